"""The ``tops`` command line: ``train``, ``evaluate``, ``verify``, ``sweep``, ``plot``, ``frontier``, ``bench``,
``algorithms``."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Optional

import typer

from .cli_args import parse_duration, parse_grid, parse_group, parse_lams, parse_pairs, parse_seeds, parse_settings

app = typer.Typer(add_completion=False, no_args_is_help=True, rich_markup_mode=None,
                  help="Risk-averse RL with TOPS and its baselines.")


def preset_names() -> list[str]:
    """The sweep presets shipped with the package (``tops/sweeps/presets``), by name."""
    from .sweeps.spec import PRESETS

    return sorted(p.stem for p in PRESETS.glob("*.yaml"))


def _fail(exc: Exception) -> None:
    typer.secho(f"error: {exc}", fg=typer.colors.RED, err=True)
    raise typer.Exit(2)


RUN_OPTIONS = ("algo", "env", "lam", "steps", "seed", "eval_interval", "eval_episodes", "final_eval_episodes",
               "checkpoint_every", "tensorboard")


def _given(ctx: typer.Context, name: str) -> bool:
    """Whether the user typed ``--name`` (a default is not a request)."""
    source = ctx.get_parameter_source(name)  # compared by name: typer may carry its own click
    return source is not None and source.name not in ("DEFAULT", "DEFAULT_MAP")


def _resume(ctx: typer.Context, resume: list[Path], settings: dict, quiet: bool) -> list[Path]:
    from .runs.train import check_unchanged, resume_many

    given = {k: ctx.params[k] for k in RUN_OPTIONS if _given(ctx, k)} | settings
    for run in resume:
        check_unchanged(run, given)
    return resume_many(resume, progress=not quiet, steps=given.get("steps"), report=typer.echo)


@app.command()
def train(
    ctx: typer.Context,
    algo: str = typer.Option("tops-npg", help="Registered algorithm (see `tops algorithms`)."),
    env: str = typer.Option("CartPole-v1", help="Gymnasium env id."),
    lam: Optional[float] = typer.Option(None, help="Risk aversion lambda >= 0, in units of 1 / reward (J = mean - lam x variance).  [default: 1; npg and ppo fix 0]"),
    lam_range: Optional[str] = typer.Option(
        None, help="Train one agent for every lambda in LOW:HIGH (e.g. 0:10): lambda becomes an input of "
        "its policy and critic (tops-npg, tops-ppo); --lam is then where its periodic evaluations act."),
    steps: int = typer.Option(50_000, help="Environment steps."),
    seed: int = typer.Option(0, help="Random seed."),
    seeds: Optional[str] = typer.Option(
        None, help="Several seeds in one process, trained in lockstep (e.g. 0-9 or 0,3,7): one run "
        "directory per seed, OUT/seed-<s>, each the same as a run of that --seed alone."),
    out: Optional[Path] = typer.Option(None, help="Run directory (default runs/<algo>_<env>_...)."),
    eval_interval: int = typer.Option(10_000, help="Evaluate every this many steps."),
    eval_episodes: int = typer.Option(20, help="Episodes per periodic evaluation."),
    final_eval_episodes: int = typer.Option(100, help="Episodes of the final evaluation."),
    set_: list[str] = typer.Option([], "--set", help="Any config field, KEY=VALUE (repeatable)."),
    checkpoint_every: int = typer.Option(1, help="Checkpoint every this many evaluations."),
    tensorboard: bool = typer.Option(False, help="Also write TensorBoard events (needs tops[tensorboard])."),
    resume: list[Path] = typer.Option(
        [], help="Continue the run in this directory (repeatable: several runs of one configuration "
        "continue in lockstep). Options that would change the run are refused; a larger --steps "
        "continues to that budget."),
    quiet: bool = typer.Option(False, help="No progress bar."),
) -> None:
    """Train one agent (or one per seed of --seeds) and write a run directory: config.json,
    evaluations.csv, checkpoints, model.pt."""
    from .algorithms import lookup
    from .runs.rundir import default_run_dir
    from .persist import real_path
    from .runs.train import train_seeds
    from .runs.train import train as run_train

    if resume:
        try:
            given = [real_path(r) for r in resume]
            if len(set(given)) != len(given):
                twice = next(r for r, g in zip(resume, given) if given.count(g) > 1)
                raise ValueError(f"--resume {twice} is given twice; name each run once")
            if out is not None and (len(resume) > 1 or real_path(out) != real_path(resume[0])):
                raise ValueError(f"--resume continues {resume[0]} in its own directory; --out {out} is refused "
                                 f"(to continue a copy, copy {resume[0]} to {out} and --resume {out})")
            if seeds is not None:
                raise ValueError("--resume continues runs as their config.json says; --seeds is refused with it")
            settings = parse_settings(set_)
            if lam_range is not None:  # compared with the run's own, as config.json stores it
                from .conditioning import parse_range

                settings["lam_range"] = list(parse_range(lam_range))
            paths = _resume(ctx, resume, settings, quiet)
        except (ValueError, OSError) as exc:
            _fail(exc)
        _report_finished(paths)
        return
    try:
        settings = parse_settings(set_)
        named = _named_in_settings(ctx, settings)
        if lam_range is not None:
            if "lam_range" in settings:
                raise ValueError("--set lam_range=... repeats --lam-range; give it once, as --lam-range")
            settings["lam_range"] = lam_range
        lam, seed = named.get("lam", lam), named.get("seed", seed)
        run_lam = lookup(algo).resolved_lam(lam)  # what the run's directory is named after
        eval_episodes = named.get("eval_episodes", eval_episodes)
        run_args = dict(lam=lam, eval_interval=eval_interval, eval_episodes=eval_episodes,
                        final_eval_episodes=final_eval_episodes, checkpoint_every=checkpoint_every,
                        tensorboard=tensorboard, progress=not quiet, command=["tops", *sys.argv[1:]])
        if seeds is not None:
            if _given(ctx, "seed") or "seed" in named:
                raise ValueError("give --seed for one run or --seeds for several, not both")
            seed_list = parse_seeds(seeds)
            base = out or default_run_dir(algo, env, run_lam, seed_list[0]).with_name(
                f"{algo}_{env.replace('/', '_')}_lam{run_lam:g}_seeds{seeds.replace(',', '_')}")
            paths = train_seeds(algo, env, steps, seed_list, [base / f"seed-{s}" for s in seed_list],
                                **run_args, **settings)
        else:
            run_dir = out or default_run_dir(algo, env, run_lam, seed)
            paths = [run_train(algo, env, steps, run_dir, seed=seed, **run_args, **settings)]
    except (ValueError, OSError) as exc:
        _fail(exc)
    _report_finished(paths)


def _report_finished(paths: list[Path]) -> None:
    """Each run's directory, then what the runs measured (``tops.analysis.summary``)."""
    from .analysis.summary import run_summary, seeds_summary

    for path in paths:
        typer.echo(f"run directory: {path}")
    typer.echo(run_summary(paths[0]) if len(paths) == 1 else seeds_summary(paths))


