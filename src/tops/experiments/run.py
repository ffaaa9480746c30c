"""One training run -> one run directory, the single source of truth of that run.

The files and their formats belong to ``tops.experiments.rundir``; this module trains into them:
config.json first, then evaluations.csv and timing.csv at every evaluation, a checkpoint every
``checkpoint_every`` evaluations (the newest two kept), and at the end the final row, final.json
(which marks a finished run) and model.pt. ``RUN_DIR/.lock`` is held by the one process
training the run.

A run killed at any moment resumes from its newest readable checkpoint (``resume``) and then
writes the same evaluations.csv and final.json as an uninterrupted run: a checkpoint holds the
full training state (``Agent.state``: weights, optimisers, statistics, every RNG, the last
training statistics) with the training envs' running episodes (``tops.envs.state``) and the
evaluation rows so far; evaluation envs are seeded by evaluation index. Where an env's state
cannot be saved (an envpool pool, an attribute of a user's env that is no plain data), its
episodes restart on resume; config.json then records under ``"inexact_resumes"`` where and why.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..agent import Agent, agent_from_payload, make
from ..persist import read_model, run_lock
from . import rundir
from .rundir import Row, read_config, read_rows, write_config, write_rows

KEEP_CHECKPOINTS = 2
RUN_DEFAULTS = dict(eval_interval=10_000, eval_episodes=20, final_eval_episodes=100, checkpoint_every=1,
                    tensorboard=False)


def git_commit() -> str | None:
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent, capture_output=True, text=True, timeout=5
        )
        return out.stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None


SOFTWARE = ("torch", "numpy", "gymnasium", "mujoco", "envpool")


def software() -> dict[str, str]:
    """Python, the machine and the installed versions of the packages that shape a run's numbers.

    A seed reproduces a run exactly on the same machine and software; another MuJoCo or torch
    release, or another CPU, can change floating-point results and so the trajectory."""
    import platform
    from importlib.metadata import PackageNotFoundError, version

    found = {"python": platform.python_version(), "machine": f"{platform.system()} {platform.machine()}"}
    for name in SOFTWARE:
        try:
            found[name] = version(name)
        except PackageNotFoundError:
            pass
    return found


def default_run_dir(algo: str, env: str, lam: float, seed: int) -> Path:
    safe_env = env.replace("/", "_")
    return Path("runs") / f"{algo}_{safe_env}_lam{lam:g}_s{seed}_{time.strftime('%Y%m%d-%H%M%S')}"


def check_run_options(**values: int) -> None:
    """Refuse run options that no run can have (``steps`` and ``final_eval_episodes`` may be 0)."""
    for name, v in values.items():
        minimum = rundir.RUN_OPTIONS.get(name, 1)
        if not isinstance(v, int) or isinstance(v, bool) or v < minimum:
            raise ValueError(f"{name} must be an integer >= {minimum}, got {v!r}")


def train(
    algo: str,
    env: Any,
    steps: int,
    run_dir: str | os.PathLike,
    *,
    lam: float | None = None,
    seed: int = 0,
    eval_interval: int = RUN_DEFAULTS["eval_interval"],
    eval_episodes: int = RUN_DEFAULTS["eval_episodes"],
    final_eval_episodes: int = RUN_DEFAULTS["final_eval_episodes"],
    checkpoint_every: int = RUN_DEFAULTS["checkpoint_every"],
    tensorboard: bool = RUN_DEFAULTS["tensorboard"],
    progress: bool = True,
    command: list[str] | None = None,
    fingerprint: str | None = None,
    **settings: Any,
) -> Path:
    """Train ``algo`` on ``env`` for ``steps`` steps, evaluating every ``eval_interval`` steps and
    checkpointing every ``checkpoint_every`` evaluations.

    Training moves in whole batches, so the evaluation for ``k * eval_interval`` falls at the
    first batch boundary at or after it (never twice at one step); the last one at the end of
    training. The run directory is locked for the whole run: a second writer is refused
    (``tops.persist.RunBusy``). ``fingerprint`` is stored in config.json (sweeps use it to
    recognise their runs)."""
    run_args = dict(steps=steps, eval_interval=eval_interval, eval_episodes=eval_episodes,
                    final_eval_episodes=final_eval_episodes, checkpoint_every=checkpoint_every)
    check_run_options(**run_args)
    run_dir = Path(run_dir)
    _refuse_existing(run_dir)
    agent = make(algo, env, lam=lam, seed=seed, **settings)  # refuses bad settings before any file is made
    try:
        with run_lock(run_dir):
            return train_locked(agent, env, run_dir, {**run_args, "tensorboard": bool(tensorboard)}, command,
                                progress, fingerprint)
    finally:
        agent.close()


def _refuse_existing(run_dir: Path) -> None:
    if run_dir.exists() and not run_dir.is_dir():
        raise ValueError(f"{run_dir} is a file, not a run directory; give --out a directory")
    if (run_dir / rundir.CONFIG).exists():
        raise ValueError(f"{run_dir} already holds a run; resume it with `tops train --resume {run_dir}`")


def train_locked(agent: Agent, env: Any, run_dir: Path, run_args: dict, command: list[str] | None,
                 progress: bool, fingerprint: str | None = None) -> Path:
    """``train`` of a built agent, by a caller that holds the run directory's lock."""
    _refuse_existing(run_dir)  # again under the lock: another writer may have started meanwhile
    check_run_options(**{k: v for k, v in run_args.items() if k in rundir.RUN_OPTIONS})
    meta = {
        "tops_version": __version__,
        "git_commit": git_commit(),
        "software": software(),
        "command": command if command is not None else sys.argv,
        "env": env if isinstance(env, str) else repr(env),
        "env_is_id": isinstance(env, str),
        **run_args,
        "config": agent.cfg.to_dict(),
    }
    if fingerprint is not None:
        meta["fingerprint"] = fingerprint
    write_config(run_dir, meta)
    return _loop(agent, run_dir, meta, rows=[], timing=[], progress=progress)


