"""The paper-scale study's analysis, as docs/studies/paper-scale.md fixes it before any final run.

Each final run gives five measures (``measures``). A claim of the paper's Section 5 is a set of
comparisons, one per cell (a task in one actor family) and pair of contenders, on one measure;
each comparison is ``stats.compare`` of the two contenders' seeds (Welch's t, Hedges' g with BCa
intervals), the p-values of one claim and measure are Holm-corrected together, and the verdicts
roll up: a comparison is supported, contradicted or not detected (``stats.verdict``); a cell is
supported when all its comparisons are, contradicted when any is; a claim is supported when a
majority of its cells are and none is contradicted, contradicted when a majority are, otherwise
not detected.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from tops.runs import rundir

from tops.runs import sweepdir
from tops.analysis import stats

EARLY = 1 / 3  # "initial learning speed": the evaluations in the first third of the budget


def measures(rows: list[rundir.Row], steps: int) -> dict[str, float]:
    """A complete run's measures: ``final_return`` and ``j_lambda`` (``j_lambda_sigma``) of its final
    evaluation, ``early_return`` (mean return over the evaluations up to a third of ``steps``),
    ``curve_area`` (mean return over every evaluation) and ``learning_noise``
    (``sqrt(sum_t var_t / sum_t mean_t^2)`` over every evaluation: the pooled coefficient of
    variation of the evaluation returns while learning; NaN if every mean return is 0)."""
    if not rows or rows[-1].kind != "final":
        raise ValueError("measures need a complete run: its rows ending in the final evaluation")
    ret = np.array([r.eval["return_mean"] for r in rows])
    var = np.array([r.eval["return_var"] for r in rows])
    early = [r.eval["return_mean"] for r in rows if r.step <= EARLY * steps]
    scale = float((ret * ret).sum())
    return {"final_return": float(ret[-1]), "j_lambda": rows[-1].eval["j_lambda_sigma"],
            "early_return": float(np.mean(early)) if early else math.nan, "curve_area": float(ret.mean()),
            "learning_noise": math.sqrt(float(var.sum()) / scale) if scale > 0 else math.nan}


BETTER = {"final_return": +1, "j_lambda": +1, "early_return": +1, "curve_area": +1, "learning_noise": -1}
FAMILIES = {
    "NPG": {"tops": "tops-npg", "mvpi": "mvpi-npg", "varac": "varac-npg", "neutral": "npg", "mvp": "mvp"},
    "PPO": {"tops": "tops-ppo", "mvpi": "mvpi-ppo", "varac": "varac-ppo", "neutral": "ppo", "mvp": None},
}


@dataclass(frozen=True)
class Claim:
    """A claim: per family, the ``(A, B)`` pairs whose comparisons must all support "A is better
    than B" on each of ``on`` (role names of ``FAMILIES``; ``tops-q`` / ``tops-v`` are TOPS with
    the paper's / the released critic); ``large``: a supported comparison also needs Hedges' g of
    at least this in A's favour."""

    name: str
    text: str
    pairs: tuple[tuple[str, str], ...]
    on: tuple[str, ...]
    large: float | None = None
    families: tuple[str, ...] = ("NPG", "PPO")


CLAIMS = (
    Claim("a", "TOPS outperforms the risk-averse baselines", (("tops", "mvpi"), ("tops", "varac"), ("tops", "mvp")),
          ("early_return", "learning_noise", "final_return")),
    Claim("b", "... by a large margin in the mean and variance of the learning curve",
          (("tops", "mvpi"), ("tops", "varac"), ("tops", "mvp")), ("curve_area", "learning_noise"), large=0.8),
    Claim("c", "the order TOPS > VARAC > MVPI", (("tops", "varac"), ("varac", "mvpi")), ("j_lambda",)),
    Claim("d", "MVP learns nothing useful (below every NPG-family contender)",
          (("tops", "mvp"), ("mvpi", "mvp"), ("varac", "mvp"), ("neutral", "mvp")), ("final_return",),
          families=("NPG",)),
    Claim("e", "the released V~ critic beats the paper's Q~ critic", (("tops-v", "tops-q"),),
          ("final_return", "j_lambda")),
    Claim("f", "TOPS beats the risk-neutral method of its family on J_lambda", (("tops", "neutral"),), ("j_lambda",)),
)


def _label(role: str, family: str, critic: str) -> str | None:
    if role.startswith("tops-"):
        return f"{FAMILIES[family]['tops']}-{role[-1]}"
    if role == "tops":
        return f"{FAMILIES[family]['tops']}-{critic}"
    return FAMILIES[family][role]


@dataclass
class Finding:
    """One comparison of a claim: A against B on ``measure`` in a cell, with its corrected p-value
    and verdict."""

    claim: str
    measure: str
    task: str
    family: str
    a: str
    b: str
    comparison: stats.Comparison
    p_adjusted: float = math.nan
    verdict: str = "not detected"


@dataclass
class Verdict:
    """A claim's verdict on one measure, from its cells' (``cells``: ``(task, family) -> verdict``)."""

    claim: str
    measure: str
    verdict: str
    cells: dict[tuple[str, str], str] = field(default_factory=dict)
    rows: list[Finding] = field(default_factory=list)


def final_runs(sweeps) -> list[sweepdir.SweepRun]:
    """The runs of ``sweeps``: sweep directories (the runs their sweep.json lists), or the runs
    themselves (``sweepdir.SweepRun``, e.g. ``sweep.selected_runs``' final runs of a selection by
    one window rule, which its selected sweep.json need not list)."""
    if isinstance(sweeps, (list, tuple)) and sweeps and all(isinstance(r, sweepdir.SweepRun) for r in sweeps):
        return list(sweeps)
    return sweepdir.sweep_runs(sweeps)