def _named_in_settings(ctx: typer.Context, settings: dict) -> dict:
    """Settings that ``tops train`` also takes as options (``--set lam=3`` means ``--lam 3``),
    moved out of ``settings``; giving one both ways is refused."""
    named = {}
    for key in ("algo", "lam", "seed", "eval_episodes"):
        if key not in settings:
            continue
        if key == "algo" or _given(ctx, key):
            raise ValueError(f"--set {key}=... repeats --{key.replace('_', '-')}; give it once, as "
                             f"--{key.replace('_', '-')}")
        named[key] = settings.pop(key)
    return named


@app.command()
def evaluate(
    run_dir: Path = typer.Argument(..., help="A run directory written by `tops train`."),
    episodes: int = typer.Option(100, help="Episodes."),
    deterministic: bool = typer.Option(False, help="Use the policy's mode."),
    lam: Optional[str] = typer.Option(
        None, help="Comma-separated lambdas to act and score at, one column each (e.g. 0,1,3,10): a run "
        "trained with --lam-range answers for any lambda in its range. Default: the run's lam."),
) -> None:
    """Rebuild the agent from a run directory alone and print its evaluation metrics (one column
    per --lam); every lambda is played on the same episodes' randomness, the env's and the
    policy's draws alike, so a column is what --lam with that lambda alone prints."""
    from .runs.train import load_run

    try:
        lams = parse_lams(lam) if lam is not None else [None]
        agent = load_run(run_dir, report=lambda t: typer.echo(t, err=True))
        columns = agent.evaluate_lams(lams, episodes, deterministic=deterministic)
    except (ValueError, FileNotFoundError, RuntimeError) as exc:
        _fail(exc)
    width = max(map(len, columns[0]))
    if lam is None:
        for k, v in columns[0].items():
            typer.echo(f"{k:>{width}s}  {v:.6g}")
        return
    typer.echo(f"{'lam':>{width}s}  " + "  ".join(f"{x:>11g}" for x in lams))
    for k in columns[0]:
        typer.echo(f"{k:>{width}s}  " + "  ".join(f"{c[k]:>11.6g}" for c in columns))


