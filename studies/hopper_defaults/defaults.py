"""Hopper-v5 at equal budget: Stable-Baselines3 PPO (its defaults), tops ``ppo`` at SB3's
settings, tops ``ppo`` with its Box defaults, and one-change variants of those defaults.

Every contender is evaluated alike (sampled actions, 20 episodes, reset seeds ``123 + k``); one
JSON line per run goes to ``runs.jsonl`` (``run_contender``), and ``table`` tabulates the file
per seed with each contender's mean and median.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np

ENV, EPISODES, EVAL_SEED = "Hopper-v5", 20, 123
SB3, SB3_SETTINGS = "sb3-ppo", "tops ppo at SB3's settings"
VARIANTS = {  # one change each from the Box defaults (V/GAE critic since 2026-12-15)
    "defaults (critic=v)": {},
    "critic=q (the paper's critic; the Box default before)": {"critic": "q"},
    "critic=q, target_kl=None": {"critic": "q", "target_kl": None},
    "critic=q, net=mlp": {"critic": "q", "net": "mlp"},
    "net=mlp": {"net": "mlp"},
    "target_kl=None": {"target_kl": None},
}
CONTENDERS = (SB3, SB3_SETTINGS, *VARIANTS)
ROWS = {  # the table's row for each contender, in this order
    SB3: "SB3 PPO, its defaults",
    SB3_SETTINGS: "tops `ppo` at SB3's settings (`tops.bench.measure.SB3_IDENTICAL`: 64x64 tanh MLPs, V/GAE critic, "
                  "no `target_kl`, no observation normalisation)",
    "defaults (critic=v)": "**tops `ppo`, Box defaults** (width-256 two-layer ReLU network of Eq. 4-5, V/GAE "
                           "critic, `target_kl = 0.01`)",
    "critic=q (the paper's critic; the Box default before)": "defaults with `critic=\"q\"` (the paper's critic)",
    "critic=q, target_kl=None": "defaults with `critic=\"q\"`, `target_kl=None`",
    "target_kl=None": "defaults with `target_kl=None`",
    "critic=q, net=mlp": "defaults with `critic=\"q\"`, `net=\"mlp\"`",
    "net=mlp": "defaults with `net=\"mlp\"`",
}


def evaluate_sb3(model, episodes: int = EPISODES, seed: int = EVAL_SEED) -> float:
    """The mean return of an SB3 model's sampled actions over ``episodes`` episodes."""
    import gymnasium as gym

    env = gym.make(ENV)
    returns = []
    for ep in range(episodes):
        obs, _ = env.reset(seed=seed + ep)
        done, total = False, 0.0
        while not done:
            action, _ = model.predict(obs, deterministic=False)
            obs, r, term, trunc, _ = env.step(action)
            total += r
            done = term or trunc
        returns.append(total)
    env.close()
    return float(np.mean(returns))


def run_contender(job: tuple[str, int, int]) -> dict:
    """``(contender, seed, steps)`` trained and evaluated: the line ``runs.jsonl`` keeps."""
    name, seed, steps = job
    if name not in CONTENDERS:
        raise ValueError(f"unknown contender {name!r}; contenders: {', '.join(CONTENDERS)}")
    from tops.threads import one_thread

    one_thread()
    t0 = time.time()
    if name == SB3:
        from stable_baselines3 import PPO

        model = PPO("MlpPolicy", ENV, seed=seed, device="cpu", verbose=0).learn(steps)
        ret = evaluate_sb3(model)
    else:
        from tops import make
        from tops.bench.measure import SB3_IDENTICAL

        settings = SB3_IDENTICAL if name == SB3_SETTINGS else VARIANTS[name]
        agent = make("ppo", ENV, seed=seed, **settings).learn(steps)
        ret = agent.evaluate(EPISODES, seed=EVAL_SEED)["return_mean"]
        agent.close()
    return {"contender": name, "seed": seed, "steps": steps, "return_mean": ret, "seconds": time.time() - t0}


def read_runs(path: str | os.PathLike) -> list[dict]:
    """The lines of a ``runs.jsonl`` (none if it does not exist)."""
    path = Path(path)
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()] if path.exists() else []


def table(path: str | os.PathLike, seeds: int = 5, steps: int = 200_000) -> str:
    """Per contender, the return of each seed, and the mean and median where all ``seeds`` ran."""
    by = {(r["contender"], r["seed"]): r["return_mean"] for r in read_runs(path) if r["steps"] == steps}
    head = " | ".join(["seed 0", *map(str, range(1, seeds))])
    lines = [f"| contender | {head} | mean | median |", "|---|" + "---|" * (seeds + 2)]
    for name, row in ROWS.items():
        vals = [by.get((name, s)) for s in range(seeds)]
        if all(v is None for v in vals):
            continue
        cells = ["" if v is None else f"{v:.0f}" for v in vals]
        full = all(v is not None for v in vals)
        mean = f"{np.mean(vals):.0f}" if full else ""
        if full and name == "defaults (critic=v)":
            mean = f"**{mean}**"
        line = " | ".join([row, *cells, mean, f"{np.median(vals):.0f}" if full else ""])
        lines.append(f"| {line} |".replace("|  |", "| |").replace("|  |", "| |"))
    return "\n".join(lines)
