"""Faults and bad input: hostile run names, concurrent writers, kills, damaged files, NaN,
and inputs that must give one ``error:`` line (never a traceback)."""

import contextlib
import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from tops.agent import agent_from_payload
from tops.persist import read_model
from tops.runs import checkpoints
from tops.runs import train as R
from tops.cli import app
from tops.sweeps.spec import expand
from tops.sweeps.execute import run_sweep
from tops.objective import METRIC_NAMES
from tests.helpers import fake_run, held_by_another_process

runner = CliRunner()
TINY = dict(gamma=0.9, n_envs=2, n_steps=128, eval_interval=256, eval_episodes=2, final_eval_episodes=2,
            progress=False)
ENV = "tops/RiskChain-v0"
SPEC = {"algos": ["tops-npg"], "envs": [ENV], "seeds": 1, "steps": 256, "eval_interval": 256,
        "eval_episodes": 2, "final_eval_episodes": 2, "settings": {"gamma": 0.9, "n_envs": 2, "n_steps": 128}}


def tiny_run(path: Path, steps: int = 512, **kw) -> Path:
    return R.train("tops-npg", ENV, steps, path, **{**TINY, **kw})


def rows_of(run: Path) -> list[dict]:
    return list(csv.DictReader(open(run / "evaluations.csv")))


def cli(*args: str):
    res = runner.invoke(app, list(args))
    return res, res.output


def assert_one_error_line(res, *words: str) -> None:
    assert res.exit_code == 2, res.output
    assert res.exception is None or isinstance(res.exception, SystemExit), res.exception
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    errors = [ln for ln in lines if ln.startswith("error:")]
    assert len(errors) == 1 and "Traceback" not in res.output, res.output
    for w in words:
        assert w in errors[0], errors[0]


# --- 1. run names ---------------------------------------------------------------------------
@pytest.mark.parametrize("axis", [{"env_kwargs": [{"no_such_kwarg": "/../../../../ESCAPED_RUN"}]},
                                  {"critic": ["/../../../../ESCAPED_RUN"]}])
def test_grid_values_cannot_write_outside_the_sweep(tmp_path, axis):
    spec = {**SPEC, "grid": axis}
    runs = expand(spec)
    assert all("/" not in r.name and not r.name.startswith(".") for r in runs)
    with pytest.raises(ValueError, match="nothing of the sweep has run"):  # such a value is refused up front
        run_sweep(spec, tmp_path / "sw", report=lambda s: None)
    made = {p.resolve() for p in tmp_path.rglob("*")}
    assert all(str(p).startswith(str((tmp_path / "sw").resolve())) for p in made)
    assert not list(tmp_path.rglob("ESCAPED_RUN"))


def test_run_path_refuses_names_that_leave_runs(tmp_path):
    from tops.runs.sweepdir import run_path

    for bad in ("../x", "..", "a/../../b", "/etc/x"):
        with pytest.raises(ValueError, match="would leave"):
            run_path(tmp_path, bad)


def test_duplicate_runs_are_refused_by_name():
    with pytest.raises(ValueError, match="same run more than once.*s0"):
        expand({**SPEC, "seeds": [0, 0]})


def test_grid_values_that_print_alike_get_their_own_runs():
    runs = expand({**SPEC, "grid": {"critic_lr": [1e-3, 1.0000001e-3]}})
    assert len({r.name for r in runs}) == 2


# --- 3. two writers -------------------------------------------------------------------------
def test_a_second_writer_of_a_run_directory_is_refused(tmp_path):
    run = tmp_path / "run"
    with held_by_another_process(run):
        with pytest.raises(ValueError, match="in use by another process"):
            tiny_run(run)
        res, out = cli("train", "--env", ENV, "--steps", "256", "--out", str(run), "--quiet")
        assert_one_error_line(res, "in use by another process")
    assert not (run / "config.json").exists()


def test_a_second_sweep_skips_the_runs_another_process_holds(tmp_path):
    out, said = tmp_path / "sw", []
    name = expand(SPEC)[0].name
    with held_by_another_process(out / "runs" / name):
        res = run_sweep(SPEC, out, report=said.append)
    assert res[0]["status"] == "busy" and not (out / "runs" / name / "error.txt").exists()
    assert "another process" in said[-1]


