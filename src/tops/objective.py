"""The mean-volatility objective and the risk metrics reported for a policy.

The TOPS objective (paper §2) is defined on the *per-step* reward ``R``, the reward of a
state-action pair drawn from the normalised discounted occupancy ``sigma_pi``:
``J_lambda = E[R] - lambda * Var(R)``. The functions here work on samples (a batch of
transitions, or whole evaluation episodes); ``tops.tabular`` computes the same quantities
exactly on small MDPs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

METRIC_NAMES: tuple[str, ...] = (
    "return_mean",
    "return_var",
    "return_std",
    "reward_mean",
    "reward_var",
    "j_lambda_pooled",
    "reward_mean_sigma",
    "reward_var_sigma",
    "j_lambda_sigma",
    "mean_variance",
    "sharpe",
    "cvar_10",
    "episode_length",
    "failure_rate",
    "episodes",
)


def _as_float_array(values: Any, name: str) -> np.ndarray:
    """Flatten ``values`` (array-like or torch tensor) to a non-empty 1-D float array."""
    if hasattr(values, "detach"):  # a torch tensor: leave the graph and the device behind
        values = values.detach().cpu().numpy()
    try:
        arr = np.asarray(values, dtype=float).ravel()
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be numeric (an array of numbers), got {values!r}") from exc
    if arr.size == 0:
        raise ValueError(f"{name} is empty; at least one value is needed")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or infinite values; only finite numbers are accepted")
    return arr


def check_number(name: str, value: Any, minimum: float | None = None) -> float:
    """``value`` as a float: a real number (a NumPy scalar too), finite, and ``>= minimum`` where
    given; ``ValueError`` naming ``name`` otherwise (a string such as ``"1"`` or a bool is no number)."""
    import numbers

    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (numbers.Real, np.number)):
        raise ValueError(f"{name} must be a real number{'' if minimum is None else f' >= {minimum:g}'}, got {value!r}")
    out = float(value)
    if not math.isfinite(out) or (minimum is not None and out < minimum):
        raise ValueError(f"{name} must be a finite number{'' if minimum is None else f' >= {minimum:g}'}, got {value!r}")
    return out


def check_lam(lam: Any) -> float:
    """Return ``lam`` as a float, refusing anything but a finite real number >= 0."""
    return check_number("lam", lam, 0.0)


def estimate_y(rewards: Any) -> float:
    """Estimate the dual variable ``y`` as the batch mean of per-step rewards (Eq. 10).

    The maximiser of Eq. 8 over ``y`` is ``E_sigma[R]``. The batch mean estimates it without
    bias only when the batch's transitions are draws from ``sigma_pi``, e.g. when episodes
    restart from the start distribution at rate ``1 - gamma`` per step (what
    ``tops.tabular.TabularMDPEnv`` does). On tasks that terminate (InvertedPendulum, Hopper,
    Walker2d) the batch holds living steps only, so its mean is the mean reward over living
    steps, not ``E_sigma[R]`` under the absorbing view the critics use (the absorbing state's
    reward-0 mass is missing from the batch). The estimate follows Eq. 10 as the paper writes it.
    """
    return float(np.mean(_as_float_array(rewards, "rewards")))


def estimate_y_discounted(rewards: Any, clock: Any, terminated: Any, gamma: float) -> float:
    """``E_sigma[R]`` under the absorbing view, from a batch of episodic transitions.

    A ratio estimate: step ``t`` of an episode weighs ``gamma^t``, and every termination after
    step ``t`` adds the absorbing state's mass ``gamma^(t+1) / (1 - gamma)`` at reward 0. Over whole
    episodes the weights of one episode sum to ``1 / (1 - gamma)`` (a time limit far beyond the
    horizon ``1 / (1 - gamma)`` drops only a negligible tail), so this is the batch's estimate of
    what ``j_lambda_sigma`` measures in evaluation, under the convention the critics' targets use.
    For envs whose truncations are geometric restarts (they already are the discount) use the
    plain batch mean (``estimate_y``) instead.
    """
    r = _as_float_array(rewards, "rewards")
    t = _as_float_array(clock, "clock")
    term = _as_float_array(terminated, "terminated")
    if not r.shape == t.shape == term.shape:
        raise ValueError(f"rewards, clock and terminated must have one entry per transition, got "
                         f"{r.shape}, {t.shape}, {term.shape}")
    w = gamma**t
    absorbing = float((term * gamma ** (t + 1)).sum()) / (1.0 - gamma)
    return float((w * r).sum() / (w.sum() + absorbing))


def augmented_reward(r: Any, y: Any, lam: float) -> Any:
    """Augmented reward ``r - lam r^2 + 2 lam r y`` of the augmented MDP (Eq. 9).

    Pure arithmetic, so it works elementwise on floats, numpy arrays and torch tensors
    (and keeps a tensor's dtype, device and graph); ``lam`` and ``y`` may be one per element (a
    batch of several ``lam``, ``tops.conditioning``).
    """
    if getattr(lam, "ndim", 0):
        values = _as_float_array(lam, "lam")  # refuses NaN and inf
        if (values < 0).any():
            raise ValueError(f"lam must be >= 0 everywhere, got a minimum of {values.min():g}")
    else:
        lam = check_lam(lam)
    return r - lam * r**2 + 2 * lam * r * y


def j_lambda(rewards: Any, lam: float) -> float:
    """Sample mean-volatility objective ``mean(r) - lam * Var(r)`` of per-step rewards.

    Population variance (ddof=0): this is the plug-in estimate of ``E[R] - lam Var(R)``
    (paper §2, the definition of ``J_lambda``).
    """
    lam = check_lam(lam)
    arr = _as_float_array(rewards, "rewards")
    return float(arr.mean() - lam * arr.var())


def cvar(returns: Any, alpha: float = 0.1) -> float:
    """Conditional value at risk of the lower tail: mean of the worst ``ceil(alpha n)`` returns.

    ``alpha`` in (0, 1]; ``alpha=1`` gives the plain mean. With few returns the tail is
    at least one value, so ``cvar`` of a single return is that return.
    """
    arr = _as_float_array(returns, "returns")
    try:
        alpha = float(alpha)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"alpha must be a number in (0, 1], got {alpha!r}") from exc
    if not 0 < alpha <= 1:
        raise ValueError(f"alpha must be a number in (0, 1], got {alpha!r}")
    # The small slack keeps 0.1 * 30 = 3.0000000000000004 from rounding up to 4.
    k = max(1, math.ceil(alpha * arr.size - 1e-9))
    return float(np.sort(arr)[:k].mean())


def check_gamma(gamma: Any) -> float:
    """Return ``gamma`` as a float in the open interval (0, 1), the one check of a discount factor
    (``Config``'s range is the same): 0 has no future and 1 no normalised occupancy."""
    try:
        value = float(gamma)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"gamma must be in the open interval (0, 1), got {gamma!r}") from exc
    if not 0.0 < value < 1.0:
        raise ValueError(f"gamma must be in the open interval (0, 1), got {gamma!r}")
    return value


