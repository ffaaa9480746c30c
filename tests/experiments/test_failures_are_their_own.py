"""One run's failure is its own: in a loop of seeds, a run whose env returns a bad value fails
alone, named with its env, step and value, while the others finish as they would alone; rewards
and observations are checked in evaluation as in training."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from typer.testing import CliRunner

from tops.cli import app
from tops.config import Config
from tops.runs import rundir
from tops.runs import train as R
from tops.seeding import stream_seed

SMALL = dict(n_envs=2, n_steps=64, eval_interval=256, eval_episodes=2, final_eval_episodes=2, progress=False)


class PoisonEnv(gym.Env):
    """A short episodic task whose reward (or observation) turns bad in envs reset with a seed in
    ``POISON``: the eval envs of one seed's evaluation, so only that run meets it."""

    POISON: set[int] = set()
    BAD: dict = {"reward": float("nan")}

    def __init__(self):
        self.observation_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.action_space = spaces.Discrete(2)
        self.t, self.poisoned = 0, False

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if seed is not None:
            self.poisoned = seed in self.POISON
        self.t = 0
        return np.zeros(2, np.float32), {}

    def step(self, action):
        self.t += 1
        obs, r = np.full(2, 0.1 * self.t, np.float32), float(action)
        if self.poisoned and self.t == 3:
            r = self.BAD.get("reward", r)
            obs = self.BAD.get("obs", obs)
        return obs, r, False, self.t >= 8, {}


gym.register("tests/Poison-v0", entry_point=PoisonEnv)


def _poison(seed: int, evaluation: int, n_envs: int = 2) -> set[int]:
    """The reset seeds of run ``seed``'s eval envs at its ``evaluation``-th evaluation."""
    base = stream_seed(seed, "eval-rounds", Config().seeding, evaluation)
    return {base + i for i in range(n_envs)}


@pytest.fixture
def poisoned(monkeypatch):
    def set_(seed, evaluation, **bad):
        monkeypatch.setattr(PoisonEnv, "POISON", _poison(seed, evaluation))
        monkeypatch.setattr(PoisonEnv, "BAD", bad or {"reward": float("nan")})
    return set_


def test_a_nan_reward_in_one_seeds_evaluation_fails_that_seed_alone(poisoned, tmp_path):
    poisoned(0, 1)
    dirs = [tmp_path / "s0", tmp_path / "s2"]
    with pytest.raises(ValueError, match="1 of 2 runs failed") as info:
        R.train_seeds("tops-npg", "tests/Poison-v0", 1024, [0, 2], dirs, **SMALL)
    msg = str(info.value)
    assert str(dirs[0]) in msg and str(dirs[1]) not in msg
    assert "returned a non-finite reward nan at step 3 of an evaluation episode" in msg and "rewards must be finite" in msg
    assert rundir.status(dirs[1]) == "done" and rundir.status(dirs[0]) == "unfinished"
    alone = R.train("tops-npg", "tests/Poison-v0", 1024, tmp_path / "alone", seed=2, **SMALL)
    for f in ("evaluations.csv", "final.json"):  # the survivor is the run it is alone
        assert (dirs[1] / f).read_bytes() == (alone / f).read_bytes(), f


@pytest.mark.parametrize("bad, words", [
    ({"reward": float("inf")}, "a non-finite reward inf"),
    ({"reward": 1e39}, "a reward beyond float32's range, 1e+39"),
    ({"obs": np.array([np.nan, 0.0], np.float32)}, "returned a non-finite observation [nan, 0.0]"),
])
def test_neighbours_inf_huge_rewards_and_nan_observations_fail_their_seed_alone(poisoned, tmp_path, bad, words):
    poisoned(2, 2, **bad)
    dirs = [tmp_path / "s0", tmp_path / "s2"]
    with pytest.raises(ValueError, match="1 of 2 runs failed") as info:
        R.train_seeds("tops-ppo", "tests/Poison-v0", 1024, [0, 2], dirs, **SMALL)
    assert words in str(info.value) and str(dirs[1]) in str(info.value)
    assert rundir.status(dirs[0]) == "done"


def test_the_command_line_names_the_failed_seed_and_finishes_the_other(poisoned, tmp_path):
    poisoned(0, 1)
    res = CliRunner().invoke(app, ["train", "--algo", "tops-npg", "--env", "tests/Poison-v0", "--seeds", "0,2",
                                   "--steps", "1024", "--eval-interval", "256", "--eval-episodes", "2",
                                   "--final-eval-episodes", "2", "--set", "n_envs=2", "--set", "n_steps=64",
                                   "--out", str(tmp_path / "runs"), "--quiet"])
    assert res.exit_code != 0
    assert "1 of 2 runs failed" in res.output and "non-finite reward nan" in res.output
    finished = [d for d in (tmp_path / "runs").iterdir() if rundir.status(d) == "done"]
    assert [json.loads((d / "config.json").read_text())["config"]["seed"] for d in finished] == [2]


def test_one_run_alone_names_its_bad_evaluation_reward(poisoned, tmp_path):
    poisoned(0, 0)
    with pytest.raises(ValueError, match="eval env [01] returned a non-finite reward nan at step 3"):
        R.train("tops-npg", "tests/Poison-v0", 512, tmp_path / "run", seed=0, **SMALL)
