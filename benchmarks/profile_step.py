"""Where the time of one training step goes: env, sampler overhead (inference and bookkeeping),
update and evaluation, in microseconds per training environment step.

    python benchmarks/profile_step.py --env Hopper-v5 --steps 20480

Evaluation is charged at the protocol of the paper's experiments (``--eval-episodes`` episodes
every ``--eval-interval`` training steps), measured on the agent being trained. The script only
wraps public entry points (the env's ``step``/``reset``, ``Sampler.collect``, the algorithm's
``update`` and ``Agent.evaluate``), so it runs unchanged on older versions of tops for a
before/after comparison.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym

import torch
from threadpoolctl import threadpool_limits

import tops
from tops.experiments.bench import SB3_IDENTICAL

CLOCK = {"env": 0.0}


class Timed(gym.Wrapper):
    """Accumulates the time spent inside the wrapped env into ``CLOCK['env']``."""

    def step(self, action):
        t0 = time.perf_counter()
        out = self.env.step(action)
        CLOCK["env"] += time.perf_counter() - t0
        return out

    def reset(self, **kw):
        t0 = time.perf_counter()
        out = self.env.reset(**kw)
        CLOCK["env"] += time.perf_counter() - t0
        return out


def profile(name: str, env_id: str, steps: int, eval_interval: int, eval_episodes: int) -> dict:
    settings = SB3_IDENTICAL if name == "tops-ppo-sb3" else {}
    algo = "tops-ppo" if name == "tops-ppo-sb3" else name
    agent = tops.make(algo, lambda: Timed(gym.make(env_id)), lam=1.0, seed=0, **settings)
    agent.learn(agent.cfg.n_steps * agent.cfg.n_envs)  # warm-up
    t = {"collect": 0.0, "env_train": 0.0, "update": 0.0, "eval": 0.0, "env_eval": 0.0}
    n = 0
    while n < steps:
        CLOCK["env"] = 0.0
        t0 = time.perf_counter()
        batch = agent.sampler.collect(agent.policy, agent.cfg.n_steps, agent.gen)
        t1 = time.perf_counter()
        agent.algorithm.update(batch)
        t2 = time.perf_counter()
        t["collect"] += t1 - t0
        t["env_train"] += CLOCK["env"]
        t["update"] += t2 - t1
        n += len(batch)
    # evaluation: eval_episodes episodes per eval_interval training steps
    CLOCK["env"] = 0.0
    t0 = time.perf_counter()
    agent.evaluate(eval_episodes)
    per_eval = time.perf_counter() - t0
    t["eval"] = per_eval * n / eval_interval
    t["env_eval"] = CLOCK["env"] * n / eval_interval
    us = {k: 1e6 * v / n for k, v in t.items()}
    return {
        "env (training)": us["env_train"],
        "sampler overhead (inference, buffers)": us["collect"] - us["env_train"],
        "update": us["update"],
        "evaluation: env": us["env_eval"],
        "evaluation: overhead": us["eval"] - us["env_eval"],
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", default="Hopper-v5")
    p.add_argument("--steps", type=int, default=20_480)
    p.add_argument("--algos", nargs="+", default=["tops-ppo-sb3", "tops-ppo", "tops-npg"])
    p.add_argument("--eval-interval", type=int, default=10_000)
    p.add_argument("--eval-episodes", type=int, default=20)
    a = p.parse_args()
    torch.set_num_threads(1)  # as tops.threads.one_thread, which older versions lack
    threadpool_limits(1)
    rows = {name: profile(name, a.env, a.steps, a.eval_interval, a.eval_episodes) for name in a.algos}
    keys = list(next(iter(rows.values())))
    print(f"{a.env}: microseconds per training step ({tops.__version__})")
    print(f"| {'':40s} | " + " | ".join(f"{n:>12s}" for n in rows) + " |")
    print(f"|{'-' * 42}|" + "|".join("-" * 14 for _ in rows) + "|")
    for k in keys:
        print(f"| {k:40s} | " + " | ".join(f"{r[k]:12.0f}" for r in rows.values()) + " |")
    print(f"| {'total':40s} | " + " | ".join(f"{sum(r.values()):12.0f}" for r in rows.values()) + " |")


if __name__ == "__main__":
    main()
