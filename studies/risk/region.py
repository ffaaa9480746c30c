"""How much time the final policies of a noisy-region sweep spend inside the region.

On the noisy-region tasks (``tops.tasks.noisy_mujoco``) a step that ends in the region pays extra
noise, and on HalfCheetah no extra mean, so the per-step reward's mean and variance do not say how
often a policy is there. ``play`` runs a finished run's saved policy (``model.pt``) for whole
episodes, as the evaluation does (the run's own ``eval_deterministic``, seeds of its own), and reads
``info["in_region"]`` and ``info["x_velocity"]`` at every step; ``region_table`` does so for every
complete run of one or more sweeps and tabulates, per contender and ``lam``, the share of steps in
the region, the forward speed and its spread within a run, and the return.
"""

from __future__ import annotations

import os
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

import numpy as np

from tops.runs import rundir

PLAY_SEED = 20_000
"""The first episode's reset seed: episode ``k`` starts from ``PLAY_SEED + k``, the same for every run."""


@dataclass(frozen=True)
class Play:
    """One policy's episodes: the share of steps in the region, the mean forward speed and its
    standard deviation over steps, the mean return, and the steps and episodes played."""

    share: float
    speed: float
    speed_std: float
    return_mean: float
    steps: int
    episodes: int


def play(run_dir: str | os.PathLike, episodes: int) -> Play:
    """``episodes`` whole episodes of the run's saved policy on its own env."""
    import gymnasium as gym

    from tops import load

    if not isinstance(episodes, int) or isinstance(episodes, bool) or episodes < 1:
        raise ValueError(f"episodes must be a positive integer, got {episodes!r}")
    run_dir = Path(run_dir)
    if not rundir.has_model(run_dir):
        raise ValueError(f"{run_dir} kept no weights ({rundir.MODEL}): its policy cannot be played")
    meta = rundir.read_config(run_dir)
    agent = load(rundir.model_path(run_dir), env=meta["env"])
    det = bool(meta["config"]["eval_deterministic"])
    env = gym.make(meta["env"], **meta["config"]["env_kwargs"])
    inside, speed, returns = [], [], []
    try:
        for ep in range(episodes):
            obs, _ = env.reset(seed=PLAY_SEED + ep)
            done, ret = False, 0.0
            while not done:
                obs, r, term, trunc, info = env.step(agent.act(obs, deterministic=det))
                if "in_region" not in info:
                    raise ValueError(f"{meta['env']} reports no info['in_region']: it is not a noisy-region task")
                inside.append(bool(info["in_region"]))
                speed.append(float(info.get("x_velocity", np.nan)))
                ret += float(r)
                done = term or trunc
            returns.append(ret)
    finally:
        env.close()
        agent.close()
    return Play(float(np.mean(inside)), float(np.mean(speed)), float(np.std(speed)), float(np.mean(returns)),
                len(inside), episodes)


def region_table(sweep_dirs: str | os.PathLike | Iterable[str | os.PathLike], episodes: int = 10) -> str:
    """The table of every complete run with saved weights, per env, contender and ``lam``, as
    markdown, with a line saying how many complete runs kept no weights."""
    from tops.analysis.plot import groups

    cells: dict[tuple, list[Play]] = defaultdict(list)
    missing = 0
    for (env, label), runs in groups(sweep_dirs).items():
        for r in runs:
            if r.result().excluded is not None:
                continue
            if not rundir.has_model(r.dir):
                missing += 1
                continue
            lam = rundir.read_config(r.dir)["config"]["lam"]
            cells[(env, label.split(" (")[0], lam)].append(play(r.dir, episodes))
    lines = ["| env | contender | lam | seeds | share of steps in the region | mean speed (m/s) | "
             "speed std within a run | return |", "|---|---|---|---|---|---|---|---|"]
    for (env, label, lam), plays in sorted(cells.items()):
        share = np.array([p.share for p in plays])
        lines.append(f"| {env} | {label} | {lam:g} | {len(plays)} | {share.mean():.3f} (min {share.min():.3f}, "
                     f"max {share.max():.3f}) | {np.mean([p.speed for p in plays]):.2f} | "
                     f"{np.mean([p.speed_std for p in plays]):.2f} | {np.mean([p.return_mean for p in plays]):.0f} |")
    lines.append(f"\n{episodes} episodes per run; {missing} finished runs without saved weights left out.")
    return "\n".join(lines)
