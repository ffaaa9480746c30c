"""One training run -> one run directory, the single source of truth of that run.

The files and their formats belong to ``tops.runs.rundir``; this module trains into them:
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
import sys
import time
from pathlib import Path
from typing import Any

from ..agent import Agent, agent_from_payload, make
from ..config import with_predated
from ..persist import real_path, run_lock
from ..version import __version__
from . import rundir
from .checkpoints import (latest_checkpoint, read_final_model, rebuild_rows, saved_rows,
                          write_checkpoint, write_model)
from .exact_score import exact_point, frontier_record, policy_table
from .provenance import env_name, fingerprint as run_fingerprint, git_commit, software
from .rundir import Row, read_config, write_config, write_rows

RUN_DEFAULTS = dict(eval_interval=10_000, eval_episodes=20, final_eval_episodes=100, checkpoint_every=1,
                    tensorboard=False)


def check_run_options(**values: int) -> None:
    """Refuse run options that no run can have (``steps`` and ``final_eval_episodes`` may be 0)."""
    for name, v in values.items():
        minimum = rundir.RUN_OPTIONS.get(name, 1)
        if not isinstance(v, int) or isinstance(v, bool) or v < minimum:
            raise ValueError(f"{name} must be an integer >= {minimum}, got {v!r}")


def train(algo: str, env: Any, steps: int, run_dir: str | os.PathLike, *, seed: int = 0, **options: Any) -> Path:
    """Train ``algo`` on ``env`` for ``steps`` steps, evaluating every ``eval_interval`` steps and
    checkpointing every ``checkpoint_every`` evaluations.

    Training moves in whole batches, so the evaluation for ``k * eval_interval`` falls at the
    first batch boundary at or after it (never twice at one step); the last one at the end of
    training. The run directory is locked for the whole run: a second writer is refused
    (``tops.persist.RunBusy``). ``options``: ``train_seeds``' run options (``lam``,
    ``eval_interval``, ``eval_episodes``, ``final_eval_episodes``, ``checkpoint_every``,
    ``tensorboard``, ``progress``, ``command``, ``fingerprint``, stored in config.json: sweeps use
    it to recognise their runs) and any ``Config`` field."""
    return train_seeds(algo, env, steps, [seed], [run_dir], **options)[0]


def train_seeds(
    algo: str,
    env: Any,
    steps: int,
    seeds: list[int],
    run_dirs: list[str | os.PathLike],
    *,
    lam: float | None = None,
    eval_interval: int = RUN_DEFAULTS["eval_interval"],
    eval_episodes: int = RUN_DEFAULTS["eval_episodes"],
    final_eval_episodes: int = RUN_DEFAULTS["final_eval_episodes"],
    checkpoint_every: int = RUN_DEFAULTS["checkpoint_every"],
    tensorboard: bool = RUN_DEFAULTS["tensorboard"],
    progress: bool = True,
    command: list[str] | None = None,
    fingerprint: str | None = None,
    **settings: Any,
) -> list[Path]:
    """``train`` of one configuration on several seeds, ``run_dirs[k]`` for ``seeds[k]``, in one
    process and in lockstep (``tops.runs.lockstep``): each run directory is the one ``train`` writes
    for its seed, bit for bit, and each resumes on its own (``tops train --resume``). A run that
    fails stops; the others finish, and then the failures are raised together."""
    from contextlib import ExitStack

    run_args = dict(steps=steps, eval_interval=eval_interval, eval_episodes=eval_episodes,
                    final_eval_episodes=final_eval_episodes, checkpoint_every=checkpoint_every)
    check_run_options(**run_args)
    seeds, run_dirs = list(seeds), [Path(d) for d in run_dirs]
    if not seeds or len(seeds) != len(run_dirs):
        raise ValueError(f"one run directory per seed: {len(seeds)} seeds, {len(run_dirs)} directories")
    if len(set(seeds)) != len(seeds) or len({real_path(d) for d in run_dirs}) != len(run_dirs):
        raise ValueError(f"seeds and run directories must be distinct, got seeds {seeds}")
    if fingerprint is not None and len(seeds) > 1:
        raise ValueError("a fingerprint names one run; give it with one seed (each seed's run has its own)")
    for d in run_dirs:
        rundir.check_empty(d)
    agents = [make(algo, env, lam=lam, seed=s, **settings) for s in seeds]  # bad settings refused first
    given = {**settings, **({} if lam is None else {"lam": lam})}
    prints = [fingerprint or run_fingerprint(algo, env_name(env), s, steps, given, run_args) for s in seeds]
    with ExitStack() as stack:
        for a in agents:
            stack.callback(a.close)
        for d in run_dirs:
            stack.enter_context(run_lock(d))
        prepared = [prepare_new(a, env, d, {**run_args, "tensorboard": bool(tensorboard)}, command, fp)
                    for a, d, fp in zip(agents, run_dirs, prints)]
        done = loop_many(prepared, progress)
    return _all_or_raise(done)


def _all_or_raise(done: dict[Path, BaseException | None]) -> list[Path]:
    """The run directories, or the failures raised: one run's as it is, several listed."""
    errors = {d: e for d, e in done.items() if e is not None}
    if len(done) == 1 and errors:
        raise next(iter(errors.values()))
    if errors:
        listed = "; ".join(f"{d}: {e}" for d, e in errors.items())
        raise ValueError(f"{len(errors)} of {len(done)} runs failed (the others finished): {listed}")
    return list(done)


