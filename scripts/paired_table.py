"""Final metrics of contenders from several sweep directories, on the seeds they share, task by task.

    python scripts/paired_table.py results/reproduction/selected:tops-npg-q \\
        results/reproduction/qlambda:tops-npg-qlambda results/reproduction/selected:tops-npg-v \\
        --metric return_mean --metric j_lambda_sigma

Each argument is ``SWEEP_DIR:LABEL``. For every task that all of them ran, the table gives each
contender's mean over the seeds that every contender finished (a seed-for-seed comparison), with
the per-seed values, from each run's ``final.json``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from tops.experiments.rundir import sweep_runs


def finals(sweep_dir: Path, label: str) -> dict[tuple[str, int], dict]:
    out = {}
    for r in sweep_runs(sweep_dir):
        if r.label != label:
            continue
        res = r.result()  # complete runs of the stated budget only
        if res.excluded is None:
            out[(r.env, int(r.seed))] = res.final.eval
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("contenders", nargs="+", help="SWEEP_DIR:LABEL")
    ap.add_argument("--metric", action="append", default=None)
    a = ap.parse_args()
    metrics = a.metric or ["return_mean"]
    runs = {}
    for c in a.contenders:
        d, sep, label = c.rpartition(":")
        if not sep or not d:
            raise SystemExit(f"{c!r}: expected SWEEP_DIR:LABEL")
        runs[label] = finals(Path(d), label)
    envs = sorted(set.intersection(*({e for e, _ in r} for r in runs.values())))
    print("| task | seeds | " + " | ".join(f"{label}: {m}" for m in metrics for label in runs) + " |")
    print("|---|---|" + "---|" * (len(metrics) * len(runs)))
    for env in envs:
        seeds = sorted(set.intersection(*({s for e, s in r if e == env} for r in runs.values())))
        cells = []
        for m in metrics:
            for r in runs.values():
                vals = [r[(env, s)][m] for s in seeds]
                cells.append(f"{sum(vals) / len(vals):.4g} ({', '.join(f'{v:.4g}' for v in vals)})")
        print(f"| {env} | {', '.join(map(str, seeds))} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
