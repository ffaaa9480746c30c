"""Exact checks of the baselines on the random-MDP family (what the slow tests of
tests/learning/test_baselines.py assert), printed as a table.

    python -m studies.exact_mdps.baselines_check --instances 10 --workers 2

mvpi-npg: normalised J_lambda gap to the global optimum (restart env, transitions).
varac-npg, varac-ppo (return form), mvp: their own objective E[G] - lam Var(G), exact, against the uniform
policy (episodic env: 50-step episodes, no random restarts, so an episode's return is G).
The checks are ``tops.verify.checks.baseline_check`` and ``baseline_table``.
"""

from __future__ import annotations

import argparse
import os
from concurrent.futures import ProcessPoolExecutor

from tops.verify.checks import BASELINE_INSTANCE_OFFSETS, baseline_check, baseline_table


def one(args):
    return baseline_check(*args)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--instances", type=int, default=10)
    p.add_argument("--steps", type=int, default=200_000)
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    p.add_argument("--algos", nargs="+", default=["mvpi-npg", "varac-npg", "varac-ppo", "mvp"])
    p.add_argument("--lams", nargs="+", type=float, default=[0.0, 1.0])
    a = p.parse_args()
    jobs = [(algo, lam, BASELINE_INSTANCE_OFFSETS.get(algo, 4000) + i, a.steps) for algo in a.algos
            for lam in a.lams for i in range(a.instances)]
    results = []
    with ProcessPoolExecutor(a.workers) as pool:
        for r in pool.map(one, jobs):
            print(*[f"{x:.4f}" if isinstance(x, float) else x for x in r], flush=True)
            results.append(r)
    print()
    print(baseline_table(results))


if __name__ == "__main__":
    main()
