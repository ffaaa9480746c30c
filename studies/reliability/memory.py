"""Peak memory of a few ordinary runs, each in a process of its own (one thread), for the memory
paragraph of docs/reliability.md:

    python -m studies.reliability.memory --out results/reliability
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from tops.persist import atomic_write

RUNS = {
    "tops-ppo on Hopper-v5, defaults, 20,480 steps": ["--algo", "tops-ppo", "--env", "Hopper-v5", "--steps", "20480"],
    "tops-npg on Hopper-v5, defaults, 20,480 steps": ["--algo", "tops-npg", "--env", "Hopper-v5", "--steps", "20480"],
    "tops-ppo on tops/Portfolio-v0, defaults, 20,480 steps (exact score at the end)":
        ["--algo", "tops-ppo", "--env", "tops/Portfolio-v0", "--steps", "20480"],
    "tops-ppo on CartPole-v1, 10 seeds in lockstep, 20,480 steps":
        ["--algo", "tops-ppo", "--env", "CartPole-v1", "--seeds", "0-9", "--steps", "20480"],
}
WRAP = ("import resource, runpy, sys\n"
        "sys.argv = ['tops'] + sys.argv[1:]\n"
        "try:\n    runpy.run_module('tops.cli', run_name='__main__')\n"
        "except SystemExit:\n    pass\n"
        "print('PEAK_RSS_KB', resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)\n")


def peak_mb(args: list[str]) -> float:
    """The peak resident memory (MiB) of ``tops train ARGS`` in a fresh process."""
    env = {**os.environ, "TOPS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    with tempfile.TemporaryDirectory() as d:
        out = subprocess.run([sys.executable, "-c", WRAP, "train", *args, "--quiet", "--out", f"{d}/run"],
                             capture_output=True, text=True, env=env, check=True).stdout
    kb = next(int(line.split()[1]) for line in out.splitlines() if line.startswith("PEAK_RSS_KB"))
    return kb / 1024


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=Path("results/reliability"))
    a = p.parse_args()
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    record = {"date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d"), "commit": commit,
              "cpu_count": os.cpu_count(), "runs": {name: round(peak_mb(args), 1) for name, args in RUNS.items()},
              "load_average_1m": round(os.getloadavg()[0], 2)}
    a.out.mkdir(parents=True, exist_ok=True)
    atomic_write(a.out / "memory.json", json.dumps(record, indent=1) + "\n")
    print(json.dumps(record, indent=1))


if __name__ == "__main__":
    main()