def prepare_new(agent: Agent, env: Any, run_dir: Path, run_args: dict, command: list[str] | None,
                fingerprint: str) -> "LiveRun":
    """A new run's config.json written and its loop made ready (the caller holds the lock), in an
    empty directory (``rundir.check_empty``); ``fingerprint`` names the run on every file it writes."""
    rundir.check_empty(run_dir)  # again under the lock: another writer may have started meanwhile
    rundir.clean_temp(run_dir)
    check_run_options(**{k: v for k, v in run_args.items() if k in rundir.RUN_OPTIONS})
    meta = {
        "tops_version": __version__,
        "git_commit": git_commit(),
        "software": software(),
        "command": command if command is not None else sys.argv,
        "env": env if isinstance(env, str) else repr(env),
        "env_is_id": isinstance(env, str),
        **run_args,
        "config": agent.spec.record(agent.cfg, agent.act_spec.discrete),
        "config_record": rundir.RECORD,
        "fingerprint": fingerprint,
    }
    write_config(run_dir, meta)
    return LiveRun(agent, run_dir, meta, rows=[], timing=[])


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


def resume_many(run_dirs: list[str | os.PathLike], env: Any = None, progress: bool = True,
                steps: int | None = None, report=None) -> list[Path]:
    """``resume`` of several runs in one process; those of one configuration that stand at the
    same step continue in lockstep (``tops.runs.lockstep``), each as it would alone."""
    from contextlib import ExitStack

    run_dirs = [Path(d) for d in run_dirs]
    for d in run_dirs:
        read_config(d)
    with ExitStack() as stack:
        for d in run_dirs:
            stack.enter_context(run_lock(d))
        prepared = [prepare_resume(d, env, steps, report) for d in run_dirs]
        for p in prepared:
            if isinstance(p, LiveRun):
                stack.callback(p.close)
        done = loop_many([p for p in prepared if isinstance(p, LiveRun)], progress)
    _all_or_raise(done)
    return [p if isinstance(p, Path) else p.run_dir for p in prepared]


def _say(report, text: str) -> None:
    (report or (lambda t: print(t, file=sys.stderr)))(text)


def resume_locked(run_dir: Path, env: Any = None, progress: bool = True, steps: int | None = None,
                  report=None) -> Path:
    """``resume``, by a caller that holds the run directory's lock."""
    prepared = prepare_resume(run_dir, env, steps, report)
    return prepared if isinstance(prepared, Path) else _all_or_raise(loop_many([prepared], progress))[0]


