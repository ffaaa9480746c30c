"""The optimum of a small finite MDP and the exact iterations that seek it: the global optimum
of ``J_lambda`` (enumeration of deterministic policies, or a grid over ``y`` with policy
iteration on the augmented MDP: ``optimum``), the exact mean-variance frontier, and the exact
TOPS, global TOPS and MVPI iterations against which the learning agents are checked. The
conventions are ``exact``'s."""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator
from typing import Any

import numpy as np

from ..config import DEFAULT_NPG_STEP
from ..models.distributions import log_softmax
from ..objective import augmented_reward, check_lam
from .exact import (check_policy, episode_return_moments, j_lambda, raw_occupancy, raw_values, sigma_moments,
                    validate_mdp)

ENUMERATE_LIMIT = 200_000  # "auto" enumerates when A**S is at most this


def exact_frontier(P: Any, R: Any, mu0: Any, gamma: float, lams: Any) -> list[dict[str, Any]]:
    """The optimum of ``J_lambda`` for each ``lam`` of ``lams`` and where it sits: per-step
    ``mean`` and ``var`` under ``sigma_pi``, ``return_mean`` and ``return_std`` of a restarting
    episode (``episode_return_moments``), ``j`` and the one-hot ``pi``. Together the points trace
    the efficient frontier of mean against per-step variance that the objective moves along."""
    P, R, mu0, gamma = validate_mdp(P, R, mu0, gamma)
    out = []
    for lam in np.atleast_1d(np.asarray(lams, dtype=float)):
        j, pi = optimum(P, R, mu0, gamma, float(lam))
        mean, var = sigma_moments(raw_occupancy(P, mu0, gamma, pi), R)
        ret_mean, ret_var = episode_return_moments(P, R, mu0, gamma, pi)
        out.append({"lam": float(lam), "mean": mean, "var": var, "return_mean": ret_mean,
                    "return_std": math.sqrt(ret_var), "j": j, "pi": pi})
    return out


def _one_hot(actions: np.ndarray, n_actions: int) -> np.ndarray:
    """Policy matrix of the deterministic policy ``s -> actions[s]``."""
    return np.eye(n_actions)[actions]


def deterministic_policies(n_states: int, n_actions: int) -> Iterator[np.ndarray]:
    """Yield all ``A**S`` deterministic policies as one-hot (S, A) arrays.

    The order is that of ``itertools.product(range(A), repeat=S)``: state 0 varies slowest.
    """
    if n_states < 1 or n_actions < 1:
        raise ValueError(f"n_states and n_actions must be >= 1, got {n_states}, {n_actions}")
    for actions in itertools.product(range(n_actions), repeat=n_states):
        yield _one_hot(np.array(actions), n_actions)


