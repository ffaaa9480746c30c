"""docs/reliability.md from the probe's committed results (``probe.json``, ``memory.json``).

    python -m studies.reliability.report results/reliability > docs/reliability.md
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from studies.reliability.classify import CLASSES


def counts(results: list[dict]) -> dict[str, int]:
    """Cases per class, in ``CLASSES`` order."""
    return {c: sum(r["class"] == c for r in results) for c in CLASSES}


def page(results_dir: Path) -> str:
    probe = json.loads((results_dir / "probe.json").read_text())
    memory_path = results_dir / "memory.json"
    memory = json.loads(memory_path.read_text()) if memory_path.exists() else {}
    rs = probe["results"]
    out = ["# Reliability: a probe of hostile cases", "",
           f"- Date: {probe['date']}. Machine: {probe['cpu_count']}-core CPU (no GPU), load average "
           f"{probe['load_average_1m']:g} at the end (other work ran beside it). Commit: {probe['commit']}.",
           "- Commands (the page is generated from the committed results):", "",
           "      python -m studies.reliability.probe --out results/reliability",
           "      python -m studies.reliability.memory --out results/reliability",
           "      python -m studies.reliability.report results/reliability > docs/reliability.md", "",
           f"Each case runs one command in a directory of its own, in a process with one thread, "
           f"{probe['memory_cap_gib']:g} GiB of address space and {probe['time_limit_s']} s. It is classed by "
           "`studies/reliability/classify.py`, in this order: a hang (past the time limit), memory exhaustion, "
           "a file written outside the case's directory, a traceback, a failed check of what the command left "
           "(silently wrong, or data loss), an exit or message other than expected (unclear), else ok. The "
           "cases are new ones, written for this probe, in the classes of the hostile report of 2026-12-24 "
           "(`studies/reliability/cases.py`); the report's own cases are tests in `tests/`.", "",
           "| class | cases |", "|---|---|"]
    out += [f"| {c} | {n} |" for c, n in counts(rs).items()]
    out += ["", f"{len(rs)} cases.", "", "| case | probes for | class | seconds | what it said |", "|---|---|---|---|---|"]
    for r in rs:
        said = r["message"].replace("|", "\\|")
        out.append(f"| {r['case']} | {r['probes']} | {r['class']} | {r['seconds']:g} | {said} |")
    if memory:
        if "runs" in memory:
            when = (f"on {memory['date']}, commit {memory['commit']}, a {memory['cpu_count']}-core CPU at load "
                    f"average {memory['load_average_1m']:g}")
        else:  # written before the record carried its date and commit
            when = "its date and commit not recorded"
        out += ["", "## Peak memory of ordinary runs", "",
                "Peak resident memory of `tops train` in a process of its own, one thread "
                f"(`studies/reliability/memory.py`), {when}:", "",
                "| run | peak MiB |", "|---|---|"]
        out += [f"| {name} | {mb:.0f} |" for name, mb in memory.get("runs", memory).items()]
    return "\n".join(out) + "\n"


if __name__ == "__main__":
    print(page(Path(sys.argv[1])), end="")
