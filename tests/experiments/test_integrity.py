"""Every number is the number measured: logged rows hold what ``evaluate`` returned, a resumed run
is the run an uninterrupted one is, finished results are never lost, and tables take complete
runs of the stated budget only."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import tops
from tops.agent import Agent, merge_stats
from tops.algorithms import REGISTRY
from tops.runs import rundir
from tops.runs import sweepdir
from tops.runs import train as R
from tops.objective import METRIC_NAMES
from tests.helpers import fake_run

TINY = dict(n_envs=2, n_steps=64, eval_interval=128, eval_episodes=2, final_eval_episodes=3, progress=False)


# --- 1. evaluation metrics and training statistics never overwrite each other ------------------
@pytest.mark.parametrize("algo", sorted(REGISTRY))
def test_every_logged_evaluation_metric_is_what_evaluate_returned(algo, tmp_path, monkeypatch):
    returned = []
    real = Agent.eval_metrics

    def recording(self, *a, **kw):
        returned.append(real(self, *a, **kw))
        return returned[-1]

    monkeypatch.setattr(Agent, "eval_metrics", recording)
    run = R.train(algo, "tops/RiskChain-v0", 256, tmp_path / "run", gamma=0.9, **TINY)
    rows = rundir.read_rows(run)
    assert len(rows) == len(returned) >= 3
    for row, metrics in zip(rows, returned):
        assert row.eval == pytest.approx(metrics, rel=0, abs=0)  # every metric, exactly as returned
        assert set(row.eval) == set(METRIC_NAMES)
    assert rows[-1].train, "the training statistics are logged too, in their own namespace"
    final = rundir.read_final(run)
    assert final["metrics"] == pytest.approx(returned[-1], rel=0, abs=0)


def test_mvp_reports_its_training_returns_under_their_own_names(tmp_path):
    run = R.train("mvp", "tops/RiskChain-v0", 512, tmp_path / "run", gamma=0.9, **TINY)
    header = (run / "evaluations.csv").read_text().splitlines()[0].split(",")
    assert "train/batch_discounted_return" in header and "eval/return_mean" in header
    assert not [h for h in header if h not in ("step", "kind") and "/" not in h]  # every column namespaced


def test_two_sources_of_one_training_statistic_are_refused():
    with pytest.raises(ValueError, match="episodes"):
        merge_stats({"y": 1.0, "episodes": 3.0}, {"episodes": 2.0})
    assert merge_stats({"y": 1.0}, {"episodes": 2.0}) == {"y": 1.0, "episodes": 2.0}


def test_a_row_refuses_names_that_are_no_evaluation_metric():
    with pytest.raises(ValueError, match="unknown evaluation metric"):
        rundir.Row(0, "periodic", {"return_mean": 1.0, "y": 0.5})
    with pytest.raises(ValueError, match="namespace"):
        rundir.Row(0, "periodic", {"return_mean": 1.0}, {"train/y": 0.5})


def _legacy_mvp_run(run_dir: Path, overwritten: float) -> None:
    """A format-1 run of MVP: its training return replaced the evaluation's (as tops wrote it)."""
    run_dir.mkdir(parents=True)
    (run_dir / "config.json").write_text(json.dumps({"steps": 100, "eval_episodes": 20, "final_eval_episodes": 100,
                                                     "config": {"algo": "mvp", "lam": 1.0, "seed": 0, "gamma": 0.99}}))
    header = ["step", "kind", *METRIC_NAMES, "y", "critic_loss", "kl", "entropy", "train_return_mean",
              "train_episodes", "steps_per_second"]
    values = {m: 0.0 for m in METRIC_NAMES} | {"reward_mean": 0.5, "episode_length": 300.0, "return_var": 4.0}
    lines = [",".join(header)]
    for step, kind in ((0, "periodic"), (100, "periodic"), (100, "final")):
        row = values | {"return_mean": overwritten if step else 150.0, "episodes": 7.0 if step else 20.0}
        lines.append(",".join([str(step), kind, *(repr(row[m]) for m in METRIC_NAMES), "3.0", "", "", "0.1", "9.0",
                               "2", "123.0"]))
    (run_dir / "evaluations.csv").write_text("\n".join(lines) + "\n")
    last = dict(zip(header, lines[-1].split(",")))
    (run_dir / "final.json").write_text(json.dumps({"steps": 100, "seconds": 5.0, "metrics": last}))


