"""The matched-critic study's analysis, as docs/studies/matched-critic.md fixes it before the final runs.

Nine arms per actor family: each of TOPS, MVPI and VARAC with each of three critics,

* ``q``: the one-step Q~ of Eq. 13, its target re-evaluated before every minibatch step
  (``td_hold="minibatch"``, the paper-scale study's Q~);
* ``q-epoch``: the same Q~ with its target held fixed during each epoch (``td_hold="epoch"``);
* ``v``: V~ fit to GAE returns (VARAC: both moment critics V critics).

Two kinds of question, each a set of comparisons of ten final seeds (``stats.compare``: Welch's
t, Hedges' g and the difference with 95% BCa intervals), Holm-corrected together per question and
measure, each comparison read as supported, contradicted or not detected (``stats.verdict``):

* algorithms under one critic (the paper's claims with the critic matched): ``a-<critic>`` TOPS
  against MVPI and VARAC on the early and the final return; ``b-<critic>`` the same on the
  learning-curve area by a large margin (Hedges' g of at least 0.8); ``c-<critic>`` the order
  TOPS > VARAC > MVPI on ``J_lambda``;
* critics within one algorithm: ``hold-<algo>`` Q~ held per epoch against Q~ re-evaluated per
  minibatch, and ``v-<algo>`` V~ against Q~ held per epoch, each on the final return and
  ``J_lambda``.

A cell is one task in one family: supported when every comparison of the cell is, contradicted
when any is, not detected otherwise. A question's verdict over its cells (``roll_up``): supported
(a majority of cells supported, none contradicted), contradicted (a majority contradicted, none
supported), partly supported (some supported, none contradicted, not a majority), partly
contradicted (some contradicted, none supported, not a majority), mixed (some of each), not
detected (none either way). The permutation test of the same differences, corrected the same
way, stands beside every comparison (``test="permutation"``), and the page lists the cells where
the two tests disagree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from studies.paper_scale import claims
from tops.runs import sweepdir
from tops.analysis import stats
from tops.sweeps.selection import selected_runs

ALGOS = ("tops", "mvpi", "varac")
CRITICS = ("q", "q-epoch", "v")
FAMILIES = ("npg", "ppo")
TASKS = ("Walker2d-v5", "Hopper-v5")
NAMES = {"tops": "TOPS", "mvpi": "MVPI", "varac": "VARAC", "q": "Q~ per minibatch", "q-epoch": "Q~ held per epoch",
         "v": "V~ (GAE)"}
# the paper-scale study's labels for the arms it ran (its MVPI had V~, its VARAC the per-minibatch Q~)
REUSED = {("mvpi", "v"): "mvpi-{f}", ("varac", "q"): "varac-{f}"}
VERDICTS = claims.READINGS
roll_up = claims.reading  # a question's verdict from its cells' (module docstring)
LARGE = 0.8


def label(algo: str, critic: str, family: str) -> str:
    """The contender label of an arm: ``tops-npg-q-epoch``, ``mvpi-ppo`` (the paper-scale study's V~
    MVPI), ``varac-npg`` (its per-minibatch Q~ VARAC), ..."""
    if algo not in ALGOS or critic not in CRITICS or family not in FAMILIES:
        raise ValueError(f"no arm {algo!r} / {critic!r} / {family!r}: algorithms {ALGOS}, critics {CRITICS}, "
                         f"families {FAMILIES}")
    return REUSED.get((algo, critic), "{a}-{f}-{c}").format(a=algo, f=family, c=critic)


def arm_of(lab: str) -> tuple[str, str, str] | None:
    """``label``'s inverse: ``(algo, critic, family)``, or None for a label of no arm."""
    for a in ALGOS:
        for c in CRITICS:
            for f in FAMILIES:
                if label(a, c, f) == lab:
                    return a, c, f
    return None


@dataclass(frozen=True)
class Question:
    """A question: per cell, ``pairs`` of arms ``((algo, critic), (algo, critic))`` whose
    comparisons test "the first is better than the second" on each of ``on``; ``large``: a
    supported comparison also needs Hedges' g of at least this in the first's favour."""

    name: str
    text: str
    pairs: tuple[tuple[tuple[str, str], tuple[str, str]], ...]
    on: tuple[str, ...]
    large: float | None = None


