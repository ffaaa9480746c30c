"""The portfolio tasks' keywords are checked as tops' own settings are: every bad value is refused
by name, and a task too large for the exact solver still trains and is scored without a gap."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import tops
from tops.runs.exact_score import exact_point
from tops.tasks.markowitz import MAX_EXACT_ASSETS, TooManyAssets, markowitz

NAN = float("nan")


@pytest.mark.parametrize("task, kwargs, words", [
    ("tops/Portfolio-v0", {"mu": [NAN, 0.02, 0.03, 0.01]}, "finite numbers"),
    ("tops/Portfolio-v0", {"mu": [math.inf, 0.02, 0.03, 0.01]}, "finite numbers"),
    ("tops/Portfolio-v0", {"vol": [-0.15, 0.05, 0.2, 0.01]}, "volatilities >= 0"),
    ("tops/Portfolio-v0", {"vol": [NAN, 0.05, 0.2, 0.01]}, "volatilities >= 0"),
    ("tops/Portfolio-v0", {"corr": [[1.0, 0.0], [0.0, 1.0]]}, "must be a (4, 4) matrix"),
    ("tops/Portfolio-v0", {"corr": (2 * np.eye(4)).tolist()}, "ones on the diagonal"),
    ("tops/Portfolio-v0", {"corr": (np.eye(4) + np.triu(np.full((4, 4), 0.5), 1)).tolist()}, "symmetric"),
    ("tops/Portfolio-v0", {"corr": np.full((4, 4), 1.5).tolist()}, "entries in [-1, 1]"),
    ("tops/Portfolio-v0", {"mu": [0.1, 0.2]}, "shapes"),
    ("tops/Portfolio-v0", {"vol": "high"}, "vol must be"),
    ("tops/Portfolio-v0", {"steps_per_year": 0}, "steps_per_year must be a positive number"),
    ("tops/Portfolio-v0", {"horizon": 0}, "horizon must be a positive integer"),
    ("tops/RegimePortfolio-v0", {"vols": (-np.ones((3, 4))).tolist()}, "volatilities >= 0"),
    ("tops/CostlyPortfolio-v0", {"mu": [NAN] * 4}, "finite numbers"),
])
def test_bad_portfolio_keywords_are_refused_by_name(task, kwargs, words):
    with pytest.raises(ValueError, match=words.replace("(", "\\(").replace(")", "\\)").replace("[", "\\[")):
        gym.make(task, **kwargs)


def test_a_negative_volatility_is_not_taken_as_positive():
    """The reported case: vol=-v once gave the same covariance as +v."""
    with pytest.raises(ValueError, match="no sign"):
        gym.make("tops/Portfolio-v0", vol=[-0.16, 0.06, 0.2, 0.01])


def test_the_exact_solver_refuses_more_assets_than_it_enumerates():
    n = MAX_EXACT_ASSETS + 1
    with pytest.raises(TooManyAssets, match=f"at most {MAX_EXACT_ASSETS} assets; this task has {n}"):
        markowitz(np.full(n, 0.05), np.eye(n) * 0.01, 1.0)
    assert markowitz(np.linspace(0.01, 0.1, MAX_EXACT_ASSETS), np.eye(MAX_EXACT_ASSETS) * 0.01, 1.0).sum() == \
        pytest.approx(1.0)


@pytest.mark.parametrize("n", [20, 200])
def test_a_task_too_large_for_the_exact_optimum_trains_and_is_scored_without_a_gap(n):
    kwargs = {"mu": np.linspace(0.0, 0.08, n).tolist(), "vol": np.linspace(0.01, 0.3, n).tolist(),
              "corr": np.eye(n).tolist()}
    agent = tops.make("tops-ppo", "tops/Portfolio-v0", env_kwargs=kwargs, n_envs=1, n_steps=64, gamma=0.9)
    agent.learn(64)
    point = exact_point(agent, draws=2_000)
    assert "gap" not in point and "gap" not in point["deterministic"]
    assert np.isfinite([point["step_mean"], point["step_var"], point["deterministic"]["step_var"]]).all()
    assert not gym.make("tops/Portfolio-v0", **kwargs).unwrapped.exact_optimum
