"""Every critic mode against the exact answer on random 6-state MDPs at gamma 0.99, at the MuJoCo
studies' batch, epochs and minibatch and two step sizes of the paper's grid
(``tops.verify.critics``); the table of docs/guide/algorithms.md, "Known answers for the critics":

    python -m studies.critics.known_answers --out results/critic-known-answers/fits.csv

writes one row per mode, step size and MDP, then prints the table from that file
(``--table FILE`` prints it from a committed file without fitting anything). ``--modes NAME ...``
fits only those modes and puts their rows in place of theirs in an existing ``--out`` file, the
other modes' rows kept.
"""

from __future__ import annotations

import argparse
import csv
import io
from pathlib import Path

import numpy as np

from tops.persist import atomic_write
from tops.verify.critics import MODES

FIELDS = ("mode", "critic_lr", "mdp", "v_err", "a_corr", "a_err")


def fit_all(lrs=(1e-2, 1e-3), mdps=range(4), modes=None) -> list[dict]:
    """One row per mode (``modes``, default every one), step size and MDP."""
    from tops.verify.critics import critic_fit
    from tops.threads import one_thread

    one_thread()
    rows = []
    for name in MODES if modes is None else modes:
        algo, settings = MODES[name]
        for lr in lrs:
            for m in mdps:
                f = critic_fit(algo, {**settings, "critic_lr": lr}, m)
                rows.append({"mode": name, "critic_lr": lr, "mdp": m, "v_err": f.v_err, "a_corr": f.a_corr,
                             "a_err": f.a_err})
                print(rows[-1], flush=True)
    return rows


def table(rows: list[dict]) -> str:
    """Per mode and step size: the worst and the mean advantage correlation, the worst advantage
    and value errors, over the MDPs."""
    lines = ["| critic | critic_lr | advantage corr., worst / mean | advantage error, worst | V~ error, worst |",
             "|---|---|---|---|---|"]
    keys = list(dict.fromkeys((r["mode"], float(r["critic_lr"])) for r in rows))
    for mode, lr in keys:
        rs = [r for r in rows if r["mode"] == mode and float(r["critic_lr"]) == lr]
        c = [float(r["a_corr"]) for r in rs]
        lines.append(f"| {mode} | {lr:g} | {min(c):.2f} / {np.mean(c):.2f} | {max(float(r['a_err']) for r in rs):.2f} | "
                     f"{max(float(r['v_err']) for r in rs):.3f} |")
    return "\n".join(lines)


def merge(old: list[dict], new: list[dict]) -> list[dict]:
    """``old`` with the rows of every mode in ``new`` replaced by ``new``'s, modes in ``MODES``'
    order (a mode no longer defined is dropped)."""
    fitted = {r["mode"] for r in new}
    by_mode = {m: [r for r in old if r["mode"] == m and m not in fitted] + [r for r in new if r["mode"] == m]
               for m in MODES}
    return [r for m in MODES for r in by_mode[m]]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--out", type=Path, help="fit every mode and write the rows here")
    g.add_argument("--table", type=Path, help="print the table of a file written by --out")
    p.add_argument("--modes", nargs="+", choices=list(MODES), help="fit only these modes (with --out)")
    a = p.parse_args()
    if a.modes and a.out is None:
        p.error("--modes goes with --out")
    if a.out is not None:
        rows = fit_all(modes=a.modes)
        if a.modes and a.out.exists():
            with open(a.out) as f:
                rows = merge(list(csv.DictReader(f)), rows)
        buf = io.StringIO()
        w = csv.DictWriter(buf, FIELDS)
        w.writeheader()
        w.writerows(rows)
        a.out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(a.out, buf.getvalue())
    else:
        with open(a.table) as f:
            rows = list(csv.DictReader(f))
    print(table(rows))


if __name__ == "__main__":
    main()
