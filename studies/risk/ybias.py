"""How far the training estimate of ``y`` strays from the value it stands for: per task and
contender, the final return and ``J_lambda``, the batches' ``y`` (Eq. 10, logged at every
evaluation) and the evaluation's ``E_sigma[R]`` (``reward_mean_sigma``, the per-step mean reward
of the same policy), both averaged over the last third of each run's evaluations, then over seeds
(the segment study of docs/studies/risk.md; ``studies/risk/segments.py``)."""

from __future__ import annotations

from collections import defaultdict

import numpy as np

from tops.analysis.plot import groups, results


def last_third(rows, key: str) -> float:
    """The mean of ``key`` over the last third (at least one) of the rows where it is finite."""
    vals = [v for v in (r.value(key) for r in rows) if np.isfinite(v)]
    return float(np.mean(vals[-max(1, len(vals) // 3):])) if vals else float("nan")


def y_bias_table(sweep_dir) -> str:
    """The Markdown table (complete runs only), with its note on what ``±`` is."""
    table: dict[tuple, dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    for (env, label), runs in groups(sweep_dir).items():
        for res in results(runs):  # complete runs only
            periodic = res.periodic
            cell = table[(env, label)]
            cell["return"].append(res.final.eval["return_mean"])
            cell["j"].append(res.final.eval["j_lambda_sigma"])
            cell["y"].append(last_third(periodic, "y"))
            cell["sigma_mean"].append(last_third(periodic, "reward_mean_sigma"))
    lines = ["| task | contender | seeds | final return | final J_lambda (sigma) | training y (last third) | "
             "E_sigma[R] in evaluation | y - E_sigma[R] |", "|---|---|---|---|---|---|---|---|"]
    for (env, label), c in sorted(table.items()):
        m = {k: float(np.mean(v)) for k, v in c.items()}
        se = float(np.std(c["return"], ddof=1) / np.sqrt(len(c["return"]))) if len(c["return"]) > 1 else 0.0
        lines.append(f"| {env} | {label} | {len(c['return'])} | {m['return']:.1f} ± {se:.1f} | {m['j']:.3f} | "
                     f"{m['y']:.3f} | {m['sigma_mean']:.3f} | {m['y'] - m['sigma_mean']:+.3f} |")
    return "\n".join(lines) + "\n\nMeans over seeds; ± is the standard error of the final return."
