"""Every path derived from user input stays inside its root, and an input given twice is refused
rather than counted twice."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from typer.testing import CliRunner

from tops.cli import app
from tops.persist import file_name
from tops.sweeps.execute import run_sweep


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    root = tmp_path_factory.mktemp("deep") / "a" / "b"
    spec = {"name": "paths", "algos": ["tops-npg"], "envs": ["tops/RiskChain-v0"], "seeds": 2, "steps": 512,
            "eval_interval": 256, "eval_episodes": 2, "final_eval_episodes": 2, "settings": {"gamma": 0.9},
            "grid": {"lam": [0.0, 5.0]}}
    run_sweep(spec, root / "sweep", workers=1, report=lambda _: None)
    return root / "sweep"


def _tree(root: Path) -> set[Path]:
    return {p for p in root.rglob("*")}


def _plot(*args):
    return CliRunner().invoke(app, ["plot", *map(str, args)])


@pytest.mark.parametrize("args, written", [
    (["--group", "../../x/grp=tops-npg (lam=0.0)"], "x-grp_return_mean.png"),
    (["--group", "/etc/grp=tops-npg (lam=0.0)"], "etc-grp_return_mean.png"),
    (["--metric", "train/y"], "train-y.png"),  # the form the docs give for a training statistic
])
def test_figures_named_from_user_input_stay_in_the_output_directory(sweep, args, written):
    top = sweep.parents[2]
    before = _tree(top)
    res = _plot(sweep, *args)
    assert res.exit_code == 0, res.output
    new = _tree(top) - before
    assert sweep / written in new
    assert all(sweep in p.parents for p in new), sorted(new)


def test_a_metric_no_run_logs_is_refused_and_writes_nothing(sweep):
    top = sweep.parents[2]
    before = _tree(top)
    res = _plot(sweep, "--metric", "train/../../../x/m")
    assert res.exit_code == 2 and "logs train/../../../x/m" in res.output and "Warning" not in res.output
    assert _tree(top) == before


@pytest.mark.parametrize("text, name", [("..", "unnamed"), ("a/../b", "a-b"), ("~/x", "x"), ("C:\\x", "C-x"),
                                        (".bashrc", "bashrc"), ("eval/return_mean", "eval-return_mean")])
def test_file_names_keep_no_separator_nor_parent_reference(text, name):
    out = file_name(text)
    assert out == name and "/" not in out and "\\" not in out and ".." not in out and not out.startswith(".")


def test_a_directory_given_twice_is_refused_not_counted_twice(sweep, tmp_path):
    res = _plot(sweep, "--with", sweep, "--out", tmp_path / "p")
    assert res.exit_code == 2 and "is reached twice" in res.output and "count as two seeds" in res.output
    res = CliRunner().invoke(app, ["frontier", str(sweep), "--with", str(sweep), "--out", str(tmp_path / "f")])
    assert res.exit_code == 2 and "is reached twice" in res.output
    run = next((sweep / "runs").iterdir())
    res = _plot(sweep, "--with", run, "--out", tmp_path / "q")  # a run beside its own sweep
    assert res.exit_code == 2 and "is reached twice" in res.output
    res = _plot(sweep, "--with", Path(os.path.relpath(sweep)), "--out", tmp_path / "r")  # the same, spelt otherwise
    assert res.exit_code == 2 and "is reached twice" in res.output


def test_an_out_directory_in_a_symlink_loop_is_one_clear_line(tmp_path):
    loop = tmp_path / "loop"
    os.symlink(loop, loop)
    res = CliRunner().invoke(app, ["train", "--algo", "tops-npg", "--env", "CartPole-v1", "--steps", "256",
                                   "--out", str(loop / "run"), "--quiet"])
    assert res.exit_code != 0 and "Traceback" not in res.output and "loop of symbolic links" in res.output
    res = CliRunner().invoke(app, ["sweep", "--algo", "tops-npg", "--env", "CartPole-v1", "--steps", "256",
                                   "--out", str(loop / "sw")])
    assert res.exit_code != 0 and "Traceback" not in res.output and "symbolic links" in res.output
