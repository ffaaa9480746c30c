"""The verdicts of the paper-scale study, by the analysis docs/studies/paper-scale.md fixed before its
final runs (``studies.paper_scale.claims``): per claim and measure, the verdict, each cell's, and
every comparison with its effect sizes, Welch's t, p-value and Holm-corrected p-value.

    python -m studies.paper_scale.verdicts results/paper-scale/selected [--rule steps|rows] [--critic v] \
        [--test permutation] [--beside results/reproduction/selected [--beside-rule steps|rows]]

A final sweep directory's runs are those its sweep.json lists, or with ``--rule`` those of the
selection its tuning sweep (the directory above it: ``tops sweep`` puts the final runs of
SWEEP_DIR under SWEEP_DIR/selected) makes when a run's score reads its last evaluations by that
window rule (``sweep.WINDOW_RULES``, ``sweep.selected_runs``): "steps", the plan's, or "rows", the
code's until 2026-12-24, whose final runs stay beside the others for the record.

``--beside`` first sets another study's verdicts under the same analysis beside these, claim by
claim, with the cells that changed (``claims.side_by_side``); ``--beside-rule`` picks its runs as
``--rule`` does (the same directories beside themselves under the other rule: the two rules'
verdicts side by side).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from studies.paper_scale import claims
from tops.sweeps.spec import WINDOW_RULES
from tops.sweeps.selection import selected_runs

TASKS = ["Walker2d-v5", "Hopper-v5", "InvertedPendulum-v5"]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("sweeps", nargs="+", help="the final runs' sweep directories")
    p.add_argument("--rule", choices=sorted(WINDOW_RULES), help="the final runs of the tuning's selection by this "
                   "window rule (default: those the final sweep.json lists)")
    p.add_argument("--tasks", nargs="+", default=TASKS)
    p.add_argument("--critic", choices=("q", "v"), default="q", help="TOPS's critic: q (the paper's) or v (released)")
    p.add_argument("--test", choices=("welch", "permutation"), default="welch")
    p.add_argument("--beside", nargs="+", metavar="SWEEP", help="another study's final sweeps, to set beside")
    p.add_argument("--beside-rule", choices=sorted(WINDOW_RULES), help="--rule for the --beside sweeps")
    p.add_argument("--names", nargs=2, default=("this study", "beside"), help="the two columns' heads for --beside")
    a = p.parse_args()
    verdicts = judged(runs_of(a.sweeps, a.rule), a)
    if a.beside:
        print(claims.side_by_side(verdicts, judged(runs_of(a.beside, a.beside_rule), a), tuple(a.names)) + "\n")
    text = {c.name: c.text for c in claims.CLAIMS}
    for v in verdicts:
        print(f"## ({v.claim}) {text[v.claim]}: {v.measure}: **{v.verdict}**\n")
        print("| task | family | A | B | mean A | mean B | diff [95% BCa] | g [95% BCa] | Welch t (df) | p | p (Holm) | verdict |")
        print("|---|---|---|---|---|---|---|---|---|---|---|---|")
        for r in v.rows:
            c = r.comparison
            print(f"| {r.task} | {r.family} | {r.a} | {r.b} | {c.mean_a:.4g} | {c.mean_b:.4g} | {c.diff:.4g} "
                  f"[{c.diff_ci[0]:.4g}, {c.diff_ci[1]:.4g}] | {c.g:.2f} [{c.g_ci[0]:.2f}, {c.g_ci[1]:.2f}] | "
                  f"{c.t:.2f} ({c.df:.1f}) | {c.p:.3g} | {r.p_adjusted:.3g} | {r.verdict} |")
        print("\nCells: " + ", ".join(f"{t} {f}: {x}" for (t, f), x in v.cells.items()) + "\n")
        print(f"Six-way reading of the cells (added 2026-12-24, after the runs; not the plan's roll-up): "
              f"{claims.reading(list(v.cells.values()))}\n")


def runs_of(sweeps: list[str], rule: str | None) -> list:
    """The final sweep directories as given (their listed runs), or with ``rule`` the final runs of
    their tuning's selection by that window rule."""
    if rule is None:
        return sweeps
    runs = []
    for d in map(Path, sweeps):
        if d.name != "selected":
            raise SystemExit(f"--rule reads the selection of the tuning sweep whose final runs {d} holds, and "
                             f"tops sweep puts those under SWEEP_DIR/selected: give that directory")
        try:
            runs += selected_runs(d.parent, rule)
        except ValueError as exc:
            raise SystemExit(f"{d}: {exc}") from None
    return runs


def judged(sweeps: list, a: argparse.Namespace) -> list[claims.Verdict]:
    """Every claim's verdicts on the complete runs of ``sweeps`` (directories or runs,
    ``claims.final_runs``); refuses while any of them is not complete."""
    missing = claims.incomplete_runs(sweeps)
    if missing:
        listed = "; ".join(f"{name} ({why})" for name, why in missing[:5])
        where = ", ".join(sorted({str(r.sweep_dir) for r in claims.final_runs(sweeps)}))
        raise SystemExit(f"{len(missing)} of the runs of {where} are not complete, and the analysis is "
                         f"fixed at every seed: finish them first (tops sweep resumes them). First: {listed}")
    values = claims.seed_values(sweeps)
    return [v for claim in claims.CLAIMS for v in claims.judge(claim, values, a.tasks, a.critic, a.test)]


if __name__ == "__main__":
    main()
