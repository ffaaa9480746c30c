"""The matched-critic study's verdict page, from the committed final runs, headed by its date,
machine, commit, package versions and command:

    python -m studies.matched_critic.report results/paper-scale results/matched-critic \\
        --out docs/studies/matched-critic/verdicts.md

It reads the final runs of both studies' selections by the plan's window rule (``--rule``,
default "steps") and refuses while any of them is incomplete.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import subprocess
import sys
from importlib import metadata
from pathlib import Path

from tops.persist import atomic_write

from . import analysis

LOCK = Path("results/matched-critic/lock.txt")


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


def page(answers: list[analysis.Answer]) -> str:
    """The verdict page's body: the summary, every comparison, the power at ten seeds."""
    parts = ["## Summary\n", analysis.summary(answers), "\n## Every comparison\n"]
    parts += [analysis.details(a) for a in answers]
    parts += ["## Power at ten seeds\n", analysis.power_table(10)]
    return "\n".join(parts) + "\n"


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("paper_scale", help="the paper-scale study's tuning sweep (its final runs under selected/)")
    p.add_argument("matched", help="this study's tuning sweep (its final runs under selected/)")
    p.add_argument("--rule", default="steps", help="the selection's window rule")
    p.add_argument("--out", type=Path, help="write the page here (default: print it)")
    a = p.parse_args(argv)
    answers = analysis.answers(analysis.arm_runs(a.paper_scale, a.matched, a.rule))
    text = header("Matched-critic study: the verdicts", "python -m studies.matched_critic.report "
                  + " ".join(sys.argv[1:] if argv is None else argv)) + page(answers)
    if a.out is None:
        print(text)
    else:
        a.out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(a.out, text)


if __name__ == "__main__":
    main()
