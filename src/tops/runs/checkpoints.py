"""A run's checkpoints and final model, the files of a run directory that hold an agent's state
(``rundir`` owns the rest; the two are the only code that touches a run's files).

    RUN_DIR/checkpoints/ckpt-<step>.pt   the full training state with the rows and timings so far;
                                         the newest ``KEEP_CHECKPOINTS`` kept
    RUN_DIR/model.pt                     the final model, with every row (``rebuild_rows``)
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

from ..persist import read_model
from .rundir import CHECKPOINTS, MODEL, LegacyContext, Row, read_rows, write_rows


KEEP_CHECKPOINTS = 2


def rebuild_rows(run_dir: Path) -> None:
    """A finished run's evaluations.csv, rewritten from the rows saved in model.pt when it lacks
    some (a crash between the two writes, or a deleted file)."""
    extra = read_final_model(run_dir)["extra"]
    rows = saved_rows(extra, run_dir)
    if len(read_rows(run_dir)) != len(rows):
        write_rows(run_dir, rows)


def _history(rows: list[Row], timing: list) -> dict:
    """The evaluation rows and timings as a model file keeps them beside the agent."""
    return {"rows": [r.to_dict() for r in rows], "timing": [list(t) for t in timing]}


def saved_rows(extra: dict, run_dir: Path) -> list[Row]:
    """The rows a checkpoint or model file keeps (flat format-1 rows read as ``rundir`` reads them)."""
    return [Row.from_dict(r, LegacyContext.of(run_dir)) for r in extra.get("rows", [])]


def checkpoint_files(run_dir: Path) -> list[Path]:
    """A run's checkpoints, oldest first."""
    return sorted((run_dir / CHECKPOINTS).glob("ckpt-*.pt"))


def latest_checkpoint(run_dir: Path) -> tuple[dict, Path] | None:
    """The newest checkpoint that reads; a damaged one is reported by name and skipped."""
    files = checkpoint_files(run_dir)
    errors = []
    for f in reversed(files):
        try:
            return read_model(f), f
        except ValueError as exc:
            errors.append(str(exc))
            print(f"warning: {exc}; trying the previous checkpoint", file=sys.stderr)
    if files:
        raise ValueError(f"no readable checkpoint in {run_dir / CHECKPOINTS}: " + "; ".join(errors))
    return None


def write_checkpoint(agent: Any, run_dir: Path, rows: list[Row], timing: list) -> None:
    """The agent's full state with the rows and timings so far, as the newest checkpoint; only the
    newest ``KEEP_CHECKPOINTS`` are kept."""
    path = run_dir / CHECKPOINTS / f"ckpt-{agent.num_timesteps:012d}.pt"
    agent.save(path, extra=_history(rows, timing))
    for old in checkpoint_files(run_dir)[:-KEEP_CHECKPOINTS]:
        old.unlink(missing_ok=True)


def write_model(agent: Any, run_dir: Path, rows: list[Row], timing: list) -> None:
    """The final model, with the rows and timings (so a lost evaluations.csv is rebuilt from it)."""
    agent.save(Path(run_dir) / MODEL, extra=_history(rows, timing))


def read_final_model(run_dir: str | os.PathLike) -> dict:
    """The payload of a run's model.pt (``tops.persist.read_model``)."""
    return read_model(Path(run_dir) / MODEL)
