"""The matched-critic study's verdict page, from the committed final runs, headed by its date,
machine, commit, package versions and command:

    python -m studies.matched_critic.report --pages

(the two studies' sweeps ``results/paper-scale`` and ``results/matched-critic`` by default).

It reads the final runs of both studies' selections by the plan's window rule (``--rule``,
default "steps") and refuses while any of them is incomplete. With ``--pages`` it also writes the
plan's sentences, one per critic and one across critics (``sentences``), into the generated block
``critics`` of the README, docs/studies/matched-critic.md, docs/studies/paper-scale.md and
docs/studies/reproduction.md.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import statistics
import subprocess
import sys
from importlib import metadata
from pathlib import Path

from studies.paper_scale import claims
from studies.tools import generated
from tops.persist import atomic_write

from . import analysis

LOCK = Path("results/matched-critic/lock.txt")
VERDICT_PAGE = Path("docs/studies/matched-critic/verdicts.md")
PAGES = (Path("README.md"), Path("docs/studies/matched-critic.md"), Path("docs/studies/paper-scale.md"),
         Path("docs/studies/reproduction.md"))
COMMAND = "python -m studies.matched_critic.report --pages"
MARKS = generated.markers("critics", COMMAND)
CRITIC_TEXT = {"q": "`Q~` re-evaluated per minibatch (the paper-scale study's)",
               "q-epoch": "`Q~` held per epoch", "v": "`V~` (GAE)"}


def lock_lines(path: Path) -> dict[str, str]:
    """``name -> version`` of a lock file's package lines (``name==version``; comments skipped)."""
    out = {}
    for line in path.read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if "==" in line:
            name, version = line.split("==", 1)
            out[name.strip().lower().replace("_", "-")] = version.strip()
    return out


def versions_note(lock: Path) -> str:
    """Whether this environment's versions of the lock's packages are the lock's."""
    if not lock.exists():
        return f"no lock file at {lock}"
    have = {d.metadata["Name"].lower().replace("_", "-"): d.version for d in metadata.distributions()}
    off = [f"{n} {v} (lock {want})" for n, want in lock_lines(lock).items() if (v := have.get(n)) != want
           and n not in ("setuptools", "pip", "wheel")]
    return f"the lock file's ({lock})" if not off else f"NOT the lock file's ({lock}): " + ", ".join(off[:5])


def header(title: str, command: str) -> str:
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    machine = f"{os.cpu_count()}-core CPU ({platform.machine()}), Python {platform.python_version()}"
    return (f"# {title}\n\nDate: {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d}. Machine: {machine}. "
            f"Commit: {commit or 'unknown'}. Package versions: {versions_note(LOCK)}. Command:\n\n    {command}\n\n")


ARM_MEASURES = {"final_return": "Final return", "early_return": "Early return (evaluations up to 3.3e5 steps)",
                "j_lambda": "`J_lambda` (the final evaluation's `j_lambda_sigma`)"}


