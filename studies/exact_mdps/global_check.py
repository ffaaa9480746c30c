"""Exact TOPS against exact global TOPS on the random-MDP family: how often each stops short of the
global optimum, and what the search costs in exact policy steps.

    python -m studies.exact_mdps.global_check --instances 200 --lam 3 --reward normal

Prints a Markdown table (docs/studies/global-tops.md quotes it) and, with --plot, draws the gaps
(``tops.verify.checks.global_gaps``, ``global_table``, ``global_figure``).
"""

from __future__ import annotations

import argparse

from tops.verify.checks import global_figure, global_gaps, global_table


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--instances", type=int, default=200)
    ap.add_argument("--lam", type=float, default=3.0)
    ap.add_argument("--gamma", type=float, default=0.9)
    ap.add_argument("--reward", choices=("uniform", "normal"), default="normal")
    ap.add_argument("--iterations", type=int, default=1000)
    ap.add_argument("--tol", type=float, default=0.01)
    ap.add_argument("--plot", default=None, help="write a figure of both gaps per instance here")
    a = ap.parse_args()
    gaps = global_gaps(a.instances, a.lam, a.gamma, a.reward, a.iterations)
    print(global_table(gaps, a.tol))
    if a.plot:
        global_figure(gaps, a.plot, a.tol)


if __name__ == "__main__":
    main()
