"""The lam frontier of a sweep over lam: where each contender's final policy sits in the plane of
mean against spread, as lam grows, beside the exact frontier on tabular tasks.

Two planes: the evaluation return's mean against its standard deviation, and the per-step
reward's mean against its variance under ``sigma_pi`` (the plane ``J_lambda = E[R] - lam Var(R)``
lives in). A point is one contender at one lam: the mean over seeds, with standard-error bars.

On a tabular task (a ``TabularMDPEnv`` with restarts, such as ``tops/RiskChain-v0`` or
``tops/GuardedMaze-v0``) each run's final policy table (kept in final.json) is scored exactly:
per-step moments under ``sigma_pi`` and the moments of a restarting episode's return, so every
contender is judged on the same episodes, whatever episodes it trained on (the return-based
methods train on fixed-length ones). The exact frontier, the optimum of ``J_lambda`` for a dense
range of lam (``tops.tabular.exact_frontier``), is drawn beside it.

An env that knows its own optimum (the portfolio tasks) offers the same through its unwrapped
env: ``exact_frontier(lams)`` (the optimum's per-step and return moments at each lam, or an upper
bound on them, marked ``bound``), ``objective_gap(lam, j)``, and a final policy's exact score,
which training keeps in final.json (``run.exact_point``).

Each point's ``gap`` scores the stochastic policy, its own randomness included; where the score
is exact, ``gap_deterministic`` scores the deterministic policy a user deploys: the mean action
(kept in final.json by ``exact_point``) or, on a tabular task, each state's likeliest action.
"""

from __future__ import annotations

import json
import math
from collections import defaultdict
from pathlib import Path

import numpy as np

from ..persist import atomic_write
from ..runs import rundir
from ..runs import sweepdir
from .plot import Dirs, as_dirs

AXES = ("return_mean", "return_std", "step_mean", "step_var", "gap", "gap_deterministic")


EPISODE_KWARGS = ("restart", "horizon", "max_episode_steps")  # how episodes are cut, not the MDP


def _exact_env(env_id: str, env_kwargs: dict):
    """The unwrapped env behind a Gymnasium id when it has exact answers: a ``TabularMDPEnv`` with
    restarts (the episode keywords of ``EPISODE_KWARGS`` dropped: every run is scored on the same
    episodes) or an env with ``exact_frontier``; None otherwise (or for an id this machine
    cannot build)."""
    import gymnasium as gym

    from ..tabular.mdps import TabularMDPEnv

    kwargs = {k: v for k, v in env_kwargs.items() if k not in EPISODE_KWARGS}
    try:
        env = gym.make(env_id, **kwargs).unwrapped
    except Exception:  # an id this machine cannot build: no exact scores, the evaluations still count
        return None
    return env if isinstance(env, TabularMDPEnv) or hasattr(env, "exact_frontier") else None


