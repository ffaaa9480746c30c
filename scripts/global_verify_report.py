"""The sampled global-TOPS study in one table, from the results `tops verify --out DIR` keeps.

    python scripts/global_verify_report.py results/global-verify/runs

Per algorithm, settings and budget: runs, share within 0.05 of J* at the end, the same among
instances where the exact TOPS iteration stalls (gap > 0.05), the median step after which the gap
stays within 0.05, and the instances missed.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import numpy as np


def settle_step(r: dict, tol: float = 0.05) -> int | None:
    """The first recorded step after which the gap stays within ``tol``; None if it never does."""
    ok = np.array(r["gaps"]) <= tol
    for k in range(len(ok)):
        if ok[k:].all():
            return int(r["steps"][k])
    return None


def settings_of(stem: str, algo: str) -> tuple[str, int]:
    """The explicit settings a run's file name carries (``tops.tabular.verify`` names files by
    them), less those every run of the study shares, and its steps."""
    from tops.config import FIELD_NAMES

    tag = stem[len(algo):]
    steps = int(re.search(r"_steps(\d+)", tag).group(1))
    tag = re.sub(r"_lam[^_]*|_mdp\d+|_s\d+|_gamma[^_]*|_n_actions\d+|_n_states\d+|_reward[a-z]+|_steps\d+", "", tag)
    names = sorted(FIELD_NAMES, key=len, reverse=True)
    found = []
    for token in re.finditer(r"_(" + "|".join(map(re.escape, names)) + r")([^_]+)", tag):
        found.append(f"{token.group(1)}={token.group(2)}")
    return ", ".join(found) or "defaults", steps


def main(out_dir: str) -> None:
    groups: dict[tuple[str, str, int], list[dict]] = {}
    for p in sorted(Path(out_dir).glob("*.json")):
        r = json.loads(p.read_text())
        groups.setdefault((r["algo"], *settings_of(p.stem, r["algo"])), []).append(r)
    print("| algo | settings | steps per run | runs | within 0.05 at the end | within 0.05 where the exact "
          "iteration stalls | median steps to settle within 0.05 | missed (instance: gap) |")
    print("|---|---|---|---|---|---|---|---|")
    for (algo, settings, steps) in sorted(groups):
        a = sorted(groups[algo, settings, steps], key=lambda r: r["instance"])
        final = np.array([r["gaps"][-1] for r in a])
        stall = np.array([r["exact_gap"] > 0.05 for r in a])
        settled = [s for s in map(settle_step, a) if s is not None]
        missed = ", ".join(f"{r['instance']}: {r['gaps'][-1]:.3f}" for r in a if r["gaps"][-1] > 0.05) or "none"
        print(f"| {algo} | {settings} | {steps:,} | {len(a)} | {np.mean(final <= 0.05):.0%} | "
              f"{int((final[stall] <= 0.05).sum())} of {int(stall.sum())} | "
              f"{f'{int(np.median(settled)):,}' if settled else '-'} | {missed} |")
    print("\nRandom 6x3 MDPs with N(0, 1) rewards, lam = 3, gamma = 0.9, seed 0, instances 0-39; the exact "
          "iteration runs at the agent's own step.")


if __name__ == "__main__":
    main(sys.argv[1])
