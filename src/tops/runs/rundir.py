"""The files of run and sweep directories: their layout, and the one reader and writer of each.

Every other module reads and writes these files through here (and ``checkpoints``, for the two
that hold an agent's state; ``sweepdir`` owns a sweep directory's own files), so the rules on them
hold in one place: evaluation metrics and training statistics live in separate namespaces and never
overwrite each other, a damaged file is refused by name, and only a complete run of the stated
budget counts as a result.

    RUN_DIR/config.json        how the run was made (``read_config`` / ``write_config``)
    RUN_DIR/evaluations.csv    one ``Row`` per evaluation (``read_rows`` / ``write_rows``)
    RUN_DIR/final.json         the final evaluation; marks a finished run (``read_final`` / ``write_final``)
    RUN_DIR/timing.csv         wall-clock seconds and steps per second at each evaluation (``write_timing``)
    RUN_DIR/checkpoints/       full-state checkpoints (``tops.runs.checkpoints``)
    RUN_DIR/model.pt           the final model (``tops.runs.checkpoints``; ``has_model``)
    RUN_DIR/final-<N>-steps.json  a result kept when its run continued past N steps (``keep_shorter_result``)
    RUN_DIR/error.txt          the traceback of a failed run (``write_error``)

evaluations.csv columns: ``step``, ``kind`` (``periodic`` or ``final``), ``eval/<metric>`` for
every evaluation metric (``tops.objective.METRIC_NAMES``), ``train/<statistic>`` for what the
last training iteration reported (``y``, ``critic_loss``, ...; empty before any training).
Wall-clock figures live apart, in ``timing.csv``, so that a run resumed after a kill writes the
same evaluations.csv and final.json as an uninterrupted one. Files of format 1 (bare column names, written by tops before the
namespaces) are read too: there a training statistic could replace an evaluation metric of the
same name (MVP's ``return_mean`` and ``episodes``), which ``read_rows`` undoes (``LEGACY_REPAIRS``).
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

from ..objective import METRIC_NAMES
from ..persist import LOCK_NAME, atomic_write
from ..train_stats import TRAIN_FIELDS  # the training statistics written first, in this order

CONFIG, ROWS, FINAL, TIMING, ERROR, MODEL, CHECKPOINTS = (
    "config.json", "evaluations.csv", "final.json", "timing.csv", "error.txt", "model.pt", "checkpoints")
SWEEP, SELECTION, RUNS, SELECTED = "sweep.json", "selection.json", "runs", "selected"

EVAL, TRAIN = "eval/", "train/"
KINDS = ("periodic", "final")
# format-1 column names of training statistics, and where they live now
LEGACY_TRAIN = {"y": "y", "critic_loss": "critic_loss", "kl": "kl", "entropy": "entropy",
                "train_return_mean": "episode_return_mean", "train_episodes": "episodes"}
RUN_OPTIONS = {"steps": 1, "eval_interval": 1, "eval_episodes": 1, "final_eval_episodes": 0, "checkpoint_every": 1}


class RunFileError(ValueError):
    """A run or sweep file that is missing, damaged or not what tops writes."""


# --- rows ------------------------------------------------------------------------------
@dataclass
class Row:
    """One evaluation of a run: the metrics ``evaluate`` returned, apart from the training
    statistics of the iteration before it."""

    step: int
    kind: str
    eval: dict[str, float]
    train: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        # one type for every value, so a row written live and one restored from a checkpoint
        # are written alike (an int 10 would be "10" in one and "10.0" in the other)
        self.step = int(self.step)
        self.eval = {k: float(v) for k, v in self.eval.items()}
        self.train = {k: float(v) for k, v in self.train.items()}
        if self.kind not in KINDS:
            raise ValueError(f"a row's kind is one of {', '.join(KINDS)}, got {self.kind!r}")
        bad = [k for k in (*self.eval, *self.train) if "/" in k]
        if bad:
            raise ValueError(f"metric and statistic names carry no namespace of their own: {', '.join(bad)}")
        unknown = sorted(set(self.eval) - set(METRIC_NAMES))
        if unknown:
            raise ValueError(f"unknown evaluation metric(s) {', '.join(unknown)}; evaluate returns {', '.join(METRIC_NAMES)}")

    def value(self, metric: str) -> float:
        """The value of a metric named as ``column`` accepts; NaN where this row has none (the
        training statistics of the evaluation before any training)."""
        col = column(metric)
        ns, name = col.split("/", 1)
        return float((self.eval if ns == "eval" else self.train).get(name, math.nan))

    def to_dict(self) -> dict:
        """Plain data, as checkpoints keep it."""
        return {"step": self.step, "kind": self.kind, "eval": dict(self.eval), "train": dict(self.train)}

    @classmethod
    def from_dict(cls, d: dict, legacy: "LegacyContext | None" = None) -> Row:
        """A row from ``to_dict``, or a format-1 flat row (checkpoints of older runs)."""
        if "eval" in d:
            return cls(int(d["step"]), str(d["kind"]), {k: float(v) for k, v in d["eval"].items()},
                       {k: float(v) for k, v in d.get("train", {}).items()})
        return _legacy_row({k: ("" if v is None else v) for k, v in d.items()}, legacy or LegacyContext())


def column(metric: str) -> str:
    """The evaluations.csv column of a metric: an evaluation metric by its bare name
    (``return_mean``) or as ``eval/return_mean``; a training statistic as ``train/<name>`` or
    by one of the bare names of ``TRAIN_FIELDS`` that no evaluation metric has."""
    if not isinstance(metric, str) or not metric:
        raise ValueError(f"a metric is a name, got {metric!r}")
    if metric in METRIC_NAMES:
        return EVAL + metric
    if metric in TRAIN_FIELDS:
        return TRAIN + metric
    if metric.startswith(EVAL) and metric[len(EVAL):] in METRIC_NAMES:
        return metric
    if metric.startswith(TRAIN) and len(metric) > len(TRAIN):
        return metric
    raise ValueError(f"unknown metric {metric!r}; accepted: the evaluation metrics {', '.join(METRIC_NAMES)} "
                     f"(bare or as eval/<name>), train/<statistic> (bare: {', '.join(TRAIN_FIELDS[:4])}, "
                     f"{', '.join(TRAIN_FIELDS[4:])})")


def header(rows: Iterable[Row]) -> list[str]:
    """The columns of a file of ``rows``: every evaluation metric, every training statistic any
    row reports (the usual ones first)."""
    seen = {k for r in rows for k in r.train}
    train = [k for k in TRAIN_FIELDS if k in seen] + sorted(seen - set(TRAIN_FIELDS))
    return ["step", "kind", *(EVAL + m for m in METRIC_NAMES), *(TRAIN + k for k in train)]


def write_rows(run_dir: str | os.PathLike, rows: list[Row]) -> None:
    """``RUN_DIR/evaluations.csv``, all rows, atomically."""
    names = header(rows)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(names)
    for r in rows:
        cells = {"step": r.step, "kind": r.kind, **{EVAL + k: v for k, v in r.eval.items()}, **{TRAIN + k: v for k, v in r.train.items()}}
        w.writerow([_cell(cells.get(n)) for n in names])
    atomic_write(Path(run_dir) / ROWS, buf.getvalue())


def _cell(v: Any) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return ""
    return repr(float(v)) if isinstance(v, float) else str(v)


@dataclass(frozen=True)
class LegacyContext:
    """What a format-1 file cannot say of itself: the run's algorithm and evaluation sizes."""

    algo: str | None = None
    eval_episodes: int | None = None
    final_eval_episodes: int | None = None

    @classmethod
    def of(cls, run_dir: Path) -> LegacyContext:
        try:
            meta = json.loads((run_dir / CONFIG).read_text())
        except (OSError, ValueError):
            return cls()
        algo = (meta.get("config") or {}).get("algo") if isinstance(meta, dict) else None
        return cls(algo, meta.get("eval_episodes"), meta.get("final_eval_episodes") or meta.get("final_episodes"))


