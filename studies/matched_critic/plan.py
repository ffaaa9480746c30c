"""The matched-critic study's plan in figures: the power of its tests at ten seeds and its compute,
estimated from the paper-scale study's committed final runs (``tops.sweeps.budget``).

    python -m studies.matched_critic.plan results/paper-scale

Each new arm is priced as the paper-scale arm it is closest to in what a step costs (``PROXIES``):
the same algorithm and actor on the same task, with the critic's own cost where that study ran
it; the tuning from that study's tuning runs (two seeds a process), the final runs from its final
runs (ten seeds a process): a run's share of its process clock is a half or a tenth of it.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

from tops.sweeps import budget
from tops.runs import sweepdir
from tops.sweeps.spec import SweepSpec, expand
from tops.sweeps.selection import best_points, selected_spec
from tops.sweeps.execute import drifted_defaults

from .analysis import TASKS as STUDY_TASKS
from .analysis import arm_of, power_table

TASKS = ["Walker2d-v5", "Hopper-v5"]
PROXIES = {f"{a}-{f}-{c}": p.format(f=f) for f in ("npg", "ppo") for (a, c), p in {
    ("tops", "q-epoch"): "tops-{f}-q", ("mvpi", "q-epoch"): "mvpi-{f}", ("varac", "q-epoch"): "varac-{f}",
    ("mvpi", "q"): "mvpi-{f}", ("varac", "v"): "varac-{f}"}.items()}
"""New arm -> the paper-scale arm that prices it (MVPI's inner rounds and VARAC's two critics are
what a step of theirs costs beyond TOPS's, whatever the critic)."""
GRID = {"npg": 4 * 3, "ppo": 3 * 3}  # Appendix C.2
FINAL = budget.Protocol(1_000_000, 10_000, 20, 100)
TUNE = budget.Protocol(200_000, 20_000, 10, 20)
FINAL_SEEDS, TUNE_SEEDS, PER_PROCESS = 10, 2, 10


def compute(sweep: str, cores: int = 2) -> list[tuple[str, int, float]]:
    """``(phase, runs, hours of `cores` cores)`` of the tuning and the final runs, from the
    paper-scale study's tuning sweep ``sweep`` and its final runs (``sweep``/selected)."""
    proxies = sorted(set(PROXIES.values()))
    final = budget.estimate(f"{sweep}/selected", FINAL, labels=proxies, envs=TASKS, speedup=PER_PROCESS)
    tune = budget.estimate(sweep, TUNE, labels=proxies, envs=TASKS, speedup=TUNE_SEEDS)
    out = []
    for phase, est, runs in (("tuning", tune, lambda lab: GRID[lab.split("-")[1]] * TUNE_SEEDS),
                             ("final", final, lambda lab: FINAL_SEEDS)):
        seconds = sum(est[(env, proxy)] * runs(arm) for arm, proxy in PROXIES.items() for env in TASKS)
        out.append((phase, sum(runs(arm) for arm in PROXIES) * len(TASKS), seconds / 3600 / cores))
    return out


def reused_drift(sweep: str) -> tuple[int, list[str]]:
    """The paper-scale final runs this study reuses (its arms on the study's tasks, of the
    selection by the plan's window rule) and where today's code would configure them otherwise
    (``drifted_defaults``: a changed default of a setting that applies to them); an arm is reused
    only if there is none."""
    record = sweepdir.read_sweep(sweep)
    spec = SweepSpec.parse(record["spec"])
    chosen = spec.select
    selection = best_points(sweep, chosen.metric, chosen.minimize, window=chosen.window, window_rule="steps")
    runs = [r for r in expand(selected_spec(spec, selection)) if arm_of(r.label) is not None and r.env in STUDY_TASKS]
    # this study's `q` arms are the per-minibatch Q~ by definition, whatever today's default hold
    runs = [replace(r, settings={**r.settings, "td_hold": "minibatch"}) if arm_of(r.label)[1] == "q" else r for r in runs]
    return len(runs), drifted_defaults(runs, Path(sweep) / "selected")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("sweep", help="the paper-scale study's tuning sweep (results/paper-scale), its final runs under selected/")
    p.add_argument("--cores", type=int, default=2)
    a = p.parse_args()
    print("Power of one comparison at ten seeds (Welch, family-wise alpha 0.05 at Holm's first step):\n")
    print(power_table(FINAL_SEEDS) + "\n")
    print(f"| phase | runs | hours of {a.cores} cores (the paper-scale runs' machines) |\n|---|---|---|")
    rows = compute(a.sweep, a.cores)
    for phase, n, h in rows:
        print(f"| {phase} | {n} | {h:.1f} |")
    print(f"| all | {sum(n for _, n, _ in rows)} | {sum(h for _, _, h in rows):.1f} |")
    n, drift = reused_drift(a.sweep)
    print(f"\nReused paper-scale final runs: {n}; settings today's code would configure otherwise: "
          + ("none" if not drift else "; ".join(drift)))


if __name__ == "__main__":
    main()