def _point(final: dict, row: dict | None, mdp, lam: float) -> dict:
    """A final policy's position at ``lam``: exact when its task is tabular and ``final`` (final.json,
    or one ``lam`` of a conditioned run's ``"frontier"`` in it) holds the policy, or when it holds
    the env's exact score; else from the evaluation metrics ``row`` (per-step moments under
    sigma_pi, or pooled on a restarting tabular task, where steps pooled over episodes already are
    draws from sigma_pi)."""
    from .. import tabular as exact
    from ..tabular.mdps import TabularMDPEnv

    policy, scored = final.get("policy"), final.get("exact")
    if scored is not None:  # scored at the end of training by the env itself (run.exact_point)
        det = scored.get("deterministic") or {}  # runs before 2026-12-25 kept the stochastic score only
        return {**{k: scored[k] for k in ("return_mean", "return_std", "step_mean", "step_var")},
                "gap": _nan(scored.get("gap")), "gap_deterministic": _nan(det.get("gap")), "source": "exact"}
    raw_env = mdp
    if not isinstance(mdp, TabularMDPEnv):
        mdp = None
    if mdp is not None and policy is not None:
        pi = np.asarray(policy, dtype=float)
        pi /= pi.sum(1, keepdims=True)  # rounding in the stored table
        step_mean, step_var = exact.reward_moments(mdp.P, mdp.R, mdp.mu0, mdp.gamma, pi)
        ret_mean, ret_var = exact.episode_return_moments(mdp.P, mdp.R, mdp.mu0, mdp.gamma, pi)
        gap = exact.normalized_gap(mdp.P, mdp.R, mdp.mu0, mdp.gamma, lam, pi)
        greedy = np.eye(pi.shape[1])[pi.argmax(1)]  # the deterministic policy: each state's likeliest action
        return {"return_mean": ret_mean, "return_std": math.sqrt(ret_var), "step_mean": step_mean,
                "step_var": step_var, "gap": gap,
                "gap_deterministic": exact.normalized_gap(mdp.P, mdp.R, mdp.mu0, mdp.gamma, lam, greedy),
                "source": "exact"}
    if row is None:
        raise ValueError("a conditioned run's frontier point has neither an exact score nor evaluation metrics "
                         "(final_eval_episodes=0 on a task without an exact score)")
    pooled = mdp is not None and mdp.restart
    m, v = ("reward_mean", "reward_var") if pooled else ("reward_mean_sigma", "reward_var_sigma")
    gap = math.nan
    # against the env's optimum or bound, where it has one it can compute
    if raw_env is not None and hasattr(raw_env, "objective_gap") and getattr(raw_env, "exact_optimum", True):
        gap = raw_env.objective_gap(lam, row[m] - lam * row[v])
    return {"return_mean": row["return_mean"], "return_std": math.sqrt(row["return_var"]),
            "step_mean": row[m], "step_var": row[v], "gap": gap, "gap_deterministic": math.nan,
            "source": "evaluation"}


def _nan(x) -> float:
    return math.nan if x is None else x


def frontier_points(sweep_dirs: Dirs, beside: Dirs = ()) -> list[dict]:
    """One record per complete run (finished, of the stated budget) and, for a run conditioned on
    ``lam`` (``lam_range``), one per ``lam`` its final.json scored: env, contender, lam, seed and
    its ``AXES``. The paths may be sweeps or run directories; of the runs in ``beside`` only those
    on an MDP (``_env_key``) of a conditioned run in ``sweep_dirs`` count. A contender found in
    several sweeps is one contender per sweep, its label followed by the sweep's name."""
    mdps: dict[tuple, object] = {}
    if beside:
        sweepdir.sweep_runs([*as_dirs(sweep_dirs), *as_dirs(beside)])  # refuses a run reached twice
    out = _points(as_dirs(sweep_dirs), mdps)
    if beside:
        drawn = {p["mdp"] for p in out if p["conditioned"]}
        out += [p for p in _points(as_dirs(beside), mdps) if p["mdp"] in drawn]
    if not out:
        raise ValueError(f"no complete runs in {', '.join(map(str, as_dirs(sweep_dirs)))}")
    sweeps = defaultdict(set)  # one contender in several sweeps (budgets, say) stays several contenders
    for p in out:
        if p["sweep"] is not None:
            sweeps[(p["env"], p["algo"])].add(p["sweep"])
    for p in out:
        if p["sweep"] is not None and len(sweeps[(p["env"], p["algo"])]) > 1:
            p["algo"] += f" [{p['sweep'].name}]"
    return out


