"""A run directory is claimed whole: a new run starts only where nothing is, every checkpoint and
result carries the run's fingerprint, resume and pruning trust only the run's own files, and a
command that rewrites a run checks all it needs before it changes anything."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

import tops
from tops.cli import app
from tops.runs import rundir
from tops.runs import train as R

SMALL = dict(n_envs=2, n_steps=64, eval_interval=256, eval_episodes=2, final_eval_episodes=3, progress=False)


def _run(tmp_path, name, algo="tops-npg", seed=3, steps=1024):
    return R.train(algo, "CartPole-v1", steps, tmp_path / name, seed=seed, **SMALL)


def _files(run: Path) -> dict[str, bytes]:
    return {str(p.relative_to(run)): p.read_bytes() for p in sorted(run.rglob("*")) if p.is_file() and p.name != ".lock"}


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    """A tops-npg run (seed 3) and a tops-ppo run (seed 0), both finished with their checkpoints."""
    root = tmp_path_factory.mktemp("runs")
    return _run(root, "npg"), _run(root, "ppo", algo="tops-ppo", seed=0, steps=1536)


def _unfinished(tmp_path, src: Path, name: str) -> Path:
    """``src`` as it stood when killed just after its first checkpoint."""
    run = tmp_path / name
    shutil.copytree(src, run)
    (run / "final.json").unlink()
    (run / "model.pt").unlink()
    ckpts = sorted((run / "checkpoints").iterdir())
    for f in ckpts[1:]:
        f.unlink()
    return run


# --- a new run starts in an empty or absent directory ------------------------------------------
def test_a_new_run_refuses_a_directory_holding_another_runs_checkpoints(two_runs, tmp_path):
    _, ppo = two_runs
    out = tmp_path / "out"
    (out / "checkpoints").mkdir(parents=True)
    for f in (ppo / "checkpoints").iterdir():
        shutil.copy(f, out / "checkpoints" / f.name)
    res = CliRunner().invoke(app, ["train", "--algo", "tops-npg", "--env", "CartPole-v1", "--seed", "3",
                                   "--steps", "1024", "--out", str(out), "--quiet"])
    assert res.exit_code != 0 and "is not empty (it holds checkpoints)" in res.output
    assert not (out / "config.json").exists()


@pytest.mark.parametrize("leftover", ["final.json", "model.pt", "evaluations.csv", "notes.txt"])
def test_a_new_run_refuses_any_leftover_file(two_runs, tmp_path, leftover):
    npg, _ = two_runs
    out = tmp_path / "out"
    out.mkdir()
    if (npg / leftover).exists():
        shutil.copy(npg / leftover, out / leftover)
    else:
        (out / leftover).write_text("mine")
    with pytest.raises(ValueError, match=f"is not empty \\(it holds {leftover}\\).*new directory"):
        _run(tmp_path, "out")
    assert sorted(p.name for p in out.iterdir()) == [leftover]


def test_a_new_run_may_start_in_an_empty_directory_or_one_its_killed_start_left(tmp_path):
    (tmp_path / "empty").mkdir()
    assert rundir.read_final(_run(tmp_path, "empty", steps=256)) is not None
    (tmp_path / "locked").mkdir()
    (tmp_path / "locked" / ".lock").write_text("")  # a start killed before config.json
    assert rundir.read_final(_run(tmp_path, "locked", steps=256)) is not None


# --- every file carries the run's fingerprint; resume and pruning trust only the run's own ------
def test_every_file_a_run_writes_carries_its_fingerprint(two_runs):
    npg, ppo = two_runs
    fp = json.loads((npg / "config.json").read_text())["fingerprint"]
    assert fp != json.loads((ppo / "config.json").read_text())["fingerprint"]
    assert json.loads((npg / "final.json").read_text())["fingerprint"] == fp
    assert all(f.name.endswith(f"-{fp}.pt") for f in (npg / "checkpoints").iterdir())
    from tops.persist import read_model

    assert read_model(npg / "model.pt")["extra"]["fingerprint"] == fp
    assert read_model(sorted((npg / "checkpoints").iterdir())[-1])["extra"]["fingerprint"] == fp


@pytest.mark.parametrize("rename", [False, True], ids=["as-named", "renamed-to-this-runs-fingerprint"])
def test_resume_skips_another_runs_newer_checkpoint_and_never_prunes_it(two_runs, tmp_path, rename):
    npg, ppo = two_runs
    run = _unfinished(tmp_path, npg, "run")
    fp = json.loads((run / "config.json").read_text())["fingerprint"]
    other = sorted((ppo / "checkpoints").iterdir())[-1]  # at a higher step than any of the run's
    name = other.name.rsplit("-", 1)[0] + f"-{fp}.pt" if rename else other.name
    shutil.copy(other, run / "checkpoints" / name)
    said = []
    R.resume(run, progress=False, report=said.append)
    for f in ("evaluations.csv", "final.json"):  # the run's own numbers, as if never killed
        assert (run / f).read_bytes() == (npg / f).read_bytes(), f
    assert (run / "checkpoints" / name).read_bytes() == other.read_bytes()  # left alone
    assert tops.load(run / "model.pt").cfg.algo == "tops-npg"


def test_resume_refuses_a_run_whose_only_checkpoints_are_another_runs(two_runs, tmp_path):
    npg, ppo = two_runs
    run = _unfinished(tmp_path, npg, "run")
    shutil.rmtree(run / "checkpoints")
    shutil.copytree(ppo / "checkpoints", run / "checkpoints")
    before = _files(run)
    with pytest.raises(ValueError, match="no readable checkpoint of this run.*checkpoint\\(s\\) of other runs"):
        R.resume(run, progress=False, report=lambda s: None)
    assert _files(run) == before


def test_another_runs_final_json_is_not_taken_for_this_runs_result(two_runs, tmp_path):
    npg, ppo = two_runs
    run = tmp_path / "run"
    shutil.copytree(npg, run)
    shutil.copy(ppo / "final.json", run / "final.json")
    assert rundir.status(run) == "damaged"
    assert "belongs to another run" in rundir.result(run).excluded
    with pytest.raises(rundir.RunFileError, match="final.json belongs to another run"):
        rundir.read_final(run)


def test_another_runs_model_is_refused_by_load_evaluate_and_resume(two_runs, tmp_path):
    npg, ppo = two_runs
    run = tmp_path / "run"
    shutil.copytree(npg, run)
    shutil.copy(ppo / "model.pt", run / "model.pt")
    with pytest.raises(ValueError, match="model.pt belongs to another run"):
        R.load_run(run)
    res = CliRunner().invoke(app, ["evaluate", str(run), "--episodes", "2"])
    assert res.exit_code != 0 and "belongs to another run" in res.output
    with pytest.raises(ValueError, match="belongs to another run"):
        R.resume(run, progress=False, report=lambda s: None)


def test_a_run_made_before_fingerprints_resumes_from_its_checkpoints(two_runs, tmp_path):
    """Neighbour: an older run (no fingerprint in config.json or its files, ckpt-<step>.pt names)
    is recognised by its settings, and another run's file still is not taken for its own."""
    npg, ppo = two_runs
    run = _unfinished(tmp_path, npg, "run")
    meta = json.loads((run / "config.json").read_text())
    del meta["fingerprint"]
    (run / "config.json").write_text(json.dumps(meta))
    from tops.persist import read_model, write_model

    for f in list((run / "checkpoints").iterdir()):  # rewritten as older tops wrote them
        payload = read_model(f)
        del payload["extra"]["fingerprint"]
        write_model(f.with_name(f.name.rsplit("-", 1)[0] + ".pt"),
                    **{k: payload[k] for k in ("config", "env_id", "obs_spec", "act_spec", "state", "extra")})
        f.unlink()
    foreign = sorted((ppo / "checkpoints").iterdir())[-1]
    shutil.copy(foreign, run / "checkpoints" / (foreign.name.rsplit("-", 1)[0] + ".pt"))
    R.resume(run, progress=False, report=lambda s: None)
    assert (run / "evaluations.csv").read_bytes() == (npg / "evaluations.csv").read_bytes()


