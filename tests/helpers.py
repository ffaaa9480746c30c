"""Tiny envs with known behaviour for the tests."""

from __future__ import annotations

import contextlib
import subprocess
import sys
from pathlib import Path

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


class NanRewardEnv(CountEnv):
    """``CountEnv`` with a time limit of 20 whose reward is NaN from its ``nan_at``-th step of an
    episode on (never, by default): a run that fails at run time."""

    def __init__(self, nan_at: int | None = None):
        super().__init__()
        self.nan_at = nan_at

    def step(self, action):
        obs, r, term, _, info = super().step(action)
        if self.nan_at is not None and self.t >= self.nan_at:
            r = float("nan")
        return obs, r, term, self.t >= 20, info


def count_env(terminate_at=None, max_steps=None, continuous=False, reward=None):
    def build():
        e = CountEnv(terminate_at, continuous, reward)
        return gym.wrappers.TimeLimit(e, max_steps) if max_steps else e

    return build


def fake_run(run_dir, evaluations, steps: int, algo: str = "tops-npg", final: bool = True, **config) -> None:
    """A run directory written by hand through ``tops.runs.rundir``: ``evaluations`` is a
    list of ``(step, kind, metrics)``, every evaluation metric not given is 0; ``final``: write
    final.json (a finished run)."""
    from pathlib import Path

    from tops.runs import rundir
    from tops.objective import METRIC_NAMES

    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    rundir.write_config(run_dir, {"steps": steps, "eval_interval": 100, "eval_episodes": 2,
                                  "final_eval_episodes": 2, "env": "X-v0", "env_is_id": True,
                                  "config": {"algo": algo, "lam": 1.0, "seed": 0, "gamma": 0.99, **config}})
    rows = [rundir.Row(step, kind, {m: 0.0 for m in METRIC_NAMES} | dict(metrics),
                       {"y": 0.5} if step else {}) for step, kind, metrics in evaluations]
    rundir.write_rows(run_dir, rows)
    if final and rows:
        rundir.write_final(run_dir, rows[-1])


def sweep_entry(name: str, label: str, env: str, seed: int, steps: int, algo: str | None = None,
                grid_point: dict | None = None) -> dict:
    """One run as a sweep.json lists it (``algo`` defaults to the label)."""
    return {"name": name, "algo": algo or label, "label": label, "env": env, "seed": seed, "steps": steps,
            "grid_point": grid_point or {}}


def write_sweep(root, runs: list[dict], spec: dict | None = None):
    """``ROOT/sweep.json`` listing ``runs`` (``sweep_entry`` dicts); returns ``root``."""
    import json

    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    (root / "sweep.json").write_text(json.dumps({"spec": spec or {}, "runs": runs}))
    return root


@contextlib.contextmanager
def held_by_another_process(run: Path):
    """A separate process holding ``run``'s lock (flock on RUN_DIR/.lock) until the block ends."""
    run.mkdir(parents=True, exist_ok=True)
    code = ("import fcntl, sys, time; f = open(sys.argv[1], 'a'); fcntl.flock(f, fcntl.LOCK_EX); "
            "print('held', flush=True); sys.stdin.read()")
    proc = subprocess.Popen([sys.executable, "-c", code, str(run / ".lock")], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "held"
        yield
    finally:
        proc.stdin.close()
        proc.wait(10)
