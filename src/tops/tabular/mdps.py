"""Finite MDPs to run the exact tools and the learners on: random MDPs, the RiskChain of the MVPI
paper, and ``TabularMDPEnv``, a finite MDP as a Gymnasium env whose transitions follow
``sigma_pi`` (conventions as in ``tops.tabular.exact``).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..objective import check_gamma
from .exact import validate_mdp

RISK_CHAIN_ID = "tops/RiskChain-v0"
RANDOM_MDP_ID = "tops/RandomMDP-v0"

# --------------------------------------------------------------------------- example MDPs


def random_mdp(
    n_states: int = 6,
    n_actions: int = 3,
    rng: np.random.Generator | int | None = None,
    reward: str = "uniform",
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A random MDP ``(P, R, mu0)``: ``P[s, a] ~ Dirichlet(1)``, ``mu0 ~ Dirichlet(1)``.

    ``reward="uniform"`` draws ``R ~ U[0, 1]``, ``"normal"`` draws ``R ~ N(0, 1)``. ``rng`` is a
    numpy Generator, an int seed, or None (fresh entropy).
    """
    if n_states < 1 or n_actions < 1:
        raise ValueError(f"n_states and n_actions must be >= 1, got {n_states}, {n_actions}")
    if reward not in ("uniform", "normal"):
        raise ValueError(f"reward must be 'uniform' or 'normal', got {reward!r}")
    rng = np.random.default_rng(rng)
    P = rng.dirichlet(np.ones(n_states), size=(n_states, n_actions))
    if reward == "uniform":
        R = rng.uniform(0.0, 1.0, size=(n_states, n_actions))
    else:
        R = rng.normal(0.0, 1.0, size=(n_states, n_actions))
    mu0 = rng.dirichlet(np.ones(n_states))
    return P, R, mu0


def risk_chain(gamma: float = 0.9) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The RiskChain MDP of the MVPI paper's code as ``(P, R, mu0)``.

    States s0..s3, actions a0, a1. From s0, a0 leads to s1 or s2 with probability 1/2 each
    and a1 leads to s3, both paying 0; leaving s1 pays +1, leaving s2 or s3 pays -1, and
    every action there returns to s0. Start at s0. So a0 is a fair coin (mean 0) and a1 a
    sure loss of 1, with less volatility: with
    ``nu(s0) = 1 / (1 + gamma)``, ``J_lambda(a0) = -lam gamma / (1 + gamma)`` and
    ``J_lambda(a1) = -gamma / (1 + gamma) - lam gamma / (1 + gamma)^2``, so a1 is optimal
    iff ``lam > (1 + gamma) / gamma``. The dynamics do not depend on ``gamma``; it is
    validated only, so that the call and its threshold read with the discount in use.
    """
    check_gamma(gamma)
    P = np.zeros((4, 2, 4))
    P[0, 0, 1] = P[0, 0, 2] = 0.5
    P[0, 1, 3] = 1.0
    P[1:, :, 0] = 1.0
    R = np.zeros((4, 2))
    R[1, :] = 1.0
    R[2:, :] = -1.0
    mu0 = np.array([1.0, 0.0, 0.0, 0.0])
    return P, R, mu0


# --------------------------------------------------------------------------- gymnasium env


class TabularMDPEnv(gym.Env):
    """A finite MDP ``(P, R, mu0)`` as a gymnasium env whose transitions follow ``sigma_pi``.

    ``reset`` draws ``s0 ~ mu0``; ``step(a)`` pays ``R[s, a]`` and moves to ``s' ~ P[s, a]``.
    After every step the episode is truncated with probability ``1 - gamma`` (never
    terminated), returning the true next state ``s'`` so that a learner bootstraps through
    the cut; the next ``reset`` restarts from ``mu0``. A geometric restart with rate
    ``1 - gamma`` is what makes the sampled (s, a) pairs distributed as the normalised
    discounted occupancy ``sigma_pi`` (paper §2). ``max_episode_steps`` adds an optional
    hard truncation. The MDP is kept as attributes ``P``, ``R``, ``mu0``, ``gamma`` so the
    exact tools can be applied to ``env.unwrapped``.

    ``restart=False`` turns the random restarts off: episodes then run to ``max_episode_steps``
    (required), and the discounted return of an episode approximates ``G`` (up to
    ``gamma ** max_episode_steps``), which is what the trajectory-based baselines (VARAC, MVP)
    need: with random restarts an episode's return is not a sample of the discounted ``G``.
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        P: Any,
        R: Any,
        mu0: Any,
        gamma: float,
        max_episode_steps: int | None = None,
        restart: bool = True,
    ) -> None:
        self.P, self.R, self.mu0, self.gamma = validate_mdp(P, R, mu0, gamma)
        if not restart and max_episode_steps is None:
            raise ValueError("restart=False needs max_episode_steps (episodes would never end)")
        self.restart = bool(restart)
        if max_episode_steps is not None and (
            not isinstance(max_episode_steps, (int, np.integer)) or max_episode_steps < 1
        ):
            raise ValueError(f"max_episode_steps must be None or an integer >= 1, got {max_episode_steps!r}")
        self.max_episode_steps = max_episode_steps
        n_states, n_actions = self.R.shape
        self.observation_space = spaces.Discrete(n_states)
        self.action_space = spaces.Discrete(n_actions)
        # Cumulative tables, pinned to end at exactly 1, for inverse-CDF sampling.
        self._next_cdf = np.cumsum(self.P, axis=2)
        self._next_cdf /= self._next_cdf[..., -1:]
        self._start_cdf = np.cumsum(self.mu0) / self.mu0.sum()
        self._state: int | None = None
        self._steps = 0

    def _draw(self, cdf: np.ndarray) -> int:
        """Sample an index from the distribution with cumulative table ``cdf``."""
        index = int(np.searchsorted(cdf, self.np_random.random(), side="right"))
        return min(index, cdf.size - 1)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[int, dict[str, Any]]:
        """Start an episode at ``s0 ~ mu0``; ``seed`` reseeds the env's generator."""
        super().reset(seed=seed)
        self._state = self._draw(self._start_cdf)
        self._steps = 0
        return self._state, {}

    def step(self, action: Any) -> tuple[int, float, bool, bool, dict[str, Any]]:
        """Take ``action``: reward ``R[s, a]``, next state ``s' ~ P[s, a]``, random truncation."""
        if self._state is None:
            raise RuntimeError("call reset() before step()")
        if not self.action_space.contains(action):
            raise ValueError(f"action must be an integer in [0, {self.action_space.n}), got {action!r}")
        state, action = self._state, int(action)
        reward = float(self.R[state, action])
        self._state = self._draw(self._next_cdf[state, action])
        self._steps += 1
        truncated = self.restart and bool(self.np_random.random() < 1.0 - self.gamma)
        if self.max_episode_steps is not None and self._steps >= self.max_episode_steps:
            truncated = True
        return self._state, reward, False, truncated, {}


