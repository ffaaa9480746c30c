"""Exact optima of the portfolio tasks (``tops.tasks.portfolio``): long-only Markowitz portfolios
and their Markov-regime generalisation.

A portfolio holds weights ``w`` on the simplex (``w >= 0``, ``sum w = 1``) and earns ``w . r`` for
asset returns ``r``. The per-step objective of TOPS, ``J_lambda = E[R] - lam Var(R)`` with the
reward's moments under the occupancy ``sigma_pi`` (the paper's section 2), becomes on these tasks
a quadratic programme over the simplex, which is solved here exactly by enumerating supports:

- Every maximiser of a concave quadratic ``b . w - w' H w`` over the simplex lies in the relative
  interior of some face ``{w : w_i = 0 for i outside S}``, where it solves the KKT system of that
  face, ``2 H_SS w_S + eta 1 = b_S``, ``1' w_S = 1``. Solving that system for every support ``S``
  (``2^n - 1`` of them; 15 for four assets), keeping the solutions that are consistent and
  feasible (``w_S >= 0``), and taking the best gives the global maximum, degenerate faces
  (``H = 0`` at ``lam = 0``, a riskless asset) included.
- Where no constraint binds, the face is the whole simplex and the solution is the closed form
  ``w = Sigma^-1 (mu - eta 1) / (2 lam)`` with ``eta`` set by the budget (``markowitz_closed_form``).

With regimes (``s`` observed, returns ``N(mu_s, Sigma_s)``, a Markov chain that actions do not
move) the occupancy ``d(s)`` is fixed, but the variance of the reward couples the regimes through
the spread of the per-regime means:
``Var = sum_s d_s (w_s' Sigma_s w_s + (w_s . mu_s)^2) - m^2`` with ``m = sum_s d_s w_s . mu_s``.
Eq. 8's Fenchel form ``m^2 = max_y (2 y m - y^2)`` turns ``J`` into
``max_y sum_s d_s [(1 + 2 lam y) w_s . mu_s - lam w_s' (Sigma_s + mu_s mu_s') w_s] - lam y^2``:
for each ``y`` one concave QP per regime, and a one-dimensional search over ``y``
(``regime_optimum``). Per-regime Markowitz (each regime's own ``w . mu_s - lam w' Sigma_s w``)
ignores the between-regime term and is not optimal.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

KKT_TOL = 1e-9  # residual of a face's KKT system, and the slack of w >= 0, in the solver
MAX_EXACT_ASSETS = 12  # the solver enumerates the simplex's 2^n - 1 faces: 4,095 at 12 assets, a second or less


class TooManyAssets(ValueError):
    """The exact solver was asked for more assets than ``MAX_EXACT_ASSETS``."""


class _SimplexQP:
    """``argmax_w (c b) . w - w' H w`` over the simplex, ``H`` symmetric positive semi-definite,
    for any scales ``c``. A face's KKT solution is linear in ``c`` (``c`` times the solution for
    ``(b_S, 0)`` plus the one for ``(0, 1)``), so each face is solved once, here."""

    def __init__(self, b: np.ndarray, H: np.ndarray):
        if b.size > MAX_EXACT_ASSETS:
            raise TooManyAssets(f"the exact optimum enumerates the 2^n - 1 faces of the simplex, so it is computed "
                                f"for at most {MAX_EXACT_ASSETS} assets; this task has {b.size}")
        self.b, self.H = b, H
        self.faces = []
        for k in range(1, b.size + 1):
            for S in itertools.combinations(range(b.size), k):
                idx = list(S)
                kkt = np.zeros((k + 1, k + 1))
                kkt[:k, :k] = 2.0 * H[np.ix_(idx, idx)]
                kkt[:k, k] = kkt[k, :k] = 1.0
                rhs = np.zeros((k + 1, 2))
                rhs[:k, 0], rhs[k, 1] = b[idx], 1.0
                base = np.linalg.lstsq(kkt, rhs, rcond=None)[0]
                self.faces.append((idx, base, kkt @ base - rhs))

    def __call__(self, scales) -> np.ndarray:
        """``(len(scales), n)``: the maximiser for each scale."""
        b, H, n = self.b, self.H, self.b.size
        c = np.asarray(scales, np.float64)[:, None]
        big = KKT_TOL * (1.0 + np.abs(c[:, 0]) * np.abs(b).max())
        best, best_val = np.zeros((c.shape[0], n)), np.full(c.shape[0], -math.inf)
        for idx, base, resid in self.faces:
            k = len(idx)
            sol = c * base[:, 0] + base[:, 1]
            res = c * resid[:, 0] + resid[:, 1]
            # consistent (a stationary point exists on this face) and feasible (w_S >= 0)
            ok = (np.abs(res).max(1) <= big) & (sol[:, :k].min(1) >= -KKT_TOL)
            if not ok.any():
                continue
            w = np.zeros((c.shape[0], n))
            w[:, idx] = np.clip(sol[:, :k], 0.0, None)
            w /= w.sum(1, keepdims=True)
            val = c[:, 0] * (w @ b) - np.einsum("ci,ij,cj->c", w, H, w)
            better = ok & (val > best_val + 1e-15)
            best[better], best_val[better] = w[better], val[better]
        return best  # a vertex is always a consistent, feasible face, so every row is set


def _simplex_qp(b: np.ndarray, H: np.ndarray) -> np.ndarray:
    """``argmax_w b . w - w' H w`` over the simplex."""
    return _SimplexQP(b, H)(np.ones(1))[0]