RESUMABLE_CHANGES = ("steps",)  # the only option a resume may change: a larger budget


def resume(run_dir: str | os.PathLike, env: Any = None, progress: bool = True, steps: int | None = None,
           report=None) -> Path:
    """Continue a run from its newest readable checkpoint.

    ``env``: the env of a run whose env was a callable (runs on a Gymnasium id rebuild it from
    the config). ``steps``: a larger budget to continue to (a finished run continues from its
    last checkpoint; one that kept none is refused, its result untouched). ``report`` (default:
    stderr) hears what resume decided."""
    run_dir = Path(run_dir)
    read_config(run_dir)
    with run_lock(run_dir):
        return resume_locked(run_dir, env, progress, steps, report)


def _say(report, text: str) -> None:
    (report or (lambda t: print(t, file=sys.stderr)))(text)


def resume_locked(run_dir: Path, env: Any = None, progress: bool = True, steps: int | None = None,
                  report=None) -> Path:
    """``resume``, by a caller that holds the run directory's lock."""
    meta = read_config(run_dir)
    if env is None and not meta.get("env_is_id", not str(meta["env"]).startswith("<")):
        raise ValueError(
            f"{run_dir} was trained on an env-building callable ({meta['env']}), which a run directory "
            f"cannot rebuild; resume it from Python: tops.experiments.run.resume({str(run_dir)!r}, env=<the same callable>)"
        )
    env = env if env is not None else meta["env"]
    if steps is not None and steps != meta["steps"]:
        _extend(run_dir, meta, steps, report)
    if (run_dir / rundir.MODEL).exists():
        _rebuild_rows(run_dir)
        return run_dir  # finished
    if rundir.is_finished(run_dir):
        return run_dir  # finished, its weights not kept (a committed result)
    found = latest_checkpoint(run_dir)
    if found is None:  # killed before the first checkpoint: start over with the same settings
        _say(report, f"note: {run_dir} has no checkpoint yet; starting over from step 0 with its settings")
        cfg = dict(meta["config"])
        algo, lam, seed = cfg.pop("algo"), cfg.pop("lam"), cfg.pop("seed")
        from ..algorithms import REGISTRY

        settings = {k: v for k, v in cfg.items() if k in REGISTRY[algo].accepts}
        agent = make(algo, env, lam=None if REGISTRY[algo].fixed else lam,
                     seed=seed, gamma=cfg["gamma"], **settings)
        return _loop(agent, run_dir, meta, rows=[], timing=[], progress=progress)
    payload, path = found
    agent = agent_from_payload(payload, env)
    if agent.resume_gaps:
        _record_inexact(run_dir, meta, agent.num_timesteps, agent.resume_gaps, report)
    extra = payload["extra"]
    rows = _saved_rows(extra, run_dir)
    timing = [tuple(t) for t in extra.get("timing", [])]
    return _loop(agent, run_dir, meta, rows=rows, timing=timing, progress=progress)


def _record_inexact(run_dir: Path, meta: dict, step: int, gaps: list[str], report) -> None:
    """A resume whose envs restart their episodes: said, and kept in config.json."""
    _say(report, f"warning: {run_dir} resumes at step {step} with its envs' episodes restarted, so it will not "
                 f"match an uninterrupted run exactly: {'; '.join(gaps[:3])}{' ...' if len(gaps) > 3 else ''}")
    meta.setdefault("inexact_resumes", []).append({"step": step, "not_saved": gaps})
    write_config(run_dir, meta)


