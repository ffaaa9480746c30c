"""Milliseconds per seed per iteration of an algorithm's update, for one seed alone and for K seeds
in lockstep, split by kernel: the critics' fits, the Gaussian NPG step, the PPO surrogate epochs,
and the rest (the critics' evaluations, advantages, statistics, the seeds' threads).

    python benchmarks/update_cost.py --algo tops-npg --critic q --env HalfCheetah-v5 --seeds 10

The batches are collected first (not timed); then ``--iterations`` updates are timed after one
warm-up update. One torch and one BLAS thread. A kernel that stays at the same cost per seed when
K grows is arithmetic; one that shrinks was per-call overhead that the seeds now share.
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict
from functools import partial

from tops.threads import one_thread

one_thread()

from tops.actors import npg, ppo  # noqa: E402
from tops.agent import make  # noqa: E402
from tops.models import stacked  # noqa: E402
from tops.models.batching import Batcher  # noqa: E402
from tops.sampling.sampler import collect  # noqa: E402

KERNELS = {"critic fits": (stacked, "fit_many"), "NPG step": (npg, "natural_step_many"),
           "PPO surrogate": (ppo, "surrogate_many")}


def _timed(spent: dict, name: str, fn):
    def many(requests):
        t0 = time.perf_counter()
        try:
            return fn(requests)
        finally:
            spent[name] += time.perf_counter() - t0

    return many


def measure(algo: str, env: str, critic: str | None, k: int, iterations: int) -> dict[str, float]:
    settings = {} if critic is None else {"critic": critic}
    agents = [make(algo, env, seed=s, lam=1.0, **settings) for s in range(k)]
    batches = [collect([a.sampler for a in agents], [a.policy for a in agents], agents[0].cfg.n_steps,
                       [a.gen for a in agents]) for _ in range(iterations + 1)]
    spent: dict[str, float] = defaultdict(float)
    # a kernel an older tops lacks counts in the rest (to compare commits with the same script)
    kernels = {name: (mod, attr) for name, (mod, attr) in KERNELS.items() if hasattr(mod, attr)}
    originals = {name: getattr(mod, attr) for name, (mod, attr) in kernels.items()}
    for name, (mod, attr) in kernels.items():
        setattr(mod, attr, _timed(spent, name, originals[name]))

    def update(bs):
        if k == 1:
            agents[0].train_on(bs[0])
            return
        for _, exc in Batcher().work([partial(a.train_on, b) for a, b in zip(agents, bs)]):
            if exc is not None:
                raise exc

    try:
        update(batches[0])
        spent.clear()
        t0 = time.perf_counter()
        for bs in batches[1:]:
            update(bs)
        total = time.perf_counter() - t0
    finally:
        for name, (mod, attr) in kernels.items():
            setattr(mod, attr, originals[name])
    per = 1e3 / (iterations * k)
    out = {name: spent[name] * per for name in KERNELS if spent[name]}
    out["rest"] = (total - sum(spent.values())) * per
    out["total"] = total * per
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--algo", default="tops-npg")
    p.add_argument("--critic", default=None, help="q or v (the algorithms that take one)")
    p.add_argument("--env", default="HalfCheetah-v5")
    p.add_argument("--seeds", type=int, default=10, help="K of the lockstep measurement")
    p.add_argument("--iterations", type=int, default=4)
    args = p.parse_args()
    rows = {k: measure(args.algo, args.env, args.critic, k, args.iterations) for k in (1, args.seeds)}
    names = list(dict.fromkeys(n for r in rows.values() for n in r))
    print(f"{args.algo} (critic {args.critic or 'default'}) on {args.env}: ms per seed per iteration")
    print(f"{'':>14s} " + " ".join(f"{'K=' + str(k):>8s}" for k in rows))
    for n in names:
        print(f"{n:>14s} " + " ".join(f"{rows[k].get(n, 0.0):8.1f}" for k in rows))


if __name__ == "__main__":
    main()