def check_problem(mu, sigma, lam: float) -> tuple[np.ndarray, np.ndarray]:
    """``mu`` and ``sigma`` as float arrays, checked: a vector of means, a symmetric positive
    semi-definite covariance, and ``lam >= 0``; ``ValueError`` otherwise."""
    mu, sigma = np.asarray(mu, np.float64), np.asarray(sigma, np.float64)
    if mu.ndim != 1 or mu.size < 1 or sigma.shape != (mu.size, mu.size):
        raise ValueError(f"mu must be a vector of n asset means and sigma an (n, n) covariance, got shapes "
                         f"{mu.shape} and {sigma.shape}")
    if not (np.isfinite(mu).all() and np.isfinite(sigma).all()):
        raise ValueError(f"mu and sigma must hold finite numbers, got mu={mu.tolist()}")
    if not np.allclose(sigma, sigma.T) or np.linalg.eigvalsh(sigma).min() < -1e-12:
        raise ValueError("sigma must be a symmetric positive semi-definite covariance matrix")
    if not (math.isfinite(lam) and lam >= 0):
        raise ValueError(f"lam must be a finite number >= 0, got {lam!r}")
    return mu, sigma


def markowitz(mu, sigma, lam: float) -> np.ndarray:
    """The long-only portfolio maximising ``w . mu - lam w' Sigma w`` (the per-step ``J_lambda`` of
    i.i.d. returns ``N(mu, Sigma)``), exactly."""
    mu, sigma = check_problem(mu, sigma, lam)
    return _simplex_qp(mu, lam * sigma)


def markowitz_closed_form(mu, sigma, lam: float) -> np.ndarray:
    """``Sigma^-1 (mu - eta 1) / (2 lam)`` with ``eta`` such that the weights sum to 1: the optimum
    over the budget plane, which is ``markowitz``'s answer when every weight is positive."""
    mu, sigma = check_problem(mu, sigma, lam)
    if lam <= 0:
        raise ValueError("the closed form needs lam > 0 (at lam = 0 the optimum is a vertex)")
    inv_mu, inv_one = np.linalg.solve(sigma, mu), np.linalg.solve(sigma, np.ones(mu.size))
    eta = (inv_mu.sum() - 2.0 * lam) / inv_one.sum()
    return (inv_mu - eta * inv_one) / (2.0 * lam)


@dataclass(frozen=True)
class RegimeSolution:
    """``weights[s]``: the optimal portfolio in regime ``s``; ``j``: its ``J_lambda``; ``y``: the
    optimal Fenchel variable, which equals the optimal mean reward ``mean``; ``var``: the
    reward's variance under the occupancy."""

    weights: np.ndarray
    j: float
    y: float
    mean: float
    var: float