def _check_episodes(
    episode_rewards: Sequence[Any], terminated: Sequence[bool]
) -> tuple[list[np.ndarray], np.ndarray]:
    """Validate the per-episode reward arrays and termination flags of ``episode_metrics``."""
    if len(episode_rewards) == 0:
        raise ValueError("episode_rewards is empty; at least one episode is needed")
    episodes = []
    for i, rewards in enumerate(episode_rewards):
        if hasattr(rewards, "detach"):
            rewards = rewards.detach().cpu().numpy()
        arr = np.asarray(rewards, dtype=float)
        if arr.ndim != 1:
            raise ValueError(
                f"episode_rewards[{i}] must be a 1-D array of per-step rewards, got shape {arr.shape}"
            )
        if arr.size == 0:
            raise ValueError(f"episode_rewards[{i}] has no steps; every episode needs at least one")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"episode_rewards[{i}] contains NaN or infinite values")
        episodes.append(arr)
    flags = np.asarray(terminated)
    if flags.shape != (len(episodes),):
        raise ValueError(
            f"terminated must hold one flag per episode ({len(episodes)}), got shape {flags.shape}"
        )
    if flags.dtype.kind not in "biu" or not np.isin(flags, (0, 1)).all():
        raise ValueError(f"terminated must hold booleans (True/False or 0/1), got {list(flags)}")
    return episodes, flags.astype(bool)