def test_atomic_writes_use_unique_temp_names(tmp_path, monkeypatch):
    import tempfile

    from tops.runs.rundir import atomic_write  # where run directories get it from

    names = []
    real = tempfile.mkstemp
    monkeypatch.setattr(tempfile, "mkstemp", lambda **kw: names.append(real(**kw)) or names[-1])
    atomic_write(tmp_path / "a.txt", "1")
    atomic_write(tmp_path / "a.txt", "2")
    assert names[0][1] != names[1][1] and (tmp_path / "a.txt").read_text() == "2"
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"]


def test_a_failed_write_leaves_the_old_file_and_no_temp(tmp_path):
    from tops.persist import atomic_write

    (tmp_path / "a").write_text("old")

    def boom(f):
        f.write(b"half")
        raise OSError("disk full")

    with pytest.raises(OSError):
        atomic_write(tmp_path / "a", boom)
    assert (tmp_path / "a").read_text() == "old" and len(list(tmp_path.iterdir())) == 1


# --- 4. finishing and resuming ----------------------------------------------------------------
def test_the_final_row_is_written_before_model_pt(tmp_path, monkeypatch):
    from tops.agent import Agent

    seen = []
    real = Agent.save

    def save(self, path, extra=None):
        if Path(path).name == "model.pt":
            seen.append([r["kind"] for r in rows_of(Path(path).parent)])
        return real(self, path, extra)

    monkeypatch.setattr(Agent, "save", save)
    tiny_run(tmp_path / "run")
    assert seen and seen[0][-1] == "final"


def test_a_finished_runs_csv_is_rebuilt_from_model_pt(tmp_path):
    run = tiny_run(tmp_path / "run")
    want = rows_of(run)
    (run / "evaluations.csv").write_text("step,kind\n")
    R.resume(run, progress=False)
    assert rows_of(run) == want


def test_resume_refuses_options_that_change_the_run(tmp_path):
    run = tiny_run(tmp_path / "run", steps=256)
    for opts, word in ((["--set", "lam=3"], "lam=3"), (["--algo", "tops-ppo"], "algo='tops-ppo'"),
                       (["--seed", "4"], "seed=4"), (["--steps", "128"], "below the run's budget")):
        res, _ = cli("train", "--resume", str(run), "--quiet", *opts)
        assert_one_error_line(res, word)


def test_resume_with_a_larger_budget_continues_and_says_so(tmp_path):
    run = tiny_run(tmp_path / "run", steps=256)
    res, out = cli("train", "--resume", str(run), "--steps", "512", "--quiet")
    assert res.exit_code == 0, out
    assert "continuing" in out and "512" in out
    steps = [int(r["step"]) for r in rows_of(run)]
    assert steps[-1] == 512 and [r["kind"] for r in rows_of(run)].count("final") == 1
    assert json.loads((run / "config.json").read_text())["steps"] == 512


def test_resume_without_a_checkpoint_says_it_starts_over(tmp_path):
    run = tiny_run(tmp_path / "run", steps=256)
    (run / "model.pt").unlink()
    (run / "final.json").unlink()
    for f in checkpoints.checkpoint_files(run):
        f.unlink()
    said = []
    R.resume(run, progress=False, report=said.append)
    assert any("starting over from step 0" in s for s in said)


def test_a_sweep_rerun_with_other_settings_never_mixes_runs(tmp_path):
    out = tmp_path / "sw"
    run_sweep(SPEC, out, report=lambda s: None)
    changed = {**SPEC, "settings": {**SPEC["settings"], "critic_lr": 1e-2}}
    said = []
    res = run_sweep(changed, out, report=said.append)
    assert [r["status"] for r in res] == ["done"]  # a new run, not "already done"
    assert "1 run directory" in said[1] and "not part of this sweep" in said[1]
    meta = json.loads((out / "sweep.json").read_text())
    run = out / "runs" / meta["runs"][0]["name"]
    assert json.loads((run / "config.json").read_text())["config"]["critic_lr"] == 1e-2


