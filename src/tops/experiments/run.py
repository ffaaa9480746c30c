"""One training run -> one run directory, the single source of truth of that run.

    RUN_DIR/config.json        resolved config, package version, git commit, exact command,
                               the versions of the numerical packages and the machine
    RUN_DIR/evaluations.csv    one row per evaluation (every metric + training-side figures)
    RUN_DIR/final.json         the final evaluation's metrics: written last but one, it marks a
                               finished run (with config.json and evaluations.csv, the run's
                               small result, fit to commit without the weights); on a task with
                               Discrete observations and actions also the final policy's table
                               ``pi(a|s)`` (``policy``), so exact tools can score it later
    RUN_DIR/checkpoints/       full-state checkpoints (the newest two), written atomically
    RUN_DIR/model.pt           the final model
    RUN_DIR/tensorboard/       TensorBoard events (optional, ``tensorboard=True``)
    RUN_DIR/.lock              held (``fcntl.flock``) by the one process training the run

A run killed at any moment resumes from its newest readable checkpoint (``resume``): the
evaluation rows are restored from the checkpoint itself, so none are lost or duplicated, and
evaluation envs are seeded by evaluation index, so a resumed run evaluates as an uninterrupted
one would. Environment episodes in progress at the checkpoint are restarted. The final row is
written before final.json and final.json before model.pt, so either marks a complete run.
"""

from __future__ import annotations

import csv
import io
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..agent import Agent, agent_from_payload, make
from ..objective import METRIC_NAMES
from ..persist import atomic_write, read_model, run_lock

TRAIN_FIELDS = ("y", "critic_loss", "kl", "entropy", "train_return_mean", "train_episodes")
HEADER = ["step", "kind", *METRIC_NAMES, *TRAIN_FIELDS, "steps_per_second"]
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


def _check_positive(**values: int) -> None:
    for name, v in values.items():
        minimum = 0 if name in ("steps", "final_eval_episodes") else 1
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
    _check_positive(steps=steps, eval_interval=eval_interval, eval_episodes=eval_episodes,
                    final_eval_episodes=final_eval_episodes, checkpoint_every=checkpoint_every)
    run_dir = Path(run_dir)
    _refuse_existing(run_dir)
    agent = make(algo, env, lam=lam, seed=seed, **settings)  # refuses bad settings before any file is made
    try:
        with run_lock(run_dir):
            return _train(agent, env, run_dir, dict(steps=steps, eval_interval=eval_interval,
                          eval_episodes=eval_episodes, final_eval_episodes=final_eval_episodes,
                          checkpoint_every=checkpoint_every, tensorboard=bool(tensorboard)),
                          command, progress, fingerprint)
    finally:
        agent.close()


def is_finished(run_dir: str | os.PathLike) -> bool:
    """Whether a run directory holds a finished run (its final.json, or an older run's model.pt)."""
    return (Path(run_dir) / "final.json").exists() or (Path(run_dir) / "model.pt").exists()


def _refuse_existing(run_dir: Path) -> None:
    if run_dir.exists() and not run_dir.is_dir():
        raise ValueError(f"{run_dir} is a file, not a run directory; give --out a directory")
    if (run_dir / "config.json").exists():
        raise ValueError(f"{run_dir} already holds a run; resume it with `tops train --resume {run_dir}`")


def _train(agent: Agent, env: Any, run_dir: Path, run_args: dict, command: list[str] | None,
           progress: bool, fingerprint: str | None = None) -> Path:
    """``train`` once the run directory's lock is held."""
    _refuse_existing(run_dir)  # again under the lock: another writer may have started meanwhile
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
    atomic_write(run_dir / "config.json", json.dumps(meta, indent=2))
    return _loop(agent, run_dir, meta, rows=[], progress=progress)


RESUMABLE_CHANGES = ("steps",)  # the only option a resume may change: a larger budget


def read_meta(run_dir: Path) -> dict:
    """``RUN_DIR/config.json``; ``ValueError`` naming the file if it is missing or damaged."""
    path = run_dir / "config.json"
    if not path.exists():
        raise ValueError(f"{run_dir} is not a run directory (no config.json)")
    try:
        meta = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path} is damaged ({exc}); the run cannot be resumed from it") from None
    if not isinstance(meta, dict) or not isinstance(meta.get("config"), dict) or "steps" not in meta:
        raise ValueError(f"{path} is not a tops run config (no 'config' or 'steps' key)")
    return meta