def sigma_weights(length: int, terminated: bool, gamma: float) -> tuple[np.ndarray, float]:
    """Weights of one episode's ``length`` steps under ``sigma_pi`` (paper §2), and the mass
    left on the absorbing state.

    Step ``t`` of an episode drawn from the start distribution has occupancy weight
    ``(1 - gamma) gamma^t``. A terminated episode puts the remaining ``gamma^length`` on the
    absorbing state that pays 0 forever (the critics' convention: no bootstrap at
    termination). A truncated one only hides its tail, which is taken to look like the
    observed steps: its weights are renormalised to sum to 1 and no mass is absorbed.
    """
    gamma = check_gamma(gamma)
    weights = (1 - gamma) * gamma ** np.arange(length, dtype=float)
    if terminated:
        return weights, gamma**length
    return weights / weights.sum(), 0.0


def sigma_moments(
    episode_rewards: Sequence[Any], terminated: Sequence[bool], gamma: float
) -> tuple[float, float]:
    """Mean and population variance of the per-step reward under ``sigma_pi``, estimated from
    whole episodes.

    Each episode is one draw from the start distribution, so its weighted reward distribution
    (``sigma_weights``, total mass 1) enters the mixture with weight ``1 / n_episodes``.
    """
    episodes, flags = _check_episodes(episode_rewards, terminated)
    parts = [sigma_weights(ep.size, bool(term), gamma) for ep, term in zip(episodes, flags)]
    values = np.concatenate([np.append(ep, 0.0) for ep in episodes])  # 0.0: the absorbing reward
    mass = np.concatenate([np.append(w, absorbed) for w, absorbed in parts]) / len(episodes)
    mean = float(mass @ values)
    # deviations from the mean, not E[R^2] - mean^2, which cancels badly for near-constant rewards
    return mean, float(mass @ (values - mean) ** 2)


def episode_metrics(
    episode_rewards: Sequence[Any], terminated: Sequence[bool], lam: float, gamma: float
) -> dict[str, float]:
    """Risk metrics of a set of evaluation episodes, keyed by ``METRIC_NAMES``.

    ``episode_rewards[i]`` is the 1-D array of raw per-step rewards of episode ``i``;
    ``terminated[i]`` says whether it ended by termination (before the time limit), which
    counts as a failure. Returns are undiscounted episode sums. All variances are
    population variances (ddof=0).

    Two estimates of the per-step reward's mean, variance and ``J_lambda = E[R] - lam Var(R)``
    (paper §2):

    * ``reward_mean``, ``reward_var``, ``j_lambda_pooled`` weigh every step of every episode
      alike. They ignore discounting and termination: where every living step pays the same
      (InvertedPendulum pays 1), ``j_lambda_pooled`` is that reward for every policy.
    * ``reward_mean_sigma``, ``reward_var_sigma``, ``j_lambda_sigma`` weigh steps by the
      discounted occupancy ``sigma_pi`` of discount ``gamma`` (``sigma_moments``), with the
      absorbing reward-0 state after a termination: the objective TOPS optimises.

    ``mean_variance`` is the return mean-variance ``E[G] - lam Var(G)`` (Eq. 7). ``sharpe``
    is 0.0 when the returns have (numerically) zero spread.
    """
    lam = check_lam(lam)
    gamma = check_gamma(gamma)
    episodes, flags = _check_episodes(episode_rewards, terminated)
    returns = np.array([ep.sum() for ep in episodes])
    pooled = np.concatenate(episodes)
    return_mean, return_var = float(returns.mean()), float(returns.var())
    return_std = math.sqrt(return_var)
    reward_mean, reward_var = float(pooled.mean()), float(pooled.var())
    sigma_mean, sigma_var = sigma_moments(episodes, flags, gamma)
    # Returns that differ only by float rounding would give an absurd ratio.
    flat = return_std <= 1e-12 * max(1.0, abs(return_mean))
    metrics = {
        "return_mean": return_mean,
        "return_var": return_var,
        "return_std": return_std,
        "reward_mean": reward_mean,
        "reward_var": reward_var,
        "j_lambda_pooled": reward_mean - lam * reward_var,
        "reward_mean_sigma": sigma_mean,
        "reward_var_sigma": sigma_var,
        "j_lambda_sigma": sigma_mean - lam * sigma_var,
        "mean_variance": return_mean - lam * return_var,
        "sharpe": 0.0 if flat else return_mean / return_std,
        "cvar_10": cvar(returns, 0.1),
        "episode_length": float(np.mean([ep.size for ep in episodes])),
        "failure_rate": float(flags.mean()),
        "episodes": float(len(episodes)),
    }
    return metrics