# Training statistics that format-1 files let replace an evaluation metric of the same name,
# by algorithm: each metric is recomputed from columns nothing overwrote (returns are sums of
# the pooled per-step rewards, so their mean is reward_mean x episode_length) or from config.json.
LEGACY_REPAIRS = {"mvp": ("return_mean", "episodes")}


def _legacy_row(flat: dict, ctx: LegacyContext) -> Row:
    num = lambda k: float(flat[k]) if flat.get(k, "") != "" else math.nan  # noqa: E731
    ev = {m: num(m) for m in METRIC_NAMES if m in flat}
    train = {new: num(old) for old, new in LEGACY_TRAIN.items() if old in flat and flat[old] != ""}
    kind = str(flat["kind"])
    for metric in LEGACY_REPAIRS.get(ctx.algo or "", ()):
        if metric == "return_mean" and {"reward_mean", "episode_length"} <= set(ev):
            ev[metric] = ev["reward_mean"] * ev["episode_length"]
        elif metric == "episodes":
            n = ctx.final_eval_episodes if kind == "final" else ctx.eval_episodes
            if n:
                ev[metric] = float(n)
    return Row(int(float(flat["step"])), kind, ev, train)


def read_rows(run_dir: str | os.PathLike) -> list[Row]:
    """The rows of ``RUN_DIR/evaluations.csv`` (none if the file is missing); ``RunFileError``
    naming the file and line where it is cut, damaged or not a tops file."""
    run_dir = Path(run_dir)
    path = run_dir / ROWS
    if not path.exists():
        return []
    try:
        text = path.read_text()
    except UnicodeDecodeError:
        raise RunFileError(f"{path} is not text (a binary or damaged file); tops writes it as CSV") from None
    lines = list(csv.reader(io.StringIO(text)))
    if not lines:
        return []
    names = lines[0]
    if "step" not in names or "kind" not in names:
        raise RunFileError(f"{path} is not a tops evaluations file: its first line has no 'step' and 'kind' columns")
    legacy = EVAL + "return_mean" not in names
    ctx = LegacyContext.of(run_dir) if legacy else None
    rows = []
    for n, cells in enumerate(lines[1:], start=2):
        if len(cells) != len(names):
            raise RunFileError(f"{path} line {n} has {len(cells)} fields where the header has {len(names)} "
                               f"(the file is cut or damaged)")
        flat = dict(zip(names, cells))
        try:
            rows.append(_legacy_row(flat, ctx) if legacy else _parse(flat))
        except ValueError as exc:
            raise RunFileError(f"{path} line {n}: {exc}") from None
    return rows


