"""tops.analysis.stats: answers known in closed form or by simulation."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("scipy")

from tops.analysis import stats  # noqa: E402


def test_holm_adjusts_step_down_and_keeps_the_order():
    # sorted 0.01, 0.03, 0.04 -> 3 * 0.01, max(that, 2 * 0.03), max(that, 1 * 0.04)
    np.testing.assert_allclose(stats.holm([0.01, 0.04, 0.03]), [0.03, 0.06, 0.06])
    np.testing.assert_allclose(stats.holm([0.5, 0.9]), [1.0, 1.0])
    assert stats.holm([0.02])[0] == 0.02
    with pytest.raises(ValueError, match="numbers in \\[0, 1\\]"):
        stats.holm([0.1, 1.5])


def test_welch_statistic_is_the_written_out_one():
    a, b = np.array([3.1, 2.4, 4.0, 3.3, 2.9]), np.array([1.2, 2.2, 1.9, 0.4, 1.1, 1.8, 2.6])
    va, vb = a.var(ddof=1) / a.size, b.var(ddof=1) / b.size
    t = (a.mean() - b.mean()) / math.sqrt(va + vb)
    df = (va + vb) ** 2 / (va**2 / (a.size - 1) + vb**2 / (b.size - 1))  # Welch-Satterthwaite
    import scipy.stats as st

    c = stats.compare(a, b)
    assert c.p == pytest.approx(2 * st.t.sf(abs(t), df))
    assert (c.t, c.df) == (pytest.approx(t), pytest.approx(df))
    assert stats.compare(b, a, test="permutation").t == pytest.approx(-t)  # reported beside either test
    assert c.diff == pytest.approx(a.mean() - b.mean()) and c.diff_ci[0] < c.diff < c.diff_ci[1]


def test_a_permutation_test_of_separated_samples_is_exact():
    # every one of the C(10, 5) = 252 relabellings is enumerated: two of them are as extreme
    c = stats.compare([10, 11, 12, 13, 14], [0, 1, 2, 3, 4], test="permutation")
    assert c.p == pytest.approx(2 / 252)


def test_hedges_g_has_the_small_sample_correction():
    a, b = np.array([1.0, 2.0, 3.0]), np.array([0.0, 1.0, 2.0])
    assert stats.hedges_g(a, b) == pytest.approx(1.0 * (1 - 3 / (4 * 4 - 1)))
    assert stats.hedges_g([1, 1], [1, 1]) == 0 and stats.hedges_g([2, 2], [1, 1]) == math.inf


def test_bca_intervals_keep_their_coverage_at_ten_seeds():
    rng = np.random.default_rng(0)
    hits, reps = 0, 300
    for i in range(reps):
        a, b = rng.normal(1.0, 1.0, 10), rng.normal(0.0, 2.0, 10)
        lo, hi = stats.compare(a, b, resamples=999, seed=i).diff_ci
        hits += lo <= 1.0 <= hi
    assert hits / reps >= 0.89  # nominal 0.95; the percentile interval falls near 0.90 and below here


def test_welch_power_matches_simulation():
    import scipy.stats as st

    rng = np.random.default_rng(1)
    n, d, sims = 10, 1.2, 4000
    a, b = rng.normal(d, 1.0, (sims, n)), rng.normal(0.0, 1.0, (sims, n))
    rejected = (st.ttest_ind(a, b, axis=1, equal_var=False).pvalue < 0.05).mean()
    assert stats.welch_power(d, n) == pytest.approx(rejected, abs=0.03)
    assert stats.welch_power(d, n, tests=6) < stats.welch_power(d, n)  # Holm's first step over six


def test_verdicts_read_direction_and_significance():
    c = stats.compare([5, 6, 7, 6, 5], [1, 2, 1, 2, 1])
    assert stats.verdict(c, 0.01) == "supported"
    assert stats.verdict(c, 0.01, better=-1) == "contradicted"  # smaller is better: A is worse
    assert stats.verdict(c, 0.2) == "not detected"
    with pytest.raises(ValueError, match="better must be"):
        stats.verdict(c, 0.01, better=0)


def test_bad_samples_are_refused():
    with pytest.raises(ValueError, match="at least 2 finite values"):
        stats.compare([1.0], [2.0, 3.0])
    with pytest.raises(ValueError, match="at least 2 finite values"):
        stats.compare([1.0, float("nan")], [2.0, 3.0])
    with pytest.raises(ValueError, match="test must be one of"):
        stats.compare([1, 2], [3, 4], test="t")
    with pytest.raises(ValueError, match="n must be an integer >= 2"):
        stats.welch_power(1.0, 1)
