"""How far a sweep has come, read from its directory alone (``tops status``): per contender and
env, how many runs are done, unfinished, failed or not started, and the share of the sweep's
training steps its runs have evaluated; the same for the sweep of selected settings beside it
(``SWEEP_DIR/selected``) once the selection has been made, unless what is there belongs to an
earlier sweep of another definition in the same directory. Reading changes nothing, so it is
safe while the sweep runs."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from ..runs import rundir

from ..runs import sweepdir

STATES = ("done", "damaged", "unfinished", "failed", "new")


@dataclass
class Cell:
    """One contender on one env: its runs by state, and steps evaluated of steps stated."""

    label: str
    env: str
    counts: dict[str, int] = field(default_factory=lambda: dict.fromkeys(STATES, 0))
    steps_done: int = 0
    steps: int = 0


def sweep_progress(sweep_dir: str | os.PathLike) -> list[Cell]:
    """The sweep's cells in the order its sweep.json lists their first runs. A done run counts its
    stated steps; an unfinished one the step of its last evaluation (a resume may go back to its
    last checkpoint, a few evaluations earlier)."""
    cells: dict[tuple[str, str], Cell] = {}
    for run in sweepdir.sweep_runs(sweep_dir):
        cell = cells.setdefault((run.label, run.env), Cell(run.label, run.env))
        state = rundir.status(run.dir)
        cell.counts[state] += 1
        stated = run.steps or 0
        cell.steps += stated
        if state == "done":
            cell.steps_done += stated
        elif state == "unfinished":
            rows = rundir.read_rows(run.dir)
            cell.steps_done += min(rows[-1].step, stated) if rows else 0
    return list(cells.values())


def _line(cells: list[Cell]) -> str:
    counts = {s: sum(c.counts[s] for c in cells) for s in STATES}
    steps, done = sum(c.steps for c in cells), sum(c.steps_done for c in cells)
    share = f"{100 * done / steps:.1f}%" if steps else "-"
    return f"{sum(counts.values())} runs: " + ", ".join(f"{counts[s]} {s}" for s in STATES) + f"; {share} of the steps"


def _not_this_sweeps(sweep_dir: Path, selected: Path) -> str | None:
    """Why the sweep in ``selected`` is not the one this sweep's selection trains (it was left by an
    earlier sweep of another definition in the same directory), or None when it may be: the
    selected sweep keeps its parent's name (with ``-selected``), contenders and envs."""
    spec, child = sweepdir.read_sweep(sweep_dir)["spec"], sweepdir.read_sweep(selected)["spec"]
    if not spec.get("select"):
        return "this sweep has no select block"
    mine = (f"{spec.get('name') or 'sweep'}-selected", spec.get("algos"), spec.get("envs"))
    if (child.get("name"), child.get("algos"), child.get("envs")) != mine:
        return "it is the selection of another sweep definition: its name, contenders or envs differ from this one's"
    return None


def progress_report(sweep_dir: str | os.PathLike) -> str:
    """A plain-text report: the sweep's totals, a Markdown table of its cells, and the same for
    ``SWEEP_DIR/selected`` when it exists, or whether a selection has been saved."""
    sweep_dir = Path(sweep_dir)
    parts = []
    first = "grid" if sweepdir.has_sweep(sweep_dir) else "run"
    for title, d in ((first, sweep_dir), ("selected", sweepdir.selected_dir(sweep_dir))):
        if title == "selected":
            if not sweepdir.has_sweep(sweep_dir):  # a run directory: no grid, so no selection
                break
            if not sweepdir.has_sweep(d):
                saved = sweepdir.has_selection(sweep_dir)
                parts.append("selection saved, its runs not started" if saved else "no selection yet")
                break
            other = _not_this_sweeps(sweep_dir, d)
            if other is not None:
                parts.append(f"selected ({d}): not this sweep's selected runs ({other}); no selection of this "
                             f"sweep has started")
                break
        cells = sweep_progress(d)
        lines = [f"{title} ({d}): {_line(cells)}", "",
                 "| contender | env | " + " | ".join(STATES) + " | steps evaluated |",
                 "|---|---|" + "---|" * len(STATES) + "---|"]
        for c in cells:
            share = f"{100 * c.steps_done / c.steps:.0f}%" if c.steps else "-"
            lines.append(f"| {c.label} | {c.env} | " + " | ".join(str(c.counts[s]) for s in STATES) + f" | {share} |")
        parts.append("\n".join(lines))
    return "\n\n".join(parts)