def make_env_fn(P: Any, R: Any, mu0: Any, gamma: float, **env_kwargs: Any) -> Callable[[], TabularMDPEnv]:
    """A zero-argument callable that builds ``TabularMDPEnv(P, R, mu0, gamma, **env_kwargs)``.

    The MDP is validated now, so a bad one fails here and not inside a worker. The
    callable is a ``functools.partial`` and therefore picklable.
    """
    P, R, mu0, gamma = validate_mdp(P, R, mu0, gamma)
    return functools.partial(TabularMDPEnv, P, R, mu0, gamma, **env_kwargs)


def risk_chain_env(gamma: float = 0.9, horizon: int | None = None, restart: bool = True) -> TabularMDPEnv:
    """The RiskChain env (``risk_chain``) with restarts at rate ``1 - gamma``; ``horizon`` caps
    episodes at that many steps, and ``restart=False`` with a ``horizon`` gives fixed-length
    episodes, for the return-based methods. (``horizon`` is ``TabularMDPEnv``'s
    ``max_episode_steps``, named apart because ``gym.make`` keeps that keyword for itself.)"""
    return TabularMDPEnv(*risk_chain(gamma), gamma, max_episode_steps=horizon, restart=restart)


def random_mdp_env(instance: int = 0, n_states: int = 6, n_actions: int = 3, reward: str = "uniform",
                   gamma: float = 0.9, horizon: int | None = None, restart: bool = True) -> TabularMDPEnv:
    """Random MDP number ``instance`` (``random_mdp(n_states, n_actions, rng=instance, reward=reward)``,
    the MDPs of ``tops verify``) as an env with restarts at rate ``1 - gamma``, registered as
    ``tops/RandomMDP-v0`` so that runs on it are run directories that ``tops frontier`` scores
    exactly; ``horizon`` and ``restart`` as for ``risk_chain_env``."""
    if not isinstance(instance, int) or isinstance(instance, bool) or instance < 0:
        raise ValueError(f"instance must be an integer >= 0 (the random MDP's seed), got {instance!r}")
    return TabularMDPEnv(*random_mdp(n_states, n_actions, rng=instance, reward=reward), gamma,
                         max_episode_steps=horizon, restart=restart)