def _points(dirs: list[Path], mdps: dict) -> list[dict]:
    """``frontier_points`` of ``dirs``, each point with its ``mdp`` and whether its run is
    ``conditioned``; ``mdps`` caches the exact envs."""
    out = []
    for r in sweepdir.sweep_runs(dirs):
        res = r.result()
        if res.excluded is not None:
            continue
        meta = rundir.read_config(res.run_dir)
        cfg = meta["config"]
        key = _env_key(r.env, cfg)
        kwargs = json.loads(key[1])
        if key not in mdps:
            mdps[key] = _exact_env(r.env, kwargs) if meta.get("env_is_id", True) else None
        others = [f"{k}={v}" for k, v in r.grid_point.items() if k != "lam"]
        if cfg.get("lam_range") is not None:
            others.insert(0, "one model, lam in [{:g}, {:g}]".format(*cfg["lam_range"]))
        label = r.label + (f" ({', '.join(others)})" if others else "")
        final = rundir.read_final(res.run_dir) or {}
        # one env id of several MDPs (tops/RandomMDP-v0's instances): each its own panel and optimum
        where = r.env + (" (" + ", ".join(f"{k}={v}" for k, v in sorted(kwargs.items())) + ")" if kwargs else "")
        base = {"env": where, "env_id": r.env, "algo": label, "seed": r.seed, "env_kwargs": kwargs, "mdp": key,
                "conditioned": cfg.get("lam_range") is not None, "sweep": r.sweep_dir if r.path is None else None}
        if cfg.get("lam_range") is not None:  # one model: a point at each lam it was scored at
            out += [{**base, "lam": float(p["lam"]), **_point(p, p.get("metrics"), mdps[key], float(p["lam"]))}
                    for p in final.get("frontier") or []]
            continue
        out.append({**base, "lam": float(cfg["lam"]), **_point(final, res.final.eval, mdps[key], float(cfg["lam"]))})
    return out


def _env_key(env: str, cfg: dict) -> tuple[str, str]:
    """A run's MDP: its env id and the env_kwargs that shape the MDP (not how episodes are cut)."""
    kwargs = {k: v for k, v in cfg.get("env_kwargs", {}).items() if k not in EPISODE_KWARGS}
    return env, json.dumps(kwargs, sort_keys=True)


def _run_envs(d: Path) -> tuple[set, set]:
    """The MDPs (``_env_key``) of the started runs in ``d`` (a sweep or a run directory): those of
    its runs conditioned on lam and those of its runs of one lam; two empty sets for a directory
    that holds no run."""
    conditioned, single = set(), set()
    try:
        runs = sweepdir.sweep_runs([d])
    except (ValueError, OSError):
        return conditioned, single
    for r in runs:
        try:
            cfg = rundir.read_config(r.dir)["config"]
        except (ValueError, OSError, KeyError):  # stated but not started
            continue
        (conditioned if cfg.get("lam_range") is not None else single).add(_env_key(r.env, cfg))
    return conditioned, single


def beside(target: str | Path) -> list[Path]:
    """The per-lam sweeps and runs beside a conditioned run or sweep, for ``tops frontier`` to draw
    with it: the directories next to ``target`` (next to its sweep, for one of a sweep's runs) whose
    runs are all of one lam, some of them on an MDP (env id and env_kwargs) that ``target``'s
    conditioned runs were trained on (``frontier_points(..., beside=)`` keeps only those). Empty
    when ``target`` holds no conditioned run."""
    target = Path(target)
    conditioned, _ = _run_envs(target)
    if not conditioned:
        return []
    anchor = target.parent.parent if target.parent.name == rundir.RUNS and sweepdir.has_sweep(target.parent.parent) else target
    found = []
    for d in sorted(p for p in anchor.resolve().parent.iterdir() if p.is_dir() and p != anchor.resolve()):
        cond_d, single_d = _run_envs(d)
        if single_d & conditioned and not cond_d:
            found.append(d)
    return found


def _mean_se(x: np.ndarray) -> tuple[float, float]:
    return float(x.mean()), float(x.std(ddof=1) / math.sqrt(len(x))) if len(x) > 1 else 0.0