def test_format_1_files_of_mvp_are_read_with_the_evaluation_metrics_it_overwrote(tmp_path):
    _legacy_mvp_run(tmp_path / "run", overwritten=12.5)
    rows = rundir.read_rows(tmp_path / "run")
    assert [r.eval["return_mean"] for r in rows] == [150.0, 150.0, 150.0]  # reward_mean x episode_length
    assert [r.eval["episodes"] for r in rows] == [20.0, 20.0, 100.0]  # from config.json
    assert rows[-1].train == {"y": 3.0, "entropy": 0.1, "episode_return_mean": 9.0, "episodes": 2.0}
    final = rundir.read_final(tmp_path / "run")
    assert final["metrics"]["return_mean"] == 150.0 and final["train"]["y"] == 3.0
    assert rundir.read_seconds(tmp_path / "run") == 5.0


def test_format_1_files_of_other_algorithms_are_read_as_written(tmp_path):
    _legacy_mvp_run(tmp_path / "run", overwritten=12.5)
    cfg = json.loads((tmp_path / "run" / "config.json").read_text())
    cfg["config"]["algo"] = "tops-npg"
    (tmp_path / "run" / "config.json").write_text(json.dumps(cfg))
    assert [r.eval["return_mean"] for r in rundir.read_rows(tmp_path / "run")] == [150.0, 12.5, 12.5]


# --- 2. a resumed run is the run it claims to be -----------------------------------------------
class Killed(BaseException):
    """Stands for a SIGKILL: nothing after it runs, nothing catches it."""


def _kill_at_batch(monkeypatch, n: int) -> None:
    real, count = Agent.train_on, [0]

    def train_on(self, batch):
        real(self, batch)
        count[0] += 1
        if count[0] == n:
            raise Killed

    monkeypatch.setattr(Agent, "train_on", train_on)


CASES = {
    "discrete": ("tops-ppo", "CartPole-v1", dict(n_envs=2, n_steps=64)),
    "mujoco": ("tops-ppo", "InvertedPendulum-v5", dict(n_envs=1, n_steps=128, action_noise=0.1)),
    "tabular": ("tops-npg", "tops/GuardedMaze-v0", dict(n_envs=2, n_steps=64, gamma=0.95)),
    "mvp-open-episodes": ("mvp", "CartPole-v1", dict(n_envs=2, n_steps=64)),
    "geometric-segments": ("mvpi-npg", "tops/RiskChain-v0",
                           dict(n_envs=2, n_steps=64, gamma=0.9, segment_length=5, segment_cut="geometric")),
    "mvpi-fresh-held-y": ("mvpi-ppo", "tops/GuardedMaze-v0",  # y and the region where it was set
                          dict(n_envs=2, n_steps=64, gamma=0.95, mvpi_inner="fresh", mvpi_max_kl=0.02)),
}


def _train(algo, env, run_dir, settings, checkpoint_every=1):
    return R.train(algo, env, 1024, run_dir, seed=7, eval_interval=256, eval_episodes=2, final_eval_episodes=3,
                   checkpoint_every=checkpoint_every, progress=False, **settings)


