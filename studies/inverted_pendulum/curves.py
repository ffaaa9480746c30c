"""Reproduce the README's InvertedPendulum-v5 curves: TOPS-NPG and TOPS-PPO, both critic variants.

    python -m studies.inverted_pendulum.curves --seeds 2 --steps 200000 --out out/inverted_pendulum

With ``--lockstep`` the seeds of a configuration train in one process, in lockstep (``tops train
--seeds``): each run directory is the one the seed writes alone.

lam = 1, action noise 0.1, default settings otherwise; evaluation every 10k steps, 20 episodes.
Each run is an ordinary `tops train` run directory; the figure is mean +- standard error over seeds.
"""

from __future__ import annotations

import argparse
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

CONFIGS = [("tops-ppo", "v"), ("tops-ppo", "q"), ("tops-npg", "v"), ("tops-npg", "q")]


def one(args) -> list[str]:
    algo, critic, seeds, steps, out = args
    from tops.threads import one_thread

    one_thread()
    from tops.runs.train import resume_many, train_seeds

    run_dirs = [Path(out) / f"{algo}_{critic}_s{seed}" for seed in seeds]
    if all((d / "config.json").exists() for d in run_dirs):  # finished (a no-op) or interrupted: continue
        return [str(d) for d in resume_many(run_dirs, progress=False)]
    train_seeds(algo, "InvertedPendulum-v5", steps, seeds, run_dirs, lam=1.0, critic=critic, action_noise=0.1,
                eval_interval=10_000, eval_episodes=20, final_eval_episodes=0, progress=False)
    return [str(d) for d in run_dirs]


def plot(out: Path, seeds: int) -> None:
    from tops.analysis.curves import figure, reach_table

    groups = {f"{algo}, {critic.upper()} critic": [out / f"{algo}_{critic}_s{s}" for s in range(seeds)]
              for algo, critic in CONFIGS}
    # j_lambda_sigma, not j_lambda_pooled: every living step pays 1, so the pooled one is 1 for every policy
    figure(groups, [("return_mean", "episodic return"), ("j_lambda_sigma", "J_lambda under sigma_pi")],
           f"InvertedPendulum-v5, lam=1, action noise 0.1 ({seeds} seeds)", out / "inverted_pendulum.png")
    print(f"figure: {out / 'inverted_pendulum.png'}")
    print(reach_table(groups))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seeds", type=int, default=2)
    p.add_argument("--steps", type=int, default=200_000)
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    p.add_argument("--out", type=Path, default=Path("out/inverted_pendulum"))
    p.add_argument("--lockstep", action="store_true", help="a configuration's seeds in one process, in lockstep")
    p.add_argument("--report", action="store_true", help="draw the figure and table from the runs in --out only")
    a = p.parse_args()
    if a.report:
        plot(a.out, a.seeds)
        return
    packs = [[s] for s in range(a.seeds)] if not a.lockstep else [list(range(a.seeds))]
    jobs = [(algo, c, seeds, a.steps, str(a.out)) for algo, c in CONFIGS for seeds in packs]
    with ProcessPoolExecutor(a.workers) as pool:
        for dirs in pool.map(one, jobs):
            print("done", *dirs, flush=True)
    plot(a.out, a.seeds)


if __name__ == "__main__":
    main()