def _parse(flat: dict) -> Row:
    def num(k: str) -> float:
        try:
            return float(flat[k]) if flat[k] != "" else math.nan
        except ValueError:
            raise ValueError(f"column {k} holds {flat[k]!r}, not a number") from None

    ev = {k[len(EVAL):]: num(k) for k in flat if k.startswith(EVAL)}
    train = {k[len(TRAIN):]: num(k) for k in flat if k.startswith(TRAIN) and flat[k] != ""}
    try:
        step = int(flat["step"])
    except ValueError:
        raise ValueError(f"column step holds {flat['step']!r}, not a step count") from None
    return Row(step, flat["kind"], ev, train)


# --- config.json -----------------------------------------------------------------------
RECORD = "applied"
"""``config_record`` of a config.json whose ``config`` holds only the settings that applied
(``AlgoSpec.record``). Without it (runs made before 2026-12-24) ``config`` holds every field of
``tops.Config``, read or not; ``read_config`` corrects the one such field that misleads: VARAC's
``critic``, the Box default "v" that VARAC never read (its moment critics were Q critics)."""


def legacy_record(cfg: dict) -> dict:
    """A config of before ``RECORD`` as it would be recorded now where it misled (see ``RECORD``)."""
    if str(cfg.get("algo", "")).startswith("varac-"):
        return {**cfg, "critic": "q"}
    return cfg

def write_config(run_dir: str | os.PathLike, meta: dict) -> None:
    """Write ``RUN_DIR/config.json`` (``meta``) atomically."""
    atomic_write(Path(run_dir) / CONFIG, json.dumps(meta, indent=2))


