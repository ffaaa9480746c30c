"""The conditioned-agent study's analysis, as docs/studies/conditioned.md fixes it before the final runs.

Scores (``scores``): every run's final policy at each ``lam`` it was scored at, exactly: the
normalised gap of its mean action (each state's likeliest action on an MDP) and of the stochastic
policy, and the mean action's per-step variance under ``sigma_pi``. A conditioned run gives one
score per ``lam`` of its final.json ``"frontier"``, a per-``lam`` run one at its ``lam``.

Then the plan's four readings: the criterion (``criterion``: the median gap of the conditioned
agent's mean action at most 0.05 at every ``lam``), the comparisons with each per-``lam`` arm
(``comparisons``: Welch's t per ``lam``, Holm over the five ``lam`` of an arm, the permutation
test beside), the arm's verdict over its ``lam`` (``arm_verdict``) and the monotone frontier
(``rises``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from tops.analysis import stats
from tops.runs import rundir, sweepdir

LAMS = (0.0, 0.3, 1.0, 3.0, 10.0)
FAMILIES = ("portfolio", "regime", "tabular")
PORTFOLIO_IDS = {"portfolio": "tops/Portfolio-v0", "regime": "tops/RegimePortfolio-v0"}  # scored by the env itself
ARMS = ("single-80k", "single-200k", "single-400k")
ARM_NAMES = {"single-80k": "per-lam agents of 8e4 steps (together the conditioned run's 4e5)",
             "single-200k": "per-lam agents of 2e5 steps (one single-lam run each)",
             "single-400k": "per-lam agents of 4e5 steps (each the conditioned run's steps)"}
CRITERION = 0.05
ALPHA = 0.05


@dataclass(frozen=True)
class Score:
    family: str
    actor: str
    arm: str  # "conditioned" or one of ARMS
    instance: int | None  # the random MDP, None on the portfolio
    seed: int
    lam: float
    gap_mean: float  # the mean action's normalised gap
    gap_stochastic: float
    var_mean: float  # the mean action's per-step variance under sigma_pi


@lru_cache(maxsize=None)
def _mdp(instance: int):
    import gymnasium as gym

    import tops  # noqa: F401  (registers the tasks)
    return gym.make("tops/RandomMDP-v0", instance=instance).unwrapped


def _tabular_point(policy: list, instance: int, lam: float) -> tuple[float, float, float]:
    from tops.tabular import normalized_gap, reward_moments

    mdp = _mdp(instance)
    pi = np.asarray(policy, dtype=float)
    pi /= pi.sum(1, keepdims=True)  # rounding in the stored table
    greedy = np.eye(pi.shape[1])[pi.argmax(1)]
    args = (mdp.P, mdp.R, mdp.mu0, mdp.gamma, lam)
    return normalized_gap(*args, greedy), normalized_gap(*args, pi), reward_moments(mdp.P, mdp.R, mdp.mu0, mdp.gamma,
                                                                                     greedy)[1]


def _run_points(results: str | Path, family: str, arms: tuple[str, ...]):
    """``(arm, config, points)`` of every complete run under ``results/<family>-<arm>`` (the study's
    sweeps): a conditioned run's points are its final.json ``"frontier"``, a per-``lam`` run's one
    point its final.json at its ``lam``."""
    for arm in arms:
        sweep = Path(results) / f"{family}-{arm}"
        if not sweep.exists():
            continue
        for run in sweepdir.sweep_runs(sweep):
            res = run.result()
            if res.excluded is not None:
                continue
            cfg = rundir.read_config(res.run_dir)["config"]
            final = rundir.read_final(res.run_dir)
            yield arm, cfg, final["frontier"] if arm == "conditioned" else [{**final, "lam": cfg["lam"]}]


def scores(results: str | Path) -> list[Score]:
    """Every complete run of the exactly scored tasks, scored at each ``lam`` it was scored at."""
    out = []
    for family in FAMILIES:
        for arm, cfg, points in _run_points(results, family, ("conditioned", *ARMS)):
            instance = cfg.get("env_kwargs", {}).get("instance")
            for p in points:
                lam = float(p["lam"])
                if family == "tabular":
                    gap_mean, gap_stochastic, var = _tabular_point(p["policy"], instance, lam)
                else:
                    det = p["exact"]["deterministic"]
                    gap_mean, gap_stochastic, var = det["gap"], p["exact"]["gap"], det["step_var"]
                out.append(Score(family, cfg["algo"].split("-")[-1], arm, instance, int(cfg["seed"]), lam,
                                 float(gap_mean), float(gap_stochastic), float(var)))
    return out


def select(rows: list[Score], **what) -> list[Score]:
    """The rows whose fields equal ``what`` (floats compared with ``math.isclose``)."""
    return [r for r in rows if all(math.isclose(getattr(r, k), v) if isinstance(v, float) else getattr(r, k) == v
                                   for k, v in what.items())]


def cells(rows: list[Score]) -> list[tuple[str, str]]:
    """The (family, actor) pairs that have conditioned runs, in a fixed order."""
    have = {(r.family, r.actor) for r in rows if r.arm == "conditioned"}
    return [(f, a) for f in FAMILIES for a in ("npg", "ppo") if (f, a) in have]


def criterion(rows: list[Score], family: str, actor: str) -> dict:
    """The plan's criterion for one family and actor: the conditioned agent's median mean-action
    gap at each ``lam``, whether all are at most 0.05, and the share of its runs within 0.05 at
    every ``lam``; with the stochastic policy's medians beside."""
    mine = select(rows, family=family, actor=actor, arm="conditioned")
    medians = {lam: float(np.median([r.gap_mean for r in select(mine, lam=lam)])) for lam in LAMS}
    stochastic = {lam: float(np.median([r.gap_stochastic for r in select(mine, lam=lam)])) for lam in LAMS}
    runs: dict[tuple, list[float]] = {}
    for r in mine:
        if any(math.isclose(r.lam, lam) for lam in LAMS):
            runs.setdefault((r.instance, r.seed), []).append(r.gap_mean)
    return {"medians": medians, "stochastic": stochastic, "met": all(m <= CRITERION for m in medians.values()),
            "runs": len(runs), "share_all": float(np.mean([max(g) <= CRITERION for g in runs.values()]))}