def _extend(run_dir: Path, meta: dict, steps: int, report) -> None:
    """Raise the run's budget to ``steps``; a finished run is reopened at its last checkpoint
    (written at the end of training, so nothing is retrained). A finished run that kept no
    checkpoint is refused: its result is never deleted."""
    check_run_options(steps=steps)
    if steps < meta["steps"]:
        raise ValueError(f"--steps {steps} is below the run's budget of {meta['steps']} steps "
                         f"({run_dir / rundir.CONFIG}); a resume can only continue to a larger budget")
    if rundir.is_finished(run_dir) and not checkpoint_files(run_dir):
        raise ValueError(
            f"{run_dir} is a finished run of {meta['steps']} steps that kept no checkpoint (as a committed "
            f"result keeps only config.json, evaluations.csv and final.json), so it cannot continue to {steps} "
            f"steps; its result is left as it is. Train a new run with --steps {steps} in another directory")
    _say(report, f"continuing {run_dir} to {steps} steps (its budget was {meta['steps']})")
    old = meta["steps"]
    meta["steps"] = steps
    # the shorter run's result is kept beside the run under its budget, never deleted
    for marker in (rundir.FINAL, rundir.MODEL):
        if (run_dir / marker).exists():
            stem, dot, ext = marker.partition(".")
            os.replace(run_dir / marker, run_dir / f"{stem}-{old}-steps{dot}{ext}")
    write_config(run_dir, meta)


def check_unchanged(run_dir: str | os.PathLike, given: dict[str, Any]) -> None:
    """Refuse options that would change a run being resumed (its config.json decides them)."""
    meta = read_config(Path(run_dir))
    stored = {**meta["config"], **{k: v for k, v in meta.items() if k != "config"}}
    changed = []
    for key, value in given.items():
        have = stored.get(key, "<not set>")
        if key in RESUMABLE_CHANGES or same_value(value, have):
            continue
        changed.append(f"{key}={value!r} (the run has {have!r})")
    if changed:
        raise ValueError(f"--resume continues {run_dir} as {Path(run_dir) / rundir.CONFIG} configures it; "
                         f"refused: {'; '.join(changed)}. Only a larger --steps may be given")


def same_value(a: Any, b: Any) -> bool:
    """Whether two settings are equal as config.json would store them (tuples as lists)."""
    import json

    norm = lambda x: json.loads(json.dumps(list(x) if isinstance(x, tuple) else x))  # noqa: E731
    try:
        return norm(a) == norm(b)
    except (TypeError, ValueError):
        return a == b


def _rebuild_rows(run_dir: Path) -> None:
    """A finished run's evaluations.csv, rewritten from the rows saved in model.pt when it lacks
    some (a crash between the two writes, or a deleted file)."""
    extra = read_model(run_dir / rundir.MODEL)["extra"]
    rows = _saved_rows(extra, run_dir)
    if len(read_rows(run_dir)) != len(rows):
        write_rows(run_dir, rows)


def _history(rows: list[Row], timing: list) -> dict:
    """The evaluation rows and timings as a model file keeps them beside the agent."""
    return {"rows": [r.to_dict() for r in rows], "timing": [list(t) for t in timing]}


def _saved_rows(extra: dict, run_dir: Path) -> list[Row]:
    """The rows a checkpoint or model file keeps (flat format-1 rows read as ``rundir`` reads them)."""
    return [Row.from_dict(r, rundir.LegacyContext.of(run_dir)) for r in extra.get("rows", [])]


def checkpoint_files(run_dir: Path) -> list[Path]:
    return sorted((run_dir / rundir.CHECKPOINTS).glob("ckpt-*.pt"))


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
        raise ValueError(f"no readable checkpoint in {run_dir / rundir.CHECKPOINTS}: " + "; ".join(errors))
    return None


def _checkpoint(agent: Agent, run_dir: Path, rows: list[Row], timing: list) -> None:
    path = run_dir / rundir.CHECKPOINTS / f"ckpt-{agent.num_timesteps:012d}.pt"
    agent.save(path, extra=_history(rows, timing))
    for old in checkpoint_files(run_dir)[:-KEEP_CHECKPOINTS]:
        old.unlink(missing_ok=True)


