"""Run the README's quickstart as a user would, and keep what the README reports of it: the two
``tops train`` runs (their directories, under OUT) and the tabular part of the Python snippet
(OUT/tabular.json: its seconds and the normalised gap it prints), with the machine's load.

    python -m studies.quickstart.run --out results/quickstart

A run whose final.json exists is kept (delete it to run it again); then
``python -m studies.quickstart.report results/quickstart --write`` rewrites the README's blocks.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import subprocess
import sys
import time
from pathlib import Path

from studies.quickstart.readme import README, tabular_snippet, train_commands
from tops.persist import atomic_write


def machine() -> dict:
    return {"date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d"),
            "cpu_count": os.cpu_count(), "load_average_1m": round(os.getloadavg()[0], 2)}


def run_commands(text: str, out: Path) -> None:
    for args in train_commands(text):
        i = args.index("--out")
        run_dir = out / Path(args[i + 1]).name
        if (run_dir / "final.json").exists():
            print(f"{run_dir}: finished, kept")
            continue
        args = [*args[:i + 1], str(run_dir), *args[i + 2:]]
        atomic_write(out / f"{run_dir.name}.machine.json", json.dumps(machine()) + "\n")
        subprocess.run([sys.executable, "-m", "tops.cli", *args], check=True)


def run_tabular(text: str, out: Path) -> None:
    path = out / "tabular.json"
    if path.exists():
        print(f"{path}: kept")
        return
    import numpy as np

    from tops import tabular

    code, env = tabular_snippet(text).replace("print(", "_gap = ("), {}
    start, t0 = machine(), time.perf_counter()
    exec(compile(code, "README.md", "exec"), env)
    seconds = time.perf_counter() - t0
    gap = tabular.normalized_gap(env["P"], env["R"], env["mu0"], 0.9, 1.0, np.asarray(env["pi"]))
    if not np.isclose(gap, env["_gap"], rtol=0, atol=1e-12):
        raise AssertionError(f"the snippet printed {env['_gap']}, its policy's gap is {gap}")
    atomic_write(path, json.dumps({**start, "seconds": seconds, "gap": float(gap)}, indent=1) + "\n")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=Path("results/quickstart"))
    a = p.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    text = README.read_text()
    run_commands(text, a.out)
    run_tabular(text, a.out)


if __name__ == "__main__":
    main()
