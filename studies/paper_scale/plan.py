"""The paper-scale study's plan in figures: its compute, estimated from the reproduction study's
finished runs (``tops.sweeps.budget``: the tuning and final phases, per task and in all, in
hours of this machine's cores), and the power of its tests at ten seeds
(``tops.analysis.stats.welch_power``, Holm's first step over each claim's comparisons).

    python -m studies.paper_scale.plan results/reproduction/selected \\
        --speedup-from results/throughput/k1=1 results/throughput/k5=5

``--speedup-from`` names two sweeps of the same runs at two seed counts per process; their ratio
of seeds per hour (``tops.sweeps.budget.study_cost``) is what packing seeds gains. The protocol
(tasks, contenders, grids, seeds, budgets) is read from the ``paper-scale`` preset, never re-typed.
"""

from __future__ import annotations

import argparse

from collections import Counter

from tops.analysis.stats import welch_power
from tops.sweeps import budget
from tops.sweeps.budget import study_cost
from tops.sweeps.spec import expand, load_sweep

SPEC = load_sweep("paper-scale")
ENVS = list(SPEC.envs)
TUNE = budget.Protocol(SPEC.steps, SPEC.eval_interval, SPEC.eval_episodes, SPEC.final_eval_episodes)
FINAL = budget.Protocol(SPEC.select.steps, SPEC.select.eval_interval, SPEC.select.eval_episodes,
                        SPEC.select.final_eval_episodes)
FINAL_SEEDS = SPEC.select.seeds


def tuning_runs(spec=SPEC) -> dict[str, int]:
    """Tuning runs per contender on each task (grid points times seeds; Appendix C.2's grids: a
    sweep's grid is the same on every task)."""
    per = Counter(r.label for r in expand(spec))
    return {label: per[label] // len(spec.envs) for label in spec.algos}


COMPARISONS = {"(a), each criterion": 15, "(b), each criterion": 15, "(c)": 12, "(d)": 12, "(e), each metric": 6,
               "(f)": 6}
EFFECTS = (0.8, 1.0, 1.5, 2.0)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("sweep", help="finished runs of every contender on every task (the reproduction's final runs)")
    p.add_argument("--speedup-from", nargs=2, metavar="SWEEP=K", default=None)
    p.add_argument("--cores", type=int, default=2)
    a = p.parse_args()
    speedup = 1.0
    if a.speedup_from:
        (d1, k1), (d2, k2) = (s.rpartition("=")[::2] for s in a.speedup_from)
        speedup = study_cost(d2, int(k2))["seeds_per_hour"] / study_cost(d1, int(k1))["seeds_per_hour"]
    labels, tune = list(SPEC.algos), tuning_runs()
    print(f"Packing seeds into processes: {speedup:.2f}x the seeds per hour of one seed per process.\n")
    print(f"| phase | protocol | runs | hours of {a.cores} cores |")
    print("|---|---|---|---|")
    total = 0.0
    for name, proto, runs in (("tuning", TUNE, tune),
                              ("final", FINAL, FINAL_SEEDS)):
        est = budget.estimate(a.sweep, proto, labels=labels, envs=ENVS, speedup=speedup)
        h = budget.hours(est, runs, a.cores)
        total += h
        n = sum(runs[lab] if isinstance(runs, dict) else runs for _, lab in est)
        print(f"| {name} | {proto.steps:.0e} steps, {proto.eval_episodes} episodes every {proto.eval_interval}, "
              f"{proto.final_episodes} at the end | {n} | {h:.1f} |")
    print(f"| all | | | {total:.1f} |\n")
    est = budget.estimate(a.sweep, FINAL, labels=labels, envs=ENVS, speedup=speedup)
    print(f"Final phase per task (hours of {a.cores} cores): "
          + ", ".join(f"{e} {budget.hours({k: v for k, v in est.items() if k[0] == e}, FINAL_SEEDS, a.cores):.1f}"
                      for e in ENVS))
    print(f"\nPower of the Welch test at {FINAL_SEEDS} seeds a side, family-wise alpha 0.05 (Holm's first step):\n")
    print("| claim | comparisons | " + " | ".join(f"g = {g}" for g in EFFECTS) + " |")
    print("|---|---|" + "---|" * len(EFFECTS))
    for claim, m in COMPARISONS.items():
        print(f"| {claim} | {m} | " + " | ".join(f"{welch_power(g, FINAL_SEEDS, tests=m):.2f}" for g in EFFECTS) + " |")


if __name__ == "__main__":
    main()
