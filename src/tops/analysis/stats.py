"""Comparisons over seeds that hold at the seed counts RL studies have (5-10 per contender).

A study's claim "A beats B on metric M" becomes one ``compare(a, b)`` per task (the seeds' final
values of each contender), the claim's comparisons are corrected together by ``holm``, and
``verdict`` reads each as supported, contradicted or not detected. ``welch_power`` says how large
an effect the seed count could detect, so "not detected" is read with its power.

- The test is Welch's t (unequal variances; robust at equal small samples) or an exact /
  Monte-Carlo permutation test of the difference in means (no normality assumed).
- The effect sizes are the difference in means and Hedges' g (the standardised difference with
  its small-sample correction), each with a BCa bootstrap interval: bias-corrected and
  accelerated, which keeps its coverage near the nominal level at ten seeds where the plain
  percentile interval does not.

The distributions come from SciPy (``scipy.stats``): the t and noncentral t laws, the bootstrap
and the permutation test.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

TESTS = ("welch", "permutation")
VERDICTS = ("supported", "contradicted", "not detected")


def scipy_stats():
    """``scipy.stats``, or an ImportError naming the extra that installs SciPy."""
    try:
        import scipy.stats
    except ImportError as exc:  # pragma: no cover - the message is the point
        raise ImportError("tops.analysis.stats needs SciPy: pip install 'tops[report]'") from exc
    return scipy.stats


def _sample(x, name: str) -> np.ndarray:
    x = np.asarray(x, np.float64).ravel()
    if x.size < 2 or not np.isfinite(x).all():
        raise ValueError(f"{name} must be at least 2 finite values (one per seed), got {x.tolist()!r}")
    return x


def _g(a: np.ndarray, b: np.ndarray, axis: int = -1) -> np.ndarray:
    na, nb = a.shape[axis], b.shape[axis]
    df = na + nb - 2
    pooled = np.sqrt(((na - 1) * a.var(axis, ddof=1) + (nb - 1) * b.var(axis, ddof=1)) / df)
    diff = a.mean(axis) - b.mean(axis)
    with np.errstate(divide="ignore", invalid="ignore"):
        g = np.where(pooled > 0, diff / np.where(pooled > 0, pooled, 1.0), np.sign(diff) * np.inf)
    return np.where((pooled == 0) & (diff == 0), 0.0, g) * (1.0 - 3.0 / (4.0 * df - 1.0))


def hedges_g(a, b) -> float:
    """``(mean a - mean b) / pooled sd``, times the small-sample correction ``1 - 3 / (4 df - 1)``
    (``df = n_a + n_b - 2``). 0 when both samples are constant and equal, +-inf when constant and
    apart."""
    return float(_g(np.asarray(a, np.float64), np.asarray(b, np.float64)))


@dataclass(frozen=True)
class Comparison:
    """One comparison of contender A's seeds against B's on one metric."""

    n_a: int
    n_b: int
    mean_a: float
    mean_b: float
    diff: float
    """mean A - mean B."""
    diff_ci: tuple[float, float]
    """BCa bootstrap interval of ``diff`` at ``level``."""
    g: float
    """Hedges' g (``hedges_g``)."""
    g_ci: tuple[float, float]
    """BCa bootstrap interval of ``g``."""
    p: float
    """Two-sided p-value of ``test`` (uncorrected)."""
    test: str
    level: float
    t: float = math.nan
    """Welch's t statistic of A against B, reported whichever ``test`` gave ``p`` (NaN when
    neither sample has spread)."""
    df: float = math.nan
    """Its Welch-Satterthwaite degrees of freedom."""


def _bca(data: tuple, statistic, level: float, resamples: int, seed: int) -> tuple[float, float]:
    point = float(statistic(*data))
    if all(np.ptp(x) == 0 for x in data) or not math.isfinite(point):
        return (point, point)  # nothing to resample: every resample gives the same value
    # resamples without spread give infinite g: BCa's jackknife then fails, and the percentile
    # interval below takes over, so its warnings are expected
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return _bootstrap(data, statistic, level, resamples, seed)


def _bootstrap(data: tuple, statistic, level: float, resamples: int, seed: int) -> tuple[float, float]:
    st = scipy_stats()
    res = st.bootstrap(data, statistic, n_resamples=resamples, confidence_level=level, method="BCa",
                       vectorized=True, random_state=np.random.default_rng(seed))
    lo, hi = float(res.confidence_interval.low), float(res.confidence_interval.high)
    if not (math.isfinite(lo) and math.isfinite(hi)):  # a degenerate resample distribution
        res = st.bootstrap(data, statistic, n_resamples=resamples, confidence_level=level, method="percentile",
                           vectorized=True, random_state=np.random.default_rng(seed))
        lo, hi = float(res.confidence_interval.low), float(res.confidence_interval.high)
    return (lo, hi)


