"""The exact checks' tables (tops.verify.checks): the global search against plain exact TOPS,
and the sampled baselines' gains."""

from __future__ import annotations

import numpy as np
import pytest

from tops.verify import checks


def test_risk_neutral_exact_tops_and_its_global_search_both_reach_the_optimum():
    # at lam = 0 the objective has no local optimum that is not global
    gaps = checks.global_gaps(4, lam=0.0, iterations=300)
    assert gaps["plain"].max() < 1e-3 and gaps["global"].max() < 1e-3
    table = checks.global_table(gaps).splitlines()
    assert table[4].startswith("| exact_tops | 300 | 0 | 0 |") and table[5].startswith("| exact_global_tops |")


def test_the_global_table_counts_misses_from_the_gaps(tmp_path):
    gaps = {"plain": np.array([0.5, 0.0, 0.02, 0.0]), "global": np.array([0.0, 0.0, 0.0, 0.2]), "cost": [90] * 4,
            "iterations": 10, "lam": 3.0, "gamma": 0.9, "reward": "normal"}
    rows = checks.global_table(gaps, tol=0.01).splitlines()
    assert rows[4] == "| exact_tops | 10 | 2 | 1 | 0.01 | 0.5 | 0.5 |"
    assert rows[5] == "| exact_global_tops | 90 | 1 | 1 | 0 | 0.2 | 0 |"
    checks.global_figure(gaps, str(tmp_path / "g.png"))
    assert (tmp_path / "g.png").stat().st_size > 0


def test_a_baseline_check_scores_its_policy_against_the_uniform_one():
    algo, lam, inst, measure, value, passed = checks.baseline_check("mvp", 1.0, 4000, 2048)
    assert (algo, lam, inst, measure) == ("mvp", 1.0, 4000, "gain over uniform") and passed == (value > 0)
    table = checks.baseline_table([("mvp", 1.0, 0, "gain", 0.3, True), ("mvp", 1.0, 1, "gain", -0.1, False),
                                   ("mvp", 1.0, 2, "gain", 0.2, True)]).splitlines()
    assert table[1].split() == ["mvp", "1", "3", "67%", "0.2000"]


@pytest.mark.parametrize("lam", [1.0])
def test_mvpi_is_checked_by_its_gap(lam):
    r = checks.baseline_check("mvpi-npg", lam, 5000, 2048)
    assert r[3] == "gap" and r[5] == (r[4] <= 0.05)