@dataclass
class ArmComparison:
    lam: float
    welch: stats.Comparison
    permutation: stats.Comparison
    p_holm: float
    p_holm_permutation: float
    verdict: str  # "supported": the conditioned agent closer to the optimum
    verdict_permutation: str


def comparisons(rows: list[Score], family: str, actor: str, arm: str) -> list[ArmComparison]:
    """The conditioned agent's mean-action gaps against one per-``lam`` arm's, at each ``lam``: Welch's t
    and the permutation test, each Holm-corrected over the five ``lam``; smaller is better."""
    out = []
    for lam in LAMS:
        a = [r.gap_mean for r in select(rows, family=family, actor=actor, arm="conditioned", lam=lam)]
        b = [r.gap_mean for r in select(rows, family=family, actor=actor, arm=arm, lam=lam)]
        if len(a) < 2 or len(b) < 2:
            return []
        out.append((lam, stats.compare(a, b, "welch"), stats.compare(a, b, "permutation")))
    hw = stats.holm([w.p for _, w, _ in out])
    hp = stats.holm([p.p for _, _, p in out])
    return [ArmComparison(lam, w, p, float(x), float(y), stats.verdict(w, float(x), ALPHA, -1),
                          stats.verdict(p, float(y), ALPHA, -1))
            for (lam, w, p), x, y in zip(out, hw, hp)]


def arm_verdict(verdicts: list[str]) -> str:
    """An arm's verdict over its ``lam``: supported when some ``lam`` is and none is contradicted,
    contradicted when some is and none supported, mixed when both, not detected otherwise."""
    up, down = "supported" in verdicts, "contradicted" in verdicts
    return "mixed" if up and down else "supported" if up else "contradicted" if down else "not detected"


def optimum_variance(family: str, instance: int | None, lams) -> dict[float, float]:
    """The exact optimum's per-step variance at each of ``lams``."""
    if family == "tabular":
        from tops.tabular import exact_frontier

        mdp = _mdp(instance)
        curve = exact_frontier(mdp.P, mdp.R, mdp.mu0, mdp.gamma, np.asarray(lams, dtype=float))
    else:
        import gymnasium as gym

        import tops  # noqa: F401
        curve = gym.make(PORTFOLIO_IDS[family]).unwrapped.exact_frontier(list(lams))
    return {float(c["lam"]): float(c["var"]) for c in curve}