def test_a_run_directory_of_other_settings_is_refused_by_a_sweep(tmp_path):
    out = tmp_path / "sw"
    run_sweep(SPEC, out, report=lambda s: None)
    name = expand(SPEC)[0].name
    meta_path = out / "runs" / name / "config.json"
    meta = json.loads(meta_path.read_text())
    meta["fingerprint"] = "something-else"
    meta_path.write_text(json.dumps(meta))
    (out / "runs" / name / "model.pt").unlink()
    (out / "runs" / name / "final.json").unlink()
    res = run_sweep(SPEC, out, report=lambda s: None)
    assert res[0]["status"] == "failed"
    assert "other settings" in (out / "runs" / name / "error.txt").read_text()


def test_a_truncated_config_json_is_named(tmp_path):
    run = tiny_run(tmp_path / "run", steps=256)
    (run / "config.json").write_text('{"tops_version": "0.1')
    res, _ = cli("train", "--resume", str(run), "--quiet")
    assert_one_error_line(res, "config.json", "damaged")


def test_a_run_on_a_callable_env_says_how_to_resume_and_resumes_from_python(tmp_path):
    from tests.helpers import count_env

    env = count_env(terminate_at=5)
    run = R.train("tops-npg", env, 512, tmp_path / "run", **TINY)
    (run / "model.pt").unlink()
    (run / "final.json").unlink()
    res, _ = cli("train", "--resume", str(run), "--quiet")
    assert_one_error_line(res, "callable", "tops.runs.train.resume(")
    R.resume(run, env=env, progress=False)
    assert (run / "model.pt").exists() and rows_of(run)[-1]["kind"] == "final"


# --- 2. NaN and bad types never reach the weights ----------------------------------------------
class BadObsEnv:
    """A Box env whose observation turns into ``value`` at step ``at``."""

    def __init__(self, value=float("nan"), at=3, reward=1.0):
        import gymnasium as gym
        import numpy as np

        class Env(gym.Env):
            observation_space = gym.spaces.Box(-np.inf, np.inf, (2,), np.float32)
            action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

            def reset(self, *, seed=None, options=None):
                super().reset(seed=seed)
                self.t = 0
                return np.zeros(2, np.float32), {}

            def step(self, action):
                self.t += 1
                obs = np.full(2, value if self.t == at else 0.0, np.float32)
                return obs, reward if self.t == at else 0.0, self.t >= 20, False, {}

        self.cls = Env

    def __call__(self):
        return self.cls()


@pytest.mark.parametrize("value", [float("nan"), float("inf")])
def test_non_finite_observations_stop_the_run_naming_env_and_step(value):
    import tops

    agent = tops.make("tops-npg", BadObsEnv(value, at=3), n_steps=64)
    with pytest.raises(ValueError, match=r"env 0 returned a non-finite observation .* at environment step 3;"):
        agent.learn(64)


def test_a_reward_beyond_float32_is_named_with_its_step():
    import tops

    agent = tops.make("tops-npg", BadObsEnv(0.0, at=5, reward=1e200), n_steps=64)
    with pytest.raises(ValueError, match=r"env 0 returned a reward beyond float32's range, 1e\+200 at environment step 5;"):
        agent.learn(64)


@pytest.mark.parametrize("algo, key, value, word", [
    ("tops-ppo", "ent_coef", float("nan"), "finite"),
    ("tops-ppo", "ent_coef", -5, ">= 0"),
    ("tops-npg", "log_std_init", float("nan"), "finite"),
    ("tops-npg", "action_noise", float("nan"), "finite"),
    ("mvpi-npg", "mvpi_tol", float("nan"), "finite"),
    ("tops-npg", "critic_lr", float("inf"), "finite"),
    ("tops-npg", "eval_deterministic", "abc", "true or false"),
    ("tops-npg", "normalize_obs", "no", "true or false"),
    ("tops-npg", "gae_lambda", "x", "finite number"),
    ("tops-npg", "env_kwargs", "abc", "mapping"),
    ("tops-npg", "width", 2.5, "integer"),
])
def test_settings_are_checked_by_their_declared_type(algo, key, value, word):
    import tops
    from tests.helpers import count_env

    with pytest.raises(ValueError, match=f"{key} must be .*{word}"):
        tops.make(algo, count_env(continuous=True, max_steps=10), **{key: value})


