"""A run's checkpoints and final model, the files of a run directory that hold an agent's state
(``rundir`` owns the rest; the two are the only code that touches a run's files).

    RUN_DIR/checkpoints/ckpt-<step>-<fingerprint>.pt   the full training state with the rows and
                                                       timings so far; the newest ``KEEP_CHECKPOINTS``
                                                       of the run's own kept
    RUN_DIR/model.pt                                   the final model, with every row (``rebuild_rows``)

Each file carries the run's fingerprint (config.json's), in its name and inside it. A file of
another run (copied in, or left by one) is never loaded, never pruned and never taken for this
run's: ``owner_error`` says whose it is. Runs made before fingerprints were kept on every file
(``ckpt-<step>.pt``, no fingerprint inside) are recognised by their settings instead.
"""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path
from typing import Any

from ..persist import read_model
from .rundir import CHECKPOINTS, CONFIG, MODEL, LegacyContext, Row, read_config, read_rows, write_rows


KEEP_CHECKPOINTS = 2
_NAME = re.compile(r"ckpt-(\d+)(?:-([0-9a-f]+))?\.pt")
IDENTITY = ("algo", "seed", "lam", "gamma")  # what a file without a fingerprint must share with its run


def owner_error(payload: dict, meta: dict, path: Path) -> str | None:
    """Why the model or checkpoint ``payload`` (read from ``path``) is not of the run that
    config.json ``meta`` describes, or None when it is: the fingerprints differ, or, for a file
    without one (written before files kept it), the algorithm, seed, lam, discount or env."""
    have, want = payload.get("extra", {}).get("fingerprint"), meta.get("fingerprint")
    if have is not None:  # a run without a fingerprint writes none: a file with one is another run's
        return None if have == want else f"{path} belongs to another run (fingerprint {have}; this run's is {want})"
    cfg, rec = payload.get("config", {}), meta.get("config", {})
    diff = [f"{k} {cfg.get(k)!r} (the run has {rec[k]!r})" for k in IDENTITY if k in rec and cfg.get(k) != rec[k]]
    if meta.get("env_is_id", True) and payload.get("env_id") not in (None, meta.get("env")):
        diff.append(f"env {payload.get('env_id')!r} (the run has {meta.get('env')!r})")
    return f"{path} belongs to another run: {', '.join(diff)}" if diff else None


def read_owned(path: Path, meta: dict) -> dict:
    """The payload of ``path`` when it is the run's own (``owner_error``); ``ValueError`` otherwise."""
    payload = read_model(path)
    error = owner_error(payload, meta, path)
    if error is not None:
        raise ValueError(error)
    return payload


def rebuild_rows(run_dir: Path) -> None:
    """A finished run's evaluations.csv, rewritten from the rows saved in model.pt when it lacks
    some, or is damaged (a crash between the two writes, a cut or deleted file)."""
    from .rundir import RunFileError

    extra = read_final_model(run_dir)["extra"]
    rows = saved_rows(extra, run_dir)
    try:
        have = len(read_rows(run_dir))
    except RunFileError:
        have = -1
    if have != len(rows):
        write_rows(run_dir, rows)


def _history(rows: list[Row], timing: list, fingerprint: str | None) -> dict:
    """The evaluation rows and timings as a model file keeps them beside the agent, with the run's
    fingerprint."""
    out: dict[str, Any] = {"rows": [r.to_dict() for r in rows], "timing": [list(t) for t in timing]}
    if fingerprint is not None:
        out["fingerprint"] = fingerprint
    return out


def saved_rows(extra: dict, run_dir: Path) -> list[Row]:
    """The rows a checkpoint or model file keeps (flat format-1 rows read as ``rundir`` reads them)."""
    return [Row.from_dict(r, LegacyContext.of(run_dir)) for r in extra.get("rows", [])]


def checkpoint_files(run_dir: Path, named: tuple[str | None, ...] | None = None) -> list[Path]:
    """A run's checkpoint files, oldest first: with ``named``, only those whose name carries one of
    these fingerprints (``None``: the names of runs made before fingerprints, ``ckpt-<step>.pt``)."""
    found = []
    for f in (run_dir / CHECKPOINTS).glob("ckpt-*.pt"):
        m = _NAME.fullmatch(f.name)
        if m and (named is None or m.group(2) in named):
            found.append((int(m.group(1)), f.name, f))
    return [f for *_, f in sorted(found)]


def _own_names(fingerprint: str | None) -> tuple[str | None, ...]:
    """The name fingerprints a run's own checkpoints may carry: its own, and the unnamed ones a
    run made before fingerprints wrote (for a run with one, recognised by their contents)."""
    return (None,) if fingerprint is None else (fingerprint, None)


def latest_checkpoint(run_dir: Path) -> tuple[dict, Path] | None:
    """The newest checkpoint of this run that reads; a damaged one, or one of another run, is
    reported by name and skipped. None if there are no checkpoint files at all."""
    meta = read_config(run_dir)
    files = checkpoint_files(run_dir, _own_names(meta.get("fingerprint")))
    foreign = len(checkpoint_files(run_dir)) - len(files)
    errors = []
    for f in reversed(files):
        try:
            return read_owned(f, meta), f
        except ValueError as exc:
            errors.append(str(exc))
            print(f"warning: {exc}; trying the previous checkpoint", file=sys.stderr)
    if files or foreign:
        others = f"; {foreign} checkpoint(s) of other runs (other fingerprints) left alone" if foreign else ""
        raise ValueError(f"no readable checkpoint of this run in {run_dir / CHECKPOINTS}: "
                         + ("; ".join(errors) or "none") + others)
    return None


def write_checkpoint(agent: Any, run_dir: Path, rows: list[Row], timing: list, fingerprint: str | None) -> None:
    """The agent's full state with the rows and timings so far, as the newest checkpoint; only the
    newest ``KEEP_CHECKPOINTS`` named for this run are kept (files of other runs are left alone)."""
    name = f"ckpt-{agent.num_timesteps:012d}" + (f"-{fingerprint}" if fingerprint else "") + ".pt"
    agent.save(run_dir / CHECKPOINTS / name, extra=_history(rows, timing, fingerprint))
    for old in checkpoint_files(run_dir, (fingerprint,))[:-KEEP_CHECKPOINTS]:
        old.unlink(missing_ok=True)


def write_model(agent: Any, run_dir: Path, rows: list[Row], timing: list, fingerprint: str | None) -> None:
    """The final model, with the rows and timings (so a lost evaluations.csv is rebuilt from it)."""
    agent.save(Path(run_dir) / MODEL, extra=_history(rows, timing, fingerprint))


def read_final_model(run_dir: str | os.PathLike) -> dict:
    """The payload of a run's model.pt (``tops.persist.read_model``), refused when it is another
    run's (``owner_error``) where the run's config.json is there to say."""
    run_dir = Path(run_dir)
    if not (run_dir / CONFIG).exists():
        return read_model(run_dir / MODEL)
    return read_owned(run_dir / MODEL, read_config(run_dir))