def read_config(run_dir: str | os.PathLike) -> dict:
    """``RUN_DIR/config.json``, checked: ``RunFileError`` naming the file and the key where it is
    missing, damaged, or holds what no run has (``"steps": "4000"``, ``eval_interval: 0``)."""
    path = Path(run_dir) / CONFIG
    if not path.exists():
        raise RunFileError(f"{run_dir} is not a run directory (no {CONFIG})")
    meta = read_json(path)
    if not isinstance(meta, dict) or not isinstance(meta.get("config"), dict) or "steps" not in meta:
        raise RunFileError(f"{path} is not a tops run config (no 'config' or 'steps' key)")
    for key, least in RUN_OPTIONS.items():
        if key in meta:
            v = meta[key]
            if not isinstance(v, int) or isinstance(v, bool) or v < least:
                raise RunFileError(f"{path}: {key} must be an integer >= {least}, found {v!r}")
    cfg = meta["config"]
    for key in ("algo", "lam", "seed", "gamma"):
        if key not in cfg:
            raise RunFileError(f"{path}: its 'config' has no {key!r}")
    if meta.get("config_record") != RECORD:
        meta["config"] = legacy_record(cfg)
    return meta


def read_json(path: Path) -> Any:
    """The JSON a run or sweep file holds; ``RunFileError`` naming the file if it is damaged or cut."""
    try:
        return json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise RunFileError(f"{path} is damaged or cut ({exc})") from None


# --- final.json ------------------------------------------------------------------------
def write_final(run_dir: str | os.PathLike, row: Row, policy: list | None = None, exact: dict | None = None,
                fingerprint: str | None = None, frontier: list[dict] | None = None) -> None:
    """``RUN_DIR/final.json``: the final evaluation's metrics apart from the training statistics
    (and the policy table of a tabular task, or the exact score of the final policy on a task
    that gives one, ``run.exact_point``; for a conditioned run the same at each ``lam`` of its
    ``frontier``, ``run.frontier_record``) and the run's fingerprint; written last but one, it
    marks a finished run."""
    final: dict[str, Any] = {"steps": row.step, "kind": row.kind, "metrics": dict(row.eval),
                             "train": dict(row.train)}
    if policy is not None:
        final["policy"] = policy
    if exact is not None:
        final["exact"] = exact
    if frontier is not None:
        final["frontier"] = frontier
    if fingerprint is not None:
        final["fingerprint"] = fingerprint
    atomic_write(Path(run_dir) / FINAL, json.dumps(final, indent=2, default=float))


def read_final(run_dir: str | os.PathLike) -> dict | None:
    """``RUN_DIR/final.json`` with ``metrics`` holding the evaluation metrics only (a format-1
    file's flat metrics are split and repaired as ``read_rows`` does); None if there is none,
    ``RunFileError`` if it is empty, cut or not a tops file."""
    run_dir = Path(run_dir)
    path = run_dir / FINAL
    if not path.exists():
        return None
    final = read_json(path)
    if not isinstance(final, dict) or not isinstance(final.get("metrics"), dict) or not isinstance(
            final.get("steps"), int):
        raise RunFileError(f"{path} is not a finished run's record (no 'steps' and 'metrics')")
    meta = read_json(run_dir / CONFIG) if (run_dir / CONFIG).exists() else None
    want = meta.get("fingerprint") if isinstance(meta, dict) else None
    if want is not None and final.get("fingerprint", want) != want:
        raise RunFileError(f"{path} belongs to another run (fingerprint {final['fingerprint']}; this run's "
                           f"config.json has {want})")
    if "train" not in final:  # format 1: every figure of the final row in one mapping
        try:
            row = _legacy_row({k: v for k, v in final["metrics"].items()}, LegacyContext.of(run_dir))
        except (KeyError, ValueError, TypeError) as exc:
            raise RunFileError(f"{path}: its metrics do not read ({exc})") from None
        final = {**final, "metrics": row.eval, "train": row.train}
    return final


def write_timing(run_dir: str | os.PathLike, records: list[tuple[int, float, float]]) -> None:
    """``RUN_DIR/timing.csv``: ``(step, seconds, steps_per_second)`` at each evaluation, the
    seconds counted over every session of the run (resumes included)."""
    lines = ["step,seconds,steps_per_second", *(f"{s},{t!r},{sps!r}" for s, t, sps in records)]
    atomic_write(Path(run_dir) / TIMING, "\n".join(lines) + "\n")