def frontier_records(points: list[dict]) -> list[dict]:
    """Mean and standard error over seeds per (env, contender, lam)."""
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for p in points:
        groups[(p["env"], p["algo"], p["lam"])].append(p)
    records = []
    for (env, algo, lam), ps in sorted(groups.items()):
        rec = {"env": env, "algo": algo, "lam": lam, "seeds": len(ps),
               "source": "/".join(sorted({p["source"] for p in ps}))}
        for axis in AXES:
            rec[axis], rec[axis + "_se"] = _mean_se(np.array([p[axis] for p in ps]))
        records.append(rec)
    return records


def _rises(rs: list[dict], spread: str) -> int:
    """How often the spread grows from one lam to the next larger one by more than noise: twice
    the standard errors combined and 1% of the larger value."""
    out = 0
    for a, b in zip(rs, rs[1:]):
        tol = max(2 * math.hypot(a[spread + "_se"], b[spread + "_se"]), 0.01 * max(abs(a[spread]), abs(b[spread])))
        out += b[spread] > a[spread] + tol
    return out


TIE = 0.01  # share of an env's range within which two points count as level


def _efficient(records: list[dict], mean: str, spread: str) -> list[bool]:
    """Whether each record is on the empirical efficient frontier of its env: no other point is
    better in one coordinate (by more than ``TIE`` of the env's range) and no worse in the other
    (up to the same margin)."""
    out = []
    for r in records:
        env = [o for o in records if o["env"] == r["env"]]
        tm = TIE * (max(o[mean] for o in env) - min(o[mean] for o in env))
        ts = TIE * (max(o[spread] for o in env) - min(o[spread] for o in env))
        dominated = any(o is not r and o[mean] >= r[mean] - tm and o[spread] <= r[spread] + ts
                        and (o[mean] > r[mean] + tm or o[spread] < r[spread] - ts) for o in env)
        out.append(not dominated)
    return out


def frontier_summary(records: list[dict]) -> list[dict]:
    """Per (env, contender): does it move along a frontier as lam grows (how often its per-step
    variance, and its return std, rise from one lam to the next beyond noise: 0 is a steady
    retreat from risk), and how many of its lam points are efficient among all contenders' points
    (per-step plane, return plane)."""
    eff_step = _efficient(records, "step_mean", "step_var")
    eff_ret = _efficient(records, "return_mean", "return_std")
    groups: dict[tuple, list[int]] = defaultdict(list)
    for i, r in enumerate(records):
        groups[(r["env"], r["algo"])].append(i)
    out = []
    for (env, algo), idx in sorted(groups.items()):
        rs = sorted((records[i] for i in idx), key=lambda r: r["lam"])
        out.append({
            "env": env, "algo": algo, "lams": len(rs),
            "step_var_rises": _rises(rs, "step_var"),
            "return_std_rises": _rises(rs, "return_std"),
            "efficient_step": sum(eff_step[i] for i in idx),
            "efficient_return": sum(eff_ret[i] for i in idx),
        })
    return out


def _exact_curves(points: list[dict], lams: np.ndarray) -> dict[str, list[dict]]:
    """``env -> exact frontier`` for the envs among the points that have one."""
    from ..tabular import exact_frontier
    from ..tabular.mdps import TabularMDPEnv

    out = {}
    for p in points:
        if p["env"] in out:
            continue
        env = _exact_env(p["env_id"], p["env_kwargs"])
        if isinstance(env, TabularMDPEnv) and p["source"] == "exact":
            out[p["env"]] = exact_frontier(env.P, env.R, env.mu0, env.gamma, lams)
        elif env is not None and hasattr(env, "exact_frontier") and getattr(env, "exact_optimum", True):
            out[p["env"]] = env.exact_frontier(lams)
    return out


def _g(x: float) -> str:
    """An exact optimum's figure to four digits, its rounding residue (|x| < 1e-12) shown as 0."""
    return f"{0.0 if abs(x) < 1e-12 else x:.4g}"


