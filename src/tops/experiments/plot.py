"""Figures and tables of a sweep: the paper's Fig. 2/3 layout and a final-performance table."""

from __future__ import annotations

import csv
import io
import json
from collections import defaultdict
from pathlib import Path

import numpy as np

from ..persist import atomic_write
from .run import HEADER, read_rows


TABLE_METRICS = ("return_mean", "return_var", "j_lambda_sigma", "cvar_10", "failure_rate")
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


Dirs = "str | Path | list[str | Path] | tuple[str | Path, ...]"


def _dirs(sweep_dirs) -> list[Path]:
    return [Path(d) for d in (sweep_dirs if isinstance(sweep_dirs, (list, tuple)) else [sweep_dirs])]


def _groups(sweep_dirs: Dirs) -> dict[tuple[str, str], list[Path]]:
    """``(env, label) -> run dirs`` (one per seed) over one or more sweeps; the label is the
    contender (algorithm or variant) plus its grid point."""
    from .sweep import run_path  # a crafted sweep.json must not point reads outside runs/

    groups: dict[tuple[str, str], list[Path]] = defaultdict(list)
    for sweep_dir in _dirs(sweep_dirs):
        for r in read_sweep_json(sweep_dir)["runs"]:
            point = ", ".join(f"{k}={v}" for k, v in r["grid_point"].items())
            label = (r.get("label") or r["algo"]) + (f" ({point})" if point else "")
            groups[(r["env"], label)].append(run_path(sweep_dir, r["name"]))
    return groups


def _pick(groups: dict, labels: list[str] | None) -> list[tuple[tuple[str, str], list[Path]]]:
    """The groups of ``labels`` in that order (all, sorted, when None)."""
    if labels is None:
        return sorted(groups.items())
    have = {label for _, label in groups}
    unknown = [x for x in labels if x not in have]
    if unknown:
        raise ValueError(f"no runs of {', '.join(unknown)}; the sweep(s) hold: {', '.join(sorted(have))}")
    order = {label: i for i, label in enumerate(labels)}
    return sorted(((k, v) for k, v in groups.items() if k[1] in order), key=lambda kv: (kv[0][0], order[kv[0][1]]))


def logged_metrics() -> tuple[str, ...]:
    """Every column of evaluations.csv that holds a number: the evaluation metrics and the
    training-side figures (``y``, ``critic_loss``, ...)."""
    return tuple(h for h in HEADER if h not in ("step", "kind"))


def check_metric(metric: str) -> None:
    if metric not in logged_metrics():
        raise ValueError(f"unknown metric {metric!r}; accepted (any logged metric): {', '.join(logged_metrics())}")


def left_out(sweep_dirs: Dirs) -> list[str]:
    """The runs of a sweep that figures and tables cannot use, each with why."""
    out = []
    for dirs in _groups(sweep_dirs).values():
        for d in dirs:
            if read_rows(d):
                continue
            why = ("failed, see error.txt" if (d / "error.txt").exists() else
                   "no evaluations yet" if (d / "config.json").exists() else "not run")
            out.append(f"{d.name} ({why})")
    return sorted(out)


def _curves(dirs: list[Path], metric: str) -> list[tuple[np.ndarray, np.ndarray]]:
    curves = []
    for d in dirs:
        rows = [r for r in read_rows(d) if r["kind"] == "periodic"]
        if rows:
            curves.append((np.array([int(r["step"]) for r in rows]), metric_values(rows, metric, d)))
    return curves


def mean_band(ax, curves: list[tuple[np.ndarray, np.ndarray]], label: str) -> None:
    """Plot the mean over ``(steps, values)`` curves (cut to the shortest) with a standard-error band."""
    n = min(len(c[1]) for c in curves)
    steps, ys = curves[0][0][:n], np.array([c[1][:n] for c in curves])
    mean = ys.mean(0)
    se = ys.std(0, ddof=1) / np.sqrt(len(ys)) if len(ys) > 1 else np.zeros_like(mean)
    ax.plot(steps, mean, label=label)
    ax.fill_between(steps, mean - se, mean + se, alpha=0.2)


def plot_sweep(sweep_dir: Dirs, metric: str = "return_mean", out: str | Path | None = None, *,
               labels: list[str] | None = None, title: str | None = None) -> Path:
    """One panel per env, one line per contender: mean over seeds with standard-error bands.

    ``sweep_dir`` may be several sweeps (a study and its reference runs); ``labels`` draws those
    contenders only, in that order. Default ``out``: ``<first sweep>/<metric>.png``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    check_metric(metric)
    chosen = _pick(_groups(sweep_dir), labels)
    envs = sorted({e for (e, _), _ in chosen})
    if not envs:
        raise ValueError(f"no runs to draw in {', '.join(map(str, _dirs(sweep_dir)))}")
    cols = min(len(envs), 3)
    rows = -(-len(envs) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(5.2 * cols, 4 * rows), squeeze=False)
    for ax in axes.flat[len(envs):]:
        ax.set_visible(False)
    for ax, env in zip(axes.flat, envs):
        for (e, label), dirs in chosen:
            curves = _curves(dirs, metric) if e == env else []
            if curves:
                mean_band(ax, curves, f"{label} ({len(curves)} seeds)")
        ax.set_title(env)
        ax.set_xlabel("environment steps")
        ax.set_ylabel(LABELS.get(metric, metric))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"{title + ': ' if title else ''}{LABELS.get(metric, metric)}: mean over seeds, shaded: standard error")
    fig.tight_layout()
    out = Path(out) if out is not None else _dirs(sweep_dir)[0] / f"{metric}.png"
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


def _final_rows(sweep_dirs: Dirs) -> list[tuple[str, str, list[tuple[Path, dict]]]]:
    """``(env, label, [(run dir, row)])``: each run's final evaluation, or its last periodic one."""
    out = []
    for (env, label), dirs in sorted(_groups(sweep_dirs).items()):
        finals = []
        for d in dirs:
            rows = read_rows(d)
            if rows:
                fin = [r for r in rows if r["kind"] == "final"] or rows[-1:]
                finals.append((d, fin[-1]))
        if finals:
            out.append((env, label, finals))
    return out


