"""NoisyGain: one state, a continuous action whose mean-variance optimum is known in closed form.

Action ``a`` in [-1, 1], reward ``r = c (1 + eps)`` with ``c`` the executed (clipped) action and
``eps ~ N(0, 1)``: a larger action pays more on average and is riskier. Episodes are truncated
(never terminated) after ``horizon`` steps. ``E[r] = E[c]`` and ``E[r^2] = 2 E[c^2]``, so

* the per-step ``J_lambda = E[c] - lambda (2 E[c^2] - E[c]^2)`` (the objective of TOPS, MVPI and
  VARAC's reward form) is maximised by the deterministic ``c = 1 / (2 lambda)`` (1 where that exceeds 1);
* the return's ``E[G] - lambda Var(G)`` (independent steps; MVP's and VARAC's return form) is
  ``S1 E[c] - lambda S2 (2 E[c^2] - E[c]^2)`` with ``S1 = sum_t gamma^t`` and
  ``S2 = sum_t gamma^(2t)`` over the horizon, maximised by ``c = S1 / (2 lambda S2)`` (likewise).

At ``lambda = 2`` and ``gamma = 0.9`` the two optima are 0.25 and 0.473: the task tells the two
objectives apart, and a learner's final policy can be scored exactly (``objectives``).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

HORIZON = 50


class NoisyGainEnv(gym.Env):
    """The task above; ``horizon`` steps per episode."""

    def __init__(self, horizon: int = HORIZON):
        if not isinstance(horizon, int) or isinstance(horizon, bool) or horizon < 1:
            raise ValueError(f"horizon must be a positive integer, got {horizon!r}")
        self.horizon = horizon
        self.observation_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.t = 0

    def reset(self, *, seed=None, options=None):
        """Start an episode: the one state's observation (0) and an empty info."""
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(1, np.float32), {}

    def step(self, action):
        """Reward ``c (1 + eps)`` for the clipped action ``c``; truncated after ``horizon`` steps."""
        a = float(np.clip(action[0], -1.0, 1.0))
        self.t += 1
        return np.zeros(1, np.float32), a * (1.0 + self.np_random.normal()), False, self.t >= self.horizon, {}


def _sums(gamma: float, horizon: int) -> tuple[float, float]:
    return sum(gamma**t for t in range(horizon)), sum(gamma ** (2 * t) for t in range(horizon))


def optima(lam: float, gamma: float, horizon: int = HORIZON) -> dict[str, float]:
    """The two objectives' maximising actions and maximal values (``lam > 0``)."""
    if not lam > 0:
        raise ValueError(f"the optima need lam > 0, got {lam!r}")
    s1, s2 = _sums(gamma, horizon)
    # a concave objective of c on [-1, 1]: an unconstrained maximiser beyond 1 means c = 1
    step, ret = min(1.0, 1 / (2 * lam)), min(1.0, s1 / (2 * lam * s2))
    return {"step_action": step, "step_value": step - lam * step**2,
            "return_action": ret, "return_value": s1 * ret - lam * s2 * ret**2}


def objectives(agent, lam: float, gamma: float, horizon: int = HORIZON, draws: int = 200_000) -> tuple[float, float]:
    """``(J_lambda, E[G] - lam Var(G))`` of the agent's policy, exact up to the ``draws`` sampled actions."""
    obs = np.zeros((draws, 1), np.float32)
    c = np.clip(agent.act(obs)[:, 0].astype(np.float64), -1.0, 1.0)
    mean, second = c.mean(), 2.0 * (c * c).mean()
    s1, s2 = _sums(gamma, horizon)
    return mean - lam * (second - mean**2), s1 * mean - lam * s2 * (second - mean**2)