def seed_values(sweep_dirs) -> dict[tuple[str, str], dict[str, list[float]]]:
    """``(env, label) -> measure -> values over its complete runs`` (seed order); ``sweep_dirs``:
    sweep directories or runs (``final_runs``)."""
    out: dict[tuple[str, str], dict[str, list[float]]] = {}
    for run in final_runs(sweep_dirs):
        res = run.result()
        if res.excluded is not None:
            continue
        for name, v in measures(res.rows, run.steps or res.final.step).items():
            out.setdefault((run.env, run.label), {}).setdefault(name, []).append(v)
    return out


def incomplete_runs(sweep_dirs) -> list[tuple[str, str]]:
    """The runs of ``sweep_dirs`` (``final_runs``) that ``seed_values`` would leave out, as ``(name,
    why)``: the analysis is fixed at every listed seed, so a verdict waits until this is empty."""
    return [(run.name, res.excluded) for run in final_runs(sweep_dirs)
            if (res := run.result()).excluded is not None]


def _roll_up(verdicts: list[str]) -> str:
    """A claim's verdict from its cells': a majority supported and none contradicted, or a
    majority contradicted; otherwise not detected."""
    n = len(verdicts)
    if sum(v == "supported" for v in verdicts) * 2 > n and "contradicted" not in verdicts:
        return "supported"
    if sum(v == "contradicted" for v in verdicts) * 2 > n:
        return "contradicted"
    return "not detected"


READINGS = ("supported", "partly supported", "not detected", "mixed", "partly contradicted", "contradicted")


def reading(cells: list[str]) -> str:
    """A claim's verdict from its cells' in six ways (``READINGS``): supported (a majority of cells
    supported, none contradicted), contradicted (a majority contradicted, none supported), partly
    supported / partly contradicted (some, not a majority, none the other way), mixed (some each
    way), not detected (none either way). The paper-scale study's plan rolled up in three
    (``_roll_up``); this reading names what its "not detected" hid, and the matched-critic study's
    plan uses it."""
    if not cells:
        raise ValueError("a claim needs at least one cell")
    n, s, c = len(cells), cells.count("supported"), cells.count("contradicted")
    if s and c:
        return "mixed"
    if s:
        return "supported" if 2 * s > n else "partly supported"
    if c:
        return "contradicted" if 2 * c > n else "partly contradicted"
    return "not detected"


def judge(claim: Claim, values: dict, tasks: list[str], critic: str = "q", test: str = "welch",
          alpha: float = 0.05) -> list[Verdict]:
    """``claim``'s verdict on each of its measures, from ``seed_values``' output over ``tasks``,
    with TOPS's critic ``critic`` ("q": the paper's; "v": the released code's)."""
    out = []
    for measure in claim.on:
        rows = []
        for task in tasks:
            for fam in claim.families:
                for ra, rb in claim.pairs:
                    a, b = _label(ra, fam, critic), _label(rb, fam, critic)
                    if a is None or b is None:
                        continue  # MVP has no PPO version
                    try:
                        va, vb = values[(task, a)][measure], values[(task, b)][measure]
                    except KeyError:
                        raise ValueError(f"claim ({claim.name}) needs complete runs of {a} and {b} on {task}") from None
                    rows.append(Finding(claim.name, measure, task, fam, a, b, stats.compare(va, vb, test=test)))
        for r, p in zip(rows, stats.holm([r.comparison.p for r in rows])):
            r.p_adjusted = float(p)
            r.verdict = stats.verdict(r.comparison, r.p_adjusted, alpha, BETTER[measure])
            if claim.large is not None and r.verdict == "supported" and r.comparison.g * BETTER[measure] < claim.large:
                r.verdict = "not detected"  # significant, but not by a large margin
        cells: dict[tuple[str, str], str] = {}
        for key in dict.fromkeys((r.task, r.family) for r in rows):
            vs = [r.verdict for r in rows if (r.task, r.family) == key]
            cells[key] = ("supported" if all(v == "supported" for v in vs)
                          else "contradicted" if "contradicted" in vs else "not detected")
        out.append(Verdict(claim.name, measure, _roll_up(list(cells.values())), cells, rows))
    return out


def side_by_side(this: list[Verdict], other: list[Verdict], names: tuple[str, str] = ("this", "other")) -> str:
    """A Markdown table setting two studies' verdicts side by side, one row per claim and measure
    of ``this`` (``judge``'s output, every claim's concatenated), with the cells whose verdict
    differs between the two, as "task family: other's -> this's"; ``names`` heads the two columns.
    A claim and measure ``other`` lacks reads "-"."""
    theirs = {(v.claim, v.measure): v for v in other}
    lines = [f"| claim | measure | {names[1]} | {names[0]} | cells that changed |", "|---|---|---|---|---|"]
    for v in this:
        o = theirs.get((v.claim, v.measure))
        changed = "-" if o is None else ", ".join(
            f"{t} {f}: {o.cells.get((t, f), '-')} -> {x}" for (t, f), x in v.cells.items()
            if o.cells.get((t, f)) != x) or "none"
        lines.append(f"| ({v.claim}) | {v.measure} | {o.verdict if o else '-'} | {v.verdict} | {changed} |")
    return "\n".join(lines)


__all__ = ["BETTER", "CLAIMS", "Claim", "EARLY", "FAMILIES", "Finding", "READINGS", "Verdict", "final_runs",
           "incomplete_runs", "judge", "measures", "reading", "seed_values", "side_by_side"]