def questions() -> tuple[Question, ...]:
    """Every question of the study, in the order the page reports them."""
    out = []
    for c in CRITICS:
        n = NAMES[c]
        vs = ((("tops", c), ("mvpi", c)), (("tops", c), ("varac", c)))
        out += [Question(f"a-{c}", f"with {n}, TOPS outperforms MVPI and VARAC", vs, ("early_return", "final_return")),
                Question(f"b-{c}", f"with {n}, TOPS outperforms them by a large margin on the learning curve", vs,
                         ("curve_area",), LARGE),
                Question(f"c-{c}", f"with {n}, the order TOPS > VARAC > MVPI",
                         ((("tops", c), ("varac", c)), (("varac", c), ("mvpi", c))), ("j_lambda",))]
    for a in ALGOS:
        out += [Question(f"hold-{a}", f"{NAMES[a]}: Q~ held per epoch beats Q~ re-evaluated per minibatch",
                         (((a, "q-epoch"), (a, "q")),), ("final_return", "j_lambda")),
                Question(f"v-{a}", f"{NAMES[a]}: V~ beats Q~ held per epoch", (((a, "v"), (a, "q-epoch")),),
                         ("final_return", "j_lambda"))]
    return tuple(out)


@dataclass
class Row:
    """One comparison: A against B on ``measure`` in a cell, by Welch (the verdict's test) and by
    permutation (beside it), each with its Holm-corrected p-value and verdict."""

    question: str
    measure: str
    task: str
    family: str
    a: str
    b: str
    welch: stats.Comparison
    permutation: stats.Comparison
    p_holm: float = math.nan
    verdict: str = "not detected"
    perm_p_holm: float = math.nan
    perm_verdict: str = "not detected"


@dataclass
class Answer:
    """A question's verdict on one measure, with its cells' (``(task, family) -> verdict``) by
    Welch and by permutation."""

    question: Question
    measure: str
    verdict: str
    cells: dict[tuple[str, str], str] = field(default_factory=dict)
    perm_verdict: str = "not detected"
    perm_cells: dict[tuple[str, str], str] = field(default_factory=dict)
    rows: list[Row] = field(default_factory=list)


def cell_verdict(verdicts: list[str]) -> str:
    """A cell's verdict from its comparisons': supported when all are, contradicted when any is."""
    if verdicts and all(v == "supported" for v in verdicts):
        return "supported"
    return "contradicted" if "contradicted" in verdicts else "not detected"


def _judge(rows: list[Row], measure: str, q: Question, test: str, alpha: float) -> None:
    which = "welch" if test == "welch" else "permutation"
    ps = stats.holm([getattr(r, which).p for r in rows])
    for r, p in zip(rows, ps):
        comp = getattr(r, which)
        v = stats.verdict(comp, float(p), alpha, claims.BETTER[measure])
        if q.large is not None and v == "supported" and comp.g * claims.BETTER[measure] < q.large:
            v = "not detected"  # significant, but not by a large margin
        if which == "welch":
            r.p_holm, r.verdict = float(p), v
        else:
            r.perm_p_holm, r.perm_verdict = float(p), v


def answer(q: Question, values: dict, tasks=TASKS, alpha: float = 0.05, resamples: int = 9999) -> list[Answer]:
    """``q``'s answer on each of its measures from ``values`` (``claims.seed_values``' output:
    ``(task, label) -> measure -> values``)."""
    out = []
    for measure in q.on:
        rows = []
        for task in tasks:
            for fam in FAMILIES:
                for (aa, ca), (ab, cb) in q.pairs:
                    a, b = label(aa, ca, fam), label(ab, cb, fam)
                    try:
                        va, vb = values[(task, a)][measure], values[(task, b)][measure]
                    except KeyError:
                        raise ValueError(f"question {q.name} needs complete runs of {a} and {b} on {task}") from None
                    rows.append(Row(q.name, measure, task, fam.upper(), a, b,
                                    stats.compare(va, vb, "welch", resamples=resamples),
                                    stats.compare(va, vb, "permutation", resamples=resamples)))
        _judge(rows, measure, q, "welch", alpha)
        _judge(rows, measure, q, "permutation", alpha)
        keys = list(dict.fromkeys((r.task, r.family) for r in rows))
        cells = {k: cell_verdict([r.verdict for r in rows if (r.task, r.family) == k]) for k in keys}
        perm = {k: cell_verdict([r.perm_verdict for r in rows if (r.task, r.family) == k]) for k in keys}
        out.append(Answer(q, measure, roll_up(list(cells.values())), cells, roll_up(list(perm.values())), perm, rows))
    return out


def hold_default(answers: list[Answer]) -> str:
    """tops' default ``td_hold`` by the study page's rule: "epoch" when some ``hold-<algo>`` question
    is supported or partly supported on a measure and no cell of any of them is contradicted on
    either; "minibatch" otherwise. One default for every algorithm: contenders compared under one
    critic fit it the same way."""
    holds = [a for a in answers if a.question.name.startswith("hold-")]
    if not holds:
        raise ValueError("no hold-<algo> answer: the default follows from those questions")
    if any("contradicted" in a.cells.values() for a in holds):
        return "minibatch"
    return "epoch" if any(a.verdict in ("supported", "partly supported") for a in holds) else "minibatch"


