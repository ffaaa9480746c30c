"""Published figures of another library, kept as a committed file, as an outside reference beside
a study's table (the paper-scale report sets CleanRL's 1e6-step PPO returns beside its final
returns). A reference file (JSON) names where its figures come from and how they were measured::

    {"what": ..., "source": URL, "commit": ..., "path": ..., "metric": ..., "steps": 1000000,
     "seeds": 3, "protocol": ..., "returns": {"Hopper-v4": [mean, std], ...}}

A reference is not a contender: its tasks, protocol and metric differ (CleanRL: MuJoCo v4, no
action noise, training episodes), and the table says so."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

REQUIRED = ("what", "source", "commit", "path", "metric", "steps", "seeds", "protocol", "returns")


def read_reference(path: str | Path) -> dict:
    """The reference file, checked: every field of ``REQUIRED``, each return a finite ``[mean, std]``."""
    path = Path(path)
    try:
        ref = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path} is not a readable reference file: {exc}") from None
    missing = [k for k in REQUIRED if k not in ref]
    if missing:
        raise ValueError(f"{path} lacks {', '.join(missing)}; a reference file names {', '.join(REQUIRED)}")
    for env, value in ref["returns"].items():
        if not (isinstance(value, list) and len(value) == 2 and all(isinstance(v, (int, float)) and math.isfinite(v)
                                                                   for v in value)):
            raise ValueError(f"{path}: returns[{env!r}] must be [mean, std], got {value!r}")
    return ref


def reference_table(ref: dict, tasks: dict[str, str], ours: dict[str, dict[str, list[float]]] | None = None) -> str:
    """A Markdown table of the reference's returns for ``tasks`` (``{our task: its task}``, e.g.
    ``{"Hopper-v5": "Hopper-v4"}``), headed by what it is and followed by its source; ``ours``
    (``{column: {our task: values over seeds}}``) adds a column each, as mean ± standard deviation
    over the seeds, the form of the reference's own figures."""
    ours = ours or {}
    lines = ["| task | reference task | " + " | ".join([ref["what"], *ours]) + " |", "|---" * (3 + len(ours)) + "|"]
    for mine, theirs in tasks.items():
        value = ref["returns"].get(theirs)
        cells = [f"{value[0]:.1f} ± {value[1]:.1f}" if value is not None else "-"]
        for column in ours.values():
            v = np.asarray(column.get(mine, []), dtype=float)
            cells.append(f"{v.mean():.1f} ± {v.std(ddof=1) if len(v) > 1 else 0.0:.1f} "
                         f"({len(v)} seed{'s' * (len(v) != 1)})" if len(v) else "-")
        lines.append(f"| {mine} | {theirs} | " + " | ".join(cells) + " |")
    lines.append(f"\n{ref['steps']:,} steps, {ref['seeds']} seeds; {ref['metric']}; {ref['protocol']}. "
                 f"Source: {ref['source']} at {ref['commit'][:10]}, {ref['path']}.")
    return "\n".join(lines)