def read_seconds(run_dir: str | os.PathLike) -> float | None:
    """The wall-clock seconds a finished run took (timing.csv, or a format-1 final.json)."""
    run_dir = Path(run_dir)
    if (run_dir / TIMING).exists():
        lines = (run_dir / TIMING).read_text().split()
        try:
            return float(lines[-1].split(",")[1]) if len(lines) > 1 else None
        except (IndexError, ValueError):
            raise RunFileError(f"{run_dir / TIMING} is damaged (its last line is {lines[-1]!r})") from None
    final = read_json(run_dir / FINAL) if (run_dir / FINAL).exists() else {}
    return float(final["seconds"]) if isinstance(final, dict) and "seconds" in final else None


def write_error(run_dir: str | os.PathLike, text: str) -> None:
    """Write a failed run's error.txt atomically."""
    atomic_write(Path(run_dir) / ERROR, text)


def clear_error(run_dir: str | os.PathLike) -> None:
    """Remove a failed run's error.txt before it is tried again (none: nothing to do)."""
    (Path(run_dir) / ERROR).unlink(missing_ok=True)


# --- a run's state -----------------------------------------------------------------------
def is_finished(run_dir: str | os.PathLike) -> bool:
    """Whether a run directory holds a finished run (its final.json, or an older run's model.pt)."""
    return (Path(run_dir) / FINAL).exists() or (Path(run_dir) / MODEL).exists()


def status(run_dir: str | os.PathLike, check: bool = True) -> str:
    """``done``, ``damaged`` (finished, but its final.json or evaluations.csv does not read, or
    belongs to another run), ``failed`` (error.txt), ``unfinished`` (config.json only) or ``new``;
    with ``check=False`` a finished run is ``done`` unread (for a caller that reads it next)."""
    run_dir = Path(run_dir)
    if is_finished(run_dir):
        if check and (run_dir / FINAL).exists():
            try:
                read_final(run_dir)
                read_rows(run_dir)
            except RunFileError:
                return "damaged"
        return "done"
    if (run_dir / ERROR).exists():
        return "failed"
    if (run_dir / CONFIG).exists():
        return "unfinished"
    return "new"


@dataclass
class Result:
    """A complete run of its stated budget: its rows and final row; or why it is not one."""

    run_dir: Path
    rows: list[Row] = field(default_factory=list)
    excluded: str | None = None

    @property
    def final(self) -> Row:
        return self.rows[-1]

    @property
    def periodic(self) -> list[Row]:
        return [r for r in self.rows if r.kind == "periodic"]


def result(run_dir: str | os.PathLike, steps: int | None = None) -> Result:
    """The run as a result, if it is one: finished (final.json reads), its last row the final
    evaluation of ``steps`` steps at least (``steps``: the budget the sweep states; default the
    run's own), and not extended past the stated budget. Otherwise ``excluded`` says why."""
    run_dir = Path(run_dir)
    out = Result(run_dir)
    st = status(run_dir, check=False)  # its files are read, and refused by name, below
    if st != "done":
        out.excluded = {"failed": "failed, see error.txt", "unfinished": "unfinished", "new": "not run"}[st]
        return out
    try:
        final = read_final(run_dir)
        rows = read_rows(run_dir)
        meta = read_json(run_dir / CONFIG) if (run_dir / CONFIG).exists() else {}
    except RunFileError as exc:
        out.excluded = f"damaged: {exc}"
        return out
    budget = meta.get("steps") if isinstance(meta, dict) else None
    if final is None:
        out.excluded = "no final.json (an older run's model.pt only)"
    elif not rows:
        out.excluded = "no evaluations"
    elif steps is not None and isinstance(budget, int) and budget != steps:
        out.excluded = f"trained to {budget} steps, not the stated {steps}"
    elif (meta.get("final_eval_episodes", 1) if isinstance(meta, dict) else 1) and rows[-1].kind != "final":
        out.excluded = "its last evaluation is not the final one"
    elif rows[-1].step < (steps or budget or 0):
        out.excluded = f"its final evaluation is at step {rows[-1].step}, before the budget of {steps or budget}"
    else:
        out.rows = rows
    return out