def _action_batch(start: int, stop: int, n_states: int, n_actions: int) -> np.ndarray:
    """Rows ``start..stop-1`` of the enumeration of ``deterministic_policies``, as actions (B, S)."""
    index = np.arange(start, stop, dtype=np.int64)[:, None]
    place = n_actions ** np.arange(n_states - 1, -1, -1, dtype=np.int64)
    return (index // place) % n_actions


def _evaluate_deterministic(
    P: np.ndarray, R: np.ndarray, mu0: np.ndarray, gamma: float, lam: float, actions: np.ndarray
) -> np.ndarray:
    """``J_lambda`` of a batch of deterministic policies given as actions (B, S), vectorised."""
    n_states = P.shape[0]
    states = np.arange(n_states)
    p_pi = P[states, actions]  # (B, S, S)
    r_pi = R[states, actions]  # (B, S)
    lhs = np.eye(n_states) - gamma * np.swapaxes(p_pi, 1, 2)
    rhs = np.broadcast_to((1.0 - gamma) * mu0, r_pi.shape)[..., None]
    nu = np.linalg.solve(lhs, rhs)[..., 0]
    mean = np.sum(nu * r_pi, axis=1)
    var = np.sum(nu * (r_pi - mean[:, None]) ** 2, axis=1)
    return mean - lam * var


def _optimum_enumerate(
    P: np.ndarray, R: np.ndarray, mu0: np.ndarray, gamma: float, lam: float
) -> tuple[float, np.ndarray]:
    """Best deterministic policy by evaluating all ``A**S`` of them in batches."""
    n_states, n_actions = R.shape
    total = n_actions**n_states
    batch = max(1, 2_000_000 // (n_states * n_states))  # keeps each batch near 16 MB
    best_j, best_actions = -math.inf, None
    for start in range(0, total, batch):
        actions = _action_batch(start, min(start + batch, total), n_states, n_actions)
        j = _evaluate_deterministic(P, R, mu0, gamma, lam, actions)
        k = int(np.argmax(j))
        if j[k] > best_j:
            best_j, best_actions = float(j[k]), actions[k]
    return best_j, best_actions


def _policy_iteration(
    P: np.ndarray, rewards: np.ndarray, gamma: float, max_rounds: int = 1000
) -> np.ndarray:
    """Optimal deterministic actions (G, S) of G discounted MDPs with rewards (G, S, A).

    Howard's policy iteration, run on all G reward tables at once. An action is only
    replaced by a strictly better one, so ties cannot make it cycle.
    """
    n_mdps, n_states, _ = rewards.shape
    states = np.arange(n_states)
    rows = np.arange(n_mdps)[:, None]
    actions = np.argmax(rewards, axis=2)
    for _ in range(max_rounds):
        p_pi = P[states, actions]  # (G, S, S)
        r_pi = rewards[rows, states, actions]  # (G, S)
        v = np.linalg.solve(np.eye(n_states) - gamma * p_pi, r_pi[..., None])[..., 0]
        q = rewards + gamma * np.einsum("sat,gt->gsa", P, v)
        q_now = np.take_along_axis(q, actions[..., None], axis=2)[..., 0]
        better = q.max(axis=2) > q_now + 1e-10 * (1.0 + np.abs(q_now))
        if not better.any():
            return actions
        actions = np.where(better, np.argmax(q, axis=2), actions)
    raise RuntimeError(f"policy iteration did not settle in {max_rounds} rounds")


def _optimum_ygrid(
    P: np.ndarray, R: np.ndarray, mu0: np.ndarray, gamma: float, lam: float, grid: int,
    refine_rounds: int = 10,
) -> tuple[float, np.ndarray]:
    """Best policy among the optimal policies of the augmented MDPs on a grid of ``y``.

    ``max_pi J_lambda = max_y max_pi J^y`` (Eq. 8) and ``J^y`` is linear in ``sigma``, so for
    each ``y`` an optimal deterministic policy of the augmented MDP (reward Eq. 9) is a
    candidate; the optimum itself is optimal for ``y* = E_{sigma*}[R]``, which lies in
    ``[min R, max R]``. The grid is then refined by MVPI-style rounds
    ``y <- E_sigma[R]``, re-solve, which never lower ``J_lambda``.
    """
    ys = np.linspace(R.min(), R.max(), grid)
    actions = _policy_iteration(P, augmented_reward(R[None], ys[:, None, None], lam), gamma)
    candidates = np.unique(actions, axis=0)
    j = _evaluate_deterministic(P, R, mu0, gamma, lam, candidates)
    best_j, best_actions = float(j.max()), candidates[int(np.argmax(j))]
    for _ in range(refine_rounds):
        pi = _one_hot(best_actions, R.shape[1])
        y = sigma_moments(raw_occupancy(P, mu0, gamma, pi), R)[0]
        new_actions = _policy_iteration(P, augmented_reward(R, y, lam)[None], gamma)[0]
        new_j = float(_evaluate_deterministic(P, R, mu0, gamma, lam, new_actions[None])[0])
        if new_j <= best_j + 1e-13 * (1.0 + abs(best_j)):
            break
        best_j, best_actions = new_j, new_actions
    return best_j, best_actions


def j_y(P: Any, R: Any, mu0: Any, gamma: float, pi: Any, lam: float, y: float) -> float:
    """The Fenchel form ``J^y_lambda(pi) = E_sigma[r - lam r^2 + 2 lam r y] - lam y^2`` (Eq. 8)."""
    P, R, mu0, gamma = validate_mdp(P, R, mu0, gamma)
    lam = check_lam(lam)
    pi = check_policy(pi, R.shape)
    sigma = raw_occupancy(P, mu0, gamma, pi)
    return float(np.sum(sigma * augmented_reward(R, y, lam)) - lam * y**2)


def augmented_optimum(P: Any, R: Any, mu0: Any, gamma: float, lam: float, y: float) -> tuple[float, np.ndarray]:
    """``max_pi J^y_lambda(pi)`` for a fixed ``y`` and a maximiser (one-hot): the exact solution
    of the augmented MDP (reward Eq. 9), which is what MVPI's inner loop approximates."""
    P, R, mu0, gamma = validate_mdp(P, R, mu0, gamma)
    lam = check_lam(lam)
    actions = _policy_iteration(P, augmented_reward(R, y, lam)[None], gamma)[0]
    pi = _one_hot(actions, R.shape[1])
    return j_y(P, R, mu0, gamma, pi, lam, y), pi


def optimum(
    P: Any, R: Any, mu0: Any, gamma: float, lam: float, method: str = "auto", grid: int = 2001
) -> tuple[float, np.ndarray]:
    """Global maximum ``(J_star, pi_star)`` of ``J_lambda`` over all policies.

    For fixed ``y``, ``J^y`` (Eq. 8) is linear in ``sigma``, so the maximum is attained at a
    deterministic policy; ``pi_star`` is returned one-hot, shape (S, A).

    ``method``: ``"enumerate"`` evaluates all ``A**S`` deterministic policies (exact);
    ``"ygrid"`` solves the augmented MDP exactly for ``grid`` values of ``y`` spanning
    ``[min R, max R]`` and refines (exact up to the grid resolution, in practice exact);
    ``"auto"`` enumerates when ``A**S <= 200000``, else uses the grid.
    """
    P, R, mu0, gamma = validate_mdp(P, R, mu0, gamma)
    lam = check_lam(lam)
    if method not in ("auto", "enumerate", "ygrid"):
        raise ValueError(f"method must be 'auto', 'enumerate' or 'ygrid', got {method!r}")
    if not isinstance(grid, (int, np.integer)) or grid < 2:
        raise ValueError(f"grid must be an integer >= 2, got {grid!r}")
    n_states, n_actions = R.shape
    if method == "auto":
        method = "enumerate" if n_actions**n_states <= ENUMERATE_LIMIT else "ygrid"
    if method == "enumerate":
        best_j, actions = _optimum_enumerate(P, R, mu0, gamma, lam)
    else:
        best_j, actions = _optimum_ygrid(P, R, mu0, gamma, lam, int(grid))
    return best_j, _one_hot(actions, n_actions)


def _softmax(logits: np.ndarray) -> np.ndarray:
    """Row-wise softmax: the energy policy's own (``tops.models.distributions.log_softmax``)."""
    return np.exp(log_softmax(logits))


def _policy_step(logits: np.ndarray, adv: np.ndarray, step: float) -> np.ndarray:
    """One exact NPG / mirror-descent step on softmax logits.

    For a tabular softmax policy the natural gradient direction is the advantage itself,
    so ``logits + step * A`` is what the neural NPG of Eq. 11 approximates
    (``pi_{k+1} ∝ pi_k exp(step * A_k)``). Kept alone so the step rule can change.
    """
    return logits + step * adv


def _check_step(step: Any) -> float:
    try:
        value = float(step)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"step must be a finite number > 0, got {step!r}") from exc
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"step must be a finite number > 0, got {step!r}")
    return value