def prepare_resume(run_dir: Path, env: Any = None, steps: int | None = None, report=None) -> "LiveRun | Path":
    """A run's loop made ready to continue from its newest checkpoint (the caller holds the lock),
    or its directory when it is finished; temp files of killed writes are removed."""
    meta = read_config(run_dir)
    rundir.clean_temp(run_dir)
    if env is None and not meta.get("env_is_id", not str(meta["env"]).startswith("<")):
        raise ValueError(
            f"{run_dir} was trained on an env-building callable ({meta['env']}), which a run directory "
            f"cannot rebuild; resume it from Python: tops.runs.train.resume({str(run_dir)!r}, env=<the same callable>)"
        )
    env = env if env is not None else meta["env"]
    found = _UNREAD
    if steps is not None and steps != meta["steps"]:
        found = _check_extension(run_dir, meta, steps)  # everything it needs, before anything changes
        _extend(run_dir, meta, steps, report)
    if rundir.has_model(run_dir):
        rebuild_rows(run_dir)
        return run_dir  # finished
    if rundir.is_finished(run_dir):
        return run_dir  # finished, its weights not kept (a committed result)
    if found is _UNREAD:
        found = latest_checkpoint(run_dir)
    if found is None:  # killed before the first checkpoint: start over with the same settings
        _say(report, f"note: {run_dir} has no checkpoint yet; starting over from step 0 with its settings")
        algo, lam, seed, settings = recorded_settings(meta)
        return LiveRun(make(algo, env, lam=lam, seed=seed, **settings), run_dir, meta, rows=[], timing=[], env=env)
    payload, path = found
    agent = agent_from_payload(payload, env)
    if agent.resume_gaps:
        _record_inexact(run_dir, meta, agent.num_timesteps, agent.resume_gaps, report)
    extra = payload["extra"]
    rows = saved_rows(extra, run_dir)
    timing = [tuple(t) for t in extra.get("timing", [])]
    return LiveRun(agent, run_dir, meta, rows=rows, timing=timing, env=env)


def recorded_settings(meta: dict) -> tuple[str, float | None, int, dict[str, Any]]:
    """The algorithm, ``lam`` (None where the algorithm fixes it), seed and other settings that a
    run's config.json records, as ``make`` takes them; a setting added since the run was made
    reads as ``PREDATED`` says, so the agent is configured as the run was."""
    from ..algorithms import REGISTRY

    cfg = with_predated(meta["config"])
    algo = cfg["algo"]
    settings = {k: v for k, v in cfg.items() if k in REGISTRY[algo].accepts}
    return algo, None if REGISTRY[algo].fixed else cfg["lam"], cfg["seed"], {**settings, "gamma": cfg["gamma"]}


def _record_inexact(run_dir: Path, meta: dict, step: int, gaps: list[str], report) -> None:
    """A resume whose envs restart their episodes: said, and kept in config.json."""
    _say(report, f"warning: {run_dir} resumes at step {step} with its envs' episodes restarted, so it will not "
                 f"match an uninterrupted run exactly: {'; '.join(gaps[:3])}{' ...' if len(gaps) > 3 else ''}")
    meta.setdefault("inexact_resumes", []).append({"step": step, "not_saved": gaps})
    write_config(run_dir, meta)


_UNREAD = object()  # prepare_resume has not looked for a checkpoint yet


def _check_extension(run_dir: Path, meta: dict, steps: int):
    """Everything a continuation to ``steps`` needs, checked while nothing has changed: a larger
    budget, a directory it may write, and for a finished run a readable checkpoint of its own
    to continue from (which it returns; ``latest_checkpoint``'s answer)."""
    check_run_options(steps=steps)
    if steps < meta["steps"]:
        raise ValueError(f"--steps {steps} is below the run's budget of {meta['steps']} steps "
                         f"({run_dir / rundir.CONFIG}); a resume can only continue to a larger budget")
    if not os.access(run_dir, os.W_OK):
        raise ValueError(f"{run_dir} is not writable, so it cannot continue to {steps} steps; its files are unchanged")
    try:
        found = latest_checkpoint(run_dir)
    except ValueError as exc:
        if not rundir.is_finished(run_dir):
            raise
        raise ValueError(f"{run_dir} cannot continue to {steps} steps: {exc}. Its result is left as it is") from None
    if rundir.is_finished(run_dir) and found is None:
        raise ValueError(
            f"{run_dir} is a finished run of {meta['steps']} steps that kept no checkpoint (as a committed "
            f"result keeps only config.json, evaluations.csv and final.json), so it cannot continue to {steps} "
            f"steps; its result is left as it is. Train a new run with --steps {steps} in another directory")
    return found


def _extend(run_dir: Path, meta: dict, steps: int, report) -> None:
    """Raise the run's budget to ``steps`` (checked by ``_check_extension``); a finished run is
    reopened at its last checkpoint (written at the end of training, so nothing is retrained),
    its result under the old budget kept beside it."""
    _say(report, f"continuing {run_dir} to {steps} steps (its budget was {meta['steps']})")
    old = meta["steps"]
    meta["steps"] = steps
    rundir.keep_shorter_result(run_dir, old)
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


