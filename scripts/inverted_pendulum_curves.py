"""Reproduce the README's InvertedPendulum-v5 curves: TOPS-NPG and TOPS-PPO, both critic variants.

    python scripts/inverted_pendulum_curves.py --seeds 2 --steps 200000 --out out/inverted_pendulum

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

import numpy as np

CONFIGS = [("tops-ppo", "v"), ("tops-ppo", "q"), ("tops-npg", "v"), ("tops-npg", "q")]


def one(args) -> list[str]:
    algo, critic, seeds, steps, out = args
    from tops.threads import one_thread

    one_thread()
    from tops.experiments.run import resume_many, train_seeds

    run_dirs = [Path(out) / f"{algo}_{critic}_s{seed}" for seed in seeds]
    if all((d / "config.json").exists() for d in run_dirs):  # finished (a no-op) or interrupted: continue
        return [str(d) for d in resume_many(run_dirs, progress=False)]
    train_seeds(algo, "InvertedPendulum-v5", steps, seeds, run_dirs, lam=1.0, critic=critic, action_noise=0.1,
                eval_interval=10_000, eval_episodes=20, final_eval_episodes=0, progress=False)
    return [str(d) for d in run_dirs]


def read(run_dir: Path, metric: str) -> tuple[np.ndarray, np.ndarray]:
    from tops.experiments.plot import metric_values
    from tops.experiments.rundir import read_rows

    rows = [r for r in read_rows(run_dir) if r.kind == "periodic"]
    return np.array([r.step for r in rows]), metric_values(rows, metric, run_dir)


def plot(out: Path, seeds: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tops.experiments.plot import mean_band

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    # j_lambda_sigma, not j_lambda_pooled: every living step pays 1, so the pooled one is 1 for every policy
    for ax, metric, label in zip(axes, ["return_mean", "j_lambda_sigma"], ["episodic return", "J_lambda under sigma_pi"]):
        for algo, critic in CONFIGS:
            curves = [read(out / f"{algo}_{critic}_s{s}", metric) for s in range(seeds)]
            mean_band(ax, curves, f"{algo}, {critic.upper()} critic")
        ax.set_xlabel("environment steps")
        ax.set_ylabel(label)
        ax.set_title(f"InvertedPendulum-v5, lam=1, action noise 0.1 ({seeds} seeds)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "inverted_pendulum.png", dpi=110)
    print(f"figure: {out / 'inverted_pendulum.png'}")
    for algo, critic in CONFIGS:
        firsts = []
        for s in range(seeds):
            st, ret = read(out / f"{algo}_{critic}_s{s}", "return_mean")
            hit = st[ret >= 900]
            firsts.append(int(hit[0]) if len(hit) else None)
        print(f"{algo:9s} {critic}: best return per seed "
              f"{[float(read(out / f'{algo}_{critic}_s{s}', 'return_mean')[1].max()) for s in range(seeds)]}, "
              f"first step with return >= 900: {firsts}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seeds", type=int, default=2)
    p.add_argument("--steps", type=int, default=200_000)
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    p.add_argument("--out", type=Path, default=Path("out/inverted_pendulum"))
    p.add_argument("--lockstep", action="store_true", help="a configuration's seeds in one process, in lockstep")
    a = p.parse_args()
    packs = [[s] for s in range(a.seeds)] if not a.lockstep else [list(range(a.seeds))]
    jobs = [(algo, c, seeds, a.steps, str(a.out)) for algo, c in CONFIGS for seeds in packs]
    with ProcessPoolExecutor(a.workers) as pool:
        for dirs in pool.map(one, jobs):
            print("done", *dirs, flush=True)
    plot(a.out, a.seeds)


if __name__ == "__main__":
    main()