# --- validate, then change ---------------------------------------------------------------------
def test_a_longer_resume_of_a_run_with_unreadable_checkpoints_changes_nothing(two_runs, tmp_path):
    npg, _ = two_runs
    run = tmp_path / "run"
    shutil.copytree(npg, run)
    for f in (run / "checkpoints").iterdir():
        f.write_bytes(f.read_bytes()[:200])
    before = _files(run)
    res = CliRunner().invoke(app, ["train", "--resume", str(run), "--steps", "2048", "--quiet"])
    assert res.exit_code != 0 and "cannot continue to 2048 steps" in res.output and "left as it is" in res.output
    assert _files(run) == before
    assert rundir.status(run) == "done" and rundir.result(run).excluded is None


def test_a_longer_resume_in_a_directory_it_may_not_write_changes_nothing(two_runs, tmp_path, monkeypatch):
    npg, _ = two_runs
    run = tmp_path / "run"
    shutil.copytree(npg, run)
    before = _files(run)
    real = os.access
    monkeypatch.setattr(os, "access", lambda p, mode, **kw: False if Path(p) == run else real(p, mode, **kw))
    with pytest.raises(ValueError, match="is not writable"):  # as a read-only directory answers (root writes any)
        R.resume(run, steps=2048, progress=False, report=lambda s: None)
    assert _files(run) == before


def test_a_longer_resume_whose_checkpoints_are_another_runs_changes_nothing(two_runs, tmp_path):
    npg, ppo = two_runs
    run = tmp_path / "run"
    shutil.copytree(npg, run)
    shutil.rmtree(run / "checkpoints")
    shutil.copytree(ppo / "checkpoints", run / "checkpoints")
    before = _files(run)
    with pytest.raises(ValueError, match="cannot continue to 2048 steps"):
        R.resume(run, steps=2048, progress=False, report=lambda s: None)
    assert _files(run) == before
