"""Exploratory (added 2026-12-24, not part of the plan's analysis): TOPS's one-step Q~ with its
target re-evaluated per minibatch (the paper-scale tuning's ``tops-X-q``) against the same Q~ held
per epoch (this study's tuning, ``tops-X-q-epoch``), at every point of the paper's grid: each
point's mean over its two tuning seeds of the final return and of ``j_lambda_sigma`` averaged over
the plan's window (the last three evaluation steps, ``window_rule="steps"``).

    python -m studies.matched_critic.hold_grid results/paper-scale results/matched-critic

The two tunings differ in their random streams as well as in the hold: the paper-scale tuning ran
with ``seeding="offset"``, this one with independent streams, so a point's two seeds are not the
same seeds' runs; read the table as the pattern over the grid, not point by point.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from tops.sweeps.selection import point_scores

from .analysis import FAMILIES, TASKS


def grid(paper_scale: str, matched: str, metric: str, window: int) -> dict[tuple[str, str, str], tuple]:
    """``(family, task, point) -> (mean per minibatch, mean per epoch)`` over the points both hold."""
    a = point_scores(paper_scale, metric, window=window, window_rule="steps")
    b = point_scores(matched, metric, window=window, window_rule="steps")
    out = {}
    for f in FAMILIES:
        for task in TASKS:
            for (lab, env, point), vals in a.items():
                other = b.get((f"tops-{f}-q-epoch", env, point))
                if lab == f"tops-{f}-q" and env == task and other:
                    out[(f, task, point)] = (float(np.mean(vals)), float(np.mean(other)))
    return out


def by_critic_lr(scores: dict) -> list[tuple[float, int, int]]:
    """``(critic_lr, points where the held Q~ is ahead, points)`` per critic step size of ``grid``'s output."""
    out: dict[float, list[bool]] = {}
    for (_, _, point), (a, b) in scores.items():
        out.setdefault(json.loads(point)["critic_lr"], []).append(b > a)
    return [(lr, sum(v), len(v)) for lr, v in sorted(out.items(), reverse=True)]


def table(paper_scale: str, matched: str) -> str:
    ret = grid(paper_scale, matched, "return_mean", 1)
    j = grid(paper_scale, matched, "j_lambda_sigma", 3)
    lines = ["| family | task | grid point | final return: per minibatch / held per epoch | "
             "j_lambda_sigma (window 3): per minibatch / held per epoch |", "|---|---|---|---|---|"]
    for key in sorted(ret, key=lambda k: (k[0], k[1], k[2])):
        f, task, point = key
        p = ", ".join(f"{k}={v:g}" for k, v in json.loads(point).items())
        (ra, rb), (ja, jb) = ret[key], j.get(key, (float("nan"), float("nan")))
        lines.append(f"| {f.upper()} | {task} | {p} | {ra:.0f} / {rb:.0f} | {ja:.3f} / {jb:.3f} |")
    better = sum(rb > ra for ra, rb in ret.values())
    lines.append(f"\nHeld per epoch ahead on the final return at {better} of {len(ret)} grid points"
                 + "".join(f"; at critic_lr {lr:g}: {n} of {m}" for lr, n, m in by_critic_lr(ret)) + ".")
    return "\n".join(lines)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("paper_scale")
    p.add_argument("matched")
    a = p.parse_args()
    print(table(a.paper_scale, a.matched))


if __name__ == "__main__":
    main()
