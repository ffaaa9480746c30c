"""Figures and tables of a sweep: the paper's Fig. 2/3 layout and a final-performance table."""

from __future__ import annotations

import csv
import io
from collections import defaultdict
from pathlib import Path

import numpy as np

from ..objective import METRIC_NAMES
from ..persist import atomic_write, file_name
from ..runs import rundir, sweepdir
from ..runs.rundir import Result, Row
from ..runs.sweepdir import SweepRun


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
VARIANCES = ("return_var", "reward_var", "reward_var_sigma")  # drawn on a log scale: they span decades
BAND = "shaded: standard error of the mean over seeds"


def metric_values(rows: list[Row], metric: str, run_dir: Path) -> np.ndarray:
    """``metric`` of each row as floats (NaN where a training statistic is not reported yet).
    Runs written by an older tops may lack an evaluation metric (before ``j_lambda`` was split
    into ``j_lambda_pooled`` and ``j_lambda_sigma``): that is a ``ValueError`` naming the run
    and the metrics it has."""
    col = rundir.column(metric)
    name = col.split("/", 1)[1]
    if rows and col.startswith(rundir.EVAL) and name not in rows[0].eval:
        raise ValueError(f"run {run_dir} has no {metric!r} metric (written by an older tops?); it has: "
                         f"{', '.join(rows[0].eval)}")
    return np.array([r.value(col) for r in rows])


Dirs = "str | Path | list[str | Path] | tuple[str | Path, ...]"


def as_dirs(sweep_dirs) -> list[Path]:
    """One sweep directory or several, as a list of paths."""
    return [Path(d) for d in (sweep_dirs if isinstance(sweep_dirs, (list, tuple)) else [sweep_dirs])]


def groups(sweep_dirs: Dirs) -> dict[tuple[str, str], list[SweepRun]]:
    """``(env, label) -> runs`` (one per seed) over one or more sweeps; the label is the
    contender (algorithm or variant) plus its grid point."""
    out: dict[tuple[str, str], list[SweepRun]] = defaultdict(list)
    for r in sweepdir.sweep_runs(as_dirs(sweep_dirs)):
        out[(r.env, r.group)].append(r)
    return out


def results(runs: list[SweepRun]) -> list[Result]:
    """The complete runs among ``runs`` (finished, of the stated budget)."""
    return [res for res in (r.result() for r in runs) if res.excluded is None]


def _value_key(v) -> tuple:
    return (0, float(v), "") if isinstance(v, (int, float)) and not isinstance(v, bool) else (1, 0.0, str(v))


def natural_key(item: tuple[tuple[str, str], list[SweepRun]]) -> tuple:
    """A group's place in figures and tables: by env, contender, then its grid point's values as
    numbers (lam=3 before lam=10, where text would put 10 first)."""
    (env, _), runs = item
    r = runs[0]
    return (env, r.label, tuple((k, _value_key(v)) for k, v in sorted(r.grid_point.items())))


def _pick(groups: dict, labels: list[str] | None) -> list[tuple[tuple[str, str], list[SweepRun]]]:
    """The groups of ``labels`` in that order (all, in ``natural_key`` order, when None)."""
    if labels is None:
        return sorted(groups.items(), key=natural_key)
    have = {label for _, label in groups}
    unknown = [x for x in labels if x not in have]
    if unknown:
        raise ValueError(f"no runs of {', '.join(unknown)}; the sweep(s) hold: {', '.join(sorted(have))}")
    order = {label: i for i, label in enumerate(labels)}
    return sorted(((k, v) for k, v in groups.items() if k[1] in order), key=lambda kv: (kv[0][0], order[kv[0][1]]))


def logged_metrics() -> tuple[str, ...]:
    """The evaluation metrics and the usual training statistics (any ``train/<name>`` is
    accepted as well)."""
    return (*METRIC_NAMES, *rundir.TRAIN_FIELDS)


def check_metric(metric: str) -> None:
    """Refuse (``ValueError``) a metric name that names no column of evaluations.csv."""
    rundir.column(metric)


def left_out(sweep_dirs: Dirs) -> list[str]:
    """The runs of a sweep that figures and tables leave out (not complete runs of the stated
    budget), each with why."""
    out = []
    for runs in groups(sweep_dirs).values():
        for r in runs:
            res = r.result()
            if res.excluded is not None:
                out.append(f"{r.name} ({res.excluded})")
    return sorted(out)


