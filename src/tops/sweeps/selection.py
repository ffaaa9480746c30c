"""Choosing a sweep's best settings and the sweep that reruns them: every grid point's scores
(``point_scores``), the best per contender and task (``best_points``, ``select_best``), the
second sweep at those settings on fresh seeds (``selected_spec``) and its runs
(``selected_runs``). Then what the tuning selected, as tables: the chosen grid point of every
contender on every task, how a second selection rule would have chosen (the paper-scale study's sensitivity
report: its ``j_lambda_sigma`` rule against a return-based one), how the other way of reading a
run's last evaluations would have chosen (``spec.WINDOW_RULES``), and where the rule's best score
was shared by several grid points, so that the tie rule chose."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np

from ..runs import rundir, sweepdir
from ..runs.sweepdir import run_path
from .spec import RUN_KEYS, RunSpec, SweepSpec, expand, window_rows



def select_best(sweep_dir: str | os.PathLike, metric: str, minimize: bool = False,
                runs: list[RunSpec] | None = None, window: int = 1, window_rule: str = "steps") -> dict:
    """``best_points``, saved to ``SWEEP_DIR/selection.json`` and returned."""
    selection = best_points(sweep_dir, metric, minimize, runs, window, window_rule)
    sweepdir.write_selection(Path(sweep_dir), metric, selection)
    return selection


def point_scores(sweep_dir: str | os.PathLike, metric: str, runs: list[RunSpec] | None = None,
                 window: int = 1, window_rule: str = "steps") -> dict[tuple[str, str, str], list[float]]:
    """Every grid point's scores: ``{(label, env, settings as sorted JSON): [score per seed]}``, a
    score each complete run's mean ``metric`` over its last ``window`` evaluations (the final one
    included), read by ``window_rule`` (``window_rows``); runs that failed, are unfinished or were
    extended past the sweep's budget, and NaN scores, do not count. ``runs``: the sweep's runs
    (default: those its sweep.json lists)."""
    return _scores(sweep_dir, metric, runs, window, window_rule)[0]


def _scores(sweep_dir, metric: str, runs: list[RunSpec] | None, window: int, window_rule: str
            ) -> tuple[dict[tuple[str, str, str], list[float]], dict[tuple[str, str], tuple[str, int]]]:
    """``point_scores``, and per (label, env) with complete runs none of which gave a finite score:
    its algorithm and how many complete runs it has."""
    rundir.column(metric)  # an unknown metric is refused by name
    window_rows([], window, window_rule)  # so are a bad window and rule, before any run is read
    sweep_dir = Path(sweep_dir)
    stated = sweepdir.sweep_runs(sweep_dir) if runs is None else [r.in_sweep(sweep_dir) for r in runs]
    scores: dict[tuple[str, str, str], list[float]] = {}
    complete: dict[tuple[str, str], tuple[str, int]] = {}
    for r in stated:
        res = r.result()
        value = (float(np.mean([row.value(metric) for row in window_rows(res.rows, window, window_rule)]))
                 if res.excluded is None else math.nan)
        if res.excluded is None:
            complete[(r.label, r.env)] = (r.algo, complete.get((r.label, r.env), ("", 0))[1] + 1)
        if math.isfinite(value):  # NaN never wins
            scores.setdefault((r.label, r.env, json.dumps(r.grid_point, sort_keys=True)), []).append(value)
    scored = {(label, env) for label, env, _ in scores}
    return scores, {k: v for k, v in complete.items() if k not in scored}


def best_points(sweep_dir: str | os.PathLike, metric: str, minimize: bool = False,
                runs: list[RunSpec] | None = None, window: int = 1, window_rule: str = "steps") -> dict:
    """Per contender (algorithm or variant) and env, the grid point with the best mean ``metric``
    over seeds (``point_scores``); a tie keeps the grid point whose settings come first as sorted
    JSON text (string order: 0.0003 before 0.003 before 3e-05): ``{label: {env: {"settings",
    "score", "seeds"}}}``. ``runs``: the sweep's runs (default: those its sweep.json lists)."""
    scores, unscored = _scores(sweep_dir, metric, runs, window, window_rule)
    if unscored:
        listed = "; ".join(f"{label} on {env} ({algo}): {n} complete run(s)" for (label, env), (algo, n) in unscored.items())
        raise ValueError(f"no complete run of {listed} gives a finite {metric}: the metric is not logged by that "
                         f"algorithm, or is NaN in every run; select by a metric every contender logs (such as "
                         f"j_lambda_sigma or return_mean)")
    selection: dict[str, dict[str, dict]] = {}
    for (algo, env, point), vals in sorted(scores.items()):
        mean = float(np.mean(vals))
        best = selection.setdefault(algo, {}).get(env)
        if best is None or (mean < best["score"] if minimize else mean > best["score"]):
            selection[algo][env] = {"settings": json.loads(point), "score": mean, "seeds": len(vals)}
    return selection


