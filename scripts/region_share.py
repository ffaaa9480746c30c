"""How often each final policy of a noisy-region frontier sweep is inside the noisy region.

    python scripts/region_share.py results/risk/cheetah [MORE_SWEEP_DIRS] [--episodes 10] > docs/risk/cheetah/region.md

The per-step reward's mean and variance do not say how much time a policy spends in the region
on HalfCheetah (the region adds no mean there). This plays each run's saved policy (``model.pt``;
runs whose weights were not kept are left out and counted) for whole episodes, as the evaluation
does (its own config's ``eval_deterministic``, fresh seeds), and reads ``info["in_region"]`` and
``info["x_velocity"]`` at every step. Per contender and lam, over the seeds with weights: the
share of steps in the region, the mean forward speed and its spread from step to step, and the
evaluation return.
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path

import gymnasium as gym
import numpy as np

import tops
from tops.experiments.plot import groups


def play(run_dir: Path, episodes: int) -> tuple[float, float, float, float]:
    meta = json.loads((run_dir / "config.json").read_text())
    agent = tops.load(run_dir / "model.pt", env=meta["env"])
    det = bool(meta["config"]["eval_deterministic"])
    env = gym.make(meta["env"], **meta["config"]["env_kwargs"])
    inside, speed, returns = [], [], []
    for ep in range(episodes):
        obs, _ = env.reset(seed=20_000 + ep)
        done, ret = False, 0.0
        while not done:
            obs, r, term, trunc, info = env.step(agent.act(obs, deterministic=det))
            inside.append(bool(info["in_region"]))
            speed.append(float(info["x_velocity"]))
            ret += float(r)
            done = term or trunc
        returns.append(ret)
    env.close()
    agent.close()
    return float(np.mean(inside)), float(np.mean(speed)), float(np.std(speed)), float(np.mean(returns))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sweep_dirs", nargs="+", help="sweep directories (e.g. a sweep and a re-run that kept weights)")
    ap.add_argument("--episodes", type=int, default=10)
    args = ap.parse_args()
    cells: dict[tuple, list[tuple[float, float, float, float]]] = defaultdict(list)
    missing = 0
    for (env, label), runs in groups(args.sweep_dirs).items():
        for r in runs:
            d = r.dir
            if r.result().excluded is not None:
                continue  # not a complete run
            if not (d / "model.pt").exists():
                missing += 1
                continue
            lam = json.loads((d / "config.json").read_text())["config"]["lam"]
            cells[(env, label.split(" (")[0], lam)].append(play(d, args.episodes))
    print("| env | contender | lam | seeds | share of steps in the region | mean speed (m/s) | speed std within a run | return |")
    print("|---|---|---|---|---|---|---|---|")
    for (env, label, lam), vals in sorted(cells.items()):
        share, speed, spread, ret = (np.array(v) for v in zip(*vals))
        print(f"| {env} | {label} | {lam:g} | {len(vals)} | {share.mean():.3f} (min {share.min():.3f}, "
              f"max {share.max():.3f}) | {speed.mean():.2f} | {spread.mean():.2f} | {ret.mean():.0f} |")
    print(f"\n{args.episodes} episodes per run; {missing} finished runs without saved weights left out.")


if __name__ == "__main__":
    main()