@app.command()
def rerun(
    run_dir: Path = typer.Argument(..., help="A finished run directory (config.json, evaluations.csv, final.json)."),
    out: Path = typer.Option(..., help="Directory of the re-trained run (resumed if an earlier rerun was interrupted)."),
    quiet: bool = typer.Option(False, help="No progress bar."),
    rtol: float = typer.Option(0.0, help="Count metrics within this relative difference as the same (0: byte-identical files only)."),
) -> None:
    """Re-train a finished run from step 0 with the settings and protocol its config.json records,
    and compare the results: exit 0 if evaluations.csv and final.json are byte-identical (or, with
    --rtol, every metric is within it), 1 if not (with each differing metric, and the commit and
    package versions that differ)."""
    from .runs.rerun import compare_runs
    from .runs.rerun import rerun as run_again

    try:
        run_again(run_dir, out, progress=not quiet, report=typer.echo)
        comparison = compare_runs(run_dir, out, rtol)
    except (ValueError, OSError) as exc:
        _fail(exc)
    for line in comparison.lines():
        typer.echo(line)
    if not comparison.same:
        raise typer.Exit(1)


@app.command()
def verify(
    instances: int = typer.Option(8, help="Random MDPs per lambda."),
    seeds: int = typer.Option(1, help="Seeds 0..N-1 of each algorithm on each MDP."),
    seeds_per_process: int = typer.Option(
        1, help="Train up to this many seeds of an MDP in one process, in lockstep (each seed's result is "
        "the one it gets alone)."),
    lam: list[float] = typer.Option([0.0, 1.0, 3.0], help="Lambdas (repeatable)."),
    algo: list[str] = typer.Option(["tops-npg", "tops-ppo"], help="Algorithms (repeatable)."),
    steps: int = typer.Option(200_000, help="Environment steps per run."),
    states: int = typer.Option(6, help="States of each random MDP."),
    actions: int = typer.Option(3, help="Actions of each random MDP."),
    gamma: float = typer.Option(0.9, help="Discount."),
    reward: str = typer.Option("uniform", help="Reward distribution: uniform or normal."),
    workers: Optional[int] = typer.Option(None, help="Worker processes (default: all cores)."),
    plot: Path = typer.Option(Path("verify.png"), help="Where to write the gap-vs-iterations plot."),
    tol: float = typer.Option(0.05, help="Gap tolerance of the summary."),
    out: Optional[Path] = typer.Option(None, help="Keep each run's result here as JSON; a rerun reads them instead of running again."),
    set_: list[str] = typer.Option([], "--set", help="KEY=VALUE: a setting for every algorithm's runs (repeatable)."),
) -> None:
    """Run TOPS on random small MDPs and compare with the exact global optimum."""
    from .verify import optimality as V

    done = [0]
    total = len(algo) * len(lam) * instances * seeds

    def progress(r):
        done[0] += 1
        typer.echo(f"[{done[0]}/{total}] {r.algo} lam={r.lam:g} mdp={r.instance} seed={r.seed}: gap {r.final_gap:.4f} "
                   f"(exact TOPS iteration {r.exact_gap:.4f}, exact MVPI iteration {r.exact_mvpi_gap:.4f})")

    from .persist import real_path

    try:
        parent = real_path(plot).parent
        if not parent.is_dir():  # found now, not after every run
            raise ValueError(f"--plot {plot}: the directory {parent} does not exist")
        settings = parse_settings(set_)
        results = V.run_many(algo, lam, instances, seeds, workers=workers, progress=progress, out_dir=out,
                             seeds_per_process=seeds_per_process, steps=steps,
                             gamma=gamma, n_states=states, n_actions=actions, reward=reward,
                             **({"settings": settings} if settings else {}))
    except ValueError as exc:
        _fail(exc)
    rows = V.summarize(results, tol)
    typer.echo(f"\n{'algo':>9s} {'lam':>4s} {'runs':>4s} {'median gap':>10s} {'gap<=tol':>8s} "
               f"{'<=exact+tol':>11s} {'<=mvpi+tol':>10s} {'exact gap':>9s} {'exact misses':>12s}")
    for r in rows:
        typer.echo(f"{r['algo']:>9s} {r['lam']:>4g} {r['runs']:>4d} {r['median_gap']:>10.4f} "
                   f"{r['share_gap_ok']:>8.0%} {r['share_within_exact']:>11.0%} {r['share_within_exact_mvpi']:>10.0%} "
                   f"{r['median_exact_gap']:>9.4f} {r['exact_misses']:>12.0%}")
    V.plot(results, str(plot))
    typer.echo(f"plot: {plot}")


