"""The final evaluation's return of every seed of one or more ``tops train --seeds`` directories
(each holding ``seed-<s>`` run directories), with their mean: a pilot's table.

    python -m studies.tools.final_returns results/critic-hold-pilot/*
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from tops.runs import rundir


def final_returns(group: str | Path) -> dict[int, float]:
    """``seed -> return_mean`` of the final evaluation of each finished ``seed-<s>`` run under ``group``."""
    out = {}
    for d in sorted(Path(group).glob("seed-*"), key=lambda p: int(p.name.split("-")[1])):
        final = rundir.read_final(d)
        if final is not None:
            out[int(d.name.split("-")[1])] = float(final["metrics"]["return_mean"])
    return out


def main() -> None:
    print("| runs | seeds | final returns | mean |\n|---|---|---|---|")
    for group in sys.argv[1:]:
        r = final_returns(group)
        if r:
            print(f"| {Path(group).name} | {', '.join(map(str, r))} | {', '.join(f'{v:.0f}' for v in r.values())} | "
                  f"{np.mean(list(r.values())):.0f} |")


if __name__ == "__main__":
    main()