def test_every_declared_range_is_enforced():
    import dataclasses

    from tops.config import Config, resolve, validate

    checked = 0
    for f in dataclasses.fields(Config):
        if "range" not in f.metadata:
            continue
        above, at_least, below, at_most = f.metadata["range"]
        bad = above if above is not None else at_least - 1
        bad = int(bad) if f.type.startswith("int") else float(bad)
        cfg = dataclasses.replace(resolve(Config(), True), **{f.name: bad})
        with pytest.raises(ValueError, match=f"^{f.name} must be"):
            validate(cfg, True)
        checked += 1
    assert checked >= 25


def _poison(monkeypatch, algo: str = "tops-npg", after: int = 1):
    """Make ``algo``'s update write NaN into the policy from its ``after``-th call on."""
    import torch

    from tops.algorithms import REGISTRY

    cls, calls = REGISTRY[algo].cls, [0]
    real = cls.update

    def update(self, batch):
        out = real(self, batch)
        calls[0] += 1
        if calls[0] >= after:
            with torch.no_grad():
                next(self.policy.parameters()).fill_(float("nan"))
        return out

    monkeypatch.setattr(cls, "update", update)


def test_non_finite_weights_stop_the_run_naming_the_iteration(tmp_path, monkeypatch):
    _poison(monkeypatch, after=2)
    with pytest.raises(ValueError, match="diverged after iteration 2 .*non-finite weights in policy"):
        tiny_run(tmp_path / "run", steps=1024)
    assert not (tmp_path / "run" / "model.pt").exists()
    for f in checkpoints.checkpoint_files(tmp_path / "run"):  # every checkpoint left is finite
        agent_from_payload(read_model(f))._check_finite("on load")


def test_a_non_finite_model_is_never_saved(tmp_path):
    import torch

    import tops

    agent = tops.make("tops-npg", ENV, gamma=0.9)
    with torch.no_grad():
        next(agent.policy.parameters())[0] = float("inf")
    with pytest.raises(ValueError, match="non-finite weights"):
        agent.save(tmp_path / "m.pt")
    assert not list(tmp_path.iterdir())


def test_flipped_tensor_bytes_inside_an_intact_zip_are_caught(tmp_path):
    import zipfile

    import torch

    import tops

    agent = tops.make("tops-npg", ENV, gamma=0.9)
    path = agent.save(tmp_path / "m.pt")
    raw = bytearray(path.read_bytes())
    w = next(agent.policy.parameters()).detach().numpy().tobytes()
    at = raw.find(w[:64])
    assert at > 0
    raw[at + 5] ^= 0xFF
    path.write_bytes(bytes(raw))
    assert zipfile.is_zipfile(path) and torch.load(path, weights_only=True)  # the zip still reads
    with pytest.raises(ValueError, match="damaged: its contents do not match"):
        tops.load(path)


def test_a_damaged_checkpoint_never_suggests_weights_only_false(tmp_path, capsys):
    run = tiny_run(tmp_path / "run")
    (run / "model.pt").unlink()
    files = checkpoints.checkpoint_files(run)
    files[-1].write_bytes(b"garbage")
    checkpoints.latest_checkpoint(run)
    err = capsys.readouterr().err
    assert files[-1].name in err and "weights_only" not in err and "trusted" not in err


# --- 5. errors a user can act on ------------------------------------------------------------------
TRAIN = ("train", "--env", ENV, "--steps", "256", "--eval-interval", "256", "--eval-episodes", "2",
         "--final-eval-episodes", "2", "--set", "gamma=0.9", "--set", "n_steps=128", "--quiet")


@pytest.mark.parametrize("setting, key, want", [("lam=3", "lam", 3), ("seed=5", "seed", 5)])
def test_set_lam_and_seed_mean_the_options(tmp_path, setting, key, want):
    res, out = cli(*TRAIN, "--out", str(tmp_path / "r"), "--set", setting)
    assert res.exit_code == 0, out
    assert json.loads((tmp_path / "r" / "config.json").read_text())["config"][key] == want


@pytest.mark.parametrize("extra, words", [
    (["--set", "gae_lambda=x"], ["gae_lambda", "finite number"]),
    (["--set", "env_kwargs=abc"], ["env_kwargs", "mapping"]),
    (["--set", "lam=3", "--lam", "2"], ["--lam"]),
    (["--set", "nokeyvalue"], ["KEY=VALUE"]),
])
def test_bad_train_settings_give_one_error_line(tmp_path, extra, words):
    res, _ = cli(*TRAIN, "--out", str(tmp_path / "r"), *extra)
    assert_one_error_line(res, *words)


