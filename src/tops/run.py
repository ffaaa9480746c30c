"""One training run -> one run directory (resolved config, evaluation rows, final model)."""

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

from . import __version__
from .agent import Agent, make
from .objective import METRIC_NAMES

TRAIN_FIELDS = ("y", "critic_loss", "kl", "entropy")


def git_commit() -> str | None:
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent, capture_output=True, text=True, timeout=5
        )
        return out.stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None


def atomic_write_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def default_run_dir(algo: str, env: str, lam: float, seed: int) -> Path:
    safe_env = env.replace("/", "_")
    return Path("runs") / f"{algo}_{safe_env}_lam{lam:g}_s{seed}_{time.strftime('%Y%m%d-%H%M%S')}"


def train(
    algo: str,
    env: Any,
    steps: int,
    run_dir: str | os.PathLike,
    *,
    lam: float | None = None,
    seed: int = 0,
    eval_interval: int = 10_000,
    eval_episodes: int = 20,
    final_eval_episodes: int = 100,
    progress: bool = True,
    command: list[str] | None = None,
    **settings: Any,
) -> Path:
    """Train ``algo`` on ``env`` for ``steps`` steps, evaluating every ``eval_interval`` steps."""
    for name, v in (("steps", steps), ("eval_interval", eval_interval), ("eval_episodes", eval_episodes),
                    ("final_eval_episodes", final_eval_episodes)):
        if not isinstance(v, int) or v < (0 if name in ("steps", "final_eval_episodes") else 1):
            raise ValueError(f"{name} must be a positive integer, got {v!r}")
    agent = make(algo, env, lam=lam, seed=seed, **settings)
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    meta = {
        "tops_version": __version__,
        "git_commit": git_commit(),
        "command": command if command is not None else sys.argv,
        "env": env if isinstance(env, str) else repr(env),
        "steps": steps,
        "eval_interval": eval_interval,
        "eval_episodes": eval_episodes,
        "final_eval_episodes": final_eval_episodes,
        "config": agent.cfg.to_dict(),
    }
    atomic_write_text(run_dir / "config.json", json.dumps(meta, indent=2))
    header = ["step", "kind", *METRIC_NAMES, *TRAIN_FIELDS, "steps_per_second"]
    rows: list[dict] = []
    bar = _progress(steps, progress)
    t0, done_at = time.perf_counter(), 0

    def write_rows() -> None:
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=header, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
        atomic_write_text(run_dir / "evaluations.csv", buf.getvalue())

    def evaluate(kind: str, episodes: int) -> dict:
        m = agent.evaluate(episodes)
        sps = agent.num_timesteps / max(time.perf_counter() - t0, 1e-9)
        row = {"step": agent.num_timesteps, "kind": kind, **m, **agent.last_stats, "steps_per_second": sps}
        rows.append(row)
        write_rows()
        return row

    evaluate("periodic", eval_episodes)
    while agent.num_timesteps < steps:
        chunk = min(eval_interval, steps - agent.num_timesteps)
        agent.learn(chunk)
        row = evaluate("periodic", eval_episodes)
        if bar is not None:
            bar.update(agent.num_timesteps - done_at)
            bar.set_postfix(ret=f"{row['return_mean']:.3g}", J=f"{row['j_lambda']:.3g}")
        done_at = agent.num_timesteps
    if final_eval_episodes:
        evaluate("final", final_eval_episodes)
    agent.save(run_dir / "model.pt")
    if bar is not None:
        bar.close()
    agent.close()
    return run_dir


def _progress(total: int, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="step", dynamic_ncols=True)


def load_run(run_dir: str | os.PathLike) -> Agent:
    """The final model of a run directory."""
    from .agent import load

    return load(Path(run_dir) / "model.pt")