@app.command()
def sweep(
    config: Optional[Path] = typer.Argument(None, help=f"Sweep file (YAML) or preset ({', '.join(preset_names())}); or use the flags."),
    out: Path = typer.Option(Path("sweeps/sweep"), help="Sweep directory."),
    workers: int = typer.Option(1, help="Local worker processes (one torch thread each)."),
    seeds_per_process: int = typer.Option(
        1, help="Train up to this many seeds of a grid point in one process, in lockstep (each run's files "
        "are those it writes alone; see tops train --seeds)."),
    backend: str = typer.Option("local", help="local or ray."),
    address: Optional[str] = typer.Option(None, help="Ray cluster address (default: start a local Ray)."),
    algo: list[str] = typer.Option([], help="Without CONFIG: algorithm (repeatable)."),
    env: list[str] = typer.Option([], help="Without CONFIG: env id (repeatable)."),
    seeds: int = typer.Option(1, help="Without CONFIG: seeds 0..N-1."),
    steps: int = typer.Option(100_000, help="Without CONFIG: steps per run."),
    set_: list[str] = typer.Option([], "--set", help="Without CONFIG: setting for every run, KEY=VALUE."),
    grid: list[str] = typer.Option([], help="Without CONFIG: grid axis KEY=V1,V2,... (repeatable)."),
    select: Optional[str] = typer.Option(None, help="After the sweep, pick each contender/env's best grid point by this metric (default: the sweep's select.metric)."),
    minimize: bool = typer.Option(False, help="With --select: lower is better."),
    final_seeds: int = typer.Option(0, help="With --select: run the chosen settings on this many fresh seeds (OUT/selected; default: the sweep's select.seeds)."),
    allow_drift: bool = typer.Option(False, help="Run the missing runs even where a default has changed since the finished ones ran (refused otherwise)."),
    max_runs: int = typer.Option(10_000, help="Refuse a sweep that expands to more runs than this."),
    start_within: Optional[str] = typer.Option(
        None, help="Start no run later than this after the command starts (e.g. 2h, 90m, 1h30m, 3600s): the "
        "runs in progress then finish, the rest wait for the next call (for a batch job's or a lent machine's "
        "wall-clock limit)."),
) -> None:
    """Run every run of a sweep; re-running skips finished runs and resumes unfinished ones.

    CONFIG is a YAML file or the name of a preset (listed under Arguments)."""
    from .sweeps.spec import SweepSpec, expand, read_sweep_file
    from .sweeps.execute import run_sweep
    from .sweeps.selection import select_best, selected_spec, waiting_runs
    from .runs import sweepdir

    try:
        if config is not None:
            raw = read_sweep_file(config)
        elif algo and env:
            axes = parse_grid(grid)
            raw = {"algos": algo, "envs": env, "seeds": seeds, "steps": steps,
                   "settings": parse_settings(set_), "grid": axes}
        else:
            raise ValueError("give a sweep file or preset, or at least one --algo and one --env")
        source = f"sweep file {config}" if config is not None else "the sweep given by --algo/--env/--grid/--set"
        try:
            spec = SweepSpec.parse(raw)
            runs = expand(spec, max_runs)
        except ValueError as exc:
            raise ValueError(f"{source}: {exc}") from None
        chosen = spec.select
        select = select or (chosen.metric if chosen is not None else None)
        minimize = minimize or bool(chosen is not None and chosen.minimize)
        final_seeds = final_seeds or (chosen.seeds if chosen is not None and chosen.seeds else 0)
        if final_seeds and not select:
            raise ValueError("--final-seeds reruns the selected grid points, and nothing selects them: give "
                             "--select METRIC (or a select block in the sweep)")
        if select:  # a typo is refused now, not after the whole grid has trained
            from .analysis.plot import check_metric

            check_metric(select)
        limit = None if start_within is None else parse_duration(start_within, "--start-within")
        started = time.monotonic()
        results = run_sweep(spec, out, workers=workers, backend=backend, address=address, report=typer.echo,
                            allow_drift=allow_drift, max_runs=max_runs, seeds_per_process=seeds_per_process,
                            start_within=limit)
        # runs another process holds, or not started in time: a selection now would read part of the grid
        waiting = waiting_runs(out, [r.name for r in runs])
        if select and waiting:
            typer.echo(f"{len(waiting)} run(s) of the grid are not finished (e.g. {waiting[0]}; still training in "
                       f"another process, or not started in time): the selection waits until every grid run has "
                       f"finished; the process that finishes last selects, or run this command again then")
            select = final_seeds = None
        if select:
            window, rule = (chosen.window, chosen.window_rule) if chosen is not None else (1, "steps")
            selection = select_best(out, select, minimize, runs=runs, window=window, window_rule=rule)
            over = f", each run's mean over its last {window} evaluation {rule}" if window > 1 else ""
            typer.echo(f"selection by {select} ({'min' if minimize else 'max'}{over}), saved to "
                       f"{out / 'selection.json'}:")
            for algo, by_env in selection.items():
                for env, c in by_env.items():
                    typer.echo(f"  {algo:>10s} {env:>24s}: {c['settings']}  ({select} = {c['score']:.4g}, {c['seeds']} seeds)")
            left = None if limit is None else limit - (time.monotonic() - started)
            if final_seeds and left is not None and left <= 0:
                typer.echo("the time to start runs (--start-within) is over: the final runs wait for the next call")
            elif final_seeds:
                results += run_sweep(selected_spec(spec, selection, final_seeds), sweepdir.selected_dir(out), workers=workers,
                                     backend=backend, address=address, report=typer.echo, allow_drift=allow_drift,
                                     max_runs=max_runs, seeds_per_process=seeds_per_process, start_within=left)
    except (ValueError, OSError) as exc:
        _fail(exc)
    failed = [r["name"] for r in results if r["status"] == "failed"]
    if failed:
        typer.echo(f"{len(failed)} failed (see runs/<name>/error.txt): {', '.join(failed)}")
        raise typer.Exit(1)


