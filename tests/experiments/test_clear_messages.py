"""Each case ends in one clear line that says what was wrong and what is accepted, and a
message that misled now says what it means."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

import tops
from tests.experiments.test_faults import assert_one_error_line
from tops.cli import app
from tops.runs import rundir
from tops.runs import train as R
from tops.sweeps.execute import run_sweep
from tops.sweeps.selection import best_points

SMALL = dict(n_envs=2, n_steps=64, eval_interval=256, eval_episodes=2, final_eval_episodes=2, progress=False)


def _cli(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def test_selecting_by_a_metric_one_contender_does_not_log_names_it(tmp_path):
    spec = {"name": "m", "algos": ["tops-npg", "mvp"], "envs": ["tops/RiskChain-v0"], "seeds": 1, "steps": 512,
            "eval_interval": 256, "eval_episodes": 2, "final_eval_episodes": 2, "settings": {"gamma": 0.9}}
    run_sweep(spec, tmp_path, workers=1, report=lambda s: None)
    with pytest.raises(ValueError, match="no complete run of tops-npg on tops/RiskChain-v0 \\(tops-npg\\): 1 complete "
                                         "run\\(s\\) gives a finite train/batch_discounted_return: the metric is not "
                                         "logged by that algorithm"):
        best_points(tmp_path, "train/batch_discounted_return")
    assert set(best_points(tmp_path, "j_lambda_sigma")) == {"tops-npg", "mvp"}  # a metric both log


def test_the_frontier_lists_the_runs_it_leaves_out(tmp_path):
    spec = {"name": "f", "algos": ["tops-npg"], "envs": ["tops/RiskChain-v0"], "seeds": 2, "steps": 512,
            "eval_interval": 256, "eval_episodes": 2, "final_eval_episodes": 2, "settings": {"gamma": 0.9}}
    run_sweep(spec, tmp_path, workers=1, report=lambda s: None)
    run = sorted((tmp_path / "runs").iterdir())[1]
    (run / "final.json").unlink()
    (run / "model.pt").unlink()  # as if killed before its end
    res = _cli("frontier", tmp_path, "--out", tmp_path / "fr")
    assert res.exit_code == 0 and "warning: left out of the frontier: 1 run(s) (1 unfinished)" in res.output
    assert run.name in res.output


def test_a_run_given_twice_to_resume_is_named_not_called_busy(tmp_path):
    run = R.train("tops-npg", "CartPole-v1", 256, tmp_path / "run", **SMALL)
    res = _cli("train", "--resume", run, "--resume", run)
    assert_one_error_line(res, f"--resume {run} is given twice")
    assert "in use by another process" not in res.output


@pytest.mark.parametrize("value", [np.float32(1.0), np.float64(1.0), np.int64(1)])
def test_numpy_numbers_are_settings_like_python_ones(value):
    assert tops.make("tops-ppo", "CartPole-v1", lam=value).cfg.lam == 1.0
    assert tops.make("tops-ppo", "CartPole-v1", n_steps=np.int64(64), hidden=[np.int64(32)]).cfg.hidden == (32,)


@pytest.mark.parametrize("value, words", [(np.array([1.0, 2.0]), "lam must be"), (np.bool_(True), "lam must be")])
def test_numpy_arrays_and_booleans_are_still_no_lam(value, words):
    with pytest.raises(ValueError, match=words):
        tops.make("tops-ppo", "CartPole-v1", lam=value)


@pytest.mark.parametrize("env", ["CartPole-v1", "tops/Portfolio-v0"])
def test_an_env_keyword_the_env_does_not_take_is_named_with_what_it_takes(env):
    with pytest.raises(ValueError, match=f"{env} takes no keyword 'nope' \\(env_kwargs\\); its constructor names"):
        tops.make("tops-ppo", env, env_kwargs={"nope": 1})


def test_temp_files_of_killed_writes_are_removed_when_the_run_is_next_opened(tmp_path):
    run = R.train("tops-npg", "CartPole-v1", 256, tmp_path / "run", **SMALL)
    (run / ".evaluations.csv.abc123.tmp").write_text("half a row")
    (run / "checkpoints" / ".ckpt-x.pt.def456.tmp").write_bytes(b"half a file")
    mine = run / "notes.tmp"  # not a temp file of tops' writer: kept
    mine.write_text("mine")
    R.resume(run, steps=512, progress=False, report=lambda s: None)
    assert not list(run.rglob(".*.tmp")) and mine.exists()


@pytest.mark.parametrize("sps, rss, words", [
    ({"env-random": 100.0, "protocol-tops": 0.0}, {"protocol-tops": 10.0}, "rate of protocol-tops must be a positive"),
    ({"env-random": 100.0, "protocol-tops": "fast"}, {"protocol-tops": 10.0}, "must be a positive number"),
    ({"env-random": 100.0, "protocol-tops": 50.0}, {}, "protocol-tops has no peak_rss_mb"),
    ({"protocol-tops": 50.0}, {"protocol-tops": 10.0}, "no env-random rate"),
    ([1, 2], {}, "must be mappings"),
])
def test_bench_table_names_a_zero_string_or_missing_rate(tmp_path, sps, rss, words):
    (tmp_path / "r.json").write_text(json.dumps({"env": "Hopper-v5", "median_sps": sps, "peak_rss_mb": rss}))
    (tmp_path / "m.json").write_text(json.dumps({"files": [{"file": "r.json", "commit": "abc", "date": "2026-12-25"}]}))
    assert_one_error_line(_cli("bench", "--table", tmp_path / "m.json"), words)


def test_a_cut_evaluations_file_of_a_finished_run_is_rebuilt_by_resume(tmp_path):
    run = R.train("tops-npg", "CartPole-v1", 512, tmp_path / "run", **SMALL)
    whole = (run / "evaluations.csv").read_text()
    (run / "evaluations.csv").write_text(whole[:-9])  # cut mid-row
    assert rundir.status(run) == "damaged"
    R.resume(run, progress=False, report=lambda s: None)
    assert (run / "evaluations.csv").read_text() == whole and rundir.status(run) == "done"