# --- a run directory's name, and a run extended past its budget ----------------------------------


def default_run_dir(algo: str, env: str, lam: float, seed: int) -> Path:
    """Where ``tops train`` puts a run not given ``--out``: named by algorithm, env, resolved lam,
    seed and the time."""
    safe_env = env.replace("/", "_")
    return Path("runs") / f"{algo}_{safe_env}_lam{lam:g}_s{seed}_{time.strftime('%Y%m%d-%H%M%S')}"


def keep_shorter_result(run_dir: Path, steps: int) -> None:
    """Before a finished run continues to a larger budget: its result under the old budget
    (final.json, model.pt) renamed beside it (``final-<steps>-steps.json``), never deleted."""
    for marker in (FINAL, MODEL):
        if (run_dir / marker).exists():
            stem, dot, ext = marker.partition(".")
            os.replace(run_dir / marker, run_dir / f"{stem}-{steps}-steps{dot}{ext}")


def same_result_files(a: str | os.PathLike, b: str | os.PathLike) -> dict[str, bool]:
    """Whether two finished runs' result files (evaluations.csv, final.json) are byte-identical,
    final.json apart from its fingerprint (a rerun of a run made before fingerprints were kept
    has one where the original has none)."""
    def final(d) -> bytes:
        record = read_json(Path(d) / FINAL)
        record.pop("fingerprint", None)
        return json.dumps(record, indent=2).encode()

    return {ROWS: (Path(a) / ROWS).read_bytes() == (Path(b) / ROWS).read_bytes(), FINAL: final(a) == final(b)}


def check_empty(run_dir: str | os.PathLike) -> None:
    """Refuse to start a new run in ``run_dir`` unless it is absent or empty (its own lock file
    aside): files left by another run would be taken for this one's."""
    run_dir = Path(run_dir)
    if not run_dir.exists():
        return
    if not run_dir.is_dir():
        raise ValueError(f"{run_dir} is a file, not a run directory; give --out a directory")
    if has_config(run_dir):
        raise ValueError(f"{run_dir} already holds a run; resume it with `tops train --resume {run_dir}`")
    try:
        found = sorted(p.name for p in run_dir.iterdir() if p.name != LOCK_NAME and not
                       (p.name.startswith(f".{CONFIG}.") and p.name.endswith(".tmp")))  # a start killed mid-write
    except OSError as exc:
        raise ValueError(f"cannot use {run_dir} as a run directory: {exc.strerror or exc}") from None
    if found:
        listed = ", ".join(found[:5]) + (f" and {len(found) - 5} more" if len(found) > 5 else "")
        raise ValueError(f"{run_dir} is not empty (it holds {listed}); a new run starts only in an empty or "
                         f"absent directory, so that no file of another run is taken for its own: give --out a "
                         f"new directory")


def clean_temp(run_dir: str | os.PathLike) -> list[Path]:
    """Remove the temp files that killed writes left in a run directory (``atomic_write``'s
    ``.<name>.<random>.tmp``, beside the run's files and its checkpoints); the caller holds the run's
    lock, so no write of this run is in flight. Returns what was removed."""
    run_dir, gone = Path(run_dir), []
    for d in (run_dir, run_dir / CHECKPOINTS):
        for f in d.glob(".*.tmp") if d.is_dir() else []:
            f.unlink(missing_ok=True)
            gone.append(f)
    return gone


def has_config(run_dir: str | os.PathLike) -> bool:
    """Whether a run was ever started here (its config.json is written first)."""
    return (Path(run_dir) / CONFIG).exists()


def has_model(run_dir: str | os.PathLike) -> bool:
    """Whether a finished run kept its final weights (model.pt; a committed result keeps none)."""
    return (Path(run_dir) / MODEL).exists()


def model_path(run_dir: str | os.PathLike) -> Path:
    """``RUN_DIR/model.pt``: a finished run's final weights, if it kept them."""
    return Path(run_dir) / MODEL


