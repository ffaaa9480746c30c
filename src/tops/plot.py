"""Figures and tables of a sweep: the paper's Fig. 2/3 layout and a final-performance table."""

from __future__ import annotations

import csv
import io
import json
from collections import defaultdict
from pathlib import Path

import numpy as np

from .persist import atomic_write_text


TABLE_METRICS = ("return_mean", "return_var", "j_lambda_sigma", "cvar_10")
LABELS = {
    "return_mean": "episodic return",
    "return_var": "variance of episodic return",
    "reward_mean": "mean per-step reward",
    "reward_var": "per-step reward variance",
    "j_lambda_pooled": "J_lambda, steps pooled uniformly",
    "reward_mean_sigma": "mean per-step reward under sigma_pi",
    "reward_var_sigma": "per-step reward variance under sigma_pi",
    "j_lambda_sigma": "J_lambda under sigma_pi",
    "mean_variance": "E[G] - lambda Var(G)",
    "failure_rate": "failure rate",
    "cvar_10": "CVaR 10% of return",
}


def _read_rows(run_dir: Path) -> list[dict]:
    path = run_dir / "evaluations.csv"
    if not path.exists():
        return []
    with open(path) as f:
        return list(csv.DictReader(f))


def metric_values(rows: list[dict], metric: str, run_dir: Path) -> np.ndarray:
    """``metric`` of each row as floats. Runs written by an older tops may lack a metric (before
    ``j_lambda`` was split into ``j_lambda_pooled`` and ``j_lambda_sigma``): that is a
    ``ValueError`` naming the run and the columns it has."""
    if rows and metric not in rows[0]:
        have = ", ".join(k for k in rows[0] if k not in ("step", "kind"))
        raise ValueError(f"run {run_dir} has no {metric!r} column (written by an older tops?); it has: {have}")
    # training-side columns are empty where no training had happened yet (step 0)
    return np.array([float(r[metric]) if r[metric] not in ("", None) else np.nan for r in rows])


def read_sweep_json(sweep_dir: Path) -> dict:
    """``SWEEP_DIR/sweep.json``; ``ValueError`` naming the file if it is missing or damaged."""
    path = Path(sweep_dir) / "sweep.json"
    if not path.exists():
        raise ValueError(f"{sweep_dir} is not a sweep directory (no sweep.json)")
    try:
        return json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path} is damaged ({exc})") from None


def _groups(sweep_dir: Path) -> dict[tuple[str, str], list[Path]]:
    """``(env, label) -> run dirs`` (one per seed); the label is the contender (algorithm or
    variant) plus its grid point."""
    from .sweep import run_path  # a crafted sweep.json must not point reads outside runs/

    meta = read_sweep_json(sweep_dir)
    groups: dict[tuple[str, str], list[Path]] = defaultdict(list)
    for r in meta["runs"]:
        point = ", ".join(f"{k}={v}" for k, v in r["grid_point"].items())
        label = (r.get("label") or r["algo"]) + (f" ({point})" if point else "")
        groups[(r["env"], label)].append(run_path(sweep_dir, r["name"]))
    return groups


def logged_metrics() -> tuple[str, ...]:
    """Every column of evaluations.csv that holds a number: the evaluation metrics and the
    training-side figures (``y``, ``critic_loss``, ...)."""
    from .run import HEADER

    return tuple(h for h in HEADER if h not in ("step", "kind"))


def check_metric(metric: str) -> None:
    if metric not in logged_metrics():
        raise ValueError(f"unknown metric {metric!r}; accepted (any logged metric): {', '.join(logged_metrics())}")


def left_out(sweep_dir: str | Path) -> list[str]:
    """The runs of a sweep that figures and tables cannot use, each with why."""
    sweep_dir = Path(sweep_dir)
    out = []
    for dirs in _groups(sweep_dir).values():
        for d in dirs:
            if _read_rows(d):
                continue
            why = ("failed, see error.txt" if (d / "error.txt").exists() else
                   "no evaluations yet" if (d / "config.json").exists() else "not run")
            out.append(f"{d.name} ({why})")
    return sorted(out)


def mean_band(ax, curves: list[tuple[np.ndarray, np.ndarray]], label: str) -> None:
    """Plot the mean over ``(steps, values)`` curves (cut to the shortest) with a standard-error band."""
    n = min(len(c[1]) for c in curves)
    steps, ys = curves[0][0][:n], np.array([c[1][:n] for c in curves])
    mean = ys.mean(0)
    se = ys.std(0, ddof=1) / np.sqrt(len(ys)) if len(ys) > 1 else np.zeros_like(mean)
    ax.plot(steps, mean, label=label)
    ax.fill_between(steps, mean - se, mean + se, alpha=0.2)