def resume(run_dir: str | os.PathLike, env: Any = None, progress: bool = True, steps: int | None = None,
           report=None) -> Path:
    """Continue a run from its newest readable checkpoint.

    ``env``: the env of a run whose env was a callable (runs on a Gymnasium id rebuild it from
    the config). ``steps``: a larger budget to continue to (a finished run continues from its
    final state). ``report`` (default: stderr) hears what resume decided."""
    run_dir = Path(run_dir)
    read_meta(run_dir)
    with run_lock(run_dir):
        return _resume(run_dir, env, progress, steps, report)


def _say(report, text: str) -> None:
    (report or (lambda t: print(t, file=sys.stderr)))(text)


def _resume(run_dir: Path, env: Any, progress: bool, steps: int | None = None, report=None) -> Path:
    """``resume`` once the run directory's lock is held."""
    meta = read_meta(run_dir)
    if env is None and not meta.get("env_is_id", not str(meta["env"]).startswith("<")):
        raise ValueError(
            f"{run_dir} was trained on an env-building callable ({meta['env']}), which a run directory "
            f"cannot rebuild; resume it from Python: tops.experiments.run.resume({str(run_dir)!r}, env=<the same callable>)"
        )
    env = env if env is not None else meta["env"]
    if steps is not None and steps != meta["steps"]:
        _extend(run_dir, meta, steps, report)
    if (run_dir / "model.pt").exists():
        _rebuild_rows(run_dir)
        return run_dir  # finished
    if is_finished(run_dir):
        return run_dir  # finished, its weights not kept (a committed result)
    found = latest_checkpoint(run_dir)
    if found is None:  # killed before the first checkpoint: start over with the same settings
        _say(report, f"warning: {run_dir} has no checkpoint yet; starting over from step 0 with its settings")
        cfg = dict(meta["config"])
        algo, lam, seed = cfg.pop("algo"), cfg.pop("lam"), cfg.pop("seed")
        from ..algorithms import REGISTRY

        settings = {k: v for k, v in cfg.items() if k in REGISTRY[algo].accepts}
        agent = make(algo, env, lam=None if REGISTRY[algo].fixed else lam,
                     seed=seed, gamma=cfg["gamma"], **settings)
        return _loop(agent, run_dir, meta, rows=[], progress=progress)
    payload, _ = found
    agent = agent_from_payload(payload, env)
    return _loop(agent, run_dir, meta, rows=list(payload["extra"]["rows"]), progress=progress)


def _extend(run_dir: Path, meta: dict, steps: int, report) -> None:
    """Raise the run's budget to ``steps``; a finished run is reopened at its last checkpoint
    (written at the end of training, so nothing is retrained)."""
    _check_positive(steps=steps)
    if steps < meta["steps"]:
        raise ValueError(f"--steps {steps} is below the run's budget of {meta['steps']} steps "
                         f"({run_dir / 'config.json'}); a resume can only continue to a larger budget")
    _say(report, f"continuing {run_dir} to {steps} steps (its budget was {meta['steps']})")
    meta["steps"] = steps
    atomic_write(run_dir / "config.json", json.dumps(meta, indent=2))
    for marker in ("final.json", "model.pt"):  # config.json now says the run is unfinished
        (run_dir / marker).unlink(missing_ok=True)


def check_unchanged(run_dir: str | os.PathLike, given: dict[str, Any]) -> None:
    """Refuse options that would change a run being resumed (its config.json decides them)."""
    meta = read_meta(Path(run_dir))
    stored = {**meta["config"], **{k: v for k, v in meta.items() if k != "config"}}
    changed = []
    for key, value in given.items():
        have = stored.get(key, "<not set>")
        if key in RESUMABLE_CHANGES or _same(value, have):
            continue
        changed.append(f"{key}={value!r} (the run has {have!r})")
    if changed:
        raise ValueError(f"--resume continues {run_dir} as {Path(run_dir) / 'config.json'} configures it; "
                         f"refused: {'; '.join(changed)}. Only a larger --steps may be given")


def _same(a: Any, b: Any) -> bool:
    norm = lambda x: json.loads(json.dumps(list(x) if isinstance(x, tuple) else x))  # noqa: E731
    try:
        return norm(a) == norm(b)
    except (TypeError, ValueError):
        return a == b


def _rebuild_rows(run_dir: Path) -> None:
    """A finished run's evaluations.csv, rewritten from the rows saved in model.pt when it lacks
    some (a crash between the two writes, or a deleted file)."""
    rows = read_model(run_dir / "model.pt")["extra"].get("rows", [])
    if len(read_rows(run_dir)) != len(rows):
        _write_rows(run_dir, rows)


def read_rows(run_dir: str | os.PathLike) -> list[dict]:
    """The rows of ``RUN_DIR/evaluations.csv`` as strings, by column (none if the file is missing)."""
    path = Path(run_dir) / "evaluations.csv"
    if not path.exists():
        return []
    with open(path) as f:
        return list(csv.DictReader(f))


