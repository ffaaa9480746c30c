"""The portfolio pages (``studies.portfolio.report``)."""

import csv

import numpy as np

import pytest

from studies.portfolio.report import LAMS, gaps_page, replication, replication_page, tasks_page
from tops.tasks.portfolio import PortfolioEnv


def test_the_tasks_page_prints_the_envs_own_optima():
    page = tasks_page().splitlines()
    env = PortfolioEnv()
    for lam in LAMS:
        o = env.optimum(lam)
        row = next(line for line in page if line.startswith(f"| {lam:g} | ") and f"{o['j']:.5f}" in line)
        assert ", ".join(f"{x:.3f}" for x in np.asarray(o["weights"])) in row
        assert row.endswith(f"| {env.naive_j(lam):.5f} |")
    assert "## `tops/RegimePortfolio-v0`" in page


def test_the_gaps_page_has_a_table_per_task_and_a_cell_per_method_and_lam(tmp_path):
    path = tmp_path / "frontier.csv"
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, ["env", "algo", "lam", "gap", "gap_se"])
        w.writeheader()
        w.writerows([{"env": "tops/Portfolio-v0", "algo": "tops-npg", "lam": 0.0, "gap": 0.5, "gap_se": 0.01},
                     {"env": "tops/Portfolio-v0", "algo": "tops-npg", "lam": 1.0, "gap": 0.25, "gap_se": 0.02},
                     {"env": "tops/Portfolio-v0", "algo": "mvp", "lam": 1.0, "gap": 1.5, "gap_se": 0.1}])
    page = gaps_page(path).splitlines()
    i = page.index("## tops/Portfolio-v0")
    assert page[i + 2] == "| method | lam 0 | lam 1 |"
    assert page[i + 4:i + 6] == ["| mvp |  | 1.500 (0.100) |", "| tops-npg | 0.500 (0.010) | 0.250 (0.020) |"]


def _csv(path, rows):
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, sorted({k for r in rows for k in r}))
        w.writeheader()
        w.writerows(rows)
    return path


def test_the_gaps_page_gives_the_mean_action_beside_the_stochastic_policy(tmp_path):
    path = _csv(tmp_path / "frontier.csv", [
        {"env": "tops/Portfolio-v0", "algo": "tops-ppo", "lam": 3.0, "gap": 0.5, "gap_se": 0.01,
         "gap_deterministic": 0.02, "gap_deterministic_se": 0.005},
        {"env": "tops/CostlyPortfolio-v0", "algo": "tops-ppo", "lam": 3.0, "gap": 1.5, "gap_se": 0.1,
         "gap_deterministic": "nan", "gap_deterministic_se": "nan"}])
    page = gaps_page(path, ("gap", "gap_deterministic")).splitlines()
    i = page.index("## tops/Portfolio-v0: the stochastic policy (its own randomness included)")
    j = page.index("## tops/Portfolio-v0: the mean action (the deterministic policy)")
    assert page[i + 4] == "| tops-ppo | 0.500 (0.010) |" and page[j + 4] == "| tops-ppo | 0.020 (0.005) |"
    k = page.index("## tops/CostlyPortfolio-v0: the mean action (the deterministic policy)")
    assert page[k + 4] == "| tops-ppo |  |"  # no exact score: an empty cell, not 'nan'


def test_the_replication_pairs_cells_and_scales_differences_by_their_standard_error(tmp_path):
    old = _csv(tmp_path / "old.csv", [{"env": "e", "algo": "a", "lam": 1.0, "gap": 0.5, "gap_se": 0.03},
                                      {"env": "e", "algo": "a", "lam": 3.0, "gap": 0.2, "gap_se": 0.0},
                                      {"env": "e", "algo": "b", "lam": 1.0, "gap": 0.9, "gap_se": 0.1}])
    new = _csv(tmp_path / "new.csv", [{"env": "e", "algo": "a", "lam": 1.0, "gap": 0.65, "gap_se": 0.04},
                                      {"env": "e", "algo": "a", "lam": 3.0, "gap": 0.2, "gap_se": 0.0}])
    rows = {r["lam"]: r for r in replication(old, new)}
    assert set(rows) == {1.0, 3.0}  # b is only in the first table
    assert rows[1.0]["diff"] == pytest.approx(0.15) and rows[1.0]["z"] == pytest.approx(0.15 / 0.05)
    assert np.isnan(rows[3.0]["z"])
    page = replication_page(old, new)
    assert "2 cells; median |difference| 0.075, largest 0.150; |z| > 2 in 1 of them." in page
    assert "| e | a | 1 | 0.500 | 0.650 | +0.150 | +3.0 |" in page