def plot_sweep(sweep_dir: str | Path, metric: str = "return_mean", out: str | Path | None = None) -> Path:
    """One panel per env, one line per algorithm: mean over seeds with standard-error bands."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    check_metric(metric)
    sweep_dir = Path(sweep_dir)
    groups = _groups(sweep_dir)
    envs = sorted({e for e, _ in groups})
    fig, axes = plt.subplots(1, len(envs), figsize=(5.2 * len(envs), 4), squeeze=False)
    for ax, env in zip(axes[0], envs):
        for (e, label), dirs in sorted(groups.items()):
            if e != env:
                continue
            curves = []
            for d in dirs:
                rows = [r for r in _read_rows(d) if r["kind"] == "periodic"]
                if rows:
                    curves.append((np.array([int(r["step"]) for r in rows]), metric_values(rows, metric, d)))
            if not curves:
                continue
            mean_band(ax, curves, f"{label} ({len(curves)} seeds)")
        ax.set_title(env)
        ax.set_xlabel("environment steps")
        ax.set_ylabel(LABELS.get(metric, metric))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"{LABELS.get(metric, metric)}: mean over seeds, shaded: standard error")
    fig.tight_layout()
    out = Path(out) if out is not None else sweep_dir / f"{metric}.png"
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def bootstrap_ci(x: np.ndarray, reps: int = 2000, level: float = 0.95, seed: int = 0) -> tuple[float, float]:
    """Percentile bootstrap confidence interval of the mean."""
    if len(x) < 2:
        return float(x.mean()), float(x.mean())
    rng = np.random.default_rng(seed)
    means = rng.choice(x, size=(reps, len(x)), replace=True).mean(1)
    lo, hi = np.percentile(means, [(1 - level) / 2 * 100, (1 + level) / 2 * 100])
    return float(lo), float(hi)


def _final_rows(sweep_dir: Path) -> list[tuple[str, str, list[tuple[Path, dict]]]]:
    """``(env, label, [(run dir, row)])``: each run's final evaluation, or its last periodic one."""
    out = []
    for (env, label), dirs in sorted(_groups(sweep_dir).items()):
        finals = []
        for d in dirs:
            rows = _read_rows(d)
            if rows:
                fin = [r for r in rows if r["kind"] == "final"] or rows[-1:]
                finals.append((d, fin[-1]))
        if finals:
            out.append((env, label, finals))
    return out


def final_table(sweep_dir: str | Path) -> tuple[Path, Path]:
    """Final performance per env and algorithm (mean over seeds, 95% bootstrap CI), as Markdown
    and CSV. Uses each run's final evaluation, or its last periodic one if it has none.

    A ``TABLE_METRICS`` column that some run lacks (one written by an older tops) is left out of
    the table and named under it, so ``tops plot`` still reads old sweeps."""
    sweep_dir = Path(sweep_dir)
    groups = _final_rows(sweep_dir)
    rows = [r for _, _, finals in groups for _, r in finals]
    metrics = [m for m in TABLE_METRICS if all(m in r for r in rows)]
    records = []
    for env, label, finals in groups:
        rec = {"env": env, "algo": label, "seeds": len(finals)}
        for m in metrics:
            x = np.array([float(r[m]) for _, r in finals])
            lo, hi = bootstrap_ci(x)
            rec |= {m: float(x.mean()), f"{m}_lo": lo, f"{m}_hi": hi}
        records.append(rec)
    csv_path, md_path = sweep_dir / "final_table.csv", sweep_dir / "final_table.md"
    if records:
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=list(records[0]))
        w.writeheader()
        w.writerows(records)
        atomic_write_text(csv_path, buf.getvalue())
    lines = ["| env | algo | seeds | " + " | ".join(metrics) + " |", "|---|---|---|" + "---|" * len(metrics)]
    for r in records:
        cells = [f"{r[m]:.4g} [{r[m + '_lo']:.4g}, {r[m + '_hi']:.4g}]" for m in metrics]
        lines.append(f"| {r['env']} | {r['algo']} | {r['seeds']} | " + " | ".join(cells) + " |")
    note = "\n\nMean over seeds of the final evaluation, [95% bootstrap CI].\n"
    missing = [m for m in TABLE_METRICS if m not in metrics]
    if missing:
        note += f"Left out, missing from runs written by an older tops: {', '.join(missing)}.\n"
    skipped = left_out(sweep_dir)
    if skipped:
        note += f"Runs left out (no evaluations): {', '.join(skipped)}.\n"
    atomic_write_text(md_path, "\n".join(lines) + note)
    return md_path, csv_path
