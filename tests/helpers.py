"""Tiny envs with known behaviour for the tests."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces


class CountEnv(gym.Env):
    """obs = [t], reward = t + 1 for the step taken at time t; terminates when t reaches
    ``terminate_at`` (if given). Wrap in TimeLimit to get truncations."""

    def __init__(self, terminate_at: int | None = None, continuous: bool = False, reward=None):
        self.terminate_at = terminate_at
        self.observation_space = spaces.Box(-np.inf, np.inf, (1,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float32) if continuous else spaces.Discrete(2)
        self.reward = reward
        self.t = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.array([0.0], np.float32), {}

    def step(self, action):
        r = float(self.t + 1) if self.reward is None else self.reward
        self.t += 1
        term = self.terminate_at is not None and self.t >= self.terminate_at
        return np.array([float(self.t)], np.float32), r, term, False, {}


def count_env(terminate_at=None, max_steps=None, continuous=False, reward=None):
    def build():
        e = CountEnv(terminate_at, continuous, reward)
        return gym.wrappers.TimeLimit(e, max_steps) if max_steps else e

    return build
