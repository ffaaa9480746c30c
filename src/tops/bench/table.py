"""The protocol-cost table of docs/studies/performance.md, from committed ``tops bench`` results.

A manifest (JSON) lists bench result files (``tops bench --out``) in the order they were
measured, each with the commit it measured and the date::

    {"goal": 1.25, "files": [{"file": "protocol-k10-Hopper-v5.json", "commit": "a3d8c5d",
                              "date": "2026-12-18"}, ...]}

(paths relative to the manifest). A cell of the table is the cost of a paper-protocol run in raw
env time: ``env-random``'s rate over the contender's, both from the same file (one run, side by
side on one machine), so the machine's speed on the day cancels. A later file's measurement of a
cell replaces an earlier one's.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from .measure import PROTOCOL, PROTOCOL_SEEDS, SIDE_BY_SIDE


@dataclass(frozen=True)
class Cost:
    """One measured cell: ``task`` x ``variant`` with ``seeds`` runs per process."""

    task: str
    variant: str
    seeds: int
    cost: float  # the run's time over the raw env time of its env steps
    rss_mb: float
    commit: str
    date: str
    file: str


def _manifest(path: Path) -> dict:
    try:
        manifest = json.loads(path.read_text())
        files = manifest["files"]
        if not isinstance(files, list) or not all({"file", "commit", "date"} <= set(f) for f in files):
            raise KeyError
    except FileNotFoundError:
        raise ValueError(f"no bench manifest at {path}") from None
    except (json.JSONDecodeError, KeyError, TypeError):
        raise ValueError(f"{path} is not a bench manifest: expected {{\"files\": [{{\"file\", \"commit\", "
                         f"\"date\"}}, ...]}} (and an optional \"goal\")") from None
    return manifest


def _positive(x) -> bool:
    import math

    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) and x > 0


def protocol_costs(manifest_path: str | Path) -> list[Cost]:
    """Every protocol cell of the manifest's files, the newest measurement of each, in table
    order (task, then ``PROTOCOL``'s order of variants, one seed before ten)."""
    path = Path(manifest_path)
    cells: dict[tuple[str, str, int], Cost] = {}
    for entry in _manifest(path)["files"]:
        result_path = path.parent / entry["file"]
        try:
            res = json.loads(result_path.read_text())
            task, sps, rss = res["env"], res["median_sps"], res["peak_rss_mb"]
        except (FileNotFoundError, json.JSONDecodeError, KeyError, TypeError):
            raise ValueError(f"{result_path} (named in {path}) is not a readable tops bench result") from None
        if not isinstance(sps, dict) or not isinstance(rss, dict):
            raise ValueError(f"{result_path}: median_sps and peak_rss_mb must be mappings of contender to number")
        if "env-random" not in sps:
            raise ValueError(f"{result_path} has no env-random rate: its protocol runs have no yardstick")
        for name, rate in sps.items():
            if not _positive(rate):
                raise ValueError(f"{result_path}: the rate of {name} must be a positive number of steps per second, "
                                 f"got {rate!r}")
        for name, rate in sps.items():
            if not name.startswith("protocol-") or name.endswith(f"-x{SIDE_BY_SIDE}"):
                continue  # side-by-side processes measure scaling, not a run's cost
            variant = name.removeprefix("protocol-")
            seeds = 1
            if variant.endswith(f"-k{PROTOCOL_SEEDS}"):
                variant, seeds = variant.removesuffix(f"-k{PROTOCOL_SEEDS}"), PROTOCOL_SEEDS
            if name not in rss or not _positive(rss[name]):
                raise ValueError(f"{result_path}: {name} has no peak_rss_mb (a positive number of MB), got "
                                 f"{rss.get(name)!r}")
            cells[(task, variant, seeds)] = Cost(task, variant, seeds, sps["env-random"] / rate, rss[name],
                                                 entry["commit"], entry["date"], entry["file"])
    order = {v: i for i, v in enumerate(PROTOCOL)}
    return sorted(cells.values(), key=lambda c: (c.task, order.get(c.variant, len(order)), c.variant, c.seeds))


def protocol_table(manifest_path: str | Path) -> str:
    """The manifest's cells as a Markdown table: per task and variant the cost with one seed per
    process and with ten in lockstep, whether the ten-seed cost meets the goal, the ten-seed
    process's peak RSS, and the commits measured."""
    path = Path(manifest_path)
    goal = float(_manifest(path).get("goal", 1.25))
    by_cell: dict[tuple[str, str], dict[int, Cost]] = {}
    for c in protocol_costs(path):
        by_cell.setdefault((c.task, c.variant), {})[c.seeds] = c
    lines = [f"| task | variant | 1 seed per process | {PROTOCOL_SEEDS} seeds in lockstep | at most {goal:g}x "
             f"| peak RSS MB ({PROTOCOL_SEEDS} seeds) | commits (1 / {PROTOCOL_SEEDS}) |",
             "|---|---|---|---|---|---|---|"]
    for (task, variant), cells in by_cell.items():
        one, many = cells.get(1), cells.get(PROTOCOL_SEEDS)
        fmt = lambda c: f"{c.cost:.2f}x" if c else "not measured"  # noqa: E731
        met = "" if many is None else ("yes" if many.cost <= goal else "no")
        rss = f"{many.rss_mb:.0f}" if many else ""
        commits = " / ".join(c.commit if c else "-" for c in (one, many))
        lines.append(f"| {task} | {variant} | {fmt(one)} | {fmt(many)} | {met} | {rss} | {commits} |")
    return "\n".join(lines)
