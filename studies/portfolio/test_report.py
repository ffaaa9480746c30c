"""The portfolio pages (``studies.portfolio.report``)."""

import csv

import numpy as np

from studies.portfolio.report import LAMS, gaps_page, tasks_page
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