@app.command()
def status(
    sweep_dir: Path = typer.Argument(..., help="A sweep directory (its sweep.json), e.g. results/paper-scale."),
) -> None:
    """How far a sweep has come: runs done, unfinished, failed and not started, and the share of
    the steps evaluated, per contender and env; the same for its selected sweep once there is one.
    It only reads, so it is safe while the sweep runs."""
    from .sweeps.progress import progress_report

    try:
        typer.echo(progress_report(sweep_dir))
    except (ValueError, OSError) as exc:
        _fail(exc)


@app.command()
def plot(
    sweep_dir: Path = typer.Argument(..., help="A sweep directory, or one run's directory (tops train --out)."),
    metric: list[str] = typer.Option(["return_mean"], help="Logged metric(s) to draw (repeatable)."),
    with_: list[Path] = typer.Option([], "--with", help="More sweep or run directories to draw beside it (repeatable), e.g. reference runs."),
    group: list[str] = typer.Option([], help="NAME=LABEL1,LABEL2,...: one figure per metric of these contenders only, in this order (repeatable)."),
    aggregate: list[str] = typer.Option([], help="Metric(s) to aggregate across tasks with rliable: IQM, P(improvement), performance profile (the report extra)."),
    pair: list[str] = typer.Option([], help="X,Y: with --aggregate, report P(X > Y) (repeatable; default every pair). X1/X2,Y1/Y2: every X against every Y."),
    out: Optional[Path] = typer.Option(None, help="Directory for figures and tables (default: SWEEP_DIR)."),
    ci: bool = typer.Option(False, "--ci/--no-ci", help="Also draw each curve's 95% t interval of the mean (dashed)."),
) -> None:
    """Draw the paper's figure layout for a sweep (or for runs) and write its final-performance and learning tables."""
    from .analysis.plot import final_table, learning_table, left_out, left_out_summary, plot_sweep
    from .persist import file_name

    dirs = [sweep_dir, *with_]
    try:
        groups = [parse_group(g) for g in group] or [(None, None)]
        if out is not None:
            out.mkdir(parents=True, exist_ok=True)
        where = out or sweep_dir
        for name, labels in groups:
            for m in metric:
                png = where / file_name(name or "", m, suffix=".png")  # user input: kept inside WHERE
                typer.echo(f"figure: {plot_sweep(dirs, m, png, labels=labels, title=name, ci=ci)}")
        md, csv_path = final_table(dirs, out)
        typer.echo(f"tables: {md}, {csv_path}, {learning_table(dirs, out)[0]}")
        pairs = parse_pairs(pair)
        if aggregate:
            from .analysis.aggregate import aggregate as rliable_aggregate

            for m in aggregate:
                typer.echo(f"aggregates: {', '.join(map(str, rliable_aggregate(dirs, m, out, pairs=pairs or None)))}")
        skipped = left_out(dirs)
    except (ValueError, OSError) as exc:
        _fail(exc)
    if skipped:
        typer.secho(f"warning: left out of the figures and tables: {left_out_summary(skipped)}",
                    fg=typer.colors.YELLOW, err=True)


