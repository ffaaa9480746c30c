"""Re-train a finished run from its directory alone, and say whether it gave the same numbers.

A committed run holds ``config.json`` (algorithm, env, every setting, the evaluation protocol, the
commit and the package versions it ran under), ``evaluations.csv`` and ``final.json``. ``rerun``
trains the run it describes again into a new directory (resuming it there if interrupted), and
``compare_runs`` compares the two results: byte for byte, and where they differ, metric by metric.
Under the same code and package versions on the same kind of CPU the files are identical; another
MuJoCo, torch or NumPy release changes trajectories, which is why the comparison also lists the
software that differs.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

from ..config import with_predated
from ..persist import real_path
from . import rundir
from .train import recorded_settings, resume, train

def rerun(run_dir: str | os.PathLike, out: str | os.PathLike, progress: bool = True, report=None) -> Path:
    """Train the finished run in ``run_dir`` again, from step 0, into ``out`` with the settings and
    protocol its config.json records (and its fingerprint: it is the same run). An unfinished
    ``out`` from an earlier call is resumed; anything else in ``out`` is refused, a finished run
    too (a rerun always trains: a copy of the run must not pass for its re-training)."""
    run_dir, out = Path(run_dir), Path(out)
    if not rundir.is_finished(run_dir):
        raise ValueError(f"{run_dir} is not a finished run (no {rundir.FINAL}): there is nothing to re-train against")
    if real_path(run_dir) == real_path(out):
        raise ValueError(f"--out {out} is the run itself; give a new directory for the re-trained run")
    meta = rundir.read_config(run_dir)
    if not meta.get("env_is_id", True):
        raise ValueError(f"{run_dir} was trained on an env-building callable ({meta['env']}), which a run "
                         f"directory cannot rebuild; re-train it from Python with tops.runs.train.train")
    algo, lam, seed, settings = recorded_settings(meta)
    fingerprint = meta.get("fingerprint")  # None for a run made before every run kept one: computed anew
    if rundir.has_config(out):  # an earlier, interrupted rerun: it must be this run's
        other = rundir.read_config(out)
        same = (other["env"], other["steps"], recorded_settings(other)[:3]) == (meta["env"], meta["steps"], (algo, lam, seed))
        ours = same and other.get("command", [])[:2] == ["tops", "rerun"] and other.get("fingerprint") == fingerprint
        if not ours:
            raise ValueError(f"{out} holds another run ({other['config']['algo']} on {other['env']}, seed "
                             f"{other['config']['seed']}, not an interrupted rerun of {run_dir}); give a new "
                             f"directory for the re-trained run")
        if rundir.is_finished(out):
            raise ValueError(f"{out} holds a finished rerun of {run_dir} already; a rerun always trains, so give "
                             f"a new directory")
        return resume(out, progress=progress, report=report)
    options = {k: meta[k] for k in rundir.RUN_OPTIONS if k in meta and k != "steps"}
    # the protocol's eval_episodes is the run's; the setting of that name is only evaluate()'s
    # default, which a run keeps at its default (compare_runs lists it if it differs)
    settings.pop("eval_episodes", None)
    return train(algo, meta["env"], meta["steps"], out, seed=seed, lam=lam, progress=progress,
                 command=["tops", "rerun", str(run_dir), "--out", str(out)], fingerprint=fingerprint,
                 **options, **settings)


@dataclass
class RunComparison:
    """Two runs' results side by side: which result files are byte-identical, where metrics
    differ (one line per metric: its largest difference and the first step it appears at), and
    what differs in the code and software they ran under."""

    identical: dict[str, bool]
    differences: list[str] = field(default_factory=list)
    provenance: list[str] = field(default_factory=list)
    rtol: float = 0.0
    """The relative difference a metric may have and still count as the same (0: none)."""

    @property
    def same(self) -> bool:
        """Byte-identical result files, or (with ``rtol``) every metric within ``rtol``."""
        return all(self.identical.values()) or (self.rtol > 0 and not self.differences)

    def lines(self) -> list[str]:
        """The comparison as report lines: result files, metric differences, what each ran under."""
        out = [f"{name}: {'identical' if same else 'differs'}" for name, same in self.identical.items()]
        if not all(self.identical.values()) and self.same:
            out.append(f"  every metric is within rtol {self.rtol:g} of the original's")
        out += [f"  {line}" for line in self.differences]
        out += [f"ran under: {line}" for line in self.provenance] or ["ran under: the same commit and software"]
        return out


def compare_runs(original: str | os.PathLike, other: str | os.PathLike, rtol: float = 0.0) -> RunComparison:
    """``original``'s results against ``other``'s (both finished runs); with ``rtol`` > 0, metrics
    whose relative difference is at most ``rtol`` count as the same (another CPU or BLAS build can
    change the last digits of a result without changing the run)."""
    if isinstance(rtol, bool) or not isinstance(rtol, (int, float)) or not 0 <= rtol < 1:
        raise ValueError(f"rtol must be a number in [0, 1), got {rtol!r}")
    a, b = Path(original), Path(other)
    for d in (a, b):
        if not rundir.is_finished(d):
            raise ValueError(f"{d} is not a finished run (no {rundir.FINAL})")
    identical = rundir.same_result_files(a, b)
    differences = ([] if all(identical.values())
                   else _metric_differences(rundir.read_rows(a), rundir.read_rows(b), float(rtol)))
    return RunComparison(identical, differences, _provenance(rundir.read_config(a), rundir.read_config(b)),
                         float(rtol))


def _close(x: float, y: float, rtol: float) -> bool:
    return x == y or (math.isnan(x) and math.isnan(y)) or abs(x - y) <= rtol * max(abs(x), abs(y))


def _metric_differences(rows_a: list[rundir.Row], rows_b: list[rundir.Row], rtol: float = 0.0) -> list[str]:
    steps_a, steps_b = [(r.step, r.kind) for r in rows_a], [(r.step, r.kind) for r in rows_b]
    if steps_a != steps_b:
        return [f"the evaluations fall at other steps ({len(rows_a)} rows against {len(rows_b)})"]
    lines = []
    for ns in ("eval", "train"):
        names = sorted({k for r in rows_a + rows_b for k in getattr(r, ns)})
        for name in names:
            worst, first = 0.0, None
            for ra, rb in zip(rows_a, rows_b):
                x, y = getattr(ra, ns).get(name, math.nan), getattr(rb, ns).get(name, math.nan)
                if _close(x, y, rtol):
                    continue
                first = ra.step if first is None else first
                worst = max(worst, abs(x - y)) if not (math.isnan(x) or math.isnan(y)) else math.inf
            if first is not None:
                last = (rows_a[-1].eval if ns == "eval" else rows_a[-1].train).get(name, math.nan)
                lines.append(f"{ns}/{name}: differs from step {first} on, by up to {worst:.6g} "
                             f"(final value {last:.6g} in the original)")
    return lines


def _provenance(meta_a: dict, meta_b: dict) -> list[str]:
    lines = []
    ca, cb = with_predated(meta_a["config"]), with_predated(meta_b["config"])
    for key in sorted(set(ca) | set(cb)):
        if ca.get(key, "not recorded") != cb.get(key, "not recorded"):
            lines.append(f"setting {key} {ca.get(key, 'not recorded')!r} (original), "
                         f"{cb.get(key, 'not recorded')!r} (re-trained)")
    if meta_a.get("git_commit") != meta_b.get("git_commit"):
        lines.append(f"commit {meta_a.get('git_commit')} (original), {meta_b.get('git_commit')} (re-trained)")
    sa, sb = meta_a.get("software", {}), meta_b.get("software", {})
    for name in sorted(set(sa) | set(sb)):
        if sa.get(name) != sb.get(name):
            lines.append(f"{name} {sa.get(name, 'not recorded')} (original), {sb.get(name, 'not recorded')} (re-trained)")
    return lines