def rises(rows: list[Score]) -> list[dict]:
    """Every conditioned run's steps from one scored ``lam`` to the next larger where its mean action's
    per-step variance rises by more than 1e-6 plus 1% of the exact optimum's variance at the smaller
    ``lam`` (the plan's monotone check), with the run, the two ``lam`` and the two variances."""
    out = []
    runs: dict[tuple, list[Score]] = {}
    for r in rows:
        if r.arm == "conditioned":
            runs.setdefault((r.family, r.actor, r.instance, r.seed), []).append(r)
    for (family, actor, instance, seed), rs in sorted(runs.items(), key=lambda kv: str(kv[0])):
        rs = sorted(rs, key=lambda r: r.lam)
        best = optimum_variance(family, instance, [r.lam for r in rs])
        for a, b in zip(rs, rs[1:]):
            if b.var_mean > a.var_mean + 1e-6 + 0.01 * best[a.lam]:
                out.append({"family": family, "actor": actor, "instance": instance, "seed": seed, "from": a.lam,
                            "to": b.lam, "var_from": a.var_mean, "var_to": b.var_mean})
    return out


# --- part 2: the noisy-region InvertedPendulum, scored by evaluation ---------------------------
PENDULUM_LAMS = (0.0, 0.1, 0.3, 1.0)
PENDULUM_ARMS = ("single-40k", "single-100k", "single-200k")
PENDULUM_METRICS = ("j_lambda_sigma", "return_mean")  # the compared ones; larger is better
SHOWN = ("return_mean", "return_var", "reward_mean_sigma", "reward_var_sigma", "j_lambda_sigma")


@dataclass(frozen=True)
class Evaluated:
    actor: str
    arm: str
    seed: int
    lam: float
    metrics: dict


def pendulum_scores(results: str | Path) -> list[Evaluated]:
    """Every complete run under ``results/pendulum-<arm>``: its final evaluation's metrics at each
    ``lam`` it was evaluated at (a conditioned run's final.json frontier, a per-``lam`` run's final row)."""
    return [Evaluated(cfg["algo"].split("-")[-1], arm, int(cfg["seed"]), float(p["lam"]), dict(p["metrics"]))
            for arm, cfg, points in _run_points(results, "pendulum", ("conditioned", *PENDULUM_ARMS)) for p in points]


def pendulum_means(rows: list[Evaluated], actor: str, arm: str) -> dict[float, dict[str, tuple[float, float]]]:
    """Per ``lam``: each ``SHOWN`` metric's mean over seeds with its standard error."""
    out = {}
    for lam in PENDULUM_LAMS:
        rs = [r for r in rows if r.actor == actor and r.arm == arm and math.isclose(r.lam, lam)]
        if rs:
            out[lam] = {m: (float(np.mean([r.metrics[m] for r in rs])),
                            float(np.std([r.metrics[m] for r in rs], ddof=1) / math.sqrt(len(rs))) if len(rs) > 1 else 0.0)
                        for m in SHOWN}
    return out


def pendulum_comparisons(rows: list[Evaluated], actor: str, arm: str, metric: str) -> list[ArmComparison]:
    """The conditioned agent's ``metric`` against one per-``lam`` arm's at each ``lam``, Welch's t and
    the permutation test, each Holm-corrected over the four ``lam``; larger is better."""
    out = []
    for lam in PENDULUM_LAMS:
        pick = lambda a: [r.metrics[metric] for r in rows if r.actor == actor and r.arm == a and math.isclose(r.lam, lam)]  # noqa: E731
        a, b = pick("conditioned"), pick(arm)
        if len(a) < 2 or len(b) < 2:
            return []
        out.append((lam, stats.compare(a, b, "welch"), stats.compare(a, b, "permutation")))
    hw, hp = stats.holm([w.p for _, w, _ in out]), stats.holm([p.p for _, _, p in out])
    return [ArmComparison(lam, w, p, float(x), float(y), stats.verdict(w, float(x), ALPHA, +1),
                          stats.verdict(p, float(y), ALPHA, +1)) for (lam, w, p), x, y in zip(out, hw, hp)]


def pendulum_rises(rows: list[Evaluated], actor: str) -> list[tuple[float, float]]:
    """The steps from one ``lam`` to the next where the conditioned agents' mean per-step variance
    rises by more than twice the combined standard errors and 1% of the larger value."""
    means = pendulum_means(rows, actor, "conditioned")
    lams = sorted(means)
    out = []
    for a, b in zip(lams, lams[1:]):
        (va, sa), (vb, sb) = means[a]["reward_var_sigma"], means[b]["reward_var_sigma"]
        if vb > va + max(2 * math.hypot(sa, sb), 0.01 * max(abs(va), abs(vb))):
            out.append((a, b))
    return out
