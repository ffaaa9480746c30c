"""Hopper-v5 at equal budget: Stable-Baselines3 PPO (its defaults), tops `ppo` at SB3's settings,
tops `ppo` with its Box defaults, and one-change variants of those defaults.

    python scripts/hopper_defaults_check.py --seeds 5 --steps 200000 --workers 2 --out results/hopper-defaults

Every contender is evaluated by tops' evaluation loop alike (sampled actions, 20 episodes, eval
seed 123); one JSON line per run goes to OUT/runs.jsonl and finished runs are skipped on a re-run.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

VARIANTS = {  # one change each from the Box defaults (V/GAE critic since 2026-12-15)
    "defaults (critic=v)": {},
    "critic=q (the paper's critic; the Box default before)": {"critic": "q"},
    "critic=q, target_kl=None": {"critic": "q", "target_kl": None},
    "critic=q, net=mlp": {"critic": "q", "net": "mlp"},
    "net=mlp": {"net": "mlp"},
    "target_kl=None": {"target_kl": None},
}


def _evaluate_sb3(model, episodes: int = 20, seed: int = 123) -> float:
    import gymnasium as gym
    import numpy as np

    env = gym.make("Hopper-v5")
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
    return float(np.mean(returns))


def run(job: tuple[str, int, int]) -> dict:
    name, seed, steps = job
    from tops.threads import one_thread

    one_thread()
    t0 = time.time()
    if name == "sb3-ppo":
        from stable_baselines3 import PPO

        model = PPO("MlpPolicy", "Hopper-v5", seed=seed, device="cpu", verbose=0).learn(steps)
        ret = _evaluate_sb3(model)
    else:
        import tops
        from tops.experiments.bench import SB3_IDENTICAL

        settings = SB3_IDENTICAL if name == "tops ppo at SB3's settings" else VARIANTS[name]
        agent = tops.make("ppo", "Hopper-v5", seed=seed, **settings).learn(steps)
        ret = agent.evaluate(20, seed=123)["return_mean"]
    return {"contender": name, "seed": seed, "steps": steps, "return_mean": ret, "seconds": time.time() - t0}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--steps", type=int, default=200_000)
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    p.add_argument("--out", type=Path, default=Path("results/hopper-defaults"))
    p.add_argument("--only", nargs="*", help="contender names to run (default: all)")
    a = p.parse_args()
    names = a.only or ["sb3-ppo", "tops ppo at SB3's settings", *VARIANTS]
    a.out.mkdir(parents=True, exist_ok=True)
    log = a.out / "runs.jsonl"
    done = set()
    if log.exists():
        done = {(r["contender"], r["seed"], r["steps"]) for r in map(json.loads, log.read_text().splitlines())}
    jobs = [(n, s, a.steps) for n in names for s in range(a.seeds) if (n, s, a.steps) not in done]
    with ProcessPoolExecutor(a.workers) as pool, open(log, "a") as f:
        for r in pool.map(run, jobs):
            f.write(json.dumps(r) + "\n")
            f.flush()
            print(f"{r['contender']:>32s} seed {r['seed']}: {r['return_mean']:.0f} ({r['seconds']:.0f} s)", flush=True)


if __name__ == "__main__":
    main()
