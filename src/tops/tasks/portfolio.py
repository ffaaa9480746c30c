"""Portfolio choice, where mean-variance comes from: three tasks whose risk-averse optimum is
known (``tops.tasks.markowitz``).

Four asset classes, with annual means, volatilities and correlations of the order seen for
equities, government bonds, a commodity index and cash (illustrative round numbers, generated
here; nothing is downloaded). One step is ``1 / steps_per_year`` of a year (default: one year, an
annual rebalancing): means and covariances scale by it, so the per-step ``J_lambda`` of every
portfolio scales too but the optimal portfolio at each ``lam`` does not. Returns are simple
returns drawn from a normal distribution.

**Action to weights.** The action is a Box ``[-1, 1]^n``; executed actions are clipped to it and
mapped to long-only weights on the simplex by ``w_i = (a_i + 1) / sum_j (a_j + 1)`` (all ``-1``:
equal weights). Every portfolio has such an action, a corner included (``a = +1`` on one asset,
``-1`` on the others), and the map is invariant to scaling ``a + 1``.

- ``tops/Portfolio-v0``: i.i.d. returns ``N(mu, Sigma)``; the observation is a constant. The
  reward is ``w . r``; the optimum of the per-step ``J_lambda`` is the Markowitz portfolio
  ``argmax w . mu - lam w' Sigma w`` (a policy's own randomness only adds variance).
- ``tops/RegimePortfolio-v0``: a bull, bear or calm regime, observed (one-hot), with its own
  ``mu_s``, ``Sigma_s`` and a Markov transition matrix that actions do not move; episodes start
  in the chain's stationary distribution, so every step's regime is distributed as the
  occupancy ``d``. The optimum couples the regimes (``markowitz.regime_optimum``).
- ``tops/CostlyPortfolio-v0``: the i.i.d. returns with a transaction cost ``cost`` per unit of
  turnover ``sum_i |w_i - h_i|``, where ``h`` are the holdings the last step's returns left (the
  last weights, drifted: ``h_i = w_i (1 + r_i) / (1 + w . r)``); episodes start in cash and the
  observation is ``h``. Sequential, with no closed form; the frictionless Markowitz optimum bounds
  its ``J_lambda`` from above (costs lower every step's mean, and the variance of a mixture is at
  least the mean of its parts' variances).

Episodes are cut by a time limit (``horizon`` steps, default 40), never terminated.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import markowitz

ASSETS = ("equities", "bonds", "commodities", "cash")

# Annual figures, illustrative: means, volatilities, correlations.
MU = np.array([0.07, 0.03, 0.04, 0.02])
VOL = np.array([0.16, 0.06, 0.18, 0.01])
CORR = np.array([[1.0, 0.1, 0.3, 0.0],
                 [0.1, 1.0, 0.0, 0.2],
                 [0.3, 0.0, 1.0, 0.0],
                 [0.0, 0.2, 0.0, 1.0]])

REGIMES = ("bull", "bear", "calm")
REGIME_MU = np.array([[0.14, 0.02, 0.06, 0.02],
                      [-0.10, 0.05, -0.02, 0.02],
                      [0.06, 0.03, 0.03, 0.02]])
REGIME_VOL = np.array([[0.12, 0.05, 0.16, 0.01],
                       [0.25, 0.07, 0.25, 0.01],
                       [0.10, 0.04, 0.12, 0.005]])
REGIME_CORR = np.array([CORR,
                        [[1.0, -0.3, 0.5, 0.0],  # bear: flight to bonds, equities and commodities fall together
                         [-0.3, 1.0, -0.1, 0.2],
                         [0.5, -0.1, 1.0, 0.0],
                         [0.0, 0.2, 0.0, 1.0]],
                        CORR])
# Rows: from bull, bear, calm; columns: to bull, bear, calm (per year).
REGIME_P = np.array([[0.75, 0.10, 0.15],
                     [0.25, 0.50, 0.25],
                     [0.20, 0.10, 0.70]])


MAX_ASSETS = 1024  # a task's assets (its exact optimum is computed for up to markowitz.MAX_EXACT_ASSETS)


def covariance(vol, corr) -> np.ndarray:
    """The covariance matrix of volatilities ``vol`` (finite, >= 0) and correlations ``corr`` (a
    symmetric matrix with unit diagonal and entries in [-1, 1]); ``ValueError`` naming what is wrong."""
    try:
        vol, corr = np.asarray(vol, np.float64), np.asarray(corr, np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"vol must be a list of numbers and corr a square matrix of numbers, got {vol!r}, {corr!r}") from None
    if vol.ndim != 1 or not 1 <= vol.size <= MAX_ASSETS:
        raise ValueError(f"vol must be a list of 1 to {MAX_ASSETS} volatilities, one per asset, got shape {vol.shape}")
    if not (np.isfinite(vol).all() and (vol >= 0).all()):
        raise ValueError(f"vol must hold finite volatilities >= 0 (a standard deviation has no sign), got {vol.tolist()}")
    if corr.shape != (vol.size, vol.size):
        raise ValueError(f"corr must be a ({vol.size}, {vol.size}) matrix for {vol.size} assets, got shape {corr.shape}")
    if not (np.isfinite(corr).all() and np.allclose(corr, corr.T) and np.allclose(np.diag(corr), 1.0)
            and np.abs(corr).max() <= 1.0 + 1e-12):
        raise ValueError("corr must be a correlation matrix: symmetric, ones on the diagonal, entries in [-1, 1]")
    return corr * np.outer(vol, vol)


def action_to_weights(action) -> np.ndarray:
    """Long-only simplex weights of Box actions ``(..., n)``: ``(a + 1) / sum(a + 1)`` after clipping
    to ``[-1, 1]``; equal weights where every ``a_i`` is -1."""
    a = np.clip(np.asarray(action, np.float64), -1.0, 1.0) + 1.0
    total = a.sum(-1, keepdims=True)
    flat = total <= 0.0
    return np.where(flat, 1.0 / a.shape[-1], a / np.where(flat, 1.0, total))


def weights_to_action(weights) -> np.ndarray:
    """An action whose weights are ``weights`` (the largest weight's entry at +1)."""
    w = np.asarray(weights, np.float64)
    return 2.0 * w / w.max(-1, keepdims=True) - 1.0


def _check_settings(steps_per_year: float, horizon: int) -> None:
    if not (isinstance(steps_per_year, (int, float)) and math.isfinite(steps_per_year) and steps_per_year > 0):
        raise ValueError(f"steps_per_year must be a positive number (1: annual steps, 12: monthly), got "
                         f"{steps_per_year!r}")
    if not (isinstance(horizon, int) and horizon >= 1):
        raise ValueError(f"horizon must be a positive integer number of steps, got {horizon!r}")


class _PortfolioBase(gym.Env):
    """Shared Box action space, the step's return draw and the exact-frontier interface that
    ``tops frontier`` reads (``exact_frontier``, ``objective_gap``)."""

    metadata = {"render_modes": []}

    def __init__(self, mu, sigma, steps_per_year: float, horizon: int):
        _check_settings(steps_per_year, horizon)
        mu, sigma = markowitz.check_problem(mu, sigma, 0.0)
        self.steps_per_year, self.horizon = float(steps_per_year), horizon
        self.n_assets = mu.shape[-1]
        self.action_space = spaces.Box(-1.0, 1.0, (self.n_assets,), np.float32)
        self.t = 0

    def _draw(self, mu: np.ndarray, chol: np.ndarray) -> np.ndarray:
        return mu + chol @ self.np_random.standard_normal(mu.size)

    def _weights(self, action) -> np.ndarray:
        a = np.asarray(action, np.float64)
        if a.shape != (self.n_assets,) or not np.isfinite(a).all():
            raise ValueError(f"an action is {self.n_assets} finite numbers (one per asset: {', '.join(ASSETS)}), "
                             f"got {np.asarray(action).tolist()!r}")
        return action_to_weights(a)

    # --- exact answers: per-step moments of the optimum at each lam, and a policy's gap to it
    def optimum(self, lam: float) -> dict:
        raise NotImplementedError

    def exact_frontier(self, lams) -> list[dict]:
        """The optimum of the per-step ``J_lambda`` at each ``lam`` and where it sits: per-step
        ``mean`` and ``var``, ``return_mean`` and ``return_std`` of an episode, ``j``, ``weights``."""
        return [self.optimum(float(lam)) for lam in np.atleast_1d(np.asarray(lams, np.float64))]

    @property
    def exact_optimum(self) -> bool:
        """Whether ``optimum`` can be computed (at most ``markowitz.MAX_EXACT_ASSETS`` assets); the
        exact scores and frontiers of ``tops`` skip the gap where it cannot."""
        return self.n_assets <= markowitz.MAX_EXACT_ASSETS

    def objective_gap(self, lam: float, j: float) -> float:
        """``(J* - J) / (J* - J(1/n))``: 0 at the optimum, 1 for no better than equal weights."""
        best = self.optimum(lam)["j"]
        naive = self.naive_j(lam)
        return (best - j) / (best - naive) if best - naive > 1e-15 else math.nan

    def naive_j(self, lam: float) -> float:
        raise NotImplementedError

    def _step_moments(self, act, obs: np.ndarray, draws: int, mu: np.ndarray, sigma: np.ndarray) -> tuple[float, float]:
        """Mean and second moment of a step's reward at observation ``obs``: exact over the returns
        (``N(mu, sigma)``), an average over ``draws`` of the policy's actions ``act(obs batch)``."""
        w = action_to_weights(np.asarray(act(np.repeat(obs[None], draws, 0)), np.float64))
        a = w @ mu
        return float(a.mean()), float((np.einsum("bi,ij,bj->b", w, sigma, w) + a * a).mean())


class PortfolioEnv(_PortfolioBase):
    """``tops/Portfolio-v0``: i.i.d. asset returns ``N(mu, Sigma)`` per step, reward ``w . r``."""

    def __init__(self, mu=None, vol=None, corr=None, steps_per_year: float = 1, horizon: int = 40):
        mu = MU if mu is None else mu
        sigma = covariance(VOL if vol is None else vol, CORR if corr is None else corr)
        super().__init__(mu, sigma, steps_per_year, horizon)
        self.mu = np.asarray(mu, np.float64) / self.steps_per_year
        self.sigma = sigma / self.steps_per_year
        self._chol = np.linalg.cholesky(self.sigma + 1e-18 * np.eye(self.n_assets))
        self.observation_space = spaces.Box(-1.0, 1.0, (1,), np.float32)

    def reset(self, *, seed=None, options=None):
        """Start an episode: the constant observation (0) and an empty info."""
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(1, np.float32), {}

    def step(self, action):
        """One period at the action's weights ``w``: reward ``w . r`` for returns ``r ~ N(mu, Sigma)``;
        truncated after ``horizon`` steps."""
        w = self._weights(action)
        r = self._draw(self.mu, self._chol)
        self.t += 1
        return np.zeros(1, np.float32), float(w @ r), False, self.t >= self.horizon, {"weights": w}

    def optimum(self, lam: float) -> dict:
        """The Markowitz optimum of the per-step ``J_lambda`` at ``lam`` (an ``exact_frontier`` entry)."""
        w = markowitz.markowitz(self.mu, self.sigma, lam)
        mean, var = float(w @ self.mu), float(w @ self.sigma @ w)
        return {"lam": lam, "mean": mean, "var": var, "j": mean - lam * var, "weights": w,
                "return_mean": self.horizon * mean, "return_std": math.sqrt(self.horizon * var)}

    def naive_j(self, lam: float) -> float:
        """The per-step ``J_lambda`` of equal weights at ``lam`` (``objective_gap``'s reference)."""
        w = np.full(self.n_assets, 1.0 / self.n_assets)
        return float(w @ self.mu - lam * w @ self.sigma @ w)

    def policy_point(self, act, draws: int = 100_000) -> dict:
        """Where a policy sits, exactly over the returns (``_step_moments``): per-step ``step_mean``
        and ``step_var`` (its own randomness included), and its episode return's mean and std
        (steps are independent)."""
        m, second = self._step_moments(act, np.zeros(1, np.float32), draws, self.mu, self.sigma)
        v = second - m * m
        return {"step_mean": m, "step_var": v, "return_mean": self.horizon * m,
                "return_std": math.sqrt(max(self.horizon * v, 0.0))}


class RegimePortfolioEnv(_PortfolioBase):
    """``tops/RegimePortfolio-v0``: a Markov regime (observed, one-hot) sets the returns' law."""

    def __init__(self, mus=None, vols=None, corrs=None, transition=None, steps_per_year: float = 1,
                 horizon: int = 40):
        mus = np.asarray(REGIME_MU if mus is None else mus, np.float64)
        vols = np.asarray(REGIME_VOL if vols is None else vols, np.float64)
        corrs = np.asarray(REGIME_CORR if corrs is None else corrs, np.float64)
        P = np.asarray(REGIME_P if transition is None else transition, np.float64)
        if P.shape != (mus.shape[0],) * 2 or P.min() < 0 or not np.allclose(P.sum(1), 1.0):
            raise ValueError(f"transition must be a ({mus.shape[0]}, {mus.shape[0]}) row-stochastic matrix, got "
                             f"{P.tolist()}")
        sigmas = np.stack([covariance(v, c) for v, c in zip(vols, corrs)])
        super().__init__(mus[0], sigmas[0], steps_per_year, horizon)
        self.n_regimes = mus.shape[0]
        self.mus, self.sigmas = mus / self.steps_per_year, sigmas / self.steps_per_year
        self.P = P  # per step (a root of a stochastic matrix need not be one, so it is not rescaled)
        self.d = markowitz.stationary(P)
        markowitz.check_regimes(self.mus, self.sigmas, self.d, 0.0)
        self._chols = np.stack([np.linalg.cholesky(s + 1e-18 * np.eye(self.n_assets)) for s in self.sigmas])
        self.observation_space = spaces.Box(0.0, 1.0, (self.n_regimes,), np.float32)
        self.regime = 0

    def _obs(self) -> np.ndarray:
        return np.eye(self.n_regimes, dtype=np.float32)[self.regime]

    def reset(self, *, seed=None, options=None):
        """Start an episode in a regime drawn from the stationary law ``d``: its one-hot observation,
        its name in the info."""
        super().reset(seed=seed)
        self.t = 0
        self.regime = int(self.np_random.choice(self.n_regimes, p=self.d))
        return self._obs(), {"regime": REGIMES[self.regime] if self.n_regimes == 3 else self.regime}

    def step(self, action):
        """One period at the action's weights ``w``: reward ``w . r`` under the current regime's returns,
        then the regime moves by ``P``; truncated after ``horizon`` steps."""
        w = self._weights(action)
        r = self._draw(self.mus[self.regime], self._chols[self.regime])
        self.regime = int(self.np_random.choice(self.n_regimes, p=self.P[self.regime]))
        self.t += 1
        return self._obs(), float(w @ r), False, self.t >= self.horizon, {"weights": w}

    def optimum(self, lam: float) -> dict:
        """The regime policy optimal for the per-step ``J_lambda`` at ``lam``, as ``exact_frontier``
        lists it."""
        sol = markowitz.regime_optimum(self.mus, self.sigmas, self.d, lam)
        ret_mean, ret_var = markowitz.regime_return_moments(sol.weights, self.mus, self.sigmas, self.P, self.d,
                                                            self.horizon)
        return {"lam": lam, "mean": sol.mean, "var": sol.var, "j": sol.j, "weights": sol.weights,
                "return_mean": ret_mean, "return_std": math.sqrt(max(ret_var, 0.0))}

    def naive_j(self, lam: float) -> float:
        """The per-step ``J_lambda`` of equal weights in every regime at ``lam``."""
        w = np.full((self.n_regimes, self.n_assets), 1.0 / self.n_assets)
        return markowitz.regime_objective(w, self.mus, self.sigmas, self.d, lam)

    def policy_point(self, act, draws: int = 100_000) -> dict:
        """``PortfolioEnv.policy_point`` regime by regime, weighted by the occupancy ``d``."""
        eye = np.eye(self.n_regimes, dtype=np.float32)
        per = np.array([self._step_moments(act, eye[s], draws, self.mus[s], self.sigmas[s])
                        for s in range(self.n_regimes)])
        m = float(self.d @ per[:, 0])
        ret_mean, ret_var = markowitz.chain_return_moments(per[:, 0], per[:, 1], self.P, self.d, self.horizon)
        return {"step_mean": m, "step_var": float(self.d @ per[:, 1]) - m * m, "return_mean": ret_mean,
                "return_std": math.sqrt(max(ret_var, 0.0))}


class CostlyPortfolioEnv(PortfolioEnv):
    """``tops/CostlyPortfolio-v0``: ``Portfolio-v0`` with a proportional cost on turnover; the
    observation is the holdings ``h`` the last step left (the episode starts in cash)."""

    def __init__(self, cost: float = 0.005, mu=None, vol=None, corr=None, steps_per_year: float = 1,
                 horizon: int = 40):
        if not (isinstance(cost, (int, float)) and math.isfinite(cost) and 0 <= cost < 1):
            raise ValueError(f"cost is the fraction of turnover paid, a number in [0, 1), got {cost!r}")
        super().__init__(mu, vol, corr, steps_per_year, horizon)
        self.cost = float(cost)
        self.observation_space = spaces.Box(0.0, 1.0, (self.n_assets,), np.float32)
        self.holdings = self._cash()

    def _cash(self) -> np.ndarray:
        h = np.zeros(self.n_assets)
        h[-1] = 1.0
        return h

    def reset(self, *, seed=None, options=None):
        """Start an episode in cash: the holdings as the observation, an empty info."""
        super().reset(seed=seed)
        self.holdings = self._cash()
        return self.holdings.astype(np.float32), {}

    def step(self, action):
        """Rebalance to the action's weights ``w``, then one period: reward ``w . r`` less ``cost`` per
        unit of turnover; the holdings the returns leave are the observation."""
        w = self._weights(action)
        turnover = float(np.abs(w - self.holdings).sum())
        r = self._draw(self.mu, self._chol)
        growth = np.maximum(1.0 + r, 1e-9)  # a simple return below -100% would mean negative holdings
        self.holdings = w * growth / float(w @ growth)
        self.t += 1
        reward = float(w @ r) - self.cost * turnover
        return (self.holdings.astype(np.float32), reward, False, self.t >= self.horizon,
                {"weights": w, "turnover": turnover})

    def optimum(self, lam: float) -> dict:
        """The frictionless optimum: an upper bound on this task's ``J_lambda`` (module docstring)."""
        return {**super().optimum(lam), "bound": True}

    policy_point = None  # a policy's moments depend on the holdings it visits: scored by evaluation


__all__ = ["ASSETS", "CostlyPortfolioEnv", "PortfolioEnv", "REGIMES", "RegimePortfolioEnv", "action_to_weights",
           "covariance", "weights_to_action"]
