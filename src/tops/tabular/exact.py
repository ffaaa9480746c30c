"""Exact values of small finite MDPs: occupancy, values, moments (the optimum and the exact
iterations are in ``optimize``).

Conventions, used throughout:

- ``P`` has shape ``(S, A, S)`` with ``P[s, a, s']`` the transition probability;
- ``R`` has shape ``(S, A)``, the deterministic reward of ``(s, a)``;
- ``mu0`` has shape ``(S,)``, the start distribution;
- a policy ``pi`` has shape ``(S, A)``, rows summing to 1;
- ``gamma`` is the discount, in (0, 1).

The per-step reward ``R`` of the TOPS objective is the reward of ``(s, a) ~ sigma_pi``, the
normalised discounted occupancy ``sigma(s, a) = (1 - gamma) sum_t gamma^t Pr(s_t=s, a_t=a)``
(paper §2). Values are ``(1 - gamma)``-normalised as in the paper, except the return moments
(``return_moments``, ``second_moment_q``), which are those of the plain discounted return
``G = sum_t gamma^t r_t``.

Everything is solved as a linear system, never iterated to a tolerance, so these are the
reference numbers against which the learning code is checked.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..objective import augmented_reward, check_gamma, check_lam

_PROB_TOL = 1e-8  # how far a probability vector's sum may stray from 1


# --------------------------------------------------------------------------- validation


def _check_distribution(x: np.ndarray, name: str) -> None:
    """Refuse arrays whose last axis is not a probability vector."""
    if not np.all(np.isfinite(x)) or np.any(x < 0):
        raise ValueError(f"{name} must hold finite non-negative probabilities")
    sums = x.sum(axis=-1)
    if sums.ndim == 0:
        if abs(sums - 1.0) > _PROB_TOL:
            raise ValueError(f"{name} must sum to 1, got a sum of {float(sums):.10g}")
        return
    bad = np.argwhere(np.abs(sums - 1.0) > _PROB_TOL)
    if len(bad):
        row = tuple(int(i) for i in bad[0])
        raise ValueError(
            f"{name} must be probability rows summing to 1; row {row} sums to {float(sums[row]):.10g}"
        )


def _check_transitions(P: Any) -> np.ndarray:
    """Return ``P`` as a float array of shape (S, A, S) whose rows are distributions."""
    P = np.asarray(P, dtype=float)
    if P.ndim != 3 or P.shape[0] != P.shape[2] or P.shape[0] == 0 or P.shape[1] == 0:
        raise ValueError(f"P must have shape (S, A, S) with S, A >= 1, got shape {P.shape}")
    _check_distribution(P, "P[s, a, :]")
    return P


def _check_start(mu0: Any, n_states: int) -> np.ndarray:
    """Return ``mu0`` as a float distribution over ``n_states`` states."""
    mu0 = np.asarray(mu0, dtype=float)
    if mu0.shape != (n_states,):
        raise ValueError(f"mu0 must have shape (S,) = ({n_states},), got shape {mu0.shape}")
    _check_distribution(mu0, "mu0")
    return mu0


def _check_reward(R: Any, shape: tuple[int, int]) -> np.ndarray:
    """Return ``R`` as a finite float array of shape (S, A)."""
    R = np.asarray(R, dtype=float)
    if R.shape != shape:
        raise ValueError(f"R must have shape (S, A) = {shape}, got shape {R.shape}")
    if not np.all(np.isfinite(R)):
        raise ValueError("R must hold finite rewards")
    return R


def check_policy(pi: Any, shape: tuple[int, int]) -> np.ndarray:
    """Return ``pi`` as a float array of shape (S, A) whose rows are distributions."""
    pi = np.asarray(pi, dtype=float)
    if pi.shape != shape:
        raise ValueError(f"pi must have shape (S, A) = {shape}, got shape {pi.shape}")
    _check_distribution(pi, "pi[s, :]")
    return pi


def validate_mdp(
    P: Any, R: Any, mu0: Any, gamma: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Check a finite MDP and return it as ``(P, R, mu0, gamma)`` float arrays.

    Raises ``ValueError`` naming the problem: shapes other than ``(S, A, S)``, ``(S, A)``,
    ``(S,)``; negative or non-finite entries; rows of ``P`` or ``mu0`` not summing to 1;
    ``gamma`` outside (0, 1).
    """
    P = _check_transitions(P)
    n_states, n_actions = P.shape[:2]
    R = _check_reward(R, (n_states, n_actions))
    mu0 = _check_start(mu0, n_states)
    return P, R, mu0, check_gamma(gamma)


