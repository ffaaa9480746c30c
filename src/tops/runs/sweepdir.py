"""The files of a sweep directory: its record, its selection and the run directories under it,
with the one reader and writer of each (a run's own files belong to ``rundir``).

    SWEEP_DIR/sweep.json       the expanded sweep (``read_sweep`` / ``write_sweep``)
    SWEEP_DIR/selection.json   the selected grid points (``read_selection`` / ``write_selection``)
    SWEEP_DIR/.sweep.lock      held while the sweep runs (``sweep_lock_file``)
    SWEEP_DIR/runs/<name>/     one run directory per run (``run_path``, ``run_names``)
    SWEEP_DIR/selected/        the sweep of the selected settings on fresh seeds (``selected_dir``)

A run is reached once: a directory given twice, or a run given beside its own sweep, is refused
(``sweep_runs``), since it would count as two seeds.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

from ..persist import atomic_write, real_path
from .rundir import (CONFIG, RUNS, SELECTED, SELECTION, SWEEP, Result, RunFileError, read_json, has_config, read_config,
                     result)


def run_path(sweep_dir: str | os.PathLike, name: str) -> Path:
    """``SWEEP_DIR/runs/<name>``, refused unless it resolves to a direct child of ``runs``."""
    runs = real_path(Path(sweep_dir) / RUNS)
    path = real_path(runs / str(name))
    if path.parent != runs or name in ("", ".", ".."):
        raise ValueError(f"run name {name!r} would leave {runs}; run names are plain file names")
    return path


def run_names(sweep_dir: str | os.PathLike) -> set[str]:
    """The names of the run directories under ``SWEEP_DIR/runs`` (whether or not sweep.json lists them)."""
    runs = Path(sweep_dir) / RUNS
    return {p.name for p in runs.iterdir() if p.is_dir()} if runs.is_dir() else set()


def selected_dir(sweep_dir: str | os.PathLike) -> Path:
    """``SWEEP_DIR/selected``: the sweep of a selection's settings on fresh seeds."""
    return Path(sweep_dir) / SELECTED


def has_sweep(sweep_dir: str | os.PathLike) -> bool:
    """Whether ``sweep_dir`` holds a sweep (its sweep.json)."""
    return (Path(sweep_dir) / SWEEP).exists()


def has_selection(sweep_dir: str | os.PathLike) -> bool:
    """Whether a sweep holds a selection (its selection.json)."""
    return (Path(sweep_dir) / SELECTION).exists()


def sweep_lock_file(sweep_dir: str | os.PathLike) -> Path:
    """``SWEEP_DIR/.sweep.lock``, held by the processes running the sweep (the directory is made)."""
    Path(sweep_dir).mkdir(parents=True, exist_ok=True)
    return Path(sweep_dir) / ".sweep.lock"


def write_sweep(sweep_dir: str | os.PathLike, record: dict) -> None:
    """``SWEEP_DIR/sweep.json``, with the ``runs/`` directory beside it."""
    (Path(sweep_dir) / RUNS).mkdir(parents=True, exist_ok=True)
    atomic_write(Path(sweep_dir) / SWEEP, json.dumps(record, indent=2))


def read_sweep(sweep_dir: str | os.PathLike) -> dict:
    """``SWEEP_DIR/sweep.json``; ``RunFileError`` naming the file if it is missing or damaged."""
    path = Path(sweep_dir) / SWEEP
    if not path.exists():
        raise RunFileError(f"{sweep_dir} is not a sweep directory (no {SWEEP})")
    record = read_json(path)
    if not isinstance(record, dict) or not isinstance(record.get("runs"), list) or not all(
            isinstance(r, dict) and {"name", "algo", "env"} <= set(r) for r in record["runs"]):
        raise RunFileError(f"{path} is not a tops sweep record (no 'runs' list of runs with name, algo and env)")
    return record


@dataclass(frozen=True)
class SweepRun:
    """One run as a sweep states it."""

    sweep_dir: Path
    name: str
    algo: str
    label: str
    env: str
    seed: int | None
    steps: int | None
    grid_point: dict
    path: Path | None = None
    """The run directory itself, for a run outside any sweep (``sweep_dir`` is then that directory)."""

    @property
    def dir(self) -> Path:
        """The run's directory: ``SWEEP_DIR/runs/<name>``, or ``path`` for a run outside a sweep."""
        return self.path if self.path is not None else run_path(self.sweep_dir, self.name)

    @property
    def group(self) -> str:
        """The contender and its grid point: what figures and tables keep apart."""
        point = ", ".join(f"{k}={v}" for k, v in self.grid_point.items())
        return self.label + (f" ({point})" if point else "")

    def result(self) -> Result:
        """The run as a result at the budget the sweep states (``result``)."""
        return result(self.dir, self.steps)


def sweep_runs(sweep_dirs: str | os.PathLike | Iterable[str | os.PathLike]) -> list[SweepRun]:
    """Every run the sweep(s) state, in their order; a run directory given in place of a sweep
    (``tops train --out DIR``) is one run, labelled by its algorithm and lam (runs of one
    configuration on several seeds, given one by one, are that contender's seeds)."""
    dirs = [sweep_dirs] if isinstance(sweep_dirs, (str, os.PathLike)) else list(sweep_dirs)
    out = []
    for d in map(Path, dirs):
        if not has_sweep(d) and has_config(d):
            meta = read_config(d)
            cfg = meta.get("config", {})
            algo = cfg.get("algo", meta.get("contender", "?"))
            point = {"lam": cfg["lam"]} if "lam" in cfg else {}  # runs at two lams stay apart in a figure
            out.append(SweepRun(d, d.name, algo, meta.get("contender") or algo, str(meta["env"]), cfg.get("seed"),
                                meta.get("steps"), point, path=d))
            continue
        if not has_sweep(d):
            raise RunFileError(f"{d} is neither a sweep directory (no {SWEEP}) nor a run directory (no {CONFIG})")
        for r in read_sweep(d)["runs"]:
            out.append(SweepRun(d, r["name"], r["algo"], r.get("label") or r["algo"], r["env"], r.get("seed"),
                                r.get("steps"), dict(r.get("grid_point") or {})))
    _refuse_repeats(out)
    return out


def _refuse_repeats(runs: list[SweepRun]) -> None:
    """Refuse a run reached twice (a directory given twice, or a run given beside its sweep): it
    would count as two seeds and shrink every standard error."""
    seen: dict[Path, SweepRun] = {}
    for r in runs:
        key = real_path(r.dir)
        if key in seen:
            first = seen[key]
            via = (f"{first.sweep_dir} and {r.sweep_dir}" if real_path(first.sweep_dir) != real_path(r.sweep_dir)
                   else f"{r.sweep_dir}, given twice")
            raise ValueError(f"the run {r.dir} is reached twice (through {via}); each run may be given once, "
                             f"or it would count as two seeds")
        seen[key] = r


def write_selection(sweep_dir: str | os.PathLike, metric: str, selection: dict) -> None:
    """Write ``SWEEP_DIR/selection.json``: the ``selection`` and the ``metric`` it was made on."""
    atomic_write(Path(sweep_dir) / SELECTION, json.dumps({"metric": metric, "selection": selection}, indent=2))


def read_selection(sweep_dir: str | os.PathLike) -> dict | None:
    """``SWEEP_DIR/selection.json`` (None if there is none)."""
    path = Path(sweep_dir) / SELECTION
    if not path.exists():
        return None
    record = read_json(path)
    if not isinstance(record, dict) or not isinstance(record.get("selection"), dict):
        raise RunFileError(f"{path} is not a tops selection (no 'selection' mapping)")
    return record


