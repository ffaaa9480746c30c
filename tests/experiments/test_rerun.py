"""`tops rerun`: a finished run re-trained from its directory alone gives its numbers, and a
result that is not reproduced is said to be, metric by metric."""

from __future__ import annotations

import json
import shutil

import pytest
from typer.testing import CliRunner

from tops.cli import app
from tops.runs import train as R
from tops.runs.rerun import compare_runs, rerun

OPTS = dict(eval_interval=256, eval_episodes=2, final_eval_episodes=3, progress=False)
RUN = ("tops-ppo", "InvertedPendulum-v5", 512)
SETTINGS = dict(n_steps=128, action_noise=0.1)


@pytest.fixture(scope="module")
def original(tmp_path_factory):
    algo, env, steps = RUN
    return R.train(algo, env, steps, tmp_path_factory.mktemp("orig") / "run", seed=3, **OPTS, **SETTINGS)


def test_a_rerun_from_the_directory_alone_is_byte_identical(original, tmp_path):
    res = CliRunner().invoke(app, ["rerun", str(original), "--out", str(tmp_path / "again"), "--quiet"])
    assert res.exit_code == 0, res.output
    assert "evaluations.csv: identical" in res.output and "final.json: identical" in res.output
    again = json.loads((tmp_path / "again" / "config.json").read_text())
    assert again["config"] == json.loads((original / "config.json").read_text())["config"]


def test_a_run_from_before_a_setting_reruns_as_it_ran(tmp_path):
    # a config.json written before `seeding` existed: its run used the old offsets, and so must its rerun
    algo, env, steps = RUN
    old = R.train(algo, env, steps, tmp_path / "old", seed=3, seeding="offset", **OPTS, **SETTINGS)
    meta = json.loads((old / "config.json").read_text())
    del meta["config"]["seeding"]
    (old / "config.json").write_text(json.dumps(meta))
    rerun(old, tmp_path / "again", progress=False)
    assert compare_runs(old, tmp_path / "again").same
    assert json.loads((tmp_path / "again" / "config.json").read_text())["config"]["seeding"] == "offset"


def test_a_result_that_is_not_reproduced_is_named_and_exits_1(original, tmp_path):
    tampered = tmp_path / "tampered"
    shutil.copytree(original, tampered)
    final = json.loads((tampered / "final.json").read_text())
    lines = (tampered / "evaluations.csv").read_text().splitlines()
    head, last = lines[0].split(","), lines[-1].split(",")
    col = head.index("eval/return_mean")
    last[col] = repr(float(last[col]) + 1.5)
    (tampered / "evaluations.csv").write_text("\n".join(lines[:-1] + [",".join(last)]) + "\n")
    (tampered / "final.json").write_text(json.dumps({**final, "tampered": True}))
    res = CliRunner().invoke(app, ["rerun", str(tampered), "--out", str(tmp_path / "again"), "--quiet"])
    assert res.exit_code == 1, res.output
    assert "evaluations.csv: differs" in res.output and "final.json: differs" in res.output
    step = lines[-1].split(",")[head.index("step")]
    assert f"eval/return_mean: differs from step {step} on, by up to 1.5" in res.output
    assert "eval/return_var" not in res.output  # only what differs is listed


def test_an_interrupted_rerun_resumes_in_its_own_directory(original, tmp_path):
    again = tmp_path / "again"
    again.mkdir()
    meta = json.loads((original / "config.json").read_text())  # a rerun killed before its first checkpoint
    meta["command"] = ["tops", "rerun", str(original), "--out", str(again)]
    (again / "config.json").write_text(json.dumps(meta))
    rerun(original, again, progress=False, report=lambda s: None)
    assert compare_runs(original, again).same
    with pytest.raises(ValueError, match="holds a finished rerun of .* already; a rerun always trains"):
        rerun(original, again, progress=False, report=lambda s: None)


def test_a_copy_of_the_run_is_not_taken_for_its_rerun(original, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(original, copy)
    with pytest.raises(ValueError, match="not an interrupted rerun of"):
        rerun(original, copy, progress=False, report=lambda s: None)
    assert compare_runs(original, copy).same  # nothing was written into it


def test_the_comparison_names_the_settings_and_software_that_differ(original, tmp_path):
    other = tmp_path / "other"
    shutil.copytree(original, other)
    meta = json.loads((other / "config.json").read_text())
    meta["config"]["critic_lr"] = 0.5
    meta["software"]["mujoco"] = "0.0.1"
    (other / "config.json").write_text(json.dumps(meta))
    lines = compare_runs(original, other).lines()
    assert any(x.startswith("ran under: setting critic_lr") and "0.5 (re-trained)" in x for x in lines), lines
    assert any(x.startswith("ran under: mujoco") and "0.0.1 (re-trained)" in x for x in lines), lines


@pytest.mark.parametrize("case, message", [
    ("unfinished", "is not a finished run"),
    ("itself", "is the run itself"),
    ("callable", "env-building callable"),
    ("another", "holds another run"),
])
def test_bad_reruns_are_refused_with_the_reason(original, tmp_path, case, message):
    src, out = tmp_path / "src", tmp_path / "out"
    shutil.copytree(original, src)
    if case == "unfinished":
        (src / "final.json").unlink()
        (src / "model.pt").unlink(missing_ok=True)
    elif case == "itself":
        out = src
    elif case == "another":
        out.mkdir()
        meta = json.loads((src / "config.json").read_text())
        meta["config"]["seed"] = 4
        (out / "config.json").write_text(json.dumps(meta))
    else:
        meta = json.loads((src / "config.json").read_text())
        (src / "config.json").write_text(json.dumps({**meta, "env": "<function make>", "env_is_id": False}))
    res = CliRunner().invoke(app, ["rerun", str(src), "--out", str(out), "--quiet"])
    assert res.exit_code != 0 and message in res.output, res.output


def _nudged(original, where, factor):
    """A copy of ``original`` whose last return_mean is multiplied by ``factor``."""
    shutil.copytree(original, where)
    lines = (where / "evaluations.csv").read_text().splitlines()
    head, last = lines[0].split(","), lines[-1].split(",")
    col = head.index("eval/return_mean")
    last[col] = repr(float(last[col]) * factor)
    (where / "evaluations.csv").write_text("\n".join(lines[:-1] + [",".join(last)]) + "\n")
    return where


def test_rtol_accepts_differences_in_the_last_digits_and_no_more(original, tmp_path):
    close = _nudged(original, tmp_path / "close", 1 + 1e-7)
    assert not compare_runs(original, close).same  # byte for byte, by default
    within = compare_runs(original, close, rtol=1e-6)
    assert within.same and within.differences == []
    assert "  every metric is within rtol 1e-06 of the original's" in within.lines()
    far = compare_runs(original, _nudged(original, tmp_path / "far", 1.01), rtol=1e-6)
    assert not far.same and far.differences[0].startswith("eval/return_mean: differs")
    for bad in (-1e-3, 1.0, True, "0.1"):
        with pytest.raises(ValueError, match=r"rtol must be a number in \[0, 1\)"):
            compare_runs(original, close, rtol=bad)
    res = CliRunner().invoke(app, ["rerun", "--help"])
    assert "--rtol" in res.output
