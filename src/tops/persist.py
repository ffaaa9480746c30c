"""Everything tops keeps on disk goes through here: the one atomic writer, the exclusive lock of a
run directory, and the model file format (``write_model`` / ``read_model``).

``atomic_write``: the bytes go to a temp file with a unique name beside the target, are fsynced,
and replace the target in one ``os.replace``, so a reader (or a resumed run) sees the old file or
the new one, never a torn one, and two writers never share a temp file.

``run_lock`` holds an exclusive lock on ``RUN_DIR/.lock`` (``try_lock``: ``fcntl.flock`` on Linux
and other POSIX systems, ``msvcrt.locking`` where there is no ``fcntl``); the kernel releases it
when the process dies, so a SIGKILLed run never leaves a stale lock behind.

A model (or checkpoint) file is a ``torch.save`` zip of plain data and tensors only: the
config, the spaces, the full training state and an ``extra`` mapping, with its format name and
version and a SHA-256 of its contents. It is read with ``weights_only=True``, so a model file
can never run code.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
import warnings
from pathlib import Path
from typing import Any, BinaryIO, Callable, Iterator

import numpy as np

try:
    import fcntl
except ImportError:  # no POSIX locks (Windows): try_lock takes msvcrt's
    fcntl = None

LOCK_NAME = ".lock"


def try_lock(fd: int) -> bool:
    """Take an exclusive lock on the open file ``fd`` without waiting: True if taken, False if
    another open file holds it (another process, or another descriptor of this one). Closing
    ``fd`` releases it."""
    if fcntl is not None:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return False
        return True
    import msvcrt

    try:
        msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)
    except OSError:
        return False
    return True
FORMAT = "tops-agent"
FORMAT_VERSION = 4  # 4: VARAC's return form learns Var[G | s, a]; 3: the sampler's and envs' running state, rows by namespace; 2: NumPy-kernel optimiser states; 1 is read without them
READABLE_VERSIONS = (1, 2, 3, 4)


def real_path(path: str | os.PathLike) -> Path:
    """``path`` with its symbolic links followed; ``ValueError`` naming it where that cannot be
    done (a loop of symbolic links, a directory that cannot be read)."""
    try:
        return Path(path).resolve()
    except RuntimeError:  # Python's answer to a loop of links
        raise ValueError(f"{path} cannot be used: it is in a loop of symbolic links (too many levels of "
                         f"symbolic links)") from None
    except OSError as exc:
        raise ValueError(f"{path} cannot be used: {exc.strerror or exc}") from None


def file_name(*parts: str, suffix: str = "") -> str:
    """One file name made of ``parts`` (user input such as a metric or a figure group), joined by
    ``_``: path separators, ``..`` and any character outside ``[A-Za-z0-9_=+.-]`` become ``-``
    and no name starts with a dot, so the file it names stays in the directory it is written to
    (``train/y`` -> ``train-y``)."""
    import re

    text = "_".join(p for p in parts if p)
    name = re.sub(r"-{2,}", "-", re.sub(r"\.{2,}", "-", re.sub(r"[^A-Za-z0-9_=+.-]+", "-", text))).strip(".-") or "unnamed"
    return name[:200] + suffix


class RunBusy(ValueError):
    """The run directory is locked by another process."""


def atomic_write(path: str | os.PathLike, content: str | bytes | Callable[[BinaryIO], Any]) -> None:
    """Replace ``path`` atomically by ``content``: text (UTF-8), bytes, or what ``content(file)``
    writes into the binary temp file."""
    path = Path(path)
    if isinstance(content, str):
        content = content.encode()
    write = (lambda f: f.write(content)) if isinstance(content, bytes) else content  # noqa: E731
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o666 & ~UMASK)  # mkstemp makes 0600: give the file an ordinary file's mode
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if isinstance(exc, RuntimeError) and "write" in str(exc).lower():  # torch.save's words for a failed write
            detail = " ".join(str(exc).split("\n")[0].split("]")[-1].split()).lstrip(". ")
            raise OSError(f"cannot write {path}: the write failed ({detail}); is the disk full? The file it "
                          f"would have replaced is unchanged") from None
        if isinstance(exc, OSError) and exc.filename is None:
            raise OSError(exc.errno, f"cannot write {path}: {exc.strerror or exc}") from None
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


UMASK = _umask()  # read once: os.umask can only be read by setting it, which is process-wide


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
        if not try_lock(fd):
            raise RunBusy(f"{run_dir} is in use by another process (it holds {run_dir / LOCK_NAME})")
        yield run_dir
    finally:
        os.close(fd)  # closing the descriptor releases the lock


# --- the model file ---------------------------------------------------------------------
def write_model(path: str | os.PathLike, *, config: dict, env_id: str | None, obs_spec: dict, act_spec: dict,
                state: dict, extra: dict) -> Path:
    """Write a model file atomically: the parts, the format's name and version, the tops version
    and the hash of it all."""
    import torch

    from .version import __version__

    path = Path(path)
    payload = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "tops_version": __version__,
        "config": config,
        "env_id": env_id,
        "obs_spec": obs_spec,
        "act_spec": act_spec,
        "state": state,
        "extra": extra,
    }
    payload["sha256"] = content_hash(payload)
    atomic_write(path, lambda f: torch.save(payload, f))
    return path


MAX_MODEL_DEPTH = 64  # nesting of a model file's contents (tops writes about 8)
MAX_MODEL_NODES = 2_000_000  # values the hash visits, shared references counted each time (a run keeps ~40 per evaluation)


class _Emit(bytes):
    """Bytes the hash walk feeds as they are (a marker, a key), kept apart from values to walk."""


def content_hash(payload: dict) -> str:
    """SHA-256 of a payload's contents (tensor bytes, dtypes, shapes, every key and value), so a
    file whose tensor data changed under an intact zip is caught on load. The walk is iterative and
    bounded (``MAX_MODEL_DEPTH`` levels, ``MAX_MODEL_NODES`` values, a shared value counted each
    time it is reached): a small crafted file of nested or shared references is refused
    (``ValueError``) instead of exhausting the stack or running for ever."""
    import hashlib

    import torch

    h = hashlib.sha256()
    stack: list[tuple[Any, int]] = [({k: v for k, v in payload.items() if k != "sha256"}, 0)]
    visited = 0
    while stack:
        obj, depth = stack.pop()
        if isinstance(obj, _Emit):
            h.update(obj)
            continue
        visited += 1
        if visited > MAX_MODEL_NODES:
            raise ValueError(f"its contents reach more than {MAX_MODEL_NODES:,} values (shared references?); "
                             f"no tops model holds that many")
        if depth > MAX_MODEL_DEPTH:
            raise ValueError(f"its contents nest deeper than {MAX_MODEL_DEPTH} levels; no tops model does")
        if isinstance(obj, dict):
            todo: list[tuple[Any, int]] = [(_Emit(b"{%d" % len(obj)), 0)]
            for k in sorted(obj, key=repr):
                todo += [(_Emit(repr(k).encode()), 0), (obj[k], depth + 1)]
            stack.extend(reversed(todo))
        elif isinstance(obj, (list, tuple)):  # torch.load may give either: hashed alike
            stack.extend(reversed([(_Emit(b"[%d" % len(obj)), 0), *((v, depth + 1) for v in obj)]))
        elif isinstance(obj, torch.Tensor):
            t = obj.detach().cpu().contiguous()
            h.update(f"T{t.dtype}{tuple(t.shape)}".encode())
            h.update(t.reshape(-1).view(torch.uint8).numpy().tobytes())
        elif isinstance(obj, np.generic):  # NumPy scalars may come back as Python numbers
            stack.append((obj.item(), depth))
        elif isinstance(obj, float):  # np.float64 is a float, with a repr of its own
            h.update(repr(float(obj)).encode())
        else:
            h.update(repr(obj).encode())
    return h.hexdigest()


def _load_error(exc: Exception) -> str:
    """What went wrong, without torch's advice to load with ``weights_only=False`` (which would
    let a crafted file run code)."""
    import pickle

    if isinstance(exc, pickle.UnpicklingError):
        detail = str(exc).split("WeightsUnpickler error:")[-1].split("Check the documentation")[0]
        detail = " ".join(detail.split()) if "WeightsUnpickler error:" in str(exc) else "not a torch zip file"
        return f"damaged, or it holds objects other than tensors and plain data ({detail})"
    first = " ".join(str(exc).splitlines()[:1])
    for advice in (" This is an internal", " If you are seeing"):  # torch's words for its own developers
        first = first.split(advice)[0]
    return first or type(exc).__name__


PAYLOAD_KEYS = {"config": dict, "obs_spec": dict, "act_spec": dict, "state": dict, "extra": dict}
MAX_EXPANSION = 20  # torch stores tensors uncompressed: a file that declares far more is a zip bomb
MIN_SIZE_CHECKED = 64 * 2**20


def _check_declared_size(path: Path) -> None:
    """Refuse a model file whose entries declare far more bytes than the file holds, before
    anything is decompressed (a few hundred KB of deflated zeros can declare gigabytes)."""
    import zipfile

    try:
        with zipfile.ZipFile(path) as z:
            declared = sum(i.file_size for i in z.infolist())
    except (zipfile.BadZipFile, OSError):
        return  # not a zip: torch.load says what it is
    on_disk = path.stat().st_size
    if declared > max(MIN_SIZE_CHECKED, MAX_EXPANSION * on_disk):
        raise ValueError(f"{path} declares {declared / 2**20:.0f} MiB of contents in a {on_disk / 2**20:.1f} MiB "
                         f"file; tops writes its tensors uncompressed, so this is no tops model (refused unread)")


def read_model(path: str | os.PathLike) -> dict:
    """The payload of a model or checkpoint file, read with ``weights_only=True`` (a model file
    can never run code); ``ValueError`` naming the file if it is damaged or not a tops model."""
    import torch

    path = Path(path)
    _check_declared_size(path)
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise
    except Exception as exc:  # truncated, corrupted or code-carrying files
        raise ValueError(f"cannot read tops model {path}: {_load_error(exc)}") from exc
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise ValueError(f"{path} is not a tops model file")
    if payload.get("format_version") not in READABLE_VERSIONS:
        raise ValueError(
            f"{path} has model format version {payload.get('format_version')}; this tops reads "
            f"versions {', '.join(map(str, READABLE_VERSIONS))}"
        )
    missing = [k for k, kind in PAYLOAD_KEYS.items() if not isinstance(payload.get(k), kind)]
    if missing:
        raise ValueError(f"{path} is not a complete tops model: it lacks {', '.join(missing)} "
                         f"(a model file holds {', '.join(PAYLOAD_KEYS)})")
    try:
        same = "sha256" not in payload or payload["sha256"] == content_hash(payload)
    except ValueError as exc:
        raise ValueError(f"{path} is not a tops model: {exc}") from None
    if not same:
        raise ValueError(f"{path} is damaged: its contents do not match the hash saved with them")
    config = payload["config"]
    if payload["format_version"] < 4 and str(config.get("algo", "")).startswith("varac") and \
            config.get("varac_critics") == "return":
        raise ValueError(
            f"{path} is a VARAC return-form model of format {payload['format_version']}: its second critic "
            "learnt E[G^2 | s, a], which this tops (format 4, 2026-12-25) would read as Var[G | s, a]; "
            "retrain it, or load it with a tops of format 3")
    if payload["format_version"] == 1:
        warnings.warn(
            f"{path} was written by an older tops (format 1): weights, statistics, counters and "
            "RNG states are restored, the optimisers' moment estimates restart",
            stacklevel=2,
        )
        payload["state"]["optimizers"] = {}
    return payload
