"""The reproduction's per-task rankings page (``studies.reproduction.rankings``)."""

import csv

from studies.reproduction.rankings import rankings_report

COLS = {"final": ["return_mean", "j_lambda_sigma"], "learning": ["early_return", "learning_return_var"]}


def _table(path, cols, cells):
    """``cells``: ``(env, algo) -> {col: (mean, lo, hi)}``."""
    fields = ["env", "algo", *(f"{c}{s}" for c in cols for s in ("", "_lo", "_hi"))]
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fields)
        w.writeheader()
        for (env, algo), by_col in cells.items():
            w.writerow({"env": env, "algo": algo, **{f"{c}{s}": v for c in cols
                                                     for s, v in zip(("", "_lo", "_hi"), by_col[c])}})


def test_the_page_orders_contenders_and_reads_interval_overlap(tmp_path):
    final = {("Hopper-v5", "tops-npg-q"): {"return_mean": (300, 280, 320), "j_lambda_sigma": (1.0, 0.9, 1.1)},
             ("Hopper-v5", "mvpi-npg"): {"return_mean": (200, 180, 220), "j_lambda_sigma": (0.95, 0.8, 1.05)},
             ("Hopper-v5", "npg"): {"return_mean": (310, 250, 330), "j_lambda_sigma": (0.5, 0.4, 0.6)}}
    learning = {k: {"early_return": (1.0, 0.0, 2.0), "learning_return_var": (v, v - 1, v + 1)}
                for k, v in zip(final, (10.0, 3.0, 20.0))}
    _table(tmp_path / "final_table.csv", COLS["final"], final)
    _table(tmp_path / "learning_table.csv", COLS["learning"], learning)
    page = rankings_report(tmp_path).splitlines()
    assert "| tops-npg-q | 300 / 1.00 |" in page and "| npg | 310 / 0.50 |" in page
    i = page.index("## NPG family: steady-state mean (final return)")
    # disjoint intervals read as ">", overlapping ones as "~"
    assert page[i + 4] == ("| Hopper-v5 | npg 310 , tops-npg-q 300 , mvpi-npg 200 | tops-npg-q > mvpi-npg | "
                           "npg ~ tops-npg-q |")
    j = page.index("## NPG family: variance during learning (mean return variance)")
    assert page[j + 4].endswith("| mvpi-npg > tops-npg-q | tops-npg-q > npg |")  # lower is better here
    assert not any(line.startswith("| Hopper-v5 |") and "ppo" in line for line in page)  # no PPO rows at all