def test_out_pointing_at_a_file_is_one_error_line(tmp_path):
    (tmp_path / "f").write_text("x")
    res, _ = cli(*TRAIN, "--out", str(tmp_path / "f"))
    assert_one_error_line(res, str(tmp_path / "f"), "is a file")
    res, _ = cli(*TRAIN, "--out", str(tmp_path / "f" / "sub"))
    assert_one_error_line(res, "sub")


def test_an_unwritable_output_directory_is_one_error_line(tmp_path, monkeypatch):
    import os

    import tops.persist as P

    def deny(path, *a, **kw):
        raise PermissionError(13, "Permission denied", str(path))

    monkeypatch.setattr(P.os, "open", deny)
    res, _ = cli(*TRAIN, "--out", str(tmp_path / "r"))
    assert_one_error_line(res, "Permission denied", str(tmp_path / "r"))
    monkeypatch.setattr(P.os, "open", os.open)


def write_sweep(tmp_path, text: str) -> str:
    (tmp_path / "s.yaml").write_text(text)
    return str(tmp_path / "s.yaml")


BASE = f"envs: [{ENV}]\nsteps: 256\n"


@pytest.mark.parametrize("text, words", [
    ("algos: [tops-npg\nenvs: [x]\n", ["s.yaml", "not valid YAML", "line"]),
    ("algos: tops-npg\n" + BASE, ["algos must be a non-empty list", "'tops-npg'"]),
    (f"algos: [tops-npg]\nenvs: [{ENV}]\nsteps: abc\n", ["steps must be an integer", "'abc'"]),
    ("algos: [tops-npg]\n" + BASE + "grid: {critic_lr: []}\n", ["grid axis critic_lr", "non-empty"]),
    ("algos: [tops-npg]\n" + BASE + "grid: {critic_lr: [1.0e-3, abc]}\n", ["critic_lr must be a finite number"]),
    ("algos: [tops-npg]\n" + BASE + "seeds: [0, x]\n", ["seeds must be"]),
    ("algos: [tops-npg]\n" + BASE + "settings: [1, 2]\n", ["settings must be a mapping"]),
    ("algos: [tops-npg]\n" + BASE + "env_settings: {a: 1}\n", ["env_settings must be a mapping of mappings"]),
])
def test_bad_sweep_files_give_one_error_line_naming_file_and_key(tmp_path, text, words):
    res, _ = cli("sweep", write_sweep(tmp_path, text), "--out", str(tmp_path / "o"))
    assert_one_error_line(res, "s.yaml", *words)
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("grid, words", [("critic_lr=1e-3,abc", ["critic_lr must be a finite number", "'abc'"]),
                                         ("critic_lr=", ["grid axis critic_lr", "non-empty"])])
def test_bad_grid_flags_give_one_error_line(tmp_path, grid, words):
    res, _ = cli("sweep", "--algo", "tops-npg", "--env", ENV, "--steps", "256", "--grid", grid,
                 "--out", str(tmp_path / "o"))
    assert_one_error_line(res, "--grid", *words)


# --- 6. figures and selection never hide failures --------------------------------------------------
def fake_sweep(tmp_path, scores: dict[str, float | None], failed=()) -> Path:
    """A sweep directory written by hand: one run per grid point ``critic_lr=name``; ``None`` is a
    run whose CSV has a header only."""
    out = tmp_path / "sw"
    runs = []
    for i, (name, score) in enumerate(scores.items()):
        run = out / "runs" / name
        metrics = {m: score for m in METRIC_NAMES} if score is not None else None
        fake_run(run, [(step, kind, metrics) for step, kind in ((0, "periodic"), (100, "periodic"), (100, "final"))]
                 if metrics is not None else [], 100, final=score is not None)
        if name in failed:
            (run / "error.txt").write_text("Traceback ...")
        runs.append({"name": name, "algo": "tops-npg", "env": "CartPole-v1", "grid_point": {"critic_lr": i},
                     "steps": 100})
    (out / "sweep.json").write_text(json.dumps({"spec": {}, "runs": runs}))
    return out