def arm_runs(paper_scale: str | Path, matched: str | Path, rule: str = "steps") -> list[sweepdir.SweepRun]:
    """The final runs of every arm on the study's tasks: the paper-scale study's selection and this
    study's, each by the window ``rule``; runs of other contenders or tasks are left out."""
    runs = [*selected_runs(paper_scale, rule), *selected_runs(matched, rule)]
    return [r for r in runs if arm_of(r.label) is not None and r.env in TASKS]


def answers(runs, tasks=TASKS, alpha: float = 0.05, resamples: int = 9999) -> list[Answer]:
    """Every question's answers from the complete final runs ``runs`` (``arm_runs``); refuses while
    any run is incomplete (the analysis is fixed at every listed seed)."""
    missing = claims.incomplete_runs(runs)
    if missing:
        raise ValueError(f"{len(missing)} final run(s) are not complete, e.g. {missing[0][0]} ({missing[0][1]})")
    values = claims.seed_values(runs)
    return [a for q in questions() for a in answer(q, values, tasks, alpha, resamples)]


def summary(answers_: list[Answer]) -> str:
    """One line per question and measure: the verdict by Welch (and by permutation where it differs)
    and the cells that are not "not detected"."""
    lines = ["| question | measure | verdict (Welch, Holm) | permutation | cells supported / contradicted |",
             "|---|---|---|---|---|"]
    for a in answers_:
        s = [f"{t} {f}" for (t, f), v in a.cells.items() if v == "supported"]
        c = [f"{t} {f}" for (t, f), v in a.cells.items() if v == "contradicted"]
        perm = a.perm_verdict if a.perm_verdict != a.verdict else "same"
        lines.append(f"| {a.question.name}: {a.question.text} | {a.measure} | **{a.verdict}** | {perm} | "
                     f"{', '.join(s) or '-'} / {', '.join(c) or '-'} |")
    return "\n".join(lines)


def details(a: Answer) -> str:
    """Every comparison of one answer, both tests side by side."""
    head = (f"### {a.question.name}: {a.question.text}, on {a.measure}: **{a.verdict}** "
            f"(permutation: {a.perm_verdict})\n\n")
    lines = ["| task | family | A | B | mean A | mean B | diff [95% BCa] | g [95% BCa] | Welch t (df) | p | p (Holm) "
             "| verdict | perm. p | perm. p (Holm) | perm. verdict |", "|" + "---|" * 15]
    for r in a.rows:
        c = r.welch
        lines.append(f"| {r.task} | {r.family} | {r.a} | {r.b} | {c.mean_a:.4g} | {c.mean_b:.4g} | {c.diff:.4g} "
                     f"[{c.diff_ci[0]:.4g}, {c.diff_ci[1]:.4g}] | {c.g:.2f} [{c.g_ci[0]:.2f}, {c.g_ci[1]:.2f}] | "
                     f"{c.t:.2f} ({c.df:.1f}) | {c.p:.3g} | {r.p_holm:.3g} | {r.verdict} | {r.permutation.p:.3g} | "
                     f"{r.perm_p_holm:.3g} | {r.perm_verdict} |")
    split = [f"{t} {f} (Welch {v}, permutation {a.perm_cells[(t, f)]})" for (t, f), v in a.cells.items()
             if a.perm_cells[(t, f)] != v]
    cells = "Cells: " + ", ".join(f"{t} {f}: {v}" for (t, f), v in a.cells.items())
    return head + "\n".join(lines) + "\n\n" + cells + ".\n" + (
        "Where the tests disagree: " + "; ".join(split) + ".\n" if split else "The two tests agree in every cell.\n")


def power_table(seeds: int = 10, effects=(1.0, 1.5, 2.0), alpha: float = 0.05) -> str:
    """The power of a Welch comparison at ``seeds`` seeds to detect each standardised effect, at
    Holm's first step over each question's number of comparisons per measure."""
    sizes = sorted({len(TASKS) * len(FAMILIES) * len(q.pairs) for q in questions()})
    lines = ["| comparisons corrected together | " + " | ".join(f"g = {e:g}" for e in effects) + " |",
             "|---|" + "---|" * len(effects)]
    for m in sizes:
        lines.append(f"| {m} | " + " | ".join(f"{stats.welch_power(e, seeds, alpha, m):.2f}" for e in effects) + " |")
    return "\n".join(lines)


__all__ = ["ALGOS", "CRITICS", "FAMILIES", "TASKS", "VERDICTS", "Answer", "Question", "Row", "answer", "answers",
           "arm_of", "arm_runs", "cell_verdict", "details", "hold_default", "label", "power_table", "questions",
           "roll_up", "summary"]
