"""The paper-scale study's tuning, as docs/paper-scale.md reports it: the grid point its rule
selected for every contender and task, and the sensitivity to the rule (what the mean return over
the same last three evaluations would have selected, and in how many cells the two differ), and
the cells where several grid points shared the best score, so that the tie rule chose, and the
cells whose chosen point sits at an end of its grid.

    python scripts/paper_scale_selection.py results/paper-scale

From the tuning runs (``tops.experiments.selection``); run it once every tuning run has finished.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from tops.experiments.rundir import sweep_runs
from tops.experiments.selection import grid_edges, rule_agreement, selection_table, tied_best
from tops.experiments.sweep import best_points

RULE, OTHER, WINDOW = "j_lambda_sigma", "return_mean", 3  # fixed in docs/paper-scale.md


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("sweep", type=Path, help="the study's tuning sweep directory")
    a = p.parse_args()
    envs = json.loads((a.sweep / "sweep.json").read_text())["spec"]["envs"]
    runs = sweep_runs(a.sweep)
    complete = sum(r.result().excluded is None for r in runs)
    if complete < len(runs):
        print(f"**Partial: {complete} of {len(runs)} tuning runs are complete; the study's selection waits for all.**\n")
    print(f"## Selected by {RULE} (mean of each run's last {WINDOW} evaluations over the tuning seeds)\n")
    chosen = best_points(a.sweep, RULE, window=WINDOW)
    print(selection_table(chosen, envs))
    table, differ, cells = rule_agreement(a.sweep, RULE, OTHER, WINDOW)
    print(f"\n## The rule's sensitivity: {RULE} against {OTHER}, {differ} of {cells} cells differ\n")
    print(table)
    table, tied, cells = tied_best(a.sweep, RULE, WINDOW)
    print(f"\n## Ties: in {tied} of {cells} cells several grid points share the best {RULE}, "
          "and the tie rule chose (the first as sorted JSON text)\n")
    print(table)
    table, edge, cells, chance = grid_edges(a.sweep, chosen)
    print(f"\n## Edges: in {edge} of {cells} cells the chosen point sits at an end of one of its grid's axes "
          f"({chance:.1f} expected were every point chosen at random)\n")
    print(table)


if __name__ == "__main__":
    main()