def left_out_summary(skipped: list[str], shown: int = 10) -> str:
    """``left_out``'s list in a line: how many runs, counted by reason (its words before any
    colon), then the first ``shown`` of them by name."""
    reasons: dict[str, int] = {}
    for entry in skipped:
        why = (entry[entry.index(" (") + 2:-1] if " (" in entry else entry).split(":")[0]
        reasons[why] = reasons.get(why, 0) + 1
    counts = "; ".join(f"{n} {why}" for why, n in sorted(reasons.items(), key=lambda kv: (-kv[1], kv[0])))
    more = f", and {len(skipped) - shown} more" if len(skipped) > shown else ""
    return f"{len(skipped)} run(s) ({counts}): {', '.join(skipped[:shown])}{more}"


def _curves(runs: list[SweepRun], metric: str) -> list[tuple[np.ndarray, np.ndarray]]:
    curves = []
    for res in results(runs):
        rows = res.periodic
        values = metric_values(rows, metric, res.run_dir) if rows else None
        if values is not None and np.isfinite(values).any():  # a run that does not log the metric draws nothing
            curves.append((np.array([r.step for r in rows]), values))
    return curves


CI_BAND = "dashed: 95% t interval of the mean (the Welch tests' scale)"


def mean_se_ci(ys: np.ndarray, level: float | None = 0.95) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Over the seeds (rows of ``ys``, ``(seeds, points)``): the mean, its standard error and the
    two ends of its Student-t interval at ``level`` (n - 1 degrees of freedom; NaN for one seed,
    and for ``level=None``, which needs no SciPy)."""
    n = len(ys)
    mean = ys.mean(0)
    nan = np.full_like(mean, np.nan, dtype=float)
    if n < 2:
        return mean, np.zeros_like(mean), nan, nan
    se = ys.std(0, ddof=1) / np.sqrt(n)
    if level is None:
        return mean, se, nan, nan
    from .stats import scipy_stats

    half = scipy_stats().t.ppf(0.5 + level / 2, n - 1) * se
    return mean, se, mean - half, mean + half


def mean_band(ax, curves: list[tuple[np.ndarray, np.ndarray]], label: str, ci: bool = False,
              color=None) -> None:
    """Plot the mean over ``(steps, values)`` curves (cut to the shortest) with a standard-error
    band, and with ``ci`` the 95% t interval of the mean as dashed lines (``color``: the line's,
    default the axes' next)."""
    n = min(len(c[1]) for c in curves)
    steps, ys = curves[0][0][:n], np.array([c[1][:n] for c in curves])
    mean, se, lo, hi = mean_se_ci(ys, 0.95 if ci else None)  # the interval alone needs SciPy
    (line,) = ax.plot(steps, mean, label=label, color=color)
    ax.fill_between(steps, mean - se, mean + se, alpha=0.2, color=line.get_color())
    if ci and len(ys) > 1:
        ax.plot(steps, lo, "--", lw=0.8, color=line.get_color())
        ax.plot(steps, hi, "--", lw=0.8, color=line.get_color())


def distinct_colours(n: int) -> list:
    """``n`` colours no two alike: matplotlib's ten, then twenty, then a continuous map's."""
    import matplotlib

    if n <= 10:
        return [matplotlib.colormaps["tab10"](i) for i in range(n)]
    if n <= 20:
        return [matplotlib.colormaps["tab20"](i) for i in range(n)]
    return [matplotlib.colormaps["turbo"](i / (n - 1)) for i in range(n)]


def plot_sweep(sweep_dir: Dirs, metric: str = "return_mean", out: str | Path | None = None, *,
               labels: list[str] | None = None, title: str | None = None, ci: bool = False) -> Path:
    """One panel per env, one line per contender: mean over seeds with standard-error bands (and
    with ``ci`` the 95% t interval of the mean).

    ``sweep_dir`` may be several sweeps (a study and its reference runs); ``labels`` draws those
    contenders only, in that order. Default ``out``: ``<first sweep>/<metric>.png``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    check_metric(metric)
    chosen = _pick(groups(sweep_dir), labels)
    envs = sorted({e for (e, _), _ in chosen})
    if not envs:
        raise ValueError(f"no runs to draw in {', '.join(map(str, as_dirs(sweep_dir)))}")
    cols = min(len(envs), 3)
    rows = -(-len(envs) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(5.2 * cols, 4 * rows), squeeze=False)
    for ax in axes.flat[len(envs):]:
        ax.set_visible(False)
    log = metric in VARIANCES or rundir.column(metric)[len(rundir.EVAL):] in VARIANCES
    contenders = list(dict.fromkeys(label for (_, label), _ in chosen))
    colour = dict(zip(contenders, distinct_colours(len(contenders))))  # one per contender, in every panel
    seeds: dict[str, set[int]] = defaultdict(set)
    for ax, env in zip(axes.flat, envs):
        for (e, label), runs in chosen:
            curves = _curves(runs, metric) if e == env else []
            if curves:
                mean_band(ax, curves, label, ci, colour[label])
                seeds[label].add(len(curves))
        ax.set_title(env)
        ax.set_xlabel("environment steps")
        ax.set_ylabel(LABELS.get(metric, metric) + (" (log scale)" if log else ""))
        finite = [np.abs(y)[np.isfinite(y)] for y in (np.asarray(line.get_ydata(), float) for line in ax.lines)]
        top = max((float(y.max()) for y in finite if y.size), default=0.0)
        if log and top > 0:  # symlog: a variance can be 0 (every episode alike); linear below top / 1e4
            ax.set_yscale("symlog", linthresh=top * 1e-4)
        ax.grid(alpha=0.3)
    if not seeds:
        plt.close(fig)
        raise ValueError(f"no complete run of {', '.join(map(str, as_dirs(sweep_dir)))} logs {metric}; the metrics "
                         f"every run logs: {', '.join(logged_metrics())} (and the train/ statistics of its algorithm)")
    # one legend beside the panels, never over the data: a contender keeps its colour in every panel
    handles = [plt.Line2D([], [], color=colour[c]) for c in contenders if c in seeds]
    names = [f"{c} ({'-'.join(map(str, sorted({min(seeds[c]), max(seeds[c])})))} seeds)" for c in contenders if c in seeds]
    fig.legend(handles, names, loc="upper left", bbox_to_anchor=(1.0, 0.95), fontsize=8, frameon=False)
    bands = f"{BAND}; {CI_BAND}" if ci else BAND
    fig.suptitle(f"{title + ': ' if title else ''}{LABELS.get(metric, metric)}: mean over seeds; {bands}")
    fig.tight_layout()
    out = Path(out) if out is not None else as_dirs(sweep_dir)[0] / file_name(metric, suffix=".png")
    fig.savefig(out, dpi=110, bbox_inches="tight")  # the legend beside the panels included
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


def _final_rows(sweep_dirs: Dirs) -> list[tuple[str, str, list[tuple[Path, Row]]]]:
    """``(env, label, [(run dir, final row)])`` of the complete runs."""
    out = []
    for (env, label), runs in sorted(groups(sweep_dirs).items(), key=natural_key):
        finals = [(res.run_dir, res.final) for res in results(runs)]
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
    and CSV (``final_table.md``/``.csv`` in ``out_dir``, default the first sweep). Only complete runs
    of the stated budget count (``tops.runs.rundir.result``); the others are listed under it.

    A ``TABLE_METRICS`` column that some run lacks (one written by an older tops) is left out of
    the table and named under it, so ``tops plot`` still reads old sweeps."""
    finals_by = _final_rows(sweep_dir)
    rows = [r for _, _, finals in finals_by for _, r in finals]
    metrics = [m for m in TABLE_METRICS if all(m in r.eval for r in rows)]
    records = [_record(env, label, {m: np.array([r.eval[m] for _, r in finals]) for m in metrics})
               for env, label, finals in finals_by]
    note = "\n\nMean over seeds of the final evaluation, [95% bootstrap CI].\n"
    missing = [m for m in TABLE_METRICS if m not in metrics]
    if missing:
        note += f"Left out, missing from runs written by an older tops: {', '.join(missing)}.\n"
    skipped = left_out(sweep_dir)
    if skipped:
        note += f"Runs left out (only complete runs of the stated budget count): {left_out_summary(skipped)}.\n"
    md_path = Path(out_dir or as_dirs(sweep_dir)[0]) / "final_table.md"
    return md_path, _write_table(records, metrics, md_path, note)


LEARNING_METRICS = ("early_return", "learning_return_var", "late_return")


def learning_table(sweep_dir: Dirs, out_dir: str | Path | None = None, early: float = 1 / 3) -> tuple[Path, Path]:
    """How each contender learns, per env (mean over seeds, 95% bootstrap CI), from the periodic
    evaluations: ``early_return``, the mean evaluation return over the first ``early`` of the
    budget (initial learning speed); ``learning_return_var``, the mean over all evaluations of
    the return's variance (variance during learning); ``late_return``, the mean return over the
    last ``early`` of the budget (steady state). Written as ``learning_table.md``/``.csv``."""
    records = []
    for (env, label), runs in sorted(groups(sweep_dir).items(), key=natural_key):
        cols: dict[str, list[float]] = {m: [] for m in LEARNING_METRICS}
        for res in results(runs):
            rows, d = res.periodic, res.run_dir
            if len(rows) < 2:
                continue
            steps = np.array([r.step for r in rows])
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
    md_path = Path(out_dir or as_dirs(sweep_dir)[0]) / "learning_table.md"
    return md_path, _write_table(records, list(LEARNING_METRICS), md_path, note)