def _table(records: list[dict], summary: list[dict], exact: dict) -> str:
    lines = ["| env | algo | lam | seeds | return mean | return std | per-step mean | per-step var | gap to J* | "
             "gap, deterministic | scored by |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    f = lambda r, a: "" if math.isnan(r[a]) else f"{r[a]:.4g} ± {r[a + '_se']:.2g}"  # noqa: E731
    for r in records:
        lines.append(f"| {r['env']} | {r['algo']} | {r['lam']:g} | {r['seeds']} | {f(r, 'return_mean')} | "
                     f"{f(r, 'return_std')} | {f(r, 'step_mean')} | {f(r, 'step_var')} | {f(r, 'gap')} | "
                     f"{f(r, 'gap_deterministic')} | {r['source']} |")
    lines += ["", "Mean ± standard error over seeds of each run's final position. Gap to J*: on tabular tasks, "
              "(J* - J(pi)) / (J* - J(uniform)) for J_lambda at the run's lam; on the portfolio tasks "
              "(J* - J(pi)) / (J* - J(equal weights)), with J* the frictionless optimum where costs make it a "
              "bound (0: the exact optimum; the objective of TOPS and MVPI, not of the return-variance methods "
              "VARAC and MVP). The other columns score the stochastic policy, its own randomness included; "
              "'gap, deterministic' scores the policy a user deploys: its mean action (on a Box task), or each "
              "state's likeliest action (on a tabular one), where an exact score can say.", "",
              "| env | algo | lam points | per-step variance rises | return std rises | "
              "efficient points (per-step) | efficient points (return) |", "|---|---|---|---|---|---|---|"]
    for s in summary:
        lines.append(f"| {s['env']} | {s['algo']} | {s['lams']} | {s['step_var_rises']} | "
                     f"{s['return_std_rises']} | {s['efficient_step']} | {s['efficient_return']} |")
    lines += ["", "Rises: of the steps from one lam to the next, how many raised the spread beyond noise (twice the "
              "combined standard error and 1%); 0 means the contender never takes more risk at a larger lam. "
              "Efficient: no other point of the env (any contender, any lam) is better in one coordinate by more "
              "than 1% of the env's range and no worse in the other."]
    lams = sorted({r["lam"] for r in records})
    for env, curve in exact.items():
        if "weights" in curve[0]:  # a continuum of optima: the ones at the sweep's lams
            bound = curve[0].get("bound", False)
            lines += ["", f"{'Frictionless optima (upper bounds)' if bound else 'Exact optima'} of J_lambda on {env}:",
                      "", "| lam | weights | per-step mean | per-step var | J* | return mean | return std |",
                      "|---|---|---|---|---|---|---|"]
            for c in curve:
                if any(math.isclose(c["lam"], lam) for lam in lams):
                    w = np.asarray(c["weights"]).round(3).tolist()
                    lines.append(f"| {c['lam']:g} | {w} | {_g(c['mean'])} | {_g(c['var'])} | {_g(c['j'])} | "
                                 f"{_g(c['return_mean'])} | {_g(c['return_std'])} |")
            continue
        optima = []  # distinct optima in lam order
        for c in curve:
            if not optima or abs(c["mean"] - optima[-1]["mean"]) + abs(c["var"] - optima[-1]["var"]) > 1e-9:
                optima.append(c)
        # J_lambda of a fixed policy is linear in lam: neighbours on the envelope swap where their lines cross
        switch = [(a["mean"] - b["mean"]) / (a["var"] - b["var"]) for a, b in zip(optima, optima[1:])]
        bounds = [0.0, *switch, math.inf]
        lines += ["", f"Exact optima of J_lambda on {env}:", "",
                  "| optimal for lam in | per-step mean | per-step var | return mean | return std |",
                  "|---|---|---|---|---|"]
        for c, lo, hi in zip(optima, bounds, bounds[1:]):
            lines.append(f"| [{lo:.4g}, {hi:.4g}] | {_g(c['mean'])} | {_g(c['var'])} | {_g(c['return_mean'])} | "
                         f"{_g(c['return_std'])} |")
    return "\n".join(lines) + "\n"


def plot_frontier(sweep_dirs: Dirs, out_dir: str | Path | None = None, step_std: bool = False,
                  beside: Dirs = ()) -> tuple[Path, Path]:
    """Draw ``frontier.png`` (one row per env: return plane, per-step plane, the latter against the
    per-step variance or, with ``step_std``, its square root) and write ``frontier.md`` /
    ``frontier.csv`` (the points) in ``out_dir`` (default: the first sweep); ``beside`` as for
    ``frontier_points``."""
    import csv
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    points = frontier_points(sweep_dirs, beside)
    records = frontier_records(points)
    sweep_lams = sorted({r["lam"] for r in records})
    dense = np.unique(np.concatenate([[0.0], np.geomspace(1e-3, 1e2, 121), sweep_lams]))
    exact = _exact_curves(points, dense)
    summary = frontier_summary(records)
    envs = sorted({r["env"] for r in records})
    fig, axes = plt.subplots(len(envs), 2, figsize=(11, 4.2 * len(envs)), squeeze=False)
    for row, env in zip(axes, envs):
        algos = sorted({r["algo"] for r in records if r["env"] == env})
        for algo in algos:
            rs = sorted((r for r in records if r["env"] == env and r["algo"] == algo), key=lambda r: r["lam"])
            for ax, (y, x) in zip(row, (("return_mean", "return_std"), ("step_mean", "step_var"))):
                xs, xe = np.array([r[x] for r in rs]), np.array([r[x + "_se"] for r in rs])
                if x == "step_var" and step_std:  # std = sqrt(var); its standard error by the delta method
                    xs, xe = np.sqrt(xs), xe / (2 * np.sqrt(np.maximum(xs, 1e-300)))
                line = ax.errorbar(xs, [r[y] for r in rs], xerr=xe, yerr=[r[y + "_se"] for r in rs], marker="o",
                                   ms=4, capsize=2, lw=1, label=algo)
                for r, xv in zip(rs, xs):
                    ax.annotate(f"{r['lam']:g}", (xv, r[y]), fontsize=6, color=line[0].get_color(),
                                xytext=(3, 3), textcoords="offset points")
        if env in exact:
            ex = exact[env]
            name = "frictionless optimum (upper bound)" if ex[0].get("bound") else "exact optimum of J_lambda"
            mark = "" if "weights" in ex[0] else "x"  # a continuum of optima: a curve, no markers
            row[0].plot([c["return_std"] for c in ex], [c["return_mean"] for c in ex], "k--", lw=1,
                        marker=mark, label=name)
            row[1].plot([math.sqrt(c["var"]) if step_std else c["var"] for c in ex], [c["mean"] for c in ex], "k--",
                        lw=1, marker=mark, label=name)
        for ax, (xl, yl) in zip(row, (("std of episode return", "mean episode return"),
                                      (f"per-step reward {'std' if step_std else 'variance'} (sigma_pi)",
                                       "mean per-step reward (sigma_pi)"))):
            ax.set_title(env)
            ax.set_xlabel(xl)
            ax.set_ylabel(yl)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
    fig.suptitle("lam frontier: mean over seeds at each lam (labels), bars: standard error")
    fig.tight_layout()
    out = Path(out_dir) if out_dir is not None else as_dirs(sweep_dirs)[0]
    out.mkdir(parents=True, exist_ok=True)
    png = out / "frontier.png"
    fig.savefig(png, dpi=110)
    plt.close(fig)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(records[0]))
    w.writeheader()
    w.writerows(records)
    atomic_write(out / "frontier.csv", buf.getvalue())
    atomic_write(out / "frontier.md", _table(records, summary, exact))
    return png, out / "frontier.md"