def test_plot_warns_and_lists_the_runs_it_leaves_out(tmp_path):
    out = fake_sweep(tmp_path, {"good": 1.0, "empty": None, "broken": None}, failed=("broken",))
    (out / "runs" / "broken" / "evaluations.csv").unlink()
    res = runner.invoke(app, ["plot", str(out)])
    assert res.exit_code == 0, res.output
    assert "warning: left out of the figures and tables: 2 run(s) (1 failed, see error.txt; 1 unfinished)" in res.output
    assert "broken (failed, see error.txt)" in res.output and "empty (unfinished)" in res.output
    assert "empty (unfinished)" in (out / "final_table.md").read_text()


def test_a_crafted_sweep_json_cannot_point_outside_runs(tmp_path):
    from tops.sweeps.selection import select_best

    out = fake_sweep(tmp_path, {"a": 1.0})
    (tmp_path / "elsewhere").mkdir()
    meta = json.loads((out / "sweep.json").read_text())
    meta["runs"][0]["name"] = "../../elsewhere"
    (out / "sweep.json").write_text(json.dumps(meta))
    res = runner.invoke(app, ["plot", str(out)])
    assert_one_error_line(res, "would leave")
    with pytest.raises(ValueError, match="would leave"):
        select_best(out, "return_mean")


def test_select_never_picks_a_nan_score(tmp_path):
    from tops.sweeps.selection import select_best

    out = fake_sweep(tmp_path, {"a": float("nan"), "b": 0.5})
    sel = select_best(out, "return_mean")
    assert sel["tops-npg"]["CartPole-v1"]["settings"] == {"critic_lr": 1}
    out2 = fake_sweep(tmp_path / "2", {"a": float("nan")})
    with pytest.raises(ValueError, match="gives a finite return_mean"):  # said, not an empty selection
        select_best(out2, "return_mean")


def test_plot_takes_any_logged_metric(tmp_path):
    out = fake_sweep(tmp_path, {"a": 1.0})
    res = runner.invoke(app, ["plot", str(out), "--metric", "y"])
    assert res.exit_code == 0, res.output
    assert (out / "y.png").exists()
    res = runner.invoke(app, ["plot", str(out), "--metric", "critic_loss"])  # a name tops logs, not these runs
    assert_one_error_line(res, "logs critic_loss")
    res = runner.invoke(app, ["plot", str(out), "--metric", "yy"])
    assert_one_error_line(res, "unknown metric 'yy'", "accepted", "critic_loss", "train/<statistic>")


class FakeRay:
    """Enough of Ray's API for ``_run_ray``: tasks run at once; ``fail`` names runs whose task
    raises on ``get`` (as one that exhausted its retries does)."""

    def __init__(self, fail):
        self.fail, self.shut, self.inited, self.tasks = set(fail), False, False, {}

    def is_initialized(self):
        return self.inited

    def init(self, **kw):
        self.inited = True

    def shutdown(self):
        self.shut = True

    def remote(self, **kw):
        tasks = self.tasks

        def wrap(fn):
            class Task:
                @staticmethod
                def remote(payload, sweep_dir):  # a payload is a group of runs (seeds in lockstep)
                    ref = payload[0]["name"]  # refs are hashable, as Ray's are
                    tasks[ref] = payload
                    return ref
            return Task
        return wrap

    def wait(self, refs, num_returns=1):
        return refs[:num_returns], refs[num_returns:]

    def get(self, ref):
        if ref in self.fail:
            raise RuntimeError("WorkerCrashedError: the worker died 4 times")
        return [{"name": p["name"], "status": "done", "seconds": 0.0, "steps": p["steps"]} for p in self.tasks[ref]]


def test_a_ray_task_that_exhausts_its_retries_fails_its_run_alone(tmp_path, monkeypatch):
    import sys

    spec = {**SPEC, "seeds": 3}
    names = [r.name for r in expand(spec)]
    fake = FakeRay(fail=[names[1]])
    monkeypatch.setitem(sys.modules, "ray", fake)
    res = run_sweep(spec, tmp_path / "sw", backend="ray", report=lambda s: None)
    assert [r["status"] for r in res] == ["done", "failed", "done"]
    assert "WorkerCrashedError" in (tmp_path / "sw" / "runs" / names[1] / "error.txt").read_text()
    assert fake.shut