def _write_table(records: list[dict], metrics: list[str], md_path: Path, note: str) -> Path:
    """``records`` (env, algo, seeds, metric, metric_lo, metric_hi, ...) as Markdown and CSV."""
    csv_path = md_path.with_suffix(".csv")
    if records:
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=list(records[0]))
        w.writeheader()
        w.writerows(records)
        atomic_write(csv_path, buf.getvalue())
    lines = ["| env | algo | seeds | " + " | ".join(metrics) + " |", "|---|---|---|" + "---|" * len(metrics)]
    for r in records:
        cells = [f"{r[m]:.4g} [{r[m + '_lo']:.4g}, {r[m + '_hi']:.4g}]" for m in metrics]
        lines.append(f"| {r['env']} | {r['algo']} | {r['seeds']} | " + " | ".join(cells) + " |")
    atomic_write(md_path, "\n".join(lines) + note)
    return csv_path


def _record(env: str, label: str, columns: dict[str, np.ndarray]) -> dict:
    rec = {"env": env, "algo": label, "seeds": len(next(iter(columns.values())))}
    for m, x in columns.items():
        lo, hi = bootstrap_ci(x)
        rec |= {m: float(x.mean()), f"{m}_lo": lo, f"{m}_hi": hi}
    return rec


def final_table(sweep_dir: Dirs, out_dir: str | Path | None = None) -> tuple[Path, Path]:
    """Final performance per env and contender (mean over seeds, 95% bootstrap CI), as Markdown
    and CSV (``final_table.md``/``.csv`` in ``out_dir``, default the first sweep). Uses each run's
    final evaluation, or its last periodic one if it has none.

    A ``TABLE_METRICS`` column that some run lacks (one written by an older tops) is left out of
    the table and named under it, so ``tops plot`` still reads old sweeps."""
    groups = _final_rows(sweep_dir)
    rows = [r for _, _, finals in groups for _, r in finals]
    metrics = [m for m in TABLE_METRICS if all(m in r for r in rows)]
    records = [_record(env, label, {m: np.array([float(r[m]) for _, r in finals]) for m in metrics})
               for env, label, finals in groups]
    note = "\n\nMean over seeds of the final evaluation, [95% bootstrap CI].\n"
    missing = [m for m in TABLE_METRICS if m not in metrics]
    if missing:
        note += f"Left out, missing from runs written by an older tops: {', '.join(missing)}.\n"
    skipped = left_out(sweep_dir)
    if skipped:
        note += f"Runs left out (no evaluations): {', '.join(skipped)}.\n"
    md_path = Path(out_dir or _dirs(sweep_dir)[0]) / "final_table.md"
    return md_path, _write_table(records, metrics, md_path, note)


LEARNING_METRICS = ("early_return", "learning_return_var", "late_return")


def learning_table(sweep_dir: Dirs, out_dir: str | Path | None = None, early: float = 1 / 3) -> tuple[Path, Path]:
    """How each contender learns, per env (mean over seeds, 95% bootstrap CI), from the periodic
    evaluations: ``early_return``, the mean evaluation return over the first ``early`` of the
    budget (initial learning speed); ``learning_return_var``, the mean over all evaluations of
    the return's variance (variance during learning); ``late_return``, the mean return over the
    last ``early`` of the budget (steady state). Written as ``learning_table.md``/``.csv``."""
    records = []
    for (env, label), dirs in sorted(_groups(sweep_dir).items()):
        cols: dict[str, list[float]] = {m: [] for m in LEARNING_METRICS}
        for d in dirs:
            rows = [r for r in read_rows(d) if r["kind"] == "periodic"]
            if len(rows) < 2:
                continue
            steps = np.array([int(r["step"]) for r in rows])
            ret, var = metric_values(rows, "return_mean", d), metric_values(rows, "return_var", d)
            cut = early * steps[-1]
            cols["early_return"].append(float(ret[steps <= cut].mean()))
            cols["learning_return_var"].append(float(var.mean()))
            cols["late_return"].append(float(ret[steps >= steps[-1] - cut].mean()))
        if cols["early_return"]:
            records.append(_record(env, label, {m: np.array(v) for m, v in cols.items()}))
    note = (f"\n\nFrom the periodic evaluations: early_return, mean return over the first {early:.0%} of the "
            f"budget; learning_return_var, mean over all evaluations of the return variance; late_return, mean "
            f"return over the last {early:.0%}. Mean over seeds, [95% bootstrap CI].\n")
    md_path = Path(out_dir or _dirs(sweep_dir)[0]) / "learning_table.md"
    return md_path, _write_table(records, list(LEARNING_METRICS), md_path, note)
