"""Contenders from several sweep directories compared seed for seed: each contender's final
metrics on the seeds that every contender finished, task by task (``studies/tools/paired_table.py``),
and each seed's periodic evaluation at one step (``studies/tools/returns_at_step.py``)."""

from __future__ import annotations

from pathlib import Path

from ..runs.sweepdir import sweep_runs


def finals(sweep_dir: str | Path, label: str) -> dict[tuple[str, int], dict]:
    """``(env, seed) -> final evaluation metrics`` of the complete runs of ``label`` (a contender
    of the sweep) in ``sweep_dir``; unfinished, failed or extended runs are left out."""
    out = {}
    for r in sweep_runs(Path(sweep_dir)):
        if r.label != label:
            continue
        res = r.result()  # complete runs of the stated budget only
        if res.excluded is None:
            out[(r.env, int(r.seed))] = res.final.eval
    return out


def parse_contender(arg: str) -> tuple[Path, str]:
    """``SWEEP_DIR:LABEL`` as ``(SWEEP_DIR, LABEL)``."""
    d, sep, label = arg.rpartition(":")
    if not sep or not d or not label:
        raise ValueError(f"{arg!r}: expected SWEEP_DIR:LABEL (a sweep directory and a contender's label)")
    return Path(d), label


def paired_table(contenders: list[tuple[str | Path, str]], metrics: list[str]) -> str:
    """A Markdown table: for every task that all ``contenders`` (``(sweep_dir, label)``, labels
    distinct) ran, the seeds they all finished, and per metric and contender the mean over those
    seeds with the per-seed values. The seed-for-seed comparison of docs/guide/integrations.md."""
    labels = [label for _, label in contenders]
    if len(set(labels)) != len(labels):
        raise ValueError(f"contender labels must differ, got {labels}")
    runs = {label: finals(d, label) for d, label in contenders}
    for label, r in runs.items():
        if not r:
            raise ValueError(f"no complete run of {label!r} in its sweep directory")
    envs = sorted(set.intersection(*({e for e, _ in r} for r in runs.values())))
    lines = ["| task | seeds | " + " | ".join(f"{label}: {m}" for m in metrics for label in runs) + " |",
             "|---|---|" + "---|" * (len(metrics) * len(runs))]
    for env in envs:
        seeds = sorted(set.intersection(*({s for e, s in r if e == env} for r in runs.values())))
        if not seeds:
            continue
        cells = []
        for m in metrics:
            for r in runs.values():
                vals = [float(r[(env, s)][m]) for s in seeds]
                cells.append(f"{sum(vals) / len(vals):.4g} ({', '.join(f'{v:.4g}' for v in vals)})")
        lines.append(f"| {env} | {', '.join(map(str, seeds))} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def at_step(sweep_dir: str | Path, label: str, env: str, step: int) -> dict[int, dict]:
    """``seed -> metrics`` of ``label``'s periodic evaluation at ``step`` on ``env``, for every run
    of the sweep that logged one there (finished or not: a learning curve's point)."""
    from ..runs.rundir import read_rows

    out = {}
    for r in sweep_runs(Path(sweep_dir)):
        if r.label != label or r.env != env:
            continue
        try:
            rows = read_rows(r.dir)
        except (FileNotFoundError, ValueError):
            continue  # a run that never evaluated
        hit = [row for row in rows if row.kind == "periodic" and row.step == step]
        if hit:
            out[int(r.seed)] = hit[0].eval
    return dict(sorted(out.items()))