def arms_table(values: dict, measure: str) -> str:
    """Every arm's median of ``measure`` over its seeds, with the mean in brackets: a row per task,
    family and critic, a column per algorithm (``values``: ``claims.seed_values``' output)."""
    fmt = "{:.0f}" if measure.endswith("return") else "{:.3f}"
    lines = ["| task | actor | critic | " + " | ".join(analysis.NAMES[a] for a in analysis.ALGOS) + " |",
             "|---|---|---|" + "---|" * len(analysis.ALGOS)]
    for task in analysis.TASKS:
        for f in analysis.FAMILIES:
            for c in analysis.CRITICS:
                cells = []
                for a in analysis.ALGOS:
                    v = values[(task, analysis.label(a, c, f))][measure]
                    cells.append(f"{fmt.format(statistics.median(v))} ({fmt.format(statistics.fmean(v))})")
                lines.append(f"| {task} | {f.upper()} | {analysis.NAMES[c]} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def page(answers: list[analysis.Answer], values: dict) -> str:
    """The verdict page's body: the arms' medians, the summary, every comparison, the power at
    ten seeds (``values``: the seeds' measures, ``claims.seed_values``)."""
    parts = ["## The arms\n", "Median over the ten seeds (mean in brackets), 1e6 steps.\n"]
    parts += [f"{text}:\n\n{arms_table(values, m)}" for m, text in ARM_MEASURES.items()]
    parts += ["## Summary\n", analysis.summary(answers), "\n## Every comparison\n"]
    parts += [analysis.details(a) for a in answers]
    parts += ["## Power at ten seeds\n", analysis.power_table(10)]
    return "\n".join(parts) + "\n"


def _g_range(a: analysis.Answer, opponent: str | None = None) -> str:
    """Hedges' g over an answer's comparisons (those against ``opponent``'s arms only, if given)."""
    gs = [r.welch.g for r in a.rows if opponent is None or analysis.arm_of(r.b)[0] == opponent]
    lo, hi = min(gs), max(gs)
    return f"g {lo:+.1f}" if round(lo, 1) == round(hi, 1) else f"g {lo:+.1f} to {hi:+.1f}"


def sentences(answers: list[analysis.Answer], link: str) -> str:
    """The plan's README sentences: per critic, what the paper's claims (a), (b), (c) read against
    MVPI and VARAC with that critic, and across critics what the held target and ``V~`` change;
    each verdict with its Hedges' g range; ``link`` the verdict page from where the text stands."""
    by = {(a.question.name, a.measure): a for a in answers}
    out = []
    for c in analysis.CRITICS:
        early, final = by[(f"a-{c}", "early_return")], by[(f"a-{c}", "final_return")]
        area, order = by[(f"b-{c}", "curve_area")], by[(f"c-{c}", "j_lambda")]
        out.append(f"- With {CRITIC_TEXT[c]}: (a) TOPS ahead of MVPI and VARAC **{final.verdict}** on the final "
                   f"return ({_g_range(final, 'mvpi')} vs MVPI, {_g_range(final, 'varac')} vs VARAC), "
                   f"**{early.verdict}** on the early one; (b) by a large margin **{area.verdict}**; (c) TOPS > "
                   f"VARAC > MVPI **{order.verdict}**.")
    across = []
    for kind, text in (("hold", "the held `Q~` over the per-minibatch one"), ("v", "`V~` over the held `Q~`")):
        parts = [f"**{by[(f'{kind}-{a}', 'final_return')].verdict}** for {analysis.NAMES[a]} "
                 f"({_g_range(by[(f'{kind}-{a}', 'final_return')])})" for a in analysis.ALGOS]
        across.append(f"{text} {', '.join(parts)}")
    out.append(f"- Across critics (final return): {across[0]}; {across[1]}. So tops' default `td_hold` is "
               f"`\"{analysis.hold_default(answers)}\"` (the study page's rule).")
    out.append(f"\nWelch with Holm, ten seeds, 1e6 steps on Hopper-v5 and Walker2d-v5, both actors; effects under "
               f"g = 1.5 are likely missed ([every comparison]({link})).")
    return "\n".join(out)


def page_block(answers: list[analysis.Answer], page: Path) -> str:
    """The ``critics`` block of ``page`` (one of ``PAGES``): the sentences, linked to the verdict
    page from where ``page`` stands."""
    return sentences(answers, os.path.relpath(VERDICT_PAGE, page.parent))


def write_pages(answers: list[analysis.Answer], root: Path = Path(".")) -> None:
    """The ``critics`` block of every page in ``PAGES`` (under ``root``)."""
    for page in PAGES:
        generated.write(root / page, MARKS, page_block(answers, page))


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("paper_scale", nargs="?", default="results/paper-scale",
                   help="the paper-scale study's tuning sweep (its final runs under selected/)")
    p.add_argument("matched", nargs="?", default="results/matched-critic",
                   help="this study's tuning sweep (its final runs under selected/)")
    p.add_argument("--rule", default="steps", help="the selection's window rule")
    p.add_argument("--out", type=Path, help="write the page here (default: print it; with --pages: "
                   f"{VERDICT_PAGE})")
    p.add_argument("--pages", action="store_true", help="write the verdict page and the sentences into the README and "
                   "study pages")
    a = p.parse_args(argv)
    runs = analysis.arm_runs(a.paper_scale, a.matched, a.rule)
    answers = analysis.answers(runs)
    if a.pages:
        write_pages(answers)
        a.out = a.out or VERDICT_PAGE
    text = header("Matched-critic study: the verdicts", "python -m studies.matched_critic.report "
                  + " ".join(sys.argv[1:] if argv is None else argv)) + page(answers, claims.seed_values(runs))
    if a.out is None:
        print(text)
    else:
        a.out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(a.out, text)


if __name__ == "__main__":
    main()
