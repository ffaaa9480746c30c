"""What a study will cost, estimated from finished runs of the same contenders on the same tasks.

A finished run says what it cost per env step (its seconds over its training steps plus its
evaluations' env steps, ``episodes x episode_length`` of each evaluation row) and how long its
evaluation episodes were as it learnt. A planned run of the same contender on the same task, at
another budget and evaluation protocol, is priced at that cost per env step over the env steps
the plan implies: its training steps, plus ``eval_episodes`` episodes at every
``eval_interval`` and ``final_episodes`` at the end, each as long as the finished run's episodes
were at that step (as long as its last ones beyond the step it reached). Later policies that
stand longer than the finished run's last ones make the estimate low, not high; the page that
quotes it says so.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..runs import rundir, sweepdir
from ..runs.sweepdir import run_path
from .execute import pack
from .spec import RunSpec


@dataclass(frozen=True)
class RunCost:
    """What one finished run cost: its training steps, its evaluations' env steps, its
    seconds, and its evaluation episodes' mean length at each evaluation step."""

    env: str
    label: str
    train_steps: int
    eval_env_steps: float
    seconds: float
    lengths: tuple[tuple[int, float], ...]

    @property
    def seconds_per_env_step(self) -> float:
        return self.seconds / (self.train_steps + self.eval_env_steps)

    def length_at(self, step: int) -> float:
        """Mean evaluation episode length at ``step``: the last evaluation at or before it (the
        first one before any)."""
        at = [n for s, n in self.lengths if s <= step]
        return at[-1] if at else self.lengths[0][1]


def run_cost(run: sweepdir.SweepRun) -> RunCost:
    """The cost of a finished run of a sweep; ``ValueError`` if it is not finished."""
    seconds = rundir.read_seconds(run.dir)
    rows = rundir.read_rows(run.dir)
    if seconds is None or not rows:
        raise ValueError(f"{run.dir} is not a finished run (no seconds or no evaluations), so its cost is unknown")
    lengths = tuple((r.step, r.eval["episode_length"]) for r in rows)
    eval_steps = sum(r.eval["episodes"] * r.eval["episode_length"] for r in rows)
    return RunCost(run.env, run.label, int(rows[-1].step), float(eval_steps), float(seconds), lengths)


@dataclass(frozen=True)
class Protocol:
    """A planned run: ``steps`` training steps, ``eval_episodes`` every ``eval_interval`` steps
    (from step 0) and ``final_episodes`` at the end."""

    steps: int
    eval_interval: int
    eval_episodes: int
    final_episodes: int

    def __post_init__(self) -> None:
        for name in ("steps", "eval_interval", "final_episodes"):
            if not (isinstance(getattr(self, name), int) and getattr(self, name) > 0):
                raise ValueError(f"{name} must be a positive integer, got {getattr(self, name)!r}")
        if not (isinstance(self.eval_episodes, int) and self.eval_episodes >= 0):
            raise ValueError(f"eval_episodes must be an integer >= 0, got {self.eval_episodes!r}")

    def env_steps(self, cost: RunCost) -> float:
        """Training plus evaluation env steps of this protocol for a run that evaluates as
        ``cost``'s run did."""
        periodic = sum(self.eval_episodes * cost.length_at(t) for t in range(0, self.steps, self.eval_interval))
        return self.steps + periodic + self.final_episodes * cost.length_at(self.steps)


def estimate(sweep_dirs, protocol: Protocol, *, labels: list[str] | None = None, envs: list[str] | None = None,
             speedup: float = 1.0) -> dict[tuple[str, str], float]:
    """Seconds of one run of ``protocol`` per ``(env, label)`` of the finished runs of
    ``sweep_dirs`` (the median over that pair's runs), on one core, divided by ``speedup``
    (what packing seeds into one process gains, measured apart)."""
    if not (math.isfinite(speedup) and speedup > 0):
        raise ValueError(f"speedup must be a positive number, got {speedup!r}")
    per: dict[tuple[str, str], list[float]] = {}
    for run in sweepdir.sweep_runs(sweep_dirs):
        if (labels is not None and run.label not in labels) or (envs is not None and run.env not in envs):
            continue
        cost = run_cost(run)
        per.setdefault((run.env, run.label), []).append(cost.seconds_per_env_step * protocol.env_steps(cost))
    missing = [(e, a) for e in (envs or []) for a in (labels or []) if (e, a) not in per]
    if missing:
        raise ValueError("no finished runs to price " + ", ".join(f"{a} on {e}" for e, a in missing))
    return {k: float(np.median(v)) / speedup for k, v in sorted(per.items())}


def hours(seconds_per_run: dict[tuple[str, str], float], runs_per_pair: int | dict[str, int], cores: int = 1) -> float:
    """Hours of ``cores`` cores for ``runs_per_pair`` runs of every ``(env, label)`` (a number, or
    one per label), the work spread evenly over the cores."""
    total = 0.0
    for (env, label), s in seconds_per_run.items():
        n = runs_per_pair if isinstance(runs_per_pair, int) else runs_per_pair[label]
        total += n * s
    return total / 3600 / cores


__all__ = ["Protocol", "RunCost", "estimate", "hours", "run_cost"]


def study_cost(sweep_dir: str | os.PathLike, seeds_per_process: int = 1, workers: int = 1,
               labels: list[str] | None = None) -> dict:
    """What a finished sweep's runs cost (those of the contenders ``labels``, or all): the runs in
    the processes ``pack`` makes of them at ``seeds_per_process``, a process's seconds the longest
    of its runs' (runs in lockstep share the process's clock); ``process_hours`` in all, and
    ``seeds_per_hour`` on ``workers`` cores, those hours spread evenly over them."""
    sweep_dir = Path(sweep_dir)
    runs = [RunSpec(**r) for r in sweepdir.read_sweep(sweep_dir)["runs"]]
    known = sorted({r.label for r in runs})
    unknown = sorted(set(labels or ()) - set(known))
    if unknown:
        raise ValueError(f"{sweep_dir} has no runs of {unknown}: its contenders are {known}")
    runs = [r for r in runs if labels is None or r.label in labels]
    if not runs:
        raise ValueError(f"{sweep_dir}: no runs to cost (labels {labels!r}; its contenders are {known})")
    seconds = []
    for group in pack(runs, seeds_per_process):
        times = [rundir.read_seconds(run_path(sweep_dir, r.name)) for r in group]
        missing = [r.name for r, t in zip(group, times) if t is None]
        if missing:
            raise ValueError(f"{sweep_dir}: runs not finished, so their cost is unknown: {', '.join(missing)} "
                             "(name only finished contenders with labels)")
        seconds.append(max(times))
    hours = sum(seconds) / 3600
    return {"runs": len(runs), "processes": len(seconds), "process_hours": hours,
            "seeds_per_process_hour": len(runs) / hours, "seeds_per_hour": workers * len(runs) / hours}
