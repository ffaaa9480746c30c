"""Exact checks of the baselines on the random-MDP family (what tests/test_baselines.py's slow
tests assert), printed as a table.

    python scripts/baselines_check.py --instances 10 --workers 2

mvpi-npg: normalised J_lambda gap to the global optimum (restart env, transitions).
varac-npg, varac-ppo (return form), mvp: their own objective E[G] - lam Var(G), exact, against the uniform
policy (episodic env: 50-step episodes, no random restarts, so an episode's return is G).
"""

from __future__ import annotations

import argparse
import os
from concurrent.futures import ProcessPoolExecutor

import numpy as np

GAMMA = 0.9


def one(args):
    algo, lam, inst, steps = args
    from tops.threads import one_thread

    one_thread()
    import tops
    from tops import tabular
    from tops.tabular import verify

    if algo.startswith("mvpi"):
        r = verify.run_instance(algo, lam, inst, seed=inst, steps=steps)
        return algo, lam, inst, "gap", r.final_gap, r.final_gap <= 0.05
    P, R, mu0 = tabular.random_mdp(6, 3, rng=inst)
    env = tabular.make_env_fn(P, R, mu0, GAMMA, max_episode_steps=50, restart=False)
    kw = {"varac_critics": "return"} if algo.startswith("varac") else {}  # the objective checked below
    agent = tops.make(algo, env, gamma=GAMMA, lam=lam, seed=inst, **kw).learn(steps)

    def objective(pi):
        eg, vg = tabular.return_moments(P, R, mu0, GAMMA, pi)
        return eg - lam * vg

    gain = objective(agent.action_probabilities(np.arange(6))) - objective(np.full((6, 3), 1 / 3))
    return algo, lam, inst, "gain over uniform", gain, gain > 0


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--instances", type=int, default=10)
    p.add_argument("--steps", type=int, default=200_000)
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    p.add_argument("--algos", nargs="+", default=["mvpi-npg", "varac-npg", "varac-ppo", "mvp"])
    p.add_argument("--lams", nargs="+", type=float, default=[0.0, 1.0])
    a = p.parse_args()
    offsets = {"mvpi-npg": 5000}
    jobs = [(algo, lam, offsets.get(algo, 4000) + i, a.steps) for algo in a.algos for lam in a.lams
            for i in range(a.instances)]
    results = []
    with ProcessPoolExecutor(a.workers) as pool:
        for r in pool.map(one, jobs):
            print(*[f"{x:.4f}" if isinstance(x, float) else x for x in r], flush=True)
            results.append(r)
    print("\nalgo        lam  runs  share passing  median value")
    for algo in a.algos:
        for lam in a.lams:
            rs = [r for r in results if r[0] == algo and r[1] == lam]
            print(f"{algo:10s} {lam:4g} {len(rs):5d} {np.mean([r[5] for r in rs]):14.0%} {np.median([r[4] for r in rs]):13.4f}")


if __name__ == "__main__":
    main()