def _per_regime(w: np.ndarray, mus: np.ndarray, sigmas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each regime's reward mean ``w_s . mu_s`` and second moment ``w_s' Sigma_s w_s + mean^2``
    for weights ``(..., regimes, n)``."""
    a = np.einsum("...si,si->...s", w, mus)
    return a, np.einsum("...si,sij,...sj->...s", w, sigmas, w) + a**2


def regime_moments(weights, mus, sigmas, d) -> tuple[float, float]:
    """Mean and variance of the per-step reward under the occupancy ``d`` of a deterministic
    regime policy ``weights[s]``."""
    w, mus, sigmas, d = (np.asarray(x, np.float64) for x in (weights, mus, sigmas, d))
    a, second = _per_regime(w, mus, sigmas)
    m = float(d @ a)
    return m, float(d @ second - m * m)


def regime_objective(weights, mus, sigmas, d, lam: float) -> float:
    """``J_lambda`` of a deterministic regime policy (``regime_moments``)."""
    m, v = regime_moments(weights, mus, sigmas, d)
    return m - lam * v


def check_regimes(mus, sigmas, d, lam: float):
    """``mus``, ``sigmas`` and ``d`` as float arrays, checked: shapes that agree, ``d`` a probability
    vector and each regime a valid problem at ``lam``; ``ValueError`` otherwise."""
    mus, sigmas, d = (np.asarray(x, np.float64) for x in (mus, sigmas, d))
    if mus.ndim != 2 or sigmas.shape != (*mus.shape, mus.shape[1]) or d.shape != (mus.shape[0],):
        raise ValueError(f"mus (regimes, assets), sigmas (regimes, assets, assets) and d (regimes,) do not "
                         f"agree: shapes {mus.shape}, {sigmas.shape}, {d.shape}")
    if d.min() < 0 or not math.isclose(float(d.sum()), 1.0, abs_tol=1e-9):
        raise ValueError(f"d must be a probability vector over regimes, got {d.tolist()}")
    for m, s in zip(mus, sigmas):
        check_problem(m, s, lam)
    return mus, sigmas, d


def _best_for_y(qps: list, mus, sigmas, d, lam: float, ys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each ``y`` of ``ys``, the per-regime maximisers of the inner problem (weights
    ``(len(ys), regimes, n)``) and their exact ``J_lambda``."""
    scales = 1.0 + 2.0 * lam * np.asarray(ys, np.float64)
    ws = np.stack([qp(scales) for qp in qps], 1)
    a, second = _per_regime(ws, mus, sigmas)
    m = a @ d
    return ws, m - lam * (second @ d - m * m)


def regime_optimum(mus, sigmas, d, lam: float, grid: int = 2001, tol: float = 1e-9) -> RegimeSolution:
    """The regime policy maximising ``J_lambda`` for returns ``N(mus[s], sigmas[s])`` in regime ``s``
    and a fixed regime occupancy ``d``.

    For each ``y`` the inner problem is one simplex QP per regime (module docstring); its value,
    as a function of ``y``, is maximised over the range the mean reward can take (every optimum
    has ``y`` equal to its mean) by a grid of ``grid`` points and golden-section refinement
    around the best of them to ``tol`` (in y). Every candidate is scored by its own exact ``J_lambda``,
    so the answer is a policy's true objective, never an upper bound."""
    mus, sigmas, d = check_regimes(mus, sigmas, d, lam)
    lo, hi = float(mus.min()), float(mus.max())
    ys = np.linspace(lo, hi, grid) if lam > 0 else np.zeros(1)
    qps = [_SimplexQP(mu, lam * (s + np.outer(mu, mu))) for mu, s in zip(mus, sigmas)]
    ws, vals = _best_for_y(qps, mus, sigmas, d, lam, ys)
    i = int(np.argmax(vals))
    best_w, best_j = ws[i], float(vals[i])
    if lam > 0:
        f = lambda y: _best_for_y(qps, mus, sigmas, d, lam, np.array([y]))  # noqa: E731
        a, b = ys[max(i - 1, 0)], ys[min(i + 1, grid - 1)]
        phi = (math.sqrt(5.0) - 1.0) / 2.0
        c, e = b - phi * (b - a), a + phi * (b - a)
        fc, fe = f(c)[1][0], f(e)[1][0]
        while b - a > tol * max(1.0, hi - lo):
            if fc >= fe:
                b, e, fe = e, c, fc
                c = b - phi * (b - a)
                fc = f(c)[1][0]
            else:
                a, c, fc = c, e, fe
                e = a + phi * (b - a)
                fe = f(e)[1][0]
        w_ref, j_ref = f(0.5 * (a + b))
        if j_ref[0] > best_j:
            best_w, best_j = w_ref[0], float(j_ref[0])
    m, v = regime_moments(best_w, mus, sigmas, d)
    return RegimeSolution(best_w, best_j, m, m, v)


def per_regime_markowitz(mus, sigmas, lam: float) -> np.ndarray:
    """Each regime's own Markowitz portfolio: the natural guess that the exact optimum beats."""
    return np.stack([markowitz(m, s, lam) for m, s in zip(mus, sigmas)])


def regime_return_moments(weights, mus, sigmas, P, d, horizon: int) -> tuple[float, float]:
    """Mean and variance of the undiscounted return of a ``horizon``-step episode that starts in
    the stationary distribution ``d`` of the regime chain ``P``, under a deterministic regime
    policy (``chain_return_moments``)."""
    w, mus, sigmas = (np.asarray(x, np.float64) for x in (weights, mus, sigmas))
    return chain_return_moments(*_per_regime(w, mus, sigmas), P, d, horizon)


def chain_return_moments(a, second, P, d, horizon: int) -> tuple[float, float]:
    """Mean and variance of the undiscounted ``horizon``-step return when the regime follows the
    chain ``P`` from its stationary distribution ``d``, a step's reward has mean ``a[s]`` and
    second moment ``second[s]`` in regime ``s``, and rewards are independent given the regimes
    (returns and a policy's action draws are): ``Var(G) = sum_t Var(r_t) + 2 sum_{t<u}
    Cov(a_{s_t}, a_{s_u})``."""
    a, second, P, d = (np.asarray(x, np.float64) for x in (a, second, P, d))
    m = float(d @ a)
    v = float(d @ second) - m * m
    cov, pk = 0.0, np.eye(P.shape[0])
    for k in range(1, horizon):
        pk = pk @ P
        cov += (horizon - k) * (float(d @ (a * (pk @ a))) - m * m)
    return horizon * m, horizon * v + 2.0 * cov


def stationary(P) -> np.ndarray:
    """The stationary distribution of the (irreducible) transition matrix ``P``."""
    P = np.asarray(P, np.float64)
    n = P.shape[0]
    A = np.vstack([P.T - np.eye(n), np.ones(n)])
    return np.linalg.lstsq(A, np.append(np.zeros(n), 1.0), rcond=None)[0]


__all__ = ["RegimeSolution", "markowitz", "markowitz_closed_form", "per_regime_markowitz", "regime_moments",
           "regime_objective", "regime_optimum", "regime_return_moments", "chain_return_moments", "stationary"]