def _mean_diff(x, y, axis: int = -1):
    return np.mean(x, axis) - np.mean(y, axis)


def compare(a, b, test: str = "welch", level: float = 0.95, resamples: int = 9999, seed: int = 0) -> Comparison:
    """A's values against B's (one per seed): the difference in means and Hedges' g with BCa
    intervals, and the two-sided p-value of Welch's t or of a permutation test (exact when the
    relabellings are fewer than ``resamples``)."""
    a, b = _sample(a, "a"), _sample(b, "b")
    if test not in TESTS:
        raise ValueError(f"test must be one of {', '.join(TESTS)}, got {test!r}")
    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1), got {level!r}")
    st = scipy_stats()
    welch = st.ttest_ind(a, b, equal_var=False) if np.ptp(a) > 0 or np.ptp(b) > 0 else None
    if test == "welch":
        # no spread at all: the samples are equal or they are not
        p = float(welch.pvalue) if welch else 1.0 if a[0] == b[0] else 0.0
    else:
        p = float(st.permutation_test((a, b), _mean_diff, permutation_type="independent", vectorized=True,
                                      n_resamples=resamples, alternative="two-sided",
                                      random_state=np.random.default_rng(seed)).pvalue)
    return Comparison(a.size, b.size, float(a.mean()), float(b.mean()), float(_mean_diff(a, b)),
                      _bca((a, b), _mean_diff, level, resamples, seed), hedges_g(a, b),
                      _bca((a, b), _g, level, resamples, seed), p, test, level,
                      float(welch.statistic) if welch else math.nan, float(welch.df) if welch else math.nan)


def holm(pvalues) -> np.ndarray:
    """Holm's step-down adjusted p-values (family-wise error at any level), in the input order:
    the ``k``-th smallest is ``max_{j <= k} min(1, (m - j + 1) p_(j))``."""
    p = np.asarray(pvalues, np.float64)
    if p.ndim != 1 or p.size == 0 or ((p < 0) | (p > 1) | ~np.isfinite(p)).any():
        raise ValueError(f"pvalues must be a non-empty list of numbers in [0, 1], got {np.asarray(pvalues).tolist()!r}")
    order = np.argsort(p, kind="stable")
    m = p.size
    adjusted = np.minimum(1.0, np.maximum.accumulate((m - np.arange(m)) * p[order]))
    out = np.empty(m)
    out[order] = adjusted
    return out


def verdict(comparison: Comparison, p_adjusted: float, alpha: float = 0.05, better: int = +1) -> str:
    """The claim "A is better than B" (``better = +1``: larger is better; -1: smaller is) read from
    one corrected comparison: ``supported`` when significant at ``alpha`` in the claimed direction,
    ``contradicted`` when significant against it, ``not detected`` otherwise."""
    if better not in (1, -1):
        raise ValueError(f"better must be +1 (larger is better) or -1 (smaller is), got {better!r}")
    if not 0 <= p_adjusted <= 1:
        raise ValueError(f"p_adjusted must be in [0, 1], got {p_adjusted!r}")
    if p_adjusted >= alpha or comparison.diff == 0:
        return "not detected"
    return "supported" if comparison.diff * better > 0 else "contradicted"


def welch_power(effect: float, n: int, alpha: float = 0.05, tests: int = 1) -> float:
    """Power of the two-sided Welch test with ``n`` seeds per side to detect a standardised
    difference ``effect`` (in units of the common sd) at family-wise level ``alpha`` over
    ``tests`` comparisons (Holm's first step, ``alpha / tests``: its power for the strongest
    effect). With equal variances and sizes Welch's degrees of freedom are ``2 n - 2`` and the
    statistic is noncentral t with noncentrality ``effect sqrt(n / 2)``."""
    if not (isinstance(n, int) and n >= 2):
        raise ValueError(f"n must be an integer >= 2 (seeds per contender), got {n!r}")
    if not 0 < alpha < 1 or not (isinstance(tests, int) and tests >= 1):
        raise ValueError(f"alpha must be in (0, 1) and tests an integer >= 1, got {alpha!r}, {tests!r}")
    st = scipy_stats()
    df, nc = 2 * n - 2, abs(effect) * math.sqrt(n / 2.0)
    crit = st.t.ppf(1 - alpha / tests / 2, df)
    return float(st.nct.sf(crit, df, nc) + st.nct.cdf(-crit, df, nc))


__all__ = ["Comparison", "TESTS", "VERDICTS", "compare", "hedges_g", "holm", "verdict", "welch_power"]
