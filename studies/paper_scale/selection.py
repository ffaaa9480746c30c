"""The paper-scale study's tuning, as docs/studies/paper-scale.md reports it: the grid point its rule
selected for every contender and task; the selection window, the plan's rule (each run's last
three evaluation steps, 1.6e5, 1.8e5 and the final evaluation) beside the rule the code followed
until 2026-12-24 (its last three rows, 1.8e5, 2e5 and the final evaluation at 2e5), with the cells
where they differ; the sensitivity to the rule (what the mean return over the same evaluations
would have selected, and in how many cells the two differ); the cells where several grid points
shared the best score, so that the tie rule chose; and the cells whose chosen point sits at an end
of its grid.

    python -m studies.paper_scale.selection results/paper-scale

From the tuning runs (``tops.sweeps.selection``); run it once every tuning run has finished.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from tops.runs.sweepdir import sweep_runs
from tops.sweeps.selection import grid_edges, rule_agreement, selection_table, tied_best, window_rule_agreement
from tops.sweeps.selection import best_points

RULE, OTHER, WINDOW = "j_lambda_sigma", "return_mean", 3  # fixed in docs/studies/paper-scale.md
WINDOW_RULE, RECORD = "steps", "rows"  # the plan's reading of the window; the code's until 2026-12-24


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("sweep", type=Path, help="the study's tuning sweep directory")
    a = p.parse_args()
    envs = json.loads((a.sweep / "sweep.json").read_text())["spec"]["envs"]
    runs = sweep_runs(a.sweep)
    complete = sum(r.result().excluded is None for r in runs)
    if complete < len(runs):
        print(f"**Partial: {complete} of {len(runs)} tuning runs are complete; the study's selection waits for all.**\n")
    print(f"## Selected by {RULE} (the mean of each run's evaluations at its last {WINDOW} evaluation steps, "
          "the final evaluation standing in for the periodic one at its step, over the tuning seeds)\n")
    chosen = best_points(a.sweep, RULE, window=WINDOW, window_rule=WINDOW_RULE)
    print(selection_table(chosen, envs))
    table, differ, cells, scores = window_rule_agreement(a.sweep, RULE, WINDOW, (WINDOW_RULE, RECORD))
    print(f"\n## The selection window: the plan's last {WINDOW} evaluation steps ({WINDOW_RULE}) against the last "
          f"{WINDOW} rows of evaluations.csv ({RECORD}, the code's reading until 2026-12-24, which counted the "
          f"policy at the last step twice), {differ} of {cells} cells differ\n")
    print(table)
    print(f"\nThe cells that differ, each point's mean {RULE} over the tuning seeds under either reading (in bold "
          "the one that chose it):\n")
    print(scores)
    print(f"\nThe sections below read the window as the plan does ({WINDOW_RULE}).")
    table, differ, cells = rule_agreement(a.sweep, RULE, OTHER, WINDOW, WINDOW_RULE)
    print(f"\n## The rule's sensitivity: {RULE} against {OTHER}, {differ} of {cells} cells differ\n")
    print(table)
    table, tied, cells = tied_best(a.sweep, RULE, WINDOW, WINDOW_RULE)
    print(f"\n## Ties: in {tied} of {cells} cells several grid points share the best {RULE}, "
          "and the tie rule chose (the first as sorted JSON text)\n")
    print(table)
    table, edge, cells, chance = grid_edges(a.sweep, chosen)
    print(f"\n## Edges: in {edge} of {cells} cells the chosen point sits at an end of one of its grid's axes "
          f"({chance:.1f} expected were every point chosen at random)\n")
    print(table)


if __name__ == "__main__":
    main()
