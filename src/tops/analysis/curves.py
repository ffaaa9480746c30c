"""Learning curves of plain run directories (``tops train``), grouped by hand: the README's
InvertedPendulum-v5 figure and its summary lines.

``tops plot`` draws sweeps; this draws any run directories, one line per named group of seeds,
one panel per metric, with the mean over seeds and its standard-error band.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .plot import mean_band, metric_values
from ..runs.rundir import read_rows

Groups = "dict[str, list[str | os.PathLike]]"


def curve(run_dir: str | os.PathLike, metric: str) -> tuple[np.ndarray, np.ndarray]:
    """The steps and values of ``metric`` at a run's periodic evaluations."""
    rows = [r for r in read_rows(run_dir) if r.kind == "periodic"]
    return np.array([r.step for r in rows]), metric_values(rows, metric, Path(run_dir))


def first_step_at(steps: np.ndarray, values: np.ndarray, threshold: float) -> int | None:
    """The first evaluation step whose value reaches ``threshold`` (None if none does)."""
    hit = np.asarray(steps)[np.asarray(values) >= threshold]
    return int(hit[0]) if len(hit) else None


def figure(groups: Groups, panels: list[tuple[str, str]], title: str, out: str | os.PathLike):
    """One panel per ``(metric, axis label)``, one line per group (mean over its runs, with a
    standard-error band); saved to ``out``. Returns the figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import EngFormatter

    if not groups or any(not dirs for dirs in groups.values()):
        raise ValueError("every group needs at least one run directory")
    fig, axes = plt.subplots(1, len(panels), figsize=(5.5 * len(panels), 4), squeeze=False)
    for ax, (metric, label) in zip(axes[0], panels):
        for name, dirs in groups.items():
            mean_band(ax, [curve(d, metric) for d in dirs], name)
        ax.xaxis.set_major_formatter(EngFormatter(sep=""))  # 150k, not 150000 run into its neighbours
        ax.set_xlabel("environment steps")
        ax.set_ylabel(label)
        ax.set_title(title)
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    return fig


def reach_table(groups: Groups, metric: str = "return_mean", target: float = 1000.0) -> str:
    """Per group, as markdown: the first evaluation step at which each seed's ``metric`` reached
    ``target``, and its lowest evaluation from then on ("never" where a seed did not reach it)."""
    lines = [f"| contender | first evaluation at {target:g} (each seed) | lowest evaluation after that |", "|---|---|---|"]
    for name, dirs in groups.items():
        firsts, lows = [], []
        for d in dirs:
            steps, values = curve(d, metric)
            first = first_step_at(steps, values, target)
            firsts.append("never" if first is None else f"{first:,}")
            lows.append("-" if first is None else f"{values[steps >= first].min():.0f}")
        lines.append(f"| {name} | {', '.join(firsts)} | {', '.join(lows)} |")
    return "\n".join(lines)