def checkpoint_files(run_dir: Path) -> list[Path]:
    return sorted((run_dir / "checkpoints").glob("ckpt-*.pt"))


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
        raise ValueError(f"no readable checkpoint in {run_dir / 'checkpoints'}: " + "; ".join(errors))
    return None


def _write_rows(run_dir: Path, rows: list[dict]) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=HEADER, extrasaction="ignore")
    w.writeheader()
    w.writerows(rows)
    atomic_write(run_dir / "evaluations.csv", buf.getvalue())


def _checkpoint(agent: Agent, run_dir: Path, rows: list[dict]) -> None:
    path = run_dir / "checkpoints" / f"ckpt-{agent.num_timesteps:012d}.pt"
    agent.save(path, extra={"rows": rows})
    for old in checkpoint_files(run_dir)[:-KEEP_CHECKPOINTS]:
        old.unlink(missing_ok=True)


def _next_eval_step(step: int, interval: int, steps: int) -> int:
    """The step count to train to before the next periodic evaluation: the first multiple of
    ``interval`` after ``step``, or the end of training. Computed from the step count alone, so
    a resumed run evaluates where an uninterrupted one would."""
    return min((step // interval + 1) * interval, steps)


def _loop(agent: Agent, run_dir: Path, meta: dict, rows: list[dict], progress: bool) -> Path:
    steps, interval = meta["steps"], meta["eval_interval"]
    _write_rows(run_dir, rows)  # rows written after the checkpoint we resumed from are dropped
    bar = _progress(steps, agent.num_timesteps, progress)
    t0, start_steps = time.perf_counter(), agent.num_timesteps
    writer = _tensorboard(run_dir, agent.num_timesteps) if meta.get("tensorboard") else None

    def evaluate(kind: str, episodes: int) -> dict:
        # seeded by evaluation index: a resumed run evaluates exactly as an uninterrupted one
        m = agent.evaluate(episodes, seed=agent.cfg.seed + 10_000 + 7919 * len(rows))
        sps = (agent.num_timesteps - start_steps) / max(time.perf_counter() - t0, 1e-9)
        row = {"step": agent.num_timesteps, "kind": kind, **m, **agent.last_stats, "steps_per_second": sps}
        rows.append(row)
        if writer is not None:
            for k, v in row.items():
                if isinstance(v, (int, float)) and k != "step":
                    writer.add_scalar(f"{kind}/{k}", v, agent.num_timesteps)
            writer.flush()
        return row

    if not rows:
        evaluate("periodic", meta["eval_episodes"])
        _checkpoint(agent, run_dir, rows)
        _write_rows(run_dir, rows)
    periodic = sum(r["kind"] == "periodic" for r in rows)
    while agent.num_timesteps < steps:
        # learn rounds up to whole batches: this stops at the first batch boundary at or after
        # the target, and a batch that crosses several multiples is evaluated once
        agent.learn(_next_eval_step(agent.num_timesteps, interval, steps) - agent.num_timesteps)
        row = evaluate("periodic", meta["eval_episodes"])
        periodic += 1
        if periodic % meta.get("checkpoint_every", 1) == 0 or agent.num_timesteps >= steps:
            _checkpoint(agent, run_dir, rows)
        _write_rows(run_dir, rows)
        if bar is not None:
            bar.update(agent.num_timesteps - bar.n)
            bar.set_postfix(ret=f"{row['return_mean']:.3g}", J=f"{row['j_lambda_sigma']:.3g}")
    if meta["final_eval_episodes"]:
        evaluate("final", meta["final_eval_episodes"])
    _write_rows(run_dir, rows)  # before final.json and model.pt, which mark a run complete
    final = {"steps": agent.num_timesteps, "seconds": time.perf_counter() - t0, "metrics": rows[-1]}
    table = policy_table(agent)
    if table is not None:
        final["policy"] = table
    atomic_write(run_dir / "final.json", json.dumps(final, indent=2, default=float))
    agent.save(run_dir / "model.pt", extra={"rows": rows})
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


def load_run(run_dir: str | os.PathLike) -> Agent:
    """The final model of a run directory (or its newest checkpoint if unfinished)."""
    run_dir = Path(run_dir)
    if (run_dir / "model.pt").exists():
        return agent_from_payload(read_model(run_dir / "model.pt"))
    found = latest_checkpoint(run_dir)
    if found is None:
        raise ValueError(f"{run_dir} has neither model.pt nor a checkpoint")
    return agent_from_payload(found[0])