def selected_spec(spec: dict | SweepSpec, selection: dict, seeds: int | None = None) -> SweepSpec:
    """The sweep of the chosen settings on fresh seeds (after the grid's own); ``seeds``, the
    budget and the evaluation keys come from the spec's ``select`` block where it gives them."""
    spec = SweepSpec.parse(spec)
    chosen = spec.select
    seeds = seeds or (chosen.seeds if chosen is not None else None)
    if not seeds:
        raise ValueError("how many fresh seeds? give final_seeds (--final-seeds) or select.seeds in the sweep")
    missing = [f"{label} on {env}" for label in spec.algos for env in spec.envs
               if env not in selection.get(label, {})]
    if missing:
        raise ValueError(f"no grid point of {', '.join(missing)} has a complete run to select from (every one "
                         f"failed or is unfinished: see their error.txt); nothing of these is trained with "
                         f"untuned defaults. Fix the failures and rerun the sweep, or drop these contenders")
    used = spec.seeds
    first = used if isinstance(used, int) else max(used) + 1
    pairs: dict[str, dict[str, dict]] = {}
    for label, by_env in selection.items():
        for env, choice in by_env.items():
            pairs.setdefault(label, {})[env] = {**spec.pair_settings.get(label, {}).get(env, {}), **choice["settings"]}
    run = {k: getattr(chosen, k) for k in ("steps", *RUN_KEYS) if chosen is not None and getattr(chosen, k) is not None}
    return spec.replace(drop=("grid", "scale_grid", "actor_grid", "select"), **run, seeds=list(range(first, first + seeds)),
                        pair_settings=pairs, name=f"{spec.name if spec.name is not None else 'sweep'}-selected")


def waiting_runs(sweep_dir: str | os.PathLike, names: list[str]) -> list[str]:
    """Those of the runs ``names`` of ``sweep_dir`` that are not started or not finished (another
    process may be training them): a selection waits for them."""
    return [n for n in names if rundir.status(run_path(sweep_dir, n)) in ("new", "unfinished")]


def selected_runs(sweep_dir: str | os.PathLike, window_rule: str | None = None) -> list[sweepdir.SweepRun]:
    """The final runs (under ``SWEEP_DIR/selected``) of the selection a sweep's finished grid makes
    by its recorded select block, read with ``window_rule`` in place of the block's own where given:
    the runs ``tops sweep`` trains for that selection, named as it names them, whether or not
    ``selected/sweep.json`` lists them now (a selection by another rule lists others, and the
    directories of both stay side by side). Refused while a grid run is not finished."""
    sweep_dir = Path(sweep_dir)
    record = sweepdir.read_sweep(sweep_dir)
    spec = SweepSpec.parse(record["spec"])
    if spec.select is None:
        raise ValueError(f"{sweep_dir / rundir.SWEEP} records no select block: its sweep selects nothing")
    waiting = waiting_runs(sweep_dir, [r["name"] for r in record["runs"]])
    if waiting:
        raise ValueError(f"{len(waiting)} grid run(s) of {sweep_dir} are not finished (e.g. {waiting[0]}): its "
                         f"selection waits for every one")
    chosen = spec.select
    rule = chosen.window_rule if window_rule is None else window_rule
    selection = best_points(sweep_dir, chosen.metric, chosen.minimize, window=chosen.window, window_rule=rule)
    return [r.in_sweep(sweepdir.selected_dir(sweep_dir)) for r in expand(selected_spec(spec, selection))]



def _point(settings: dict, factors: dict | None = None) -> str:
    factors = factors or {}
    return ", ".join((f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}")
                     + (f" (x{factors[k]:g})" if k in factors else "") for k, v in sorted(settings.items())) or "-"