def _check_count(name: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _start_logits(logits0: Any, shape: tuple[int, int]) -> np.ndarray:
    if logits0 is None:
        return np.zeros(shape)
    logits = np.array(logits0, dtype=float)
    if logits.shape != shape or not np.all(np.isfinite(logits)):
        raise ValueError(f"logits0 must be a finite array of shape {shape}, got {logits.shape}")
    return logits


def _tops_step(
    P: np.ndarray, R: np.ndarray, gamma: float, lam: float, logits: np.ndarray, y: float, step: float
) -> np.ndarray:
    """One exact policy step on the augmented MDP of ``y``: ``Q~`` of ``r~`` (Eqs. 9, 13), its
    advantage, then ``logits + step * A`` (Eq. 11)."""
    pi = _softmax(logits)
    q = raw_values(P, augmented_reward(R, y, lam), gamma, pi)[1]
    return _policy_step(logits, q - np.sum(pi * q, axis=1, keepdims=True), step)


def _tops_run(P, R, mu0, gamma, lam, logits, iterations, step) -> dict[str, np.ndarray]:
    """Unchecked ``exact_tops`` from ``logits``."""
    js, ys = [], []
    for k in range(iterations + 1):
        pi = _softmax(logits)
        mean, var = sigma_moments(raw_occupancy(P, mu0, gamma, pi), R)
        js.append(mean - lam * var)
        ys.append(mean)
        if k == iterations:
            break
        logits = _tops_step(P, R, gamma, lam, logits, mean, step)
    return {"pi": pi, "logits": logits, "j": np.array(js), "y": np.array(ys)}


def exact_tops(
    P: Any,
    R: Any,
    mu0: Any,
    gamma: float,
    lam: float,
    iterations: int = 1000,
    *,
    step: float = DEFAULT_NPG_STEP,
    logits0: Any = None,
) -> dict[str, np.ndarray]:
    """Run TOPS (Algorithm 1) with exact expectations in place of samples and critics.

    Iteration k: ``pi_k = softmax(logits)``, ``y_k = E_{sigma_k}[R]`` (Eq. 10 with the exact
    expectation), ``Q~ = augmented_q(..., y_k)`` (Eqs. 9, 13), ``A = Q~ - sum_a pi_k Q~``,
    then one policy step ``logits += step * A`` (Eq. 11). Logits start at 0 (uniform policy)
    unless ``logits0`` (S, A) is given.

    Returns a dict: ``pi`` the final policy, ``logits`` its logits, and ``j`` and ``y``, arrays
    of length ``iterations + 1`` holding ``J_lambda(pi_k)`` and ``y_k`` for k = 0..iterations
    (index 0 is the start, the last entry the returned policy).
    """
    P, R, mu0, gamma = validate_mdp(P, R, mu0, gamma)
    lam = check_lam(lam)
    iterations = _check_count("iterations", iterations, 0)
    return _tops_run(P, R, mu0, gamma, lam, _start_logits(logits0, R.shape), iterations, _check_step(step))


def exact_global_tops(
    P: Any,
    R: Any,
    mu0: Any,
    gamma: float,
    lam: float,
    iterations: int = 1000,
    *,
    step: float = DEFAULT_NPG_STEP,
    grid: int = 17,
    frozen_iterations: int = 30,
) -> dict[str, Any]:
    """TOPS with a search over the dual variable ``y``, exact: it reaches the global optimum
    where the plain iteration (``exact_tops``) stops at a local one.

    ``max_pi J_lambda = max_y max_pi J^y`` (Eq. 8), and for a fixed ``y`` the inner problem is an
    ordinary MDP (reward Eq. 9) with no local optima; the optimum's ``y* = E_{sigma*}[R]`` lies in
    ``[min R, max R]``. So: for each of ``grid`` values of ``y`` spread evenly over that bracket,
    ``frozen_iterations`` exact TOPS steps with ``y`` held (MVPI's inner loop) from the uniform
    policy give a candidate; the candidate of highest ``J_lambda`` starts the ordinary exact
    TOPS iteration, which runs ``iterations`` steps from there and settles in the basin of the
    candidate. Every policy step counts in ``cost``: ``grid * frozen_iterations + iterations``.

    Returns ``exact_tops``'s dict (its ``j`` and ``y`` are those of the final iteration) plus
    ``grid_y`` and ``grid_j`` (each candidate's ``y`` and ``J_lambda``) and ``cost``.
    """
    P, R, mu0, gamma = validate_mdp(P, R, mu0, gamma)
    lam = check_lam(lam)
    iterations = _check_count("iterations", iterations, 0)
    grid = _check_count("grid", grid, 1)
    frozen_iterations = _check_count("frozen_iterations", frozen_iterations, 1)
    step = _check_step(step)
    ys = np.linspace(R.min(), R.max(), grid) if grid > 1 else np.array([0.5 * (R.min() + R.max())])
    candidates, js = [], []
    for y in ys:
        logits = np.zeros(R.shape)
        for _ in range(frozen_iterations):
            logits = _tops_step(P, R, gamma, lam, logits, float(y), step)
        mean, var = sigma_moments(raw_occupancy(P, mu0, gamma, _softmax(logits)), R)
        candidates.append(logits)
        js.append(mean - lam * var)
    out = _tops_run(P, R, mu0, gamma, lam, candidates[int(np.argmax(js))], iterations, step)
    return out | {"grid_y": ys, "grid_j": np.array(js), "cost": grid * frozen_iterations + iterations}


def _mvpi_run(P, R, mu0, gamma, lam, pi, max_rounds) -> dict[str, Any]:
    """Unchecked ``exact_mvpi`` from ``pi``."""
    js, ys, converged = [], [], False
    for k in range(max_rounds + 1):
        mean, var = sigma_moments(raw_occupancy(P, mu0, gamma, pi), R)
        js.append(mean - lam * var)
        ys.append(mean)
        if k == max_rounds:
            break
        best = _one_hot(_policy_iteration(P, augmented_reward(R, mean, lam)[None], gamma)[0], R.shape[1])
        if np.array_equal(best, pi):  # pi is optimal for the augmented MDP of its own y: a fixed point
            converged = True
            break
        pi = best
    return {"pi": pi, "j": np.array(js), "y": np.array(ys), "converged": converged}


def exact_mvpi(P: Any, R: Any, mu0: Any, gamma: float, lam: float, max_rounds: int = 100,
               *, pi0: Any = None) -> dict[str, Any]:
    """Run MVPI (Algorithm 3) with exact expectations and an exact inner maximisation.

    Round k: ``y_k = E_{sigma_k}[R]`` (Eq. 10 with the exact expectation), then ``pi_{k+1}`` the
    exact maximiser of ``J^{y_k}`` (``augmented_optimum``: the augmented MDP of Eq. 9 solved by
    policy iteration). It starts from ``pi0`` (default: the uniform policy, the learners' start)
    and stops when the maximiser repeats, i.e. ``pi_k`` is optimal for the augmented MDP of its
    own ``y_k``: a stationary point of ``J_lambda``. ``J_lambda(pi_k)`` never decreases, since
    ``J(pi_{k+1}) = max_y J^y(pi_{k+1}) >= J^{y_k}(pi_{k+1}) >= J^{y_k}(pi_k) = J(pi_k)`` (Eq. 8),
    and deterministic policies are finitely many, so it ends unless exact ties make it cycle among
    policies of equal ``J_lambda`` (``max_rounds`` bounds that). Like exact TOPS it can end at a
    local optimum when ``lam > 0``.

    Returns a dict: ``pi`` the final policy (one-hot unless no round ran), ``j`` and ``y``
    arrays holding ``J_lambda(pi_k)`` and ``y_k`` for k = 0, 1, ... (index 0 is ``pi0``, the last
    the returned policy), and ``converged``: whether the maximiser repeated within
    ``max_rounds`` rounds.
    """
    P, R, mu0, gamma = validate_mdp(P, R, mu0, gamma)
    lam = check_lam(lam)
    max_rounds = _check_count("max_rounds", max_rounds, 1)
    pi = np.full(R.shape, 1.0 / R.shape[1]) if pi0 is None else check_policy(pi0, R.shape)
    return _mvpi_run(P, R, mu0, gamma, lam, pi, max_rounds)


def normalized_gap(
    P: Any,
    R: Any,
    mu0: Any,
    gamma: float,
    lam: float,
    pi: Any,
    J_star: float | None = None,
    method: str = "auto",
    grid: int = 2001,
) -> float:
    """Optimality gap of ``pi`` relative to the uniform policy's: ``(J* - J(pi)) / (J* - J(unif))``.

    0 means optimal, 1 means no better than uniform. ``J_star`` is computed with
    ``optimum(..., method, grid)`` when not given. Returns 0.0 when the uniform policy is
    already optimal (denominator below 1e-12).
    """
    P, R, mu0, gamma = validate_mdp(P, R, mu0, gamma)
    lam = check_lam(lam)
    if J_star is None:
        J_star = optimum(P, R, mu0, gamma, lam, method=method, grid=grid)[0]
    uniform = np.full(R.shape, 1.0 / R.shape[1])
    denom = J_star - j_lambda(P, R, mu0, gamma, uniform, lam)
    if abs(denom) < 1e-12:
        return 0.0
    return float((J_star - j_lambda(P, R, mu0, gamma, pi, lam)) / denom)
