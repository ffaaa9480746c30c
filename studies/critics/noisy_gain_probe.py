"""Train one algorithm on NoisyGain (``tops.tasks.noisy_gain``) and print how close it gets to the
derived risk-averse optima (docs/guide/algorithms.md).

    python -m studies.critics.noisy_gain_probe tops-npg
    python -m studies.critics.noisy_gain_probe varac-npg --set varac_critics=return

lam = 2, gamma = 0.9, seed 0: the per-step J_lambda peaks at action 0.25, the 50-step return's
E[G] - lam Var(G) at 0.473 (``optima``); the policy is scored exactly by ``objectives``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import tops
from tops.cli_args import parse_settings
from tops.tasks.noisy_gain import NoisyGainEnv, objectives, optima
from tops.threads import one_thread


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("algo")
    p.add_argument("--steps", type=int, default=200_000)
    p.add_argument("--set", dest="settings", action="append", default=[], help="KEY=VALUE, as tops train --set")
    a = p.parse_args()
    one_thread()
    settings = parse_settings(a.settings)
    lam, g = 2.0, 0.9
    o = optima(lam, g)
    agent = tops.make(a.algo, NoisyGainEnv, lam=lam, gamma=g, seed=0, **settings)
    t0 = time.time()
    while agent.num_timesteps < a.steps:
        agent.learn(25_000)
        j, r = objectives(agent, lam, g)
        mean = float(agent.act(np.zeros((1, 1), np.float32), deterministic=True)[0, 0])
        std = float(np.exp(agent.policy.log_std.detach().numpy())[0])
        print(f"{a.algo} {settings} {agent.num_timesteps:7d} steps: mean action {mean:.3f} std {std:.3f} | "
              f"J_lambda {j:.4f} (optimum {o['step_value']:.4f} at {o['step_action']:.3f}) | E[G] - lam Var(G) "
              f"{r:.3f} (optimum {o['return_value']:.3f} at {o['return_action']:.3f}) | {time.time() - t0:.0f} s",
              flush=True)


if __name__ == "__main__":
    main()