# --------------------------------------------------------------------------- exact evaluation


def _policy_transitions(P: np.ndarray, pi: np.ndarray) -> np.ndarray:
    """State-to-state kernel ``P_pi[s, s'] = sum_a pi(a|s) P[s, a, s']``."""
    return np.einsum("sa,sat->st", pi, P)


def raw_occupancy(P: np.ndarray, mu0: np.ndarray, gamma: float, pi: np.ndarray) -> np.ndarray:
    """Unchecked ``occupancy``."""
    n_states = P.shape[0]
    # nu = (1-g) mu0 + g P_pi^T nu: the fixed point of the discounted state visitation.
    lhs = np.eye(n_states) - gamma * _policy_transitions(P, pi).T
    nu = np.linalg.solve(lhs, (1.0 - gamma) * mu0)
    return nu[:, None] * pi


def sigma_moments(sigma: np.ndarray, R: np.ndarray) -> tuple[float, float]:
    """Mean and variance of ``R`` under the distribution ``sigma`` over (s, a)."""
    mean = float(np.sum(sigma * R))
    # The centred form cannot go negative through cancellation.
    return mean, float(np.sum(sigma * (R - mean) ** 2))


def raw_values(
    P: np.ndarray, r: np.ndarray, gamma: float, pi: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(1-gamma)-normalised ``V`` and ``Q`` of reward ``r`` under ``pi``, solved exactly."""
    n_states = P.shape[0]
    r_pi = np.sum(pi * r, axis=1)
    v = np.linalg.solve(np.eye(n_states) - gamma * _policy_transitions(P, pi), (1.0 - gamma) * r_pi)
    q = (1.0 - gamma) * r + gamma * P @ v
    return v, q


def occupancy(P: Any, mu0: Any, gamma: float, pi: Any) -> np.ndarray:
    """Normalised discounted occupancy ``sigma_pi`` of shape (S, A); it sums to 1.

    ``sigma(s, a) = (1 - gamma) sum_t gamma^t Pr(s_t=s, a_t=a)`` (paper §2), from one
    linear solve of ``nu = (1 - gamma) mu0 + gamma P_pi^T nu`` and ``sigma = nu * pi``.
    """
    P = _check_transitions(P)
    mu0 = _check_start(mu0, P.shape[0])
    pi = check_policy(pi, P.shape[:2])
    return raw_occupancy(P, mu0, check_gamma(gamma), pi)


def reward_moments(P: Any, R: Any, mu0: Any, gamma: float, pi: Any) -> tuple[float, float]:
    """Exact ``(E[R], Var(R))`` of the per-step reward ``R`` with ``(s, a) ~ sigma_pi``."""
    P, R, mu0, gamma = validate_mdp(P, R, mu0, gamma)
    pi = check_policy(pi, R.shape)
    return sigma_moments(raw_occupancy(P, mu0, gamma, pi), R)


def j_lambda(P: Any, R: Any, mu0: Any, gamma: float, pi: Any, lam: float) -> float:
    """Exact mean-volatility objective ``J_lambda(pi) = E[R] - lam Var(R)`` (paper §2)."""
    lam = check_lam(lam)
    mean, var = reward_moments(P, R, mu0, gamma, pi)
    return mean - lam * var


def q_values(P: Any, R: Any, gamma: float, pi: Any) -> np.ndarray:
    """Exact (1-gamma)-normalised action values ``Q = (1-gamma) R + gamma P V`` of ``pi``."""
    P = _check_transitions(P)
    R = _check_reward(R, P.shape[:2])
    pi = check_policy(pi, R.shape)
    return raw_values(P, R, check_gamma(gamma), pi)[1]


def augmented_q(P: Any, R: Any, mu0: Any, gamma: float, pi: Any, lam: float, y: float) -> np.ndarray:
    """Exact normalised action values of ``pi`` in the augmented MDP with dual variable ``y``.

    The reward is ``r~ = R - lam R^2 + 2 lam R y`` (Eq. 9), and ``Q~ = (1-gamma) r~ + gamma P V~``
    is the fixed point the TD critic of Eq. 13 estimates. ``mu0`` does not enter the values;
    it is validated so that the call matches the rest of this module.
    """
    P, R, mu0, gamma = validate_mdp(P, R, mu0, gamma)
    pi = check_policy(pi, R.shape)
    lam = check_lam(lam)
    return raw_values(P, augmented_reward(R, float(y), lam), gamma, pi)[1]


def _second_moments(
    P: np.ndarray, R: np.ndarray, gamma: float, pi: np.ndarray, continuation: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Unchecked ``second_moment_q``; ``continuation`` is the factor on the successor's second
    moment: ``gamma^2`` for the discounted return, ``gamma`` for the undiscounted return of an
    episode that goes on with probability ``gamma`` per step."""
    n_states = P.shape[0]
    c = gamma**2 if continuation is None else continuation
    p_pi = _policy_transitions(P, pi)
    eye = np.eye(n_states)
    v1 = np.linalg.solve(eye - gamma * p_pi, np.sum(pi * R, axis=1))
    q1 = R + gamma * P @ v1
    # G = r + gamma G', and G' is independent of r given s', so
    # E[G^2 | s, a] = r^2 + 2 gamma r E[G'|s, a] + gamma^2 E[G'^2 | s, a].
    cross = R**2 + 2.0 * gamma * R * (P @ v1)
    vm = np.linalg.solve(eye - c * p_pi, np.sum(pi * cross, axis=1))
    m = cross + c * P @ vm
    return q1, m


def second_moment_q(P: Any, R: Any, gamma: float, pi: Any) -> tuple[np.ndarray, np.ndarray]:
    """Exact first and second moments of the (un-normalised) discounted return given (s, a).

    ``Q1(s, a) = E[G | s, a]`` and ``M(s, a) = E[G^2 | s, a]``, where ``M`` solves the linear
    system ``M = R^2 + 2 gamma R (P V1) + gamma^2 P (sum_a' pi M)`` with
    ``V1(s') = sum_a' pi(a'|s') Q1(s', a')`` (the moments behind VARAC's return form).
    """
    P = _check_transitions(P)
    R = _check_reward(R, P.shape[:2])
    pi = check_policy(pi, R.shape)
    return _second_moments(P, R, check_gamma(gamma), pi)


def _start_moments(P, R, mu0, gamma, pi, continuation) -> tuple[float, float]:
    q1, m = _second_moments(P, R, gamma, pi, continuation)
    mean = float(mu0 @ np.sum(pi * q1, axis=1))
    second = float(mu0 @ np.sum(pi * m, axis=1))
    return mean, max(second - mean**2, 0.0)


def return_moments(P: Any, R: Any, mu0: Any, gamma: float, pi: Any) -> tuple[float, float]:
    """Exact ``(E[G], Var(G))`` of the discounted return ``G = sum_t gamma^t r_t``, ``s0 ~ mu0``.

    Infinite horizon, not normalised: ``E[G] = E[R] / (1 - gamma)``.
    """
    P, R, mu0, gamma = validate_mdp(P, R, mu0, gamma)
    return _start_moments(P, R, mu0, gamma, check_policy(pi, R.shape), None)


def episode_return_moments(P: Any, R: Any, mu0: Any, gamma: float, pi: Any) -> tuple[float, float]:
    """Exact mean and variance of the undiscounted return ``sum_{t<T} r_t`` of an episode that
    ends after each step with probability ``1 - gamma``: the episodes of ``TabularMDPEnv`` with
    restarts, which its evaluations average. The mean equals ``E[G]``; the variance differs
    from ``Var(G)`` (the horizon is random instead of the rewards discounted)."""
    P, R, mu0, gamma = validate_mdp(P, R, mu0, gamma)
    return _start_moments(P, R, mu0, gamma, check_policy(pi, R.shape), gamma)


# --------------------------------------------------------------------------- deterministic policies


# --------------------------------------------------------------------------- exact TOPS


# --------------------------------------------------------------------------- exact MVPI


