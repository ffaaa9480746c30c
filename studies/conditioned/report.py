"""The conditioned-agent study's results page and figures, from its committed runs.

    python -m studies.conditioned.report results/conditioned --out docs/studies/conditioned

writes ``results.md`` (the plan's four readings, ``studies.conditioned.analysis``) and, per task
family, ``tops frontier``'s figure and table of the conditioned runs beside the per-``lam`` runs of
one single-``lam`` budget (``<family>/frontier.png``).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from studies.conditioned import analysis as A
from studies.tools import generated
from tops.persist import atomic_write

NAMES = {"portfolio": "Portfolio-v0", "regime": "RegimePortfolio-v0", "tabular": "six random MDPs", "npg": "tops-npg",
         "ppo": "tops-ppo"}


def _f(x: float) -> str:
    return f"{0.0 if abs(x) < 5e-4 else x:.3f}"


def criterion_table(rows: list[A.Score]) -> str:
    lines = ["| task | actor | runs | " + " | ".join(f"lam {lam:g}" for lam in A.LAMS)
             + " | criterion (median <= 0.05 at every lam) | runs within 0.05 at every lam |",
             "|---|---|---|" + "---|" * (len(A.LAMS) + 2)]
    for family, actor in A.cells(rows):
        c = A.criterion(rows, family, actor)
        lines.append(f"| {NAMES[family]} | {NAMES[actor]} | {c['runs']} | "
                     + " | ".join(f"{_f(c['medians'][lam])} ({_f(c['stochastic'][lam])})" for lam in A.LAMS)
                     + f" | {'met' if c['met'] else 'not met'} | {c['share_all']:.0%} |")
    return "\n".join(lines) + "\n"


def verdicts_table(rows: list[A.Score], pendulum: list[A.Evaluated]) -> str:
    """One line per task, actor and per-lam arm: the arm's verdict over its lam, both tests."""
    cells = [(NAMES[family], actor, arm, "mean action's gap", A.comparisons(rows, family, actor, arm))
             for family, actor in A.cells(rows) for arm in A.ARMS]
    cells += [("NoisyInvertedPendulum-v0", actor, arm, metric, A.pendulum_comparisons(pendulum, actor, arm, metric))
              for actor in ("npg", "ppo") for arm in A.PENDULUM_ARMS for metric in A.PENDULUM_METRICS]
    lines = ["| task | actor | per-lam arm | measure | runs per lam (conditioned, arm) | verdict over its lam (Welch) | "
             "(permutation) |", "|---|---|---|---|---|---|---|"]
    runs = lambda comps: f"{min(c.welch.n_a for c in comps)}, {min(c.welch.n_b for c in comps)}"  # noqa: E731
    lines += [f"| {task} | {NAMES[actor]} | {arm} | {measure} | {runs(comps)} | "
              f"{A.arm_verdict([c.verdict for c in comps])} | {A.arm_verdict([c.verdict_permutation for c in comps])} |"
              for task, actor, arm, measure, comps in cells if comps]
    return "\n".join(lines) + "\n"


def summary(rows: list[A.Score], pendulum: list[A.Evaluated]) -> str:
    """The study page's generated block: the criterion, every arm's verdict, the monotone check."""
    found = A.rises(rows)
    runs = len({(r.family, r.actor, r.instance, r.seed) for r in rows if r.arm == "conditioned"})
    return "\n".join([
        "The conditioned agent's normalised gap at each lam, median over its runs, mean action (stochastic "
        "policy in brackets):", "", criterion_table(rows),
        "Each per-lam arm against the conditioned agent (supported: the conditioned agent significantly "
        "better at some lam and worse at none; Holm over the lam of an arm):", "", verdicts_table(rows, pendulum),
        f"Monotone check on the exact tasks: {len(found)} rise(s) of the mean action's variance with lam in "
        f"{runs} conditioned runs (listed in [conditioned/results.md](conditioned/results.md)).",
        "Per lam, every comparison's numbers: [conditioned/results.md](conditioned/results.md)."])


MARKERS = generated.markers("results", "python -m studies.conditioned.report results/conditioned --out docs/studies/conditioned")


