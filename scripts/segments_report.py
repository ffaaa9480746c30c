"""The segment study in one table: per task and contender, the final return and J_lambda, and how
far the training estimate of y strays from the per-step mean reward the evaluations measure.

    python scripts/segments_report.py results/risk/segments > docs/risk/segments/y_bias.md

``y`` is each batch's mean reward (Eq. 10), logged at every evaluation; the evaluation's
``reward_mean_sigma`` is ``E_sigma[R]`` of the same policy, the value ``y`` stands for. Both are
averaged over the last third of each run's evaluations, then over seeds.
"""

from __future__ import annotations

import sys
from collections import defaultdict

import numpy as np

from tops.experiments.plot import groups, results


def _last_third(rows, key: str) -> float:
    vals = [v for v in (r.value(key) for r in rows) if np.isfinite(v)]
    return float(np.mean(vals[-max(1, len(vals) // 3):])) if vals else float("nan")


def main(sweep_dir: str) -> None:
    table: dict[tuple, dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    for (env, label), runs in groups(sweep_dir).items():
        for res in results(runs):  # complete runs only
            periodic = res.periodic
            cell = table[(env, label)]
            cell["return"].append(res.final.eval["return_mean"])
            cell["j"].append(res.final.eval["j_lambda_sigma"])
            cell["y"].append(_last_third(periodic, "y"))
            cell["sigma_mean"].append(_last_third(periodic, "reward_mean_sigma"))
    print("| task | contender | seeds | final return | final J_lambda (sigma) | training y (last third) | "
          "E_sigma[R] in evaluation | y - E_sigma[R] |")
    print("|---|---|---|---|---|---|---|---|")
    for (env, label), c in sorted(table.items()):
        m = {k: float(np.mean(v)) for k, v in c.items()}
        se = float(np.std(c["return"], ddof=1) / np.sqrt(len(c["return"]))) if len(c["return"]) > 1 else 0.0
        print(f"| {env} | {label} | {len(c['return'])} | {m['return']:.1f} ± {se:.1f} | {m['j']:.3f} | "
              f"{m['y']:.3f} | {m['sigma_mean']:.3f} | {m['y'] - m['sigma_mean']:+.3f} |")
    print("\nMeans over seeds; ± is the standard error of the final return.")


if __name__ == "__main__":
    main(sys.argv[1])