def _axis_values(runs: list[dict], label: str, env: str) -> dict[str, list]:
    """Each setting of a contender's grid on a task, with the sorted values its grid points take."""
    axes: dict[str, set] = {}
    for r in runs:
        if r["label"] == label and r["env"] == env:
            for k, v in r.get("grid_point", {}).items():
                axes.setdefault(k, set()).add(v)
    return {k: sorted(v) for k, v in axes.items()}


def scale_factors(sweep_dir: str | Path, selection: dict) -> dict[tuple[str, str], dict[str, float]]:
    """For each chosen point, the factor of every setting a ``scale_grid`` axis made (its position
    among the contender's grid values on that task, read against the axis's sorted factors):
    ``{(label, env): {setting: factor}}``."""
    from ..algorithms import REGISTRY

    sweep = sweepdir.read_sweep(sweep_dir)
    scale_grid, runs = sweep["spec"].get("scale_grid") or {}, sweep["runs"]
    out: dict[tuple[str, str], dict[str, float]] = {}
    for label, by_env in selection.items():
        for env, chosen in by_env.items():
            mine = [r for r in runs if r["label"] == label and r["env"] == env]
            axes = scale_grid.get(REGISTRY[mine[0]["algo"]].actor, {}) if mine else {}
            grid = _axis_values(mine, label, env)
            for k, factors in axes.items():
                values = grid.get(k, [])
                if len(values) == len(factors) and chosen["settings"].get(k) in values:
                    out.setdefault((label, env), {})[k] = sorted(factors)[values.index(chosen["settings"][k])]
    return out


def selection_table(selection: dict, envs: list[str], factors: dict | None = None,
                    titles: list[str] | None = None) -> str:
    """A Markdown table, contender x task, of the chosen grid points (``best_points``' result);
    ``-`` where a contender has no complete run on a task. ``factors`` (``scale_factors``) adds
    each scaled setting's factor; ``titles`` names the task columns (default: the env ids)."""
    factors = factors or {}
    lines = ["| contender | " + " | ".join(titles or envs) + " |", "|---|" + "---|" * len(envs)]
    for label, by_env in selection.items():
        cells = [_point(by_env[e]["settings"], factors.get((label, e))) if e in by_env else "-" for e in envs]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _side_by_side(first: dict, second: dict, envs: list[str], heads: tuple[str, str]) -> tuple[str, int, int]:
    """Two selections (``best_points``' results) cell by cell, ``first``'s contenders in its order
    and ``envs`` in theirs: ``(table, disagreements, cells)``, the table marking each cell where
    they differ; ``heads`` names the two columns."""
    lines = [f"| contender | task | {heads[0]} | {heads[1]} | same |", "|---|---|---|---|---|"]
    differ = cells = 0
    for label in first:
        for env in envs:
            if env not in first[label]:
                continue
            a = first[label][env]["settings"]
            b = second.get(label, {}).get(env, {}).get("settings")
            same = a == b
            cells += 1
            differ += not same
            lines.append(f"| {label} | {env} | {_point(a)} | {_point(b) if b is not None else '-'} | "
                         f"{'yes' if same else '**no**'} |")
    return "\n".join(lines), differ, cells


def _envs(sweep_dir: str | Path, selection: dict) -> list[str]:
    """The sweep's envs in its order (those of ``selection`` where its sweep.json names none)."""
    return sweepdir.read_sweep(sweep_dir)["spec"].get("envs") or sorted(
        {e for by_env in selection.values() for e in by_env})


def rule_agreement(sweep_dir: str | Path, rule: str, other: str, window: int = 1,
                   window_rule: str = "steps") -> tuple[str, int, int]:
    """The grid point each of two metrics (``rule``, the study's, and ``other``) selects for every
    contender and task, both maximised over the same complete runs with the same ``window`` and
    ``window_rule``: ``(table, disagreements, cells)``, the table marking each cell where they differ."""
    first = best_points(sweep_dir, rule, window=window, window_rule=window_rule)
    second = best_points(sweep_dir, other, window=window, window_rule=window_rule)
    return _side_by_side(first, second, _envs(sweep_dir, first), (f"by {rule}", f"by {other}"))


