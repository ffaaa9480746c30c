"""Where the time of one training step goes: env, sampler overhead (inference and bookkeeping),
update and evaluation, in microseconds per training environment step.

    python benchmarks/profile_step.py --env Hopper-v5 --steps 20480
    python benchmarks/profile_step.py --env Hopper-v5 --steps 20480 --seeds 10 --algos varac-ppo

Evaluation is charged at the protocol of the paper's experiments (``--eval-episodes`` episodes
every ``--eval-interval`` training steps), measured on the agent being trained. With ``--seeds K``
the K seeds train in lockstep (``tops.runs.lockstep``, ``tops train --seeds``) and the figures are per
training step of any seed (all seeds' steps counted). The last column, the total over the env's
own time in the same run, is the overhead measured against the env's steps as this run took them
(not the random-action rate of ``tops bench``, whose episodes on a falling robot are shorter).

The single-seed path only wraps public entry points (the env's ``step``/``reset``,
``Sampler.collect``, the algorithm's ``update`` and ``Agent.evaluate``), so it runs unchanged on
older versions of tops for a before/after comparison.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym

import torch
from threadpoolctl import threadpool_limits

import tops
from tops.bench.measure import SB3_IDENTICAL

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


def _variant(name: str) -> tuple[str, dict]:
    """An algorithm and its settings: ``tops-ppo-sb3`` (SB3's PPO settings), ``ALGO-q`` / ``ALGO-v``
    (a critic), or an algorithm name."""
    if name == "tops-ppo-sb3":
        return "tops-ppo", dict(SB3_IDENTICAL)
    for critic in ("q", "v"):
        if name.endswith(f"-{critic}") and name[:-2] in tops.ALGORITHMS:
            return name[:-2], {"critic": critic}
    return name, {}


def profile(name: str, env_id: str, steps: int, eval_interval: int, eval_episodes: int, seeds: int = 1) -> dict:
    algo, settings = _variant(name)
    agents = [tops.make(algo, lambda: Timed(gym.make(env_id)), lam=1.0, seed=s, **settings) for s in range(seeds)]
    agent = agents[0]
    warm = agent.cfg.n_steps * agent.cfg.n_envs
    if seeds == 1:
        agent.learn(warm)
    else:
        from tops.runs import lockstep

        lockstep.learn(agents, warm)
    t = {"collect": 0.0, "env_train": 0.0, "update": 0.0, "eval": 0.0, "env_eval": 0.0}
    n = 0
    while n < steps * seeds:
        CLOCK["env"] = 0.0
        t0 = time.perf_counter()
        if seeds == 1:
            batches = [agent.sampler.collect(agent.policy, agent.cfg.n_steps, agent.gen)]
        else:
            from tops.sampling.sampler import collect

            batches = collect([a.sampler for a in agents], [a.policy for a in agents], agent.cfg.n_steps,
                              [a.gen for a in agents])
        t1 = time.perf_counter()
        if seeds == 1:
            agent.algorithm.update(batches[0])
        else:
            from functools import partial

            from tops.models.batching import Batcher

            for _, exc in Batcher().work([partial(a.train_on, b) for a, b in zip(agents, batches)]):
                if exc is not None:
                    raise exc
        t2 = time.perf_counter()
        t["collect"] += t1 - t0
        t["env_train"] += CLOCK["env"]
        t["update"] += t2 - t1
        n += sum(len(b) for b in batches)
    # evaluation: eval_episodes episodes per eval_interval training steps
    CLOCK["env"] = 0.0
    t0 = time.perf_counter()
    if seeds == 1:
        agent.evaluate(eval_episodes)
    else:
        from tops.runs import lockstep

        lockstep.evaluate(agents, eval_episodes)
    per_eval = time.perf_counter() - t0
    t["eval"] = per_eval * n / (eval_interval * seeds)
    t["env_eval"] = CLOCK["env"] * n / (eval_interval * seeds)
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
    p.add_argument("--seeds", type=int, default=1, help="seeds trained in lockstep (figures per step of any seed)")
    a = p.parse_args()
    torch.set_num_threads(1)  # as tops.threads.one_thread, which older versions lack
    threadpool_limits(1)
    rows = {name: profile(name, a.env, a.steps, a.eval_interval, a.eval_episodes, a.seeds) for name in a.algos}
    keys = list(next(iter(rows.values())))
    print(f"{a.env}: microseconds per training step, {a.seeds} seed(s) per process ({tops.__version__})")
    print(f"| {'':40s} | " + " | ".join(f"{n:>12s}" for n in rows) + " |")
    print(f"|{'-' * 42}|" + "|".join("-" * 14 for _ in rows) + "|")
    for k in keys:
        print(f"| {k:40s} | " + " | ".join(f"{r[k]:12.0f}" for r in rows.values()) + " |")
    print(f"| {'total':40s} | " + " | ".join(f"{sum(r.values()):12.0f}" for r in rows.values()) + " |")
    env = {n: r["env (training)"] + r["evaluation: env"] for n, r in rows.items()}
    print(f"| {'total / env time in this run':40s} | " + " | ".join(f"{sum(r.values()) / env[n]:11.2f}x"
                                                                   for n, r in rows.items()) + " |")


if __name__ == "__main__":
    main()
