"""Atomic file writes and the exclusive lock of a run directory.

Every file a run or sweep writes goes through ``atomic_write`` : the bytes go to a temp file
with a unique name beside the target, are fsynced, and replace the target in one ``os.replace``,
so a reader (or a resumed run) sees the old file or the new one, never a torn one, and two
writers never share a temp file.

``run_lock`` holds ``fcntl.flock`` on ``RUN_DIR/.lock`` (Linux and other POSIX systems; the
lock is released by the kernel when the process dies, so a SIGKILLed run never leaves a stale
lock behind).
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import tempfile
from pathlib import Path
from typing import Any, BinaryIO, Callable, Iterator

LOCK_NAME = ".lock"


class RunBusy(ValueError):
    """The run directory is locked by another process."""


def atomic_write(path: str | os.PathLike, write: Callable[[BinaryIO], Any]) -> None:
    """Replace ``path`` by what ``write(file)`` writes, atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    atomic_write(path, lambda f: f.write(text.encode()))


def atomic_torch_save(obj: Any, path: str | os.PathLike) -> None:
    import torch

    atomic_write(path, lambda f: torch.save(obj, f))


@contextlib.contextmanager
def run_lock(run_dir: str | os.PathLike) -> Iterator[Path]:
    """Hold the exclusive lock of ``run_dir`` (created if needed); ``RunBusy`` at once if another
    process holds it (never waits: a second writer must not train the same run again)."""
    run_dir = Path(run_dir)
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
        fd = os.open(run_dir / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as exc:
        raise ValueError(f"cannot use {run_dir} as a run directory: {exc.strerror or exc}") from exc
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise RunBusy(f"{run_dir} is in use by another process (it holds {run_dir / LOCK_NAME})") from None
        yield run_dir
    finally:
        os.close(fd)  # closing the descriptor releases the lock