def window_rule_agreement(sweep_dir: str | Path, metric: str, window: int,
                          rules: tuple[str, str] = ("steps", "rows")) -> tuple[str, int, int, str]:
    """The grid point ``metric`` selects (maximised) for every contender and task when a run's
    score reads its last ``window`` evaluations by each of two window rules
    (``spec.WINDOW_RULES``): ``(table, disagreements, cells, scores)``, the table marking each
    cell where they differ, ``scores`` a table of those cells alone, each with both chosen points'
    mean ``metric`` over seeds under either rule (the score that chose a point in bold)."""
    chosen = {rule: best_points(sweep_dir, metric, window=window, window_rule=rule) for rule in rules}
    means = {rule: {key: float(np.mean(vals)) for key, vals in point_scores(sweep_dir, metric, window=window,
                                                                             window_rule=rule).items()}
             for rule in rules}
    first, second = (chosen[rule] for rule in rules)
    envs = _envs(sweep_dir, first)
    table, differ, cells = _side_by_side(first, second, envs, (f"by {rules[0]}", f"by {rules[1]}"))
    lines = [f"| contender | task | grid point | chosen by | {metric} by {rules[0]} | {metric} by {rules[1]} |",
             "|---|---|---|---|---|---|"]
    for label in first:
        for env in envs:
            points = [chosen[rule].get(label, {}).get(env, {}).get("settings") for rule in rules]
            if env not in first[label] or points[0] == points[1]:
                continue
            for by, point in zip(rules, points):
                if point is None:
                    continue
                key = (label, env, json.dumps(point, sort_keys=True))
                vals = [f"**{means[r][key]:.4g}**" if r == by else f"{means[r][key]:.4g}" for r in rules]
                lines.append(f"| {label} | {env} | {_point(point)} | {by} | " + " | ".join(vals) + " |")
    return table, differ, cells, "\n".join(lines)


def tied_best(sweep_dir: str | Path, metric: str, window: int = 1, window_rule: str = "steps") -> tuple[str, int, int]:
    """The cells (contender and task) where more than one grid point shares the best mean
    ``metric`` exactly (``point_scores``, maximised), so that ``best_points``' tie rule chose among
    them: ``(table, tied cells, cells)``, the table listing each tied cell's points, the chosen one
    first."""
    means: dict[tuple[str, str], dict[str, float]] = {}
    for (label, env, point), vals in point_scores(sweep_dir, metric, window=window, window_rule=window_rule).items():
        means.setdefault((label, env), {})[point] = float(np.mean(vals))
    chosen = best_points(sweep_dir, metric, window=window, window_rule=window_rule)
    lines = [f"| contender | task | best {metric} | points sharing it | of | chosen, then the others |",
             "|---|---|---|---|---|---|"]
    tied = 0
    for (label, env), by_point in means.items():
        best = max(by_point.values())
        sharing = [json.loads(p) for p, m in sorted(by_point.items()) if m == best]
        if len(sharing) < 2:
            continue
        tied += 1
        first = chosen[label][env]["settings"]
        others = [_point(p) for p in sharing if p != first]
        lines.append(f"| {label} | {env} | {best:.4g} | {len(sharing)} | {len(by_point)} | "
                     f"**{_point(first)}**; " + "; ".join(others) + " |")
    return "\n".join(lines), tied, len(means)


def grid_edges(sweep_dir: str | Path, selection: dict) -> tuple[str, int, int, float]:
    """The cells (contender and task) whose chosen point sits at the low or high end of one of its
    grid's axes, the values the contender's grid points on that task take (an axis of fewer than
    three values has no inside, so it counts for nothing): ``(table, cells at an edge, cells,
    chance)``, ``chance`` the number of cells expected at an edge were each point chosen uniformly
    at random from its grid (with two axes of three or four values most cells are). A choice at an
    edge says the best setting may lie beyond the grid."""
    runs = sweepdir.read_sweep(sweep_dir)["runs"]
    lines = ["| contender | task | chosen | at the edge |", "|---|---|---|---|"]
    edge = cells = 0
    chance = 0.0
    for label, by_env in selection.items():
        for env, chosen in by_env.items():
            axes = {k: vals for k, vals in _axis_values(runs, label, env).items() if len(vals) >= 3}
            if not axes:
                continue
            cells += 1
            chance += 1 - float(np.prod([1 - 2 / len(vals) for vals in axes.values()]))
            ends = [f"{k}={chosen['settings'][k]:g} ({'lowest' if chosen['settings'][k] == vals[0] else 'highest'} "
                    f"of {len(vals)})" for k, vals in sorted(axes.items())
                    if chosen["settings"].get(k) in (vals[0], vals[-1])]
            if ends:
                edge += 1
                lines.append(f"| {label} | {env} | {_point(chosen['settings'])} | {'; '.join(ends)} |")
    return "\n".join(lines), edge, cells, chance
