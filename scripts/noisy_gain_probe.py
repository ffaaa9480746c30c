"""Train one algorithm on NoisyGainEnv (tests/helpers.py) and print how close it gets to the
derived risk-averse optima (docs/algorithms.md).

    python scripts/noisy_gain_probe.py tops-npg
    python scripts/noisy_gain_probe.py varac-npg --set varac_critics=return

lam = 2, gamma = 0.9, seed 0: the per-step J_lambda peaks at action 0.25, the 50-step return's
E[G] - lam Var(G) at 0.473.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repository root: tests.helpers


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("algo")
    p.add_argument("--steps", type=int, default=200_000)
    p.add_argument("--set", dest="settings", action="append", default=[], help="KEY=VALUE (JSON values)")
    a = p.parse_args()
    from tests.helpers import NoisyGainEnv, noisy_gain_objectives

    import tops
    from tops.threads import one_thread

    one_thread()
    settings = {}
    for kv in a.settings:
        k, v = kv.split("=", 1)
        try:
            settings[k] = json.loads(v)
        except json.JSONDecodeError:
            settings[k] = v
    lam, g = 2.0, 0.9
    s1, s2 = sum(g**t for t in range(50)), sum(g ** (2 * t) for t in range(50))
    a_ret = s1 / (2 * lam * s2)
    agent = tops.make(a.algo, NoisyGainEnv, lam=lam, gamma=g, seed=0, **settings)
    t0 = time.time()
    while agent.num_timesteps < a.steps:
        agent.learn(25_000)
        j, r = noisy_gain_objectives(agent, lam, g)
        mean = float(agent.act(np.zeros((1, 1), np.float32), deterministic=True)[0, 0])
        std = float(np.exp(agent.policy.log_std.detach().numpy())[0])
        print(f"{a.algo} {settings} {agent.num_timesteps:7d} steps: mean action {mean:.3f} std {std:.3f} | "
              f"J_lambda {j:.4f} (optimum {0.25 - lam * 0.25**2:.4f} at 0.25) | E[G] - lam Var(G) {r:.3f} "
              f"(optimum {s1 * a_ret - lam * s2 * a_ret**2:.3f} at {a_ret:.3f}) | {time.time() - t0:.0f} s", flush=True)


if __name__ == "__main__":
    main()
