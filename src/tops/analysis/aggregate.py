"""Aggregates across tasks with rliable (the ``report`` extra): IQM of a normalised score with a
stratified-bootstrap CI, probabilities of improvement, and a performance profile.

The score of a run on a task is its final ``metric`` normalised per task as
``(x - x_worst) / (x_best - x_worst)``, where ``x_best`` and ``x_worst`` are the best and the
worst contender's mean final value on that task: 0 is the worst contender of the comparison and
1 the best, on every task alike. (An untrained policy is no anchor for ``j_lambda_sigma``: on
tasks that terminate, a policy that lives longer can score lower before it scores higher.)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..persist import atomic_write, file_name
from .plot import Dirs, as_dirs, check_metric, groups, results


def _rliable():
    try:
        from rliable import library as rly
        from rliable import metrics
        from rliable import plot_utils
    except ImportError as exc:
        raise ValueError("aggregates need rliable: pip install 'tops[report]'") from exc
    return rly, metrics, plot_utils


def normalised_scores(sweep_dir: Dirs, metric: str, labels: list[str] | None = None
                      ) -> tuple[list[str], dict[str, np.ndarray], list[str]]:
    """``(tasks, {label: array (runs, tasks)}, notes)``: final ``metric`` normalised per task. A
    contender keeps as many runs per task as it has on its sparsest task (rliable needs a full
    matrix); one without runs on some task is left out, and so is a task where every contender's
    mean is the same (a single contender, say); ``notes`` say so."""
    check_metric(metric)
    final: dict[tuple[str, str], list[float]] = {}
    for (env, label), runs in groups(sweep_dir).items():
        if labels is not None and label not in labels:
            continue
        for res in results(runs):  # complete runs of the stated budget only
            final.setdefault((env, label), []).append(res.final.value(metric))
    notes, out = [], {}
    means = {t: [np.mean(v) for (e, _), v in final.items() if e == t] for t in sorted({e for e, _ in final})}
    tasks = []
    for t, m in means.items():
        if max(m) > min(m):
            tasks.append(t)
        else:  # one contender, or all alike: no scale to normalise by, and nothing to tell apart
            notes.append(f"{t} left out: every contender's mean final {metric} is {m[0]:.6g} "
                         f"({len(m)} contender{'s' * (len(m) != 1)}), so the task has no scale for the score")
    if not tasks:
        return [], {}, notes
    names = labels or sorted({label for _, label in final})
    for name in names:
        have = [final.get((t, name), []) for t in tasks]
        if not all(have):
            notes.append(f"{name} left out: no finished runs on {', '.join(t for t, h in zip(tasks, have) if not h)}")
            continue
        n = min(len(h) for h in have)
        if any(len(h) != n for h in have):
            notes.append(f"{name}: {n} runs per task (its sparsest task)")
        cols = []
        for t, h in zip(tasks, have):
            worst = min(means[t])
            cols.append((np.array(h[:n]) - worst) / (max(means[t]) - worst))
        out[name] = np.stack(cols, axis=1)
    return tasks, out, notes


def profile_figure(profiles: dict, cis: dict, thresholds: np.ndarray, names: list[str], title: str):
    """rliable's performance profiles, one colour per contender, with a legend whose every entry
    carries its contender's colour (rliable draws a line and a band per contender, so a legend
    of names alone would label the first artists drawn, not each contender's line)."""
    _, _, plot_utils = _rliable()
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    fig, ax = plt.subplots(figsize=(7, 4.5))
    colors = dict(zip(names, plt.cm.tab20(np.linspace(0, 1, len(names)))))
    plot_utils.plot_performance_profiles(profiles, thresholds, performance_profile_cis=cis, colors=colors,
                                         xlabel=r"normalised score $\tau$", ax=ax)
    ax.legend([Line2D([], [], color=colors[n], lw=2) for n in names], names, fontsize=7, loc="lower left")
    ax.set_title(f"{title}\nshaded: 95% stratified-bootstrap CI", fontsize=9)
    fig.tight_layout()
    return fig


def aggregate(sweep_dir: Dirs, metric: str, out_dir: str | Path | None = None, *, labels: list[str] | None = None,
              pairs: list[tuple[str, str]] | None = None, reps: int = 2000, seed: int = 0) -> list[Path]:
    """IQM and probability-of-improvement tables (``aggregate_<metric>.md``) and a performance
    profile figure (``profile_<metric>.png``). ``pairs``: ``(X, Y)`` contenders for P(X > Y);
    default every pair. Returns the written paths."""
    rly, metrics, _ = _rliable()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks, scores, notes = normalised_scores(sweep_dir, metric, labels)
    if len(scores) < 1:
        raise ValueError(f"no contender has finished runs on every task of {', '.join(map(str, as_dirs(sweep_dir)))}"
                         + "".join(f"; {n}" for n in notes))
    out_dir = Path(out_dir or as_dirs(sweep_dir)[0])
    np.random.seed(seed)  # rliable's bootstrap draws from NumPy's global generator
    iqm = lambda x: np.array([metrics.aggregate_iqm(x)])  # noqa: E731
    point, ci = rly.get_interval_estimates(scores, iqm, reps=reps)
    lines = [f"# Aggregates of {metric} over {len(tasks)} tasks ({', '.join(tasks)})", "",
             "Score: final value normalised per task, 0 = the worst contender's mean, "
             "1 = the best contender's mean. IQM with a 95% stratified-bootstrap CI "
             f"({reps} replications).", "", "| contender | runs per task | IQM | 95% CI |", "|---|---|---|---|"]
    for name in sorted(scores, key=lambda k: -point[k][0]):
        lines.append(f"| {name} | {scores[name].shape[0]} | {point[name][0]:.3f} | "
                     f"[{ci[name][0][0]:.3f}, {ci[name][1][0]:.3f}] |")
    names = list(scores)
    pairs = [p for p in (pairs or [(a, b) for a in names for b in names if a != b]) if p[0] in scores and p[1] in scores]
    if pairs:
        pair_scores = {f"{a},{b}": (scores[a], scores[b]) for a, b in pairs}
        p_point, p_ci = rly.get_interval_estimates(pair_scores, metrics.probability_of_improvement, reps=reps)
        lines += ["", "Probability of improvement P(X > Y): the chance that a run of X scores above a run of Y "
                  "on a task drawn at random (0.5: no difference), 95% stratified-bootstrap CI.", "",
                  "| X | Y | P(X > Y) | 95% CI |", "|---|---|---|---|"]
        for key in pair_scores:
            a, b = key.split(",")
            lines.append(f"| {a} | {b} | {float(np.ravel(p_point[key])[0]):.3f} | "
                         f"[{float(np.ravel(p_ci[key][0])[0]):.3f}, {float(np.ravel(p_ci[key][1])[0]):.3f}] |")
    if notes:
        lines += ["", *(f"Note: {n}." for n in notes)]
    md = out_dir / file_name("aggregate", metric, suffix=".md")
    atomic_write(md, "\n".join(lines) + "\n")
    thresholds = np.linspace(-0.25, 1.25, 61)
    profiles, profile_cis = rly.create_performance_profile(scores, thresholds, reps=reps)
    fig = profile_figure(profiles, profile_cis, thresholds, names, f"performance profile of {metric} over "
                         f"{len(tasks)} tasks (fraction of runs with score > tau)")
    png = out_dir / file_name("profile", metric, suffix=".png")
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return [md, png]