def arms_table(rows: list[A.Score]) -> str:
    lines = ["| task | actor | per-lam arm | lam | conditioned gap | arm gap | difference [95% CI] | Hedges' g | "
             "p (Welch, Holm) | reading | p (permutation, Holm) | reading |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    verdicts = ["", "| task | actor | per-lam arm | verdict over its lam (Welch) | (permutation) |", "|---|---|---|---|---|"]
    for family, actor in A.cells(rows):
        for arm in A.ARMS:
            comps = A.comparisons(rows, family, actor, arm)
            if not comps:
                continue
            for c in comps:
                w = c.welch
                lines.append(f"| {NAMES[family]} | {NAMES[actor]} | {arm} | {c.lam:g} | {_f(w.mean_a)} | {_f(w.mean_b)} | "
                             f"{w.diff:+.3f} [{w.diff_ci[0]:+.3f}, {w.diff_ci[1]:+.3f}] | {w.g:+.2f} | {c.p_holm:.3g} | "
                             f"{c.verdict} | {c.p_holm_permutation:.3g} | {c.verdict_permutation} |")
            verdicts.append(f"| {NAMES[family]} | {NAMES[actor]} | {arm} | {A.arm_verdict([c.verdict for c in comps])} | "
                            f"{A.arm_verdict([c.verdict_permutation for c in comps])} |")
    return "\n".join(lines + verdicts) + "\n"


def rises_table(rows: list[A.Score]) -> str:
    found = A.rises(rows)
    runs = len({(r.family, r.actor, r.instance, r.seed) for r in rows if r.arm == "conditioned"})
    if not found:
        return f"None: in every one of the {runs} conditioned runs the mean action's variance never rose with lam.\n"
    lines = [f"{len(found)} rise(s) in {runs} conditioned runs:", "",
             "| task | actor | MDP | seed | from lam | to lam | variance there | variance at the larger lam |",
             "|---|---|---|---|---|---|---|---|"]
    for f in found:
        lines.append(f"| {NAMES[f['family']]} | {NAMES[f['actor']]} | {'' if f['instance'] is None else f['instance']} | "
                     f"{f['seed']} | {f['from']:g} | {f['to']:g} | {f['var_from']:.4g} | {f['var_to']:.4g} |")
    return "\n".join(lines) + "\n"


def page(rows: list[A.Score]) -> str:
    return "\n".join([
        "## The criterion", "",
        "The conditioned agent's normalised gap at each lam: the median over its runs for the mean action "
        "(for the stochastic policy in brackets).", "", criterion_table(rows),
        "## Against per-lam agents", "",
        "Mean-action gaps, conditioned (4e5 steps) against each per-lam arm at each lam (means over runs; a "
        "negative difference: the conditioned agent closer to the optimum). Reading: supported, the "
        "conditioned agent significantly closer; contradicted, significantly farther; Holm over the five lam "
        "of an arm.", "", arms_table(rows),
        "## A monotone frontier", "", rises_table(rows),
        "## Exploratory: the risk the mean action takes (added after the final runs)", "",
        "The per-step variance under sigma_pi of the mean action's portfolio at each lam (the portfolio tasks): "
        "where the conditioned agent's gap is large, does it take too much risk or too little? Its "
        "effective lam: the lam whose exact optimum takes that variance (where the optimum is a corner "
        "over a range of lam, the range's end).", "",
        variance_table(rows)])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", type=Path)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args()
    rows = A.scores(args.results)
    pendulum = A.pendulum_scores(args.results)
    args.out.mkdir(parents=True, exist_ok=True)
    atomic_write(args.out / "results.md", page(rows) + ("\n" + pendulum_page(pendulum) if pendulum else ""))
    page = args.out.with_suffix(".md")  # the study page beside the folder holds the summary
    if page.exists():
        generated.write(page, MARKERS, summary(rows, pendulum))
    from tops.analysis.frontier import plot_frontier

    for family, budget in (("portfolio", "200k"), ("regime", "200k"), ("tabular", "200k"), ("pendulum", "100k")):
        cond, single = args.results / f"{family}-conditioned", args.results / f"{family}-single-{budget}"
        if cond.exists() and single.exists():
            plot_frontier([cond, single], args.out / family)
    print(f"wrote {args.out / 'results.md'} ({len(rows)} scores; median conditioned gap "
          f"{np.median([r.gap_mean for r in rows if r.arm == 'conditioned']):.3f})")


def pendulum_page(rows: list[A.Evaluated]) -> str:
    lines = ["## Part 2: the noisy-region InvertedPendulum", "",
             "Final evaluations (30 episodes) at each lam, mean ± standard error over seeds.", "",
             "| actor | arm | lam | seeds | return mean | return variance | per-step mean | per-step variance | J_lambda |",
             "|---|---|---|---|---|---|---|---|---|"]
    actors = [a for a in ("npg", "ppo") if any(r.actor == a and r.arm == "conditioned" for r in rows)]
    for actor in actors:
        for arm in ("conditioned", *A.PENDULUM_ARMS):
            for lam, m in A.pendulum_means(rows, actor, arm).items():
                n = sum(1 for r in rows if r.actor == actor and r.arm == arm and r.lam == lam)
                lines.append(f"| {NAMES[actor]} | {arm} | {lam:g} | {n} | "
                             + " | ".join(f"{m[k][0]:.4g} ± {m[k][1]:.2g}" for k in A.SHOWN) + " |")
    lines += ["", "| actor | per-lam arm | metric | lam | conditioned | arm | difference [95% CI] | Hedges' g | "
              "p (Welch, Holm) | reading | p (permutation, Holm) | reading |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for actor in actors:
        for arm in A.PENDULUM_ARMS:
            for metric in A.PENDULUM_METRICS:
                for c in A.pendulum_comparisons(rows, actor, arm, metric):
                    w = c.welch
                    lines.append(f"| {NAMES[actor]} | {arm} | {metric} | {c.lam:g} | {w.mean_a:.4g} | {w.mean_b:.4g} | "
                                 f"{w.diff:+.4g} [{w.diff_ci[0]:+.4g}, {w.diff_ci[1]:+.4g}] | {w.g:+.2f} | "
                                 f"{c.p_holm:.3g} | {c.verdict} | {c.p_holm_permutation:.3g} | {c.verdict_permutation} |")
    lines += ["", "Monotone check (the conditioned agents' mean per-step variance as lam grows): "
              + "; ".join(f"{NAMES[a]}: " + (", ".join(f"rises from {x:g} to {y:g}" for x, y in A.pendulum_rises(rows, a))
                                              or "never rises") for a in actors) + "."]
    return "\n".join(lines) + "\n"


def variance_table(rows: list[A.Score]) -> str:
    """Exploratory (added after the final runs): how much per-step variance the mean action takes at
    each lam, the conditioned agents against the per-lam agents of 2e5 steps and the exact optimum
    (on the portfolio; the random MDPs' optima differ per MDP)."""
    lines = ["| task | actor | lam | conditioned (median) | its effective lam | per-lam, 2e5 steps (median) | its effective lam | "
             "exact optimum |", "|---|---|---|---|---|---|---|---|"]
    dense = np.unique(np.concatenate([[0.0], np.geomspace(1e-2, 1e2, 401)]))
    for family, actor in A.cells(rows):
        if family not in A.PORTFOLIO_IDS:
            continue
        best = A.optimum_variance(family, None, A.LAMS)
        curve = A.optimum_variance(family, None, dense)
        for lam in A.LAMS:
            med = lambda arm: float(np.median([r.var_mean for r in A.select(rows, family=family, actor=actor, arm=arm, lam=lam)] or [np.nan]))  # noqa: E731
            a, b = med("conditioned"), med("single-200k")
            lines.append(f"| {NAMES[family]} | {NAMES[actor]} | {lam:g} | {a:.3g} | {effective_lam(a, curve)} | {b:.3g} | "
                         f"{effective_lam(b, curve)} | {best[lam]:.3g} |")
    return "\n".join(lines) + "\n"


def effective_lam(var: float, curve: dict[float, float]) -> str:
    """The ``lam`` whose exact optimum takes per-step variance ``var`` (the optimum's variance falls
    as ``lam`` grows; ``curve``: ``lam -> variance``), as text: a range where the optimum holds it
    over several ``lam`` (a corner portfolio), '<= lam' or '>= lam' beyond the curve's ends."""
    if not math.isfinite(var):
        return ""
    lams = sorted(curve)
    v = np.array([curve[x] for x in lams])
    tol = 1e-3 * max(v[0], 1e-12)
    if var >= v[0] - tol:
        last = max(x for x, w in zip(lams, v) if w >= v[0] - tol)
        return f"<= {last:.2g}"
    if var <= v[-1]:
        return f">= {lams[-1]:g}"
    i = int(np.flatnonzero(v < var)[0])  # the first lam whose optimum takes less
    lo, hi = lams[i - 1], lams[i]
    t = (v[i - 1] - var) / (v[i - 1] - v[i])
    return f"{lo + t * (hi - lo):.2g}"


if __name__ == "__main__":
    main()
