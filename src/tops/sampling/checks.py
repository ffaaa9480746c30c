"""What an env may return, checked in one place for training (``sampler``) and evaluation
(``evaluate``) alike: finite observations, and finite rewards within float32's range (a batch
stores rewards as float32, where a larger one would become inf). A failure names the env, the
step and the value, and the run it belongs to (``RunFailure``), so one run's bad env fails that
run alone."""

from __future__ import annotations

import math

import numpy as np

F32_MAX = float(np.finfo(np.float32).max)
REWARD_RULE = f"rewards must be finite numbers with |r| <= {F32_MAX:.3g}"
OBS_RULE = "observations must be finite numbers"


class RunFailure(ValueError):
    """A loop of several runs met bad data from run ``run``'s envs (its message says what)."""

    def __init__(self, message: str, run: int):
        super().__init__(message)
        self.run = run


def rewards_ok(r: np.ndarray) -> bool:
    """Whether every reward of ``r`` may be taken; one sum per step, the cheap test first (a
    large sum of fine rewards fails it, and ``bad_reward`` then finds none)."""
    return abs(float(r.sum())) <= F32_MAX or bad_reward(r) is None


def bad_reward(r: np.ndarray) -> tuple[int, str] | None:
    """The first reward of ``r`` that no run may take, as ``(index, what it is)``; None if none."""
    bad = np.flatnonzero(~np.isfinite(r) | (np.abs(r) > F32_MAX))
    if not bad.size:
        return None
    j = int(bad[0])
    kind = "a non-finite reward" if not math.isfinite(r[j]) else "a reward beyond float32's range,"
    return j, f"{kind} {float(r[j])!r}"


def obs_ok(x: np.ndarray) -> bool:
    """Whether every encoded observation (a row of ``x``) is finite; one sum, the rows only if it fails."""
    return math.isfinite(float(x.sum())) or bool(np.isfinite(x).all())


def bad_obs(x: np.ndarray) -> int:
    """The first row of ``x`` (encoded observations) that is not finite."""
    return int(np.flatnonzero(~np.isfinite(np.asarray(x, np.float64).reshape(len(x), -1)).all(1))[0])