def _same_files(a: Path, b: Path) -> None:
    for name in ("evaluations.csv", "final.json"):
        assert (a / name).read_text() == (b / name).read_text(), name


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_killed_and_resumed_run_writes_the_files_of_an_uninterrupted_one(case, tmp_path, monkeypatch):
    algo, env, settings = CASES[case]
    whole = _train(algo, env, tmp_path / "whole", settings, checkpoint_every=2)
    batch = 64 * settings["n_envs"] if settings["n_steps"] == 64 else 128
    # kill points: inside the first interval, just after a checkpoint, between checkpoints, at the end
    for k, kill in enumerate(sorted({2, 256 // batch + 1, 3 * 256 // batch, 1024 // batch})):
        run = tmp_path / f"killed{k}"
        with monkeypatch.context() as m:
            _kill_at_batch(m, kill)
            with pytest.raises(Killed):
                _train(algo, env, run, settings, checkpoint_every=2)
        R.resume(run, progress=False, report=lambda s: None)
        _same_files(run, whole)
        assert "inexact_resumes" not in json.loads((run / "config.json").read_text())


def test_a_kill_before_the_final_evaluation_keeps_its_training_statistics(tmp_path, monkeypatch):
    whole = _train("tops-npg", "CartPole-v1", tmp_path / "whole", dict(n_envs=2, n_steps=64))
    run = tmp_path / "run"
    with monkeypatch.context() as m:
        m.setattr(rundir, "write_final", lambda *a, **k: (_ for _ in ()).throw(Killed()))
        with pytest.raises(Killed):
            _train("tops-npg", "CartPole-v1", run, dict(n_envs=2, n_steps=64))
    R.resume(run, progress=False, report=lambda s: None)
    _same_files(run, whole)
    assert rundir.read_rows(run)[-1].train["y"] == rundir.read_rows(whole)[-1].train["y"]


def test_an_env_that_cannot_be_saved_is_recorded_as_an_inexact_resume(tmp_path, monkeypatch):
    from tests.helpers import count_env

    class Opaque:  # an attribute of no plain type: its state cannot be saved
        pass

    def env_fn():
        e = count_env(max_steps=20)()
        e.unwrapped.handle = Opaque()
        return e

    settings = dict(n_envs=1, n_steps=64)
    with monkeypatch.context() as m:
        _kill_at_batch(m, 6)
        with pytest.raises(Killed):
            _train("tops-npg", env_fn, tmp_path / "run", settings)
    said = []
    R.resume(tmp_path / "run", env=env_fn, progress=False, report=said.append)
    notes = json.loads((tmp_path / "run" / "config.json").read_text())["inexact_resumes"]
    assert notes and "CountEnv.handle (Opaque)" in notes[0]["not_saved"][0]
    assert any("will not match an uninterrupted run" in s for s in said)


# --- 3. results are never destroyed or mixed ---------------------------------------------------
def _committed(tmp_path) -> Path:
    run = _train("tops-npg", "CartPole-v1", tmp_path / "run", dict(n_envs=2, n_steps=64))
    shutil.rmtree(run / "checkpoints")
    (run / "model.pt").unlink()
    return run


def test_a_committed_result_is_never_retrained_nor_deleted_by_a_longer_resume(tmp_path):
    run = _committed(tmp_path)
    before = {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()}
    with pytest.raises(ValueError, match="kept no checkpoint.*left as it is.*another directory"):
        R.resume(run, steps=5000, progress=False, report=lambda s: None)
    assert {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()} == before


def test_a_longer_resume_keeps_the_shorter_result_beside_it(tmp_path):
    run = _train("tops-npg", "CartPole-v1", tmp_path / "run", dict(n_envs=2, n_steps=64))
    first = (run / "final.json").read_text()
    R.resume(run, steps=1280, progress=False, report=lambda s: None)
    assert (run / "final-1024-steps.json").read_text() == first
    assert json.loads((run / "final.json").read_text())["steps"] >= 1280


def test_selection_refuses_contenders_without_a_complete_run(tmp_path):
    from tops.sweeps.spec import SweepSpec
    from tops.sweeps.selection import selected_spec

    spec = SweepSpec.parse({"algos": ["tops-npg", "npg"], "envs": ["CartPole-v1"], "steps": 100,
                            "grid": {"npg_step": [0.1, 1.0]}})
    with pytest.raises(ValueError, match="npg on CartPole-v1.*untuned defaults"):
        selected_spec(spec, {"tops-npg": {"CartPole-v1": {"settings": {"npg_step": 0.1}, "score": 1, "seeds": 1}}},
                      seeds=2)


def test_a_second_sweep_of_another_definition_on_one_directory_is_refused(tmp_path):
    import fcntl

    from tops.sweeps.execute import _sweep_lock

    a = {"spec": {"algos": ["a"]}, "runs": []}
    sweepdir.write_sweep(tmp_path, a)
    fd = os.open(tmp_path / ".sweep.lock", os.O_RDWR | os.O_CREAT)
    fcntl.flock(fd, fcntl.LOCK_EX)  # a sweep is running there
    try:
        with pytest.raises(ValueError, match="another tops sweep of another definition"):
            with _sweep_lock(tmp_path, {"spec": {"algos": ["b"]}, "runs": []}):
                pass
        with _sweep_lock(tmp_path, a):  # the same sweep joins in
            pass
    finally:
        os.close(fd)


def test_the_first_process_of_a_sweep_removes_its_killed_writes_and_a_joining_one_leaves_them(tmp_path):
    import fcntl

    from tops.sweeps.execute import _sweep_lock

    a = {"spec": {"algos": ["a"]}, "runs": []}
    sweepdir.write_sweep(tmp_path, a)
    (tmp_path / "selected").mkdir()
    stale = [tmp_path / ".sweep.json.x1y2.tmp", tmp_path / ".selection.json.a9.tmp"]
    keep = [tmp_path / "selected" / ".sweep.json.q.tmp", tmp_path / "notes.tmp"]  # another sweep's; not a temp file
    for f in stale + keep:
        f.write_text("half a write")
    fd = os.open(tmp_path / ".sweep.lock", os.O_RDWR | os.O_CREAT)
    fcntl.flock(fd, fcntl.LOCK_EX)  # another process runs the sweep: a joiner removes nothing
    try:
        with _sweep_lock(tmp_path, a):
            assert all(f.exists() for f in stale)
    finally:
        os.close(fd)
    with _sweep_lock(tmp_path, a):  # alone: no write of this sweep is in flight
        assert not any(f.exists() for f in stale) and all(f.exists() for f in keep)
    assert sweepdir.read_sweep(tmp_path) == a


def _table_sweep(tmp_path) -> Path:
    """Four runs of one contender stated at 200 steps: complete, unfinished, extended, empty final.json."""
    d = tmp_path / "sw"
    evals = [(0, "periodic", {"return_mean": 0.0}), (200, "periodic", {"return_mean": 5.0}),
             (200, "final", {"return_mean": 10.0})]
    fake_run(d / "runs" / "complete", evals, 200)
    fake_run(d / "runs" / "unfinished", evals[:2], 200, final=False)
    fake_run(d / "runs" / "extended", [*evals[:2], (400, "periodic", {"return_mean": 50.0}),
                                       (400, "final", {"return_mean": 99.0})], 400)
    fake_run(d / "runs" / "empty", evals, 200)
    (d / "runs" / "empty" / "final.json").write_text("")
    runs = [{"name": n, "algo": "tops-npg", "env": "X-v0", "seed": i, "steps": 200, "grid_point": {}}
            for i, n in enumerate(("complete", "unfinished", "extended", "empty"))]
    sweepdir.write_sweep(d, {"spec": {}, "runs": runs})
    return d


def test_tables_take_complete_runs_of_the_stated_budget_only_and_list_the_rest(tmp_path):
    from tops.analysis.plot import final_table, learning_table, left_out, left_out_summary

    d = _table_sweep(tmp_path)
    md, csv_path = final_table(d)
    assert "| X-v0 | tops-npg | 1 | 10 [10, 10]" in md.read_text()
    out = left_out(d)
    assert out == ["empty (damaged: " + out[0].split("(damaged: ")[1], "extended (trained to 400 steps, not the stated 200)",
                   "unfinished (unfinished)"]
    assert "final.json is damaged or cut" in out[0]
    assert left_out_summary(out, shown=2) == (
        f"3 run(s) (1 damaged; 1 trained to 400 steps, not the stated 200; 1 unfinished): {out[0]}, {out[1]}, and 1 more")
    assert left_out_summary(["a (not run)", "b (not run)", "c (unfinished)"]).startswith("3 run(s) (2 not run; 1 unfinished): a (")
    assert "| X-v0 | tops-npg | 1 |" in learning_table(d)[0].read_text()


# --- 4. sweep processes --------------------------------------------------------------------------
def test_a_worker_killed_like_an_out_of_memory_kill_fails_its_run_alone(tmp_path):
    from tops.sweeps.execute import run_sweep

    spec = {"algos": ["tops-npg"], "envs": ["tops/RiskChain-v0"], "seeds": 2, "steps": 256, "eval_interval": 128,
            "eval_episodes": 2, "final_eval_episodes": 2,
            "settings": {"gamma": 0.9, "n_envs": 2, "n_steps": 64}, "grid": {"npg_step": [0.5, 1.0]}}
    import tops.sweeps.execute as S

    real = S.run_group

    def dying(runs, sweep_dir):  # the worker of one run is killed as the kernel's OOM killer would
        if any(run["seed"] == 1 and run["grid_point"]["npg_step"] == 1.0 for run in runs):
            os.kill(os.getpid(), signal.SIGKILL)
        return real(runs, sweep_dir)

    S.run_group = dying
    try:
        results = run_sweep(spec, tmp_path, workers=2, report=lambda s: None)
    finally:
        S.run_group = real
    status = sorted(r["status"] for r in results)
    assert status == ["done", "done", "done", "failed"]
    failed = [r["name"] for r in results if r["status"] == "failed"][0]
    assert "signal 9" in (tmp_path / "runs" / failed / "error.txt").read_text()


def _children(pid: int) -> list[int]:
    try:
        return [int(c) for c in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")
def test_workers_die_with_a_killed_sweep(tmp_path):
    cmd = [shutil.which("tops") or "tops", "sweep", "--algo", "tops-npg", "--env", "CartPole-v1", "--seeds", "2",
           "--steps", "200000", "--workers", "2", "--out", str(tmp_path / "sw")]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=os.environ | {"TOPS_NUM_THREADS": "1"})
    deadline, workers = time.time() + 60, []
    while time.time() < deadline and len(workers) < 2:
        workers = _children(proc.pid)
        time.sleep(0.2)
    assert len(workers) == 2, "the sweep did not start its workers"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    deadline = time.time() + 20
    while time.time() < deadline and any(Path(f"/proc/{w}").exists() and "Z" not in _state(w) for w in workers):
        time.sleep(0.2)
    assert not [w for w in workers if Path(f"/proc/{w}").exists() and "Z" not in _state(w)]


def _state(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return "Z"


# --- 5. bad input: bounded, refused by name, never a traceback ----------------------------------
from tests.experiments.test_faults import assert_one_error_line  # noqa: E402


def _cli(*args):
    from typer.testing import CliRunner

    from tops.cli import app

    return CliRunner().invoke(app, [str(a) for a in args])


def _sweep_file(tmp_path, text: str) -> Path:
    p = tmp_path / "s.yaml"
    p.write_text(text)
    return p


BASE = "algos: [tops-npg]\nenvs: [CartPole-v1]\nsteps: 256\n"


@pytest.mark.parametrize("body, words", [
    ("settings: {seed: 5}\n", ("seed is not a setting of a sweep", "seeds")),
    ("settings: {algo: ppo}\n", ("algo is not a setting of a sweep",)),
    ("settings: {lam: -1}\n", ("lam must be", "-1")),
    ("settings: {gamma: 1.0}\n", ("gamma must be",)),
    ("env_settings: {CartPol-v1: {critic_lr: 0.1}}\n", ("env_settings", "CartPol-v1", "did you mean CartPole-v1")),
    ("algo_settings: {tops-pg: {critic_lr: 0.1}}\n", ("algo_settings", "tops-pg", "did you mean tops-npg")),
    ("pair_settings: {tops-npg: {CartPole: {critic_lr: 0.1}}}\n", ("pair_settings.tops-npg", "CartPole")),
    ("settings: {env_kwargs: {render_mode: human}}\n", ("render_mode", "headless")),
    ("settings: {env_kwargs: {max_episode_steps: 2.5}}\n", ("max_episode_steps must be a positive integer",)),
    ("grid: {critic_lr: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11]}\nseeds: 1000\n", ("11000 runs", "--max-runs")),
])
def test_bad_sweep_files_are_refused_before_anything_trains(tmp_path, body, words):
    res = _cli("sweep", _sweep_file(tmp_path, BASE + body), "--out", tmp_path / "sw")
    assert_one_error_line(res, *words)
    assert not (tmp_path / "sw" / "runs").exists() or not any((tmp_path / "sw" / "runs").iterdir())


def test_a_yaml_alias_bomb_is_refused_unexpanded(tmp_path):
    bomb = "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]\n" for p, c in zip("abcdefg", "bcdefgh"))
    res = _cli("sweep", _sweep_file(tmp_path, bomb + BASE + "settings:\n  env_kwargs:\n    big: *h\n"),
               "--out", tmp_path / "sw")
    assert res.exit_code == 2 and "expands to more than" in res.output, res.output


def test_yaml_exponents_without_a_dot_are_numbers(tmp_path):
    from tops.sweeps.spec import load_sweep

    spec = load_sweep(_sweep_file(tmp_path, BASE + "settings: {critic_lr: 1e-3}\n"))
    assert spec.settings["critic_lr"] == 1e-3


def test_selection_options_are_checked_before_the_grid_trains(tmp_path):
    f = _sweep_file(tmp_path, BASE)
    assert_one_error_line(_cli("sweep", f, "--out", tmp_path / "a", "--select", "retrun_mean"), "unknown metric")
    assert_one_error_line(_cli("sweep", f, "--out", tmp_path / "b", "--final-seeds", "3"), "--final-seeds", "--select")
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


@pytest.mark.parametrize("setting, words", [("width=1000000000", "width must be"), ("n_steps=1000000000", "n_steps must be"),
                                            ("n_envs=100000", "n_envs must be")])
def test_settings_beyond_memory_are_refused(tmp_path, setting, words):
    assert_one_error_line(_cli("train", "--algo", "tops-ppo", "--env", "CartPole-v1", "--set", setting,
                               "--out", tmp_path / "r"), words)


def test_a_seed_outside_the_seed_range_is_refused(tmp_path):
    assert_one_error_line(_cli("train", "--seed", str(2**64), "--out", tmp_path / "r"), "seed must be", "4294967295")


@pytest.mark.parametrize("edit, words", [({"steps": "4000"}, ("steps must be an integer", "'4000'")),
                                         ({"eval_interval": 0}, ("eval_interval must be an integer >= 1",))])
def test_an_edited_config_json_is_refused_by_name(tmp_path, edit, words):
    run = _committed(tmp_path)
    meta = json.loads((run / "config.json").read_text()) | edit
    (run / "config.json").write_text(json.dumps(meta))
    assert_one_error_line(_cli("train", "--resume", run), "config.json", *words)


def test_resume_into_another_directory_is_refused(tmp_path):
    run = _committed(tmp_path)
    assert_one_error_line(_cli("train", "--resume", run, "--out", tmp_path / "other"), "--out", "copy")


@pytest.mark.parametrize("damage, words", [
    (lambda p: p.write_text(p.read_text()[: len(p.read_text()) // 2 + 7]), ("evaluations.csv line", "cut or damaged")),
    (lambda p: p.write_bytes(b"\x89PNG\r\n\x1a\n\x00\xff\xfe binary"), ("not text",)),
    (lambda p: p.write_text("just,some\n1,2\n"), ("not a tops evaluations file",)),
])
def test_damaged_evaluation_files_are_named_and_left_out(tmp_path, damage, words):
    run = _committed(tmp_path)
    damage(run / "evaluations.csv")
    with pytest.raises(rundir.RunFileError) as exc:
        rundir.read_rows(run)
    assert all(w in str(exc.value) for w in words), exc.value
    assert "damaged" in rundir.result(run).excluded


def test_a_truncated_final_json_is_named(tmp_path):
    run = _committed(tmp_path)
    (run / "final.json").write_text((run / "final.json").read_text()[:40])
    with pytest.raises(rundir.RunFileError, match="final.json is damaged or cut"):
        rundir.read_final(run)


def test_a_crafted_model_without_state_is_refused(tmp_path):
    import torch

    from tops.persist import FORMAT, FORMAT_VERSION

    torch.save({"format": FORMAT, "format_version": FORMAT_VERSION, "config": {}}, tmp_path / "m.pt")
    with pytest.raises(ValueError, match="not a complete tops model.*state"):
        tops.load(tmp_path / "m.pt")


def test_a_model_file_declaring_far_more_than_it_holds_is_refused_unread(tmp_path):
    import zipfile

    path = tmp_path / "bomb.pt"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("archive/data/0", b"\0" * (200 * 2**20))
    assert path.stat().st_size < 2**20
    with pytest.raises(ValueError, match="declares 200 MiB.*refused unread"):
        tops.load(path)


def test_a_model_on_an_env_of_other_spaces_is_named(tmp_path):
    agent = tops.make("tops-ppo", "InvertedPendulum-v5", n_steps=64)
    agent.save(tmp_path / "m.pt")
    with pytest.raises(ValueError, match=r"observation space Box of shape \(4,\).*\(9,\)"):
        tops.load(tmp_path / "m.pt", env="InvertedDoublePendulum-v5").evaluate(1)


def test_evaluating_an_unfinished_run_says_which_checkpoint(tmp_path, monkeypatch):
    with monkeypatch.context() as m:
        _kill_at_batch(m, 6)
        with pytest.raises(Killed):
            _train("tops-npg", "CartPole-v1", tmp_path / "run", dict(n_envs=2, n_steps=64))
    res = _cli("evaluate", tmp_path / "run", "--episodes", "2")
    assert res.exit_code == 0 and "unfinished; using its newest checkpoint ckpt-" in res.output, res.output


def test_an_env_that_never_ends_an_evaluation_episode_is_named(monkeypatch):
    from tests.helpers import count_env
    from tops.sampling import evaluate as E

    monkeypatch.setattr(E, "MAX_EPISODE_STEPS", 300)
    agent = tops.make("tops-npg", count_env(), n_envs=2, n_steps=16)
    with pytest.raises(ValueError, match="has not ended an evaluation episode in 300 steps.*time limit"):
        agent.evaluate(2)


@pytest.mark.parametrize("bad, words", [(None, "reward None"), (lambda: [1.0, 2.0], "reward [1.0, 2.0]"),
                                        ("obs", "shape (2,)")])
def test_an_env_returning_a_bad_reward_or_observation_is_named(bad, words):
    import gymnasium as gym
    import numpy as np

    from tests.helpers import count_env

    class Bad(gym.Wrapper):
        def step(self, action):
            o, r, te, tr, i = self.env.step(action)
            if bad == "obs":
                return np.zeros(2, np.float32), r, te, tr, i
            return o, (bad() if callable(bad) else bad), te, tr, i

    agent = tops.make("tops-npg", lambda: Bad(count_env(max_steps=10)()), n_envs=1, n_steps=16)
    with pytest.raises(ValueError, match=words.replace("(", r"\(").replace(")", r"\)").replace("[", r"\[").replace("]", r"\]")):
        agent.learn(16)


def test_nan_observations_in_evaluation_and_in_act_are_refused():
    import gymnasium as gym
    import numpy as np

    from tests.helpers import count_env

    class NanObs(gym.ObservationWrapper):
        def observation(self, o):
            return np.full_like(o, np.nan) if o[0] >= 3 else o

    agent = tops.make("tops-npg", lambda: NanObs(count_env(max_steps=10)()), n_envs=1, n_steps=16)
    with pytest.raises(ValueError, match="non-finite observation"):
        agent.evaluate(1)
    with pytest.raises(ValueError, match="finite"):
        agent.act(np.array([np.nan], np.float32))


@pytest.mark.parametrize("obs, words", [("float", "state index"), ("negative", "outside the observation space")])
def test_a_tabular_agent_refuses_states_that_are_not_its_own(obs, words):
    import numpy as np

    agent = tops.make("tops-npg", "tops/RiskChain-v0", gamma=0.9)
    value = np.array([1.5]) if obs == "float" else np.array([-1])
    with pytest.raises(ValueError, match=words):
        agent.act(value)
    with pytest.raises(ValueError, match=words):
        agent.action_probabilities(value)


def test_verify_refuses_a_plot_path_in_a_missing_directory_before_running(tmp_path):
    res = _cli("verify", "--instances", "1", "--plot", tmp_path / "missing" / "v.png")
    assert_one_error_line(res, "does not exist")


# --- the whole: a sweep killed at random moments -------------------------------------------------
KILL_SWEEP = {"algos": ["tops-ppo", "mvpi-npg"], "envs": ["InvertedPendulum-v5", "CartPole-v1"], "seeds": 2,
              "steps": 20_000, "eval_interval": 5_000, "eval_episodes": 5, "final_eval_episodes": 10,
              "settings": {"n_steps": 512}, "env_settings": {"InvertedPendulum-v5": {"action_noise": 0.1}}}


def _sweep_cmd(spec_file: Path, out: Path) -> list[str]:
    return [shutil.which("tops") or "tops", "sweep", str(spec_file), "--out", str(out), "--workers", "2"]


@pytest.mark.slow
def test_a_sweep_killed_at_random_moments_writes_the_files_of_an_uninterrupted_one(tmp_path):
    import random

    import yaml

    spec_file = tmp_path / "s.yaml"
    spec_file.write_text(yaml.safe_dump(KILL_SWEEP))
    env = os.environ | {"TOPS_NUM_THREADS": "1"}
    start = time.monotonic()
    subprocess.run(_sweep_cmd(spec_file, tmp_path / "whole"), check=True, env=env, capture_output=True)
    whole = time.monotonic() - start
    rng, kills, runs = random.Random(0), 0, tmp_path / "killed" / "runs"
    while not (runs.exists() and len(list(runs.glob("*/final.json"))) == 8):
        proc = subprocess.Popen(_sweep_cmd(spec_file, tmp_path / "killed"), env=env, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        try:  # six kills at random moments, then the sweep may finish; the moments scale with the uninterrupted
            # sweep's time (so a faster machine or build still gets killed), and three of them fit in 0.9 of it
            assert proc.wait(timeout=rng.uniform(0.05, 0.3) * whole if kills < 6 else None) == 0
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGKILL)
            proc.wait()
            kills += 1
    assert kills >= 3
    names = sorted(p.name for p in (tmp_path / "whole" / "runs").iterdir())
    assert names == sorted(p.name for p in (tmp_path / "killed" / "runs").iterdir()) and len(names) == 8
    for name in names:
        _same_files(tmp_path / "killed" / "runs" / name, tmp_path / "whole" / "runs" / name)


def test_files_are_written_with_an_ordinary_mode(tmp_path):
    from tops.persist import UMASK, atomic_write

    atomic_write(tmp_path / "f.txt", "x")
    assert (tmp_path / "f.txt").stat().st_mode & 0o777 == 0o666 & ~UMASK != 0o600
