"""Stable-Baselines3 PPO (its defaults) at a study's budget, evaluated exactly as tops runs are.

    python -m studies.sb3_reference.run --out results/reproduction/sb3 --seeds 2 3 4 5 6 --steps 300000 --workers 2
    python -m studies.sb3_reference.run --tops --out results/sb3-tops/sb3 --envs InvertedPendulum-v5 Hopper-v5 \
        --seeds 2 3 4 --steps 300000 --workers 2

The runs are ``studies.sb3_reference.reference.reference_runs`` (its docstring says how each is
trained and evaluated); the output is a sweep directory that ``tops plot`` reads. The committed
reference directories were evaluated before 2026-12-23: add to them with ``--seeding offset``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from studies.sb3_reference.reference import reference_runs


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, default=Path("results/reproduction/sb3"))
    p.add_argument("--envs", nargs="+", default=["HalfCheetah-v5", "Hopper-v5", "Swimmer-v5", "Walker2d-v5",
                                                  "InvertedPendulum-v5", "InvertedDoublePendulum-v5"])
    p.add_argument("--seeds", nargs="+", type=int, default=[2, 3, 4, 5, 6])
    p.add_argument("--steps", type=int, default=300_000)
    p.add_argument("--eval-interval", type=int, default=10_000)
    p.add_argument("--eval-episodes", type=int, default=10)
    p.add_argument("--final-episodes", type=int, default=100)
    p.add_argument("--action-noise", type=float, default=0.1)
    p.add_argument("--lam", type=float, default=1.0)
    p.add_argument("--gamma", type=float, default=0.99)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--tops", action="store_true",
                   help="learn from the augmented reward at --lam through tops.integrations.sb3 (TOPS-PPO, V critic)")
    p.add_argument("--max-grad-norm", type=float, default=None,
                   help="SB3 PPO's max_grad_norm instead of its default 0.5 (the label gains -mgn<value>)")
    p.add_argument("--value-scale", type=float, default=None,
                   help="with --tops, multiply r~ by this (1 - gamma: values on one reward's scale; label -vs<value>)")
    p.add_argument("--seeding", default="independent", choices=["independent", "offset"],
                   help="the evaluation envs' seeding of the tops runs compared with (offset: runs before 2026-12-23)")
    a = p.parse_args()
    reference_runs(a.out, a.envs, a.seeds, a.steps, eval_interval=a.eval_interval, eval_episodes=a.eval_episodes,
                   final_episodes=a.final_episodes, action_noise=a.action_noise, lam=a.lam, gamma=a.gamma,
                   tops=a.tops, max_grad_norm=a.max_grad_norm, value_scale=a.value_scale, seeding=a.seeding,
                   workers=a.workers, report=lambda s: print(s, flush=True))


if __name__ == "__main__":
    main()