def budget_end(steps: int, batch: int) -> int:
    """The step count a run of ``steps`` training steps ends at: training moves in whole batches of
    ``batch`` transitions, so the last one may cross the budget (the progress bar's total)."""
    return -(-steps // batch) * batch


def _next_eval_step(step: int, interval: int, steps: int) -> int:
    """The step count to train to before the next periodic evaluation: the first multiple of
    ``interval`` after ``step``, or the end of training. Computed from the step count alone, so
    a resumed run evaluates where an uninterrupted one would."""
    return min((step // interval + 1) * interval, steps)


class LiveRun:
    """One run directory in a training loop: its agent, config, rows and timings, and the
    writes of each evaluation, checkpoint and the end."""

    def __init__(self, agent: Agent, run_dir: Path, meta: dict, rows: list[Row], timing: list, env: Any = None):
        self.agent, self.run_dir, self.meta, self.rows, self.timing = agent, run_dir, meta, rows, timing
        self.env = env if env is not None else agent.env
        self.before = timing[-1][1] if timing else 0.0  # seconds of the sessions before this one
        self.start_steps = agent.num_timesteps
        self.periodic = sum(r.kind == "periodic" for r in rows)
        self.writer = None
        self.finished = False

    def open(self) -> None:
        """Write the rows and timings as they stand (dropping rows after the checkpoint resumed from)
        and open the TensorBoard writer where asked."""
        write_rows(self.run_dir, self.rows)  # rows written after the checkpoint we resumed from are dropped
        rundir.write_timing(self.run_dir, self.timing)
        if self.meta.get("tensorboard"):
            self.writer = _tensorboard(self.run_dir, self.agent.num_timesteps)

    @property
    def done(self) -> bool:
        return self.agent.num_timesteps >= self.meta["steps"]

    def group_key(self) -> str:
        """Runs of one key can share a lockstep loop: one configuration but the seed, one step."""
        import json

        cfg = {k: v for k, v in self.agent.cfg.to_dict().items() if k != "seed"}
        opts = {k: self.meta.get(k) for k in ("steps", "eval_interval", "eval_episodes", "final_eval_episodes")}
        return json.dumps([cfg, opts, self.agent.num_timesteps, self.agent.iterations], sort_keys=True, default=str)

    def eval_seed(self) -> int:
        """The seed of the next evaluation, from its index."""
        # seeded by evaluation index: a resumed run evaluates exactly as an uninterrupted one
        return self.agent.stream_seed("eval-rounds", len(self.rows))

    def add(self, kind: str, metrics: dict, elapsed: float) -> Row:
        """Record an evaluation's ``metrics`` and the last training statistics as a row, with its timing
        (and TensorBoard scalars); returns the row."""
        row = Row(self.agent.num_timesteps, kind, eval=metrics, train=dict(self.agent.last_stats))
        self.rows.append(row)
        self.timing.append((row.step, self.before + elapsed, (row.step - self.start_steps) / max(elapsed, 1e-9)))
        if self.writer is not None:
            for ns, values in (("eval", row.eval), ("train", row.train)):
                for k, v in values.items():
                    self.writer.add_scalar(f"{ns}/{k}" if kind == "periodic" else f"final/{k}", v, row.step)
            self.writer.flush()
        if kind == "periodic":
            self.periodic += 1
        return row

    def checkpoint_due(self) -> bool:
        """Whether to checkpoint now: every ``checkpoint_every`` periodic evaluations, and at the end."""
        return self.periodic % self.meta.get("checkpoint_every", 1) == 0 or self.done

    def checkpoint(self) -> None:
        """Write a checkpoint of the agent with the rows and timings so far."""
        write_checkpoint(self.agent, self.run_dir, self.rows, self.timing, self.meta.get("fingerprint"))

    def record(self) -> None:
        """Write the rows and timings so far."""
        write_rows(self.run_dir, self.rows)
        rundir.write_timing(self.run_dir, self.timing)

    def finish(self) -> None:
        """Write the final files (rows, final.json, model.pt), which mark the run complete; close it."""
        self.record()  # before final.json and model.pt, which mark a run complete
        fp = self.meta.get("fingerprint")
        # the final evaluation's envs again at every lam of a conditioned run's frontier
        frontier = frontier_record(self.agent, self.meta["final_eval_episodes"],
                                   self.agent.stream_seed("eval-rounds", len(self.rows) - 1))
        rundir.write_final(self.run_dir, self.rows[-1], policy_table(self.agent), exact_point(self.agent), fp, frontier)
        write_model(self.agent, self.run_dir, self.rows, self.timing, fp)
        self.close()

    def close(self) -> None:
        """Close the TensorBoard writer and the agent's envs."""
        if self.writer is not None:
            self.writer.close()
            self.writer = None
        self.agent.close()


def loop_many(runs: list[LiveRun], progress: bool = False) -> dict[Path, BaseException | None]:
    """Train runs to their budgets, the runs of one configuration (seeds apart) that stand at
    the same step in lockstep (``tops.runs.lockstep``), each writing its own directory exactly as
    it would alone. A run that fails (a diverged update, a bad reward of its env) stops with its
    checkpoints as they were; the runs it shared a loop with restart from their newest
    checkpoint (so their numbers stay those of an uninterrupted run) and go on. Returns each
    run's directory with its failure, or None."""
    from . import lockstep

    failed: dict[Path, BaseException | None] = {r.run_dir: None for r in runs}
    live = list(runs)
    for r in live:
        r.open()
    bar = _progress(sum(budget_end(r.meta["steps"], r.agent.cfg.n_envs * r.agent.cfg.n_steps) for r in live),
                    sum(r.agent.num_timesteps for r in live), progress)
    t0 = time.perf_counter()

    def evaluate(group: list[LiveRun], kind: str) -> None:
        episodes = group[0].meta["eval_episodes" if kind == "periodic" else "final_eval_episodes"]
        metrics = lockstep.evaluate([r.agent for r in group], episodes, seeds=[r.eval_seed() for r in group])
        for r, m in zip(group, metrics):
            r.add(kind, m, time.perf_counter() - t0)

    def fail(group: list[LiveRun], exc: lockstep.LockstepError | BaseException) -> list[LiveRun]:
        """The culprit out, its partners reloaded from their checkpoints; returns the new live list."""
        culprit = group[exc.index] if isinstance(exc, lockstep.LockstepError) else None
        cause = exc.__cause__ if isinstance(exc, lockstep.LockstepError) and exc.__cause__ is not None else exc
        keep = []
        for r in live:
            if r is culprit or (culprit is None and r in group):
                failed[r.run_dir] = cause
                r.close()
            elif r in group:
                r.close()
                reloaded = prepare_resume(r.run_dir, r.env)
                if isinstance(reloaded, LiveRun):
                    reloaded.open()
                    keep.append(reloaded)
            else:
                keep.append(r)
        return keep

    def step(group: list[LiveRun]) -> None:
        """The next stage of a group: its first evaluation, training to its next evaluation, or
        its final evaluation and files."""
        if not group[0].rows:
            evaluate(group, "periodic")
            for r in group:
                r.checkpoint()
                r.record()
        elif not group[0].done:
            a0, meta = group[0].agent, group[0].meta
            # learn rounds up to whole batches: this stops at the first batch boundary at or after
            # the target, and a batch that crosses several multiples is evaluated once
            target = _next_eval_step(a0.num_timesteps, meta["eval_interval"], meta["steps"])
            lockstep.learn([r.agent for r in group], target - a0.num_timesteps)
            evaluate(group, "periodic")
            for r in group:
                if r.checkpoint_due():
                    r.checkpoint()
                r.record()
        else:
            if group[0].meta["final_eval_episodes"]:
                evaluate(group, "final")
            for r in group:
                r.finished = True
                try:
                    r.finish()
                except ValueError as exc:  # its own files only (a model that cannot be saved)
                    failed[r.run_dir] = exc

    while live:
        low = min(r.agent.num_timesteps for r in live)
        key = next(r.group_key() for r in live if r.agent.num_timesteps == low)
        group = [r for r in live if r.group_key() == key]
        try:
            step(group)
        except (ValueError, lockstep.LockstepError) as exc:
            live = fail(group, exc)
            continue
        live = [r for r in live if not r.finished]
        if bar is not None:
            bar.update(sum(r.agent.num_timesteps for r in runs) - bar.n)
            row = group[0].rows[-1]
            bar.set_postfix(ret=f"{row.eval['return_mean']:.3g}", J=f"{row.eval['j_lambda_sigma']:.3g}")
    if bar is not None:
        bar.close()
    return failed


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
    if rundir.has_model(run_dir):
        return agent_from_payload(read_final_model(run_dir))
    found = latest_checkpoint(run_dir)
    if found is None:
        what = "a finished run that kept no weights" if rundir.is_finished(run_dir) else "no model.pt nor a checkpoint"
        raise ValueError(f"{run_dir} has {what}; nothing to evaluate")
    payload, path = found
    _say(report, f"note: {run_dir} is unfinished; using its newest checkpoint {path.name} "
                 f"(step {payload['state']['num_timesteps']})")
    return agent_from_payload(payload)