@app.command()
def frontier(
    sweep_dir: Path = typer.Argument(..., help="A sweep directory whose runs differ in lam (e.g. grid: {lam: [0, 0.1, "
                                     "0.3, 1, 3, 10]}), or a run (or sweep of runs) trained with --lam-range."),
    with_: list[Path] = typer.Option([], "--with", help="More sweep directories to draw beside it (repeatable)."),
    beside: bool = typer.Option(True, "--beside/--alone", help="For a --lam-range run or sweep: also draw the per-lam "
                                "sweeps and runs found next to it on the same MDPs (--alone: only what is named)."),
    out: Optional[Path] = typer.Option(None, help="Directory for frontier.png, frontier.md and frontier.csv (default: SWEEP_DIR)."),
    step_std: bool = typer.Option(False, "--step-std/--no-step-std", help="Per-step plane against the reward's standard "
                                  "deviation (Markowitz's picture) instead of its variance."),
) -> None:
    """Draw the lam frontier: mean against spread of each contender's final policy as lam grows, in
    the return plane and the per-step plane, with the exact frontier on tasks that have one; a run
    trained with --lam-range gives a point at each lam its final.json scored its one model at, and
    the per-lam agents beside it (sweeps and runs next to it, on the same MDPs) are drawn with it."""
    from .analysis.frontier import plot_frontier
    from .analysis.frontier import beside as found_beside
    from .analysis.plot import left_out, left_out_summary

    try:
        named = {Path(d).resolve() for d in [sweep_dir, *with_]}
        extra = [d for d in found_beside(sweep_dir) if d.resolve() not in named] if beside else []
        png, md = plot_frontier([sweep_dir, *with_], out, step_std=step_std, beside=extra)
        skipped = left_out([sweep_dir, *with_, *extra])
    except (ValueError, OSError) as exc:
        _fail(exc)
    if extra:
        typer.echo("with the per-lam runs beside it (--alone leaves them out): " + ", ".join(map(str, extra)))
    typer.echo(f"figure: {png}\ntable: {md}")
    if skipped:
        typer.secho(f"warning: left out of the frontier: {left_out_summary(skipped)}", fg=typer.colors.YELLOW, err=True)


@app.command()
def bench(
    env: str = typer.Option("Hopper-v5", help="Gymnasium env id."),
    steps: int = typer.Option(20_480, help="Timed environment steps per measurement."),
    rounds: int = typer.Option(3, help="Rounds; contenders alternate within each."),
    contender: list[str] = typer.Option(list(), help="Subset of contenders (repeatable); default all."),
    n_envs: Optional[int] = typer.Option(
        None, help="Envs per process for the raw rates and tops' defaults (n_steps = 2048 / n_envs); "
        "SB3-identical settings keep 1."),
    out: Optional[Path] = typer.Option(None, help="Also write the raw results as JSON here."),
    table: Optional[Path] = typer.Option(
        None, help="Measure nothing: print the protocol-cost table of the bench results this manifest "
        "lists (JSON: files with their commit and date, tops.bench.table)."),
) -> None:
    """Training throughput of tops against the raw env rate and SB3 PPO, side by side."""
    from .bench.measure import CONTENDERS, run
    from .persist import atomic_write

    try:
        if table is not None:
            from .bench.table import protocol_table

            typer.echo(protocol_table(table))
            return
        res = run(env, steps, rounds, contender or CONTENDERS, report=typer.echo, n_envs=n_envs)
    except (ValueError, RuntimeError) as exc:
        _fail(exc)
    if out is not None:
        atomic_write(out, json.dumps(res, indent=2))


@app.command()
def algorithms() -> None:
    """List the registered algorithms."""
    from .algorithms import REGISTRY

    width = max(map(len, REGISTRY))
    for name, spec in REGISTRY.items():
        typer.echo(f"{name:>{width}s}  {spec.summary}")


def main() -> None:  # pragma: no cover
    """Run the ``tops`` command line (``python -m tops.cli``)."""
    app()


if __name__ == "__main__":  # pragma: no cover
    main()
