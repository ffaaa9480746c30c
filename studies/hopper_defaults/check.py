"""Hopper-v5 at equal budget: Stable-Baselines3 PPO (its defaults), tops `ppo` at SB3's settings,
tops `ppo` with its Box defaults, and one-change variants of those defaults.

    python -m studies.hopper_defaults.check --seeds 5 --steps 200000 --workers 2 --out results/hopper-defaults
    python -m studies.hopper_defaults.check --out results/hopper-defaults --table   # the page's table

The contenders, runs and table are ``studies.hopper_defaults.defaults``; one JSON line per run
goes to OUT/runs.jsonl and finished runs are skipped on a re-run.
"""

from __future__ import annotations

import argparse
import json
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from studies.hopper_defaults.defaults import CONTENDERS, read_runs, run_contender, table


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--steps", type=int, default=200_000)
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    p.add_argument("--out", type=Path, default=Path("results/hopper-defaults"))
    p.add_argument("--only", nargs="*", help="contender names to run (default: all)")
    p.add_argument("--table", action="store_true", help="print the table of OUT/runs.jsonl and run nothing")
    a = p.parse_args()
    log = a.out / "runs.jsonl"
    if a.table:
        print(table(log, a.seeds, a.steps))
        return
    names = a.only or list(CONTENDERS)
    a.out.mkdir(parents=True, exist_ok=True)
    done = {(r["contender"], r["seed"], r["steps"]) for r in read_runs(log)}
    jobs = [(n, s, a.steps) for n in names for s in range(a.seeds) if (n, s, a.steps) not in done]
    with ProcessPoolExecutor(a.workers) as pool, open(log, "a") as f:
        for r in pool.map(run_contender, jobs):
            f.write(json.dumps(r) + "\n")
            f.flush()
            print(f"{r['contender']:>32s} seed {r['seed']}: {r['return_mean']:.0f} ({r['seconds']:.0f} s)", flush=True)


if __name__ == "__main__":
    main()
