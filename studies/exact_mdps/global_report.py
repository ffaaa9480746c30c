"""The sampled global-TOPS study in one table (docs/studies/global-tops.md), from the results ``tops verify
--out DIR`` keeps (``studies/exact_mdps/verify_report.py``): per algorithm, settings and budget, the
runs, the share within 0.05 of J* at the end, the same among instances where the exact TOPS
iteration stalls (gap > 0.05), the median step after which the gap stays within 0.05, and the
instances missed; and the figure of the stalling instances' gaps against environment steps."""

from __future__ import annotations

import json
import re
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
    """The explicit settings a run's file name carries (``tops.verify.optimality`` names files by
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


def plot(groups: dict[tuple[str, str, int], list[dict]], path: str) -> None:
    """Gap against steps on the stalling instances, each algorithm at its default settings."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = {algo: rs for (algo, settings, _), rs in groups.items() if settings == "defaults"}
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    for ax, actor in zip(axes, ("npg", "ppo")):
        for algo, color in ((f"tops-{actor}", "tab:gray"), (f"tops-global-{actor}", "tab:blue")):
            stalling = [r for r in runs.get(algo, []) if r["exact_gap"] > 0.05]
            for k, r in enumerate(stalling):
                ax.plot(np.array(r["steps"]) / 1e3, r["gaps"], color=color, lw=1, alpha=0.7,
                        label=f"{algo} ({len(stalling)} instances)" if k == 0 else None)
        ax.axhline(0.05, color="k", ls=":", lw=1)
        ax.set(title=f"{actor.upper()} actors", xlabel="environment steps (thousands)", ylim=(0, 1.05))
        ax.set_yscale("symlog", linthresh=0.01)
        ax.set_yticks([0, 0.01, 0.05, 0.1, 0.5, 1])
        ax.yaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
        ax.legend(loc="upper right", fontsize=8)
    axes[0].set_ylabel("normalised gap to J* (symlog)")
    fig.suptitle("Instances where the exact TOPS iteration stalls (N(0, 1) rewards, lam = 3); the global "
                 "variants' saw teeth are the search's candidates, each from the initial weights", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def read_groups(out_dir) -> dict[tuple[str, str, int], list[dict]]:
    """The results ``tops verify --out`` kept, by ``(algo, settings, steps)``."""
    groups: dict[tuple[str, str, int], list[dict]] = {}
    for p in sorted(Path(out_dir).glob("*.json")):
        r = json.loads(p.read_text())
        groups.setdefault((r["algo"], *settings_of(p.stem, r["algo"])), []).append(r)
    return groups


def report_table(groups: dict[tuple[str, str, int], list[dict]]) -> str:
    """The study's table (``read_groups``' result) with its closing note."""
    out: list[str] = []
    out.append("| algo | settings | steps per run | runs | within 0.05 at the end | within 0.05 where the exact "
          "iteration stalls | median steps to settle within 0.05 | missed (instance: gap) |")
    out.append("|---|---|---|---|---|---|---|---|")
    for (algo, settings, steps) in sorted(groups):
        a = sorted(groups[algo, settings, steps], key=lambda r: r["instance"])
        final = np.array([r["gaps"][-1] for r in a])
        stall = np.array([r["exact_gap"] > 0.05 for r in a])
        settled = [s for s in map(settle_step, a) if s is not None]
        missed = ", ".join(f"{r['instance']}: {r['gaps'][-1]:.3f}" for r in a if r["gaps"][-1] > 0.05) or "none"
        out.append(f"| {algo} | {settings} | {steps:,} | {len(a)} | {np.mean(final <= 0.05):.0%} | "
              f"{int((final[stall] <= 0.05).sum())} of {int(stall.sum())} | "
              f"{f'{int(np.median(settled)):,}' if settled else '-'} | {missed} |")
    out.append("\nRandom 6x3 MDPs with N(0, 1) rewards, lam = 3, gamma = 0.9, seed 0, instances 0-39; the exact "
          "iteration runs at the agent's own step.")
    return "\n".join(out)
