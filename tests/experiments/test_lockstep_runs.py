"""Run directories of seeds trained in lockstep (``tops train --seeds``) are the run directories of
each seed alone: the same files, the same resumes, and a failing seed leaves the others whole."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import pytest
from typer.testing import CliRunner

from tops.agent import Agent
from tops.cli import app
from tops.cli_args import parse_seeds
from tops.runs import rundir
from tops.runs import checkpoints
from tops.runs import train as R
from tops.seeding import stream_seed
from tests.helpers import CountEnv

OPTS = dict(eval_interval=256, eval_episodes=2, final_eval_episodes=3, progress=False)
CASES = {
    "discrete": ("tops-ppo", "CartPole-v1", dict(n_envs=2, n_steps=64)),
    "mujoco": ("tops-npg", "InvertedPendulum-v5", dict(n_envs=1, n_steps=128, action_noise=0.1)),
    "tabular": ("mvpi-npg", "tops/GuardedMaze-v0", dict(n_envs=2, n_steps=64, gamma=0.95)),
}
SEEDS = [3, 0, 8]


class Killed(BaseException):
    pass


def _same_files(a: Path, b: Path) -> None:
    for name in ("evaluations.csv", "final.json"):
        assert (a / name).read_text() == (b / name).read_text(), (a, name)


def _solo(tmp_path: Path, case: str, seeds=SEEDS, steps: int = 768) -> list[Path]:
    algo, env, settings = CASES[case]
    return [R.train(algo, env, steps, tmp_path / f"solo{s}", seed=s, **OPTS, **settings) for s in seeds]


def _together(tmp_path: Path, case: str, name: str = "k", seeds=SEEDS, steps: int = 768, env=None) -> list[Path]:
    algo, env_id, settings = CASES[case]
    return R.train_seeds(algo, env or env_id, steps, seeds, [tmp_path / name / f"seed-{s}" for s in seeds],
                         **OPTS, **settings)


@pytest.mark.parametrize("case", sorted(CASES))
def test_seeds_in_lockstep_write_the_run_directories_of_each_seed_alone(case, tmp_path):
    for solo, together in zip(_solo(tmp_path, case), _together(tmp_path, case)):
        _same_files(solo, together)
        meta = rundir.read_config(together)
        assert meta["config"]["seed"] == rundir.read_config(solo)["config"]["seed"]
        assert (together / rundir.MODEL).exists()


def test_killed_lockstep_runs_resume_together_even_when_one_is_behind(tmp_path, monkeypatch):
    solo = _solo(tmp_path, "discrete")
    real, count = Agent.train_on, [0]

    def train_on(self, batch):
        real(self, batch)
        count[0] += 1
        if count[0] == 3 * 5 + 2:  # during the sixth batch of the three seeds
            raise Killed

    with monkeypatch.context() as m:
        m.setattr(Agent, "train_on", train_on)
        with pytest.raises(Killed):
            _together(tmp_path, "discrete")
    runs = [tmp_path / "k" / f"seed-{s}" for s in SEEDS]
    newest = checkpoints.checkpoint_files(runs[1])[-1]
    newest.unlink()  # seed 0 now stands an evaluation behind the others
    steps = {checkpoints.latest_checkpoint(r)[0]["state"]["num_timesteps"] for r in runs}
    assert len(steps) == 2
    assert R.resume_many(runs, progress=False, report=lambda s: None) == runs
    for a, b in zip(solo, runs):
        _same_files(a, b)


class Poisoned(gym.Wrapper):
    """NaN rewards from its 100th step on in the training env of seed 1 (first reset with seed 1)."""

    poisoned, t = False, 0

    def reset(self, **kw):
        if kw.get("seed") is not None:
            self.poisoned, self.t = kw["seed"] == stream_seed(1, "train-envs"), 0  # seed 1's training env
        return self.env.reset(**kw)

    def step(self, action):
        o, r, te, tr, i = self.env.step(action)
        self.t += 1
        return o, float("nan") if self.poisoned and self.t >= 100 else r, te, tr, i


def _poisoned_env():
    return Poisoned(gym.wrappers.TimeLimit(CountEnv(), 50))


def test_a_failing_seed_stops_alone_and_the_others_finish_as_alone(tmp_path):
    algo, settings = "tops-ppo", dict(n_envs=1, n_steps=64)
    seeds = [0, 1, 2]
    with pytest.raises(ValueError, match=r"1 of 3 runs failed \(the others finished\).*seed-1.*non-finite reward"):
        R.train_seeds(algo, _poisoned_env, 512, seeds, [tmp_path / "k" / f"seed-{s}" for s in seeds], **OPTS, **settings)
    for s in (0, 2):
        alone = R.train(algo, _poisoned_env, 512, tmp_path / f"solo{s}", seed=s, **OPTS, **settings)
        _same_files(alone, tmp_path / "k" / f"seed-{s}")
    failed = tmp_path / "k" / "seed-1"
    assert not rundir.is_finished(failed) and checkpoints.checkpoint_files(failed)  # its checkpoints are kept as they were


class Raising(gym.Wrapper):
    """An env that raises (not a bad value: an exception of the env's own) from its 30th step on,
    once reset with one of ``seeds``."""

    seeds: tuple = ()
    armed, t = False, 0

    def reset(self, **kw):
        if kw.get("seed") is not None:
            self.armed, self.t = kw["seed"] in self.seeds, 0
        return self.env.reset(**kw)

    def step(self, action):
        self.t += 1
        if self.armed and self.t >= 30:
            raise RuntimeError("the simulator blew up")
        return self.env.step(action)


# seed 2's training env, or the first of its first evaluation's envs (tops.seeding: the streams
# of seeds 0, 2 and 4 start far apart)
@pytest.mark.parametrize("where, armed", [("training", stream_seed(2, "train-envs")),
                                          ("evaluation", stream_seed(2, "eval-rounds"))])
def test_an_env_that_raises_fails_its_own_seed_alone(tmp_path, monkeypatch, where, armed):
    monkeypatch.setattr(Raising, "seeds", (armed,))
    factory = lambda: Raising(gym.wrappers.TimeLimit(CountEnv(), 50))  # noqa: E731
    algo, settings, seeds = "tops-ppo", dict(n_envs=1, n_steps=64), [0, 2, 4]
    with pytest.raises(ValueError, match=r"1 of 3 runs failed \(the others finished\).*seed-2: the simulator blew up"):
        R.train_seeds(algo, factory, 512, seeds, [tmp_path / "k" / f"seed-{s}" for s in seeds], **OPTS, **settings)
    for s in (0, 4):
        _same_files(R.train(algo, factory, 512, tmp_path / f"solo{s}", seed=s, **OPTS, **settings),
                    tmp_path / "k" / f"seed-{s}")
    with pytest.raises(RuntimeError, match="blew up"):  # alone, the env's own exception
        R.train(algo, factory, 512, tmp_path / "solo2", seed=2, **OPTS, **settings)


def test_an_update_that_raises_fails_its_own_seed_alone(tmp_path, monkeypatch):
    real = Agent.train_on

    def train_on(self, batch):
        if self.cfg.seed == 2 and self.iterations == 3:
            raise RuntimeError("the update blew up")
        real(self, batch)

    monkeypatch.setattr(Agent, "train_on", train_on)
    algo, settings, seeds = "tops-ppo", dict(n_envs=1, n_steps=64), [0, 2, 4]
    with pytest.raises(ValueError, match=r"1 of 3 runs failed \(the others finished\).*seed-2: the update blew up"):
        R.train_seeds(algo, "CartPole-v1", 512, seeds, [tmp_path / "k" / f"seed-{s}" for s in seeds], **OPTS, **settings)
    for s in (0, 4):
        _same_files(R.train(algo, "CartPole-v1", 512, tmp_path / f"solo{s}", seed=s, **OPTS, **settings),
                    tmp_path / "k" / f"seed-{s}")


def test_train_seeds_refuses_mismatched_or_repeated_seeds_and_directories(tmp_path):
    with pytest.raises(ValueError, match="one run directory per seed: 2 seeds, 1 directories"):
        R.train_seeds("tops-ppo", "CartPole-v1", 256, [0, 1], [tmp_path / "a"], **OPTS)
    with pytest.raises(ValueError, match="distinct"):
        R.train_seeds("tops-ppo", "CartPole-v1", 256, [0, 0], [tmp_path / "a", tmp_path / "b"], **OPTS)
    with pytest.raises(ValueError, match="distinct"):
        R.train_seeds("tops-ppo", "CartPole-v1", 256, [0, 1], [tmp_path / "a", tmp_path / "a"], **OPTS)
    assert not (tmp_path / "a").exists()


def test_parse_seeds_takes_ranges_and_lists_and_refuses_the_rest():
    assert parse_seeds("0-3") == [0, 1, 2, 3]
    assert parse_seeds("0,3,7") == [0, 3, 7]
    assert parse_seeds("0-2,10") == [0, 1, 2, 10]
    assert parse_seeds("5") == [5]
    for bad in ("", "a-b", "0-2,1", "3-1", "-1", "1.5"):
        with pytest.raises(ValueError, match="--seeds"):
            parse_seeds(bad)


def test_tops_train_seeds_writes_one_run_directory_per_seed(tmp_path):
    runner = CliRunner()
    args = ["train", "--algo", "tops-ppo", "--env", "CartPole-v1", "--steps", "256", "--eval-interval", "128",
            "--eval-episodes", "2", "--final-eval-episodes", "2", "--set", "n_envs=2", "--set", "n_steps=64", "--quiet"]
    res = runner.invoke(app, [*args, "--seeds", "0-1", "--out", str(tmp_path / "g")])
    assert res.exit_code == 0, res.output
    assert res.output.count("run directory:") == 2
    for s in (0, 1):
        meta = json.loads((tmp_path / "g" / f"seed-{s}" / "config.json").read_text())
        assert meta["config"]["seed"] == s
    res = runner.invoke(app, [*args, "--seeds", "0-1", "--seed", "3", "--out", str(tmp_path / "h")])
    assert res.exit_code == 2 and "not both" in res.output
    res = runner.invoke(app, [*args, "--seeds", "0-x", "--out", str(tmp_path / "h")])
    assert res.exit_code == 2 and "--seeds takes integers and ranges" in res.output
    res = runner.invoke(app, ["train", "--resume", str(tmp_path / "g" / "seed-0"), "--resume",
                              str(tmp_path / "g" / "seed-1"), "--steps", "384", "--quiet"])
    assert res.exit_code == 0, res.output
    for s in (0, 1):
        assert rundir.read_final(tmp_path / "g" / f"seed-{s}")["steps"] == 384


def test_a_sweep_packing_seeds_into_processes_writes_the_runs_of_one_seed_per_process(tmp_path):
    from tops.sweeps.spec import expand
    from tops.sweeps.execute import pack, run_sweep

    spec = {"algos": ["tops-ppo", "tops-npg"], "envs": ["tops/RiskChain-v0"], "seeds": 3, "steps": 256,
            "eval_interval": 128, "eval_episodes": 2, "final_eval_episodes": 2,
            "settings": {"gamma": 0.9, "n_envs": 2, "n_steps": 64}}
    groups = pack(expand(spec), 2)
    assert [[r.seed for r in g] for g in groups] == [[0, 1], [2], [0, 1], [2]]
    assert all(len({(r.algo, r.env) for r in g}) == 1 for g in groups)
    alone = run_sweep(spec, tmp_path / "one", report=lambda s: None)
    packed = run_sweep(spec, tmp_path / "packed", workers=2, seeds_per_process=3, report=lambda s: None)
    assert sorted(r["status"] for r in packed) == ["done"] * 6 == sorted(r["status"] for r in alone)
    for r in alone:
        _same_files(tmp_path / "one" / "runs" / r["name"], tmp_path / "packed" / "runs" / r["name"])
    again = run_sweep(spec, tmp_path / "packed", seeds_per_process=3, report=lambda s: None)
    assert again == []  # every run is done: nothing to run
    with pytest.raises(ValueError, match="pack must be a positive integer"):
        run_sweep(spec, tmp_path / "bad", seeds_per_process=0, report=lambda s: None)
    assert not (tmp_path / "bad").exists()