def _next_eval_step(step: int, interval: int, steps: int) -> int:
    """The step count to train to before the next periodic evaluation: the first multiple of
    ``interval`` after ``step``, or the end of training. Computed from the step count alone, so
    a resumed run evaluates where an uninterrupted one would."""
    return min((step // interval + 1) * interval, steps)


def _loop(agent: Agent, run_dir: Path, meta: dict, rows: list[Row], timing: list, progress: bool) -> Path:
    steps, interval = meta["steps"], meta["eval_interval"]
    write_rows(run_dir, rows)  # rows written after the checkpoint we resumed from are dropped
    rundir.write_timing(run_dir, timing)
    bar = _progress(steps, agent.num_timesteps, progress)
    t0, start_steps = time.perf_counter(), agent.num_timesteps
    before = timing[-1][1] if timing else 0.0  # seconds of the sessions before this one
    writer = _tensorboard(run_dir, agent.num_timesteps) if meta.get("tensorboard") else None

    def evaluate(kind: str, episodes: int) -> Row:
        # seeded by evaluation index: a resumed run evaluates exactly as an uninterrupted one
        m = agent.evaluate(episodes, seed=agent.cfg.seed + 10_000 + 7919 * len(rows))
        row = Row(agent.num_timesteps, kind, eval=m, train=dict(agent.last_stats))
        rows.append(row)
        dt = time.perf_counter() - t0
        timing.append((row.step, before + dt, (row.step - start_steps) / max(dt, 1e-9)))
        if writer is not None:
            for ns, values in (("eval", row.eval), ("train", row.train)):
                for k, v in values.items():
                    writer.add_scalar(f"{ns}/{k}" if kind == "periodic" else f"final/{k}", v, row.step)
            writer.flush()
        return row

    def record() -> None:
        write_rows(run_dir, rows)
        rundir.write_timing(run_dir, timing)

    if not rows:
        evaluate("periodic", meta["eval_episodes"])
        _checkpoint(agent, run_dir, rows, timing)
        record()
    periodic = sum(r.kind == "periodic" for r in rows)
    while agent.num_timesteps < steps:
        # learn rounds up to whole batches: this stops at the first batch boundary at or after
        # the target, and a batch that crosses several multiples is evaluated once
        agent.learn(_next_eval_step(agent.num_timesteps, interval, steps) - agent.num_timesteps)
        row = evaluate("periodic", meta["eval_episodes"])
        periodic += 1
        if periodic % meta.get("checkpoint_every", 1) == 0 or agent.num_timesteps >= steps:
            _checkpoint(agent, run_dir, rows, timing)
        record()
        if bar is not None:
            bar.update(agent.num_timesteps - bar.n)
            bar.set_postfix(ret=f"{row.eval['return_mean']:.3g}", J=f"{row.eval['j_lambda_sigma']:.3g}")
    if meta["final_eval_episodes"]:
        evaluate("final", meta["final_eval_episodes"])
    record()  # before final.json and model.pt, which mark a run complete
    rundir.write_final(run_dir, rows[-1], policy_table(agent))
    agent.save(run_dir / rundir.MODEL, extra=_history(rows, timing))
    if bar is not None:
        bar.close()
    if writer is not None:
        writer.close()
    agent.close()
    return run_dir


MAX_TABLE_STATES = 4096  # final.json keeps pi(a|s) of tasks with at most this many states


def policy_table(agent: Agent) -> list[list[float]] | None:
    """``pi(a|s)`` for every state, as nested lists, when observations and actions are both
    Discrete (and there are at most ``MAX_TABLE_STATES`` states); None otherwise."""
    obs = agent.obs_spec
    if not (obs.discrete and agent.act_spec.discrete) or obs.dim > MAX_TABLE_STATES:
        return None
    states = obs.start + np.arange(obs.dim)
    return agent.action_probabilities(states).tolist()


def _tensorboard(run_dir: Path, step: int):
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError as exc:
        raise ValueError("tensorboard logging needs the extra: pip install 'tops[tensorboard]'") from exc
    # purge_step drops events a killed run wrote after the checkpoint it resumes from
    return SummaryWriter(str(run_dir / "tensorboard"), purge_step=step or None)


def _progress(total: int, initial: int, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="step", dynamic_ncols=True)


def load_run(run_dir: str | os.PathLike, report=None) -> Agent:
    """The final model of a run directory, or, for an unfinished run, its newest checkpoint
    (``report``, default stderr, hears which)."""
    run_dir = Path(run_dir)
    if (run_dir / rundir.MODEL).exists():
        return agent_from_payload(read_model(run_dir / rundir.MODEL))
    found = latest_checkpoint(run_dir)
    if found is None:
        what = "a finished run that kept no weights" if rundir.is_finished(run_dir) else "no model.pt nor a checkpoint"
        raise ValueError(f"{run_dir} has {what}; nothing to evaluate")
    payload, path = found
    _say(report, f"note: {run_dir} is unfinished; using its newest checkpoint {path.name} "
                 f"(step {payload['state']['num_timesteps']})")
    return agent_from_payload(payload)
