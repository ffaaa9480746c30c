"""Checking the global-optimality claim on random small MDPs where the optimum is known exactly.

For each instance: the exact global optimum ``J*`` (enumeration of deterministic policies), the
normalised optimality gap ``(J* - J(pi_k)) / (J* - J(uniform))`` of the learning agent after every
iteration (exact ``J`` of its current policy), and where the exact TOPS iteration (exact ``Q~``
and ``y``, same step, same uniform start) and the exact MVPI iteration (exact ``y``, exact solve of
the augmented MDP, same uniform start) end. The exact iteration can stop at a local optimum
when ``lam > 0`` (``J_lambda`` is not concave in the occupancy), so the agent is judged both
against the global optimum and against that exact iteration.
"""

from __future__ import annotations

import json
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from ..tabular.optimize import exact_mvpi, exact_tops, normalized_gap, optimum
from ..tabular.mdps import make_env_fn, random_mdp


@dataclass
class InstanceResult:
    algo: str
    lam: float
    instance: int
    seed: int
    steps: list[int] = field(default_factory=list)
    gaps: list[float] = field(default_factory=list)
    exact_gap: float = float("nan")
    exact_mvpi_gap: float = float("nan")  # where the exact MVPI iteration (exact_mvpi) ends

    @property
    def final_gap(self) -> float:
        return self.gaps[-1]


def run_instance(algo: str, lam: float, instance: int, seed: int = 0, **kw) -> InstanceResult:
    """Train ``algo`` on random MDP number ``instance`` and record its exact gap per iteration
    (``kw``: ``run_seeds``' settings)."""
    return run_seeds(algo, lam, instance, [seed], **kw)[0]


def run_seeds(
    algo: str,
    lam: float,
    instance: int,
    seeds: list[int],
    steps: int = 200_000,
    gamma: float = 0.9,
    n_states: int = 6,
    n_actions: int = 3,
    reward: str = "uniform",
    settings: dict | None = None,
) -> list[InstanceResult]:
    """``algo`` on random MDP number ``instance`` (``random_mdp(n_states, n_actions, rng=instance,
    reward=reward)``, discount ``gamma``) for ``steps`` steps, with the exact gap after every
    iteration, for each of ``seeds``, trained together in lockstep (``tops.runs.lockstep``): each
    seed's result is the one it gets alone, bit for bit."""
    import tops
    from ..runs import lockstep
    from ..threads import one_thread

    one_thread()
    P, R, mu0 = random_mdp(n_states, n_actions, rng=instance, reward=reward)
    j_star, _ = optimum(P, R, mu0, gamma, lam)
    agents = [tops.make(algo, make_env_fn(P, R, mu0, gamma), lam=lam, gamma=gamma, seed=s, **(settings or {}))
              for s in seeds]
    states = np.arange(n_states)
    results = {id(a): InstanceResult(algo, lam, instance, s) for a, s in zip(agents, seeds)}

    def record(a) -> None:
        pi = a.action_probabilities(states)
        results[id(a)].steps.append(a.num_timesteps)
        results[id(a)].gaps.append(normalized_gap(P, R, mu0, gamma, lam, pi, J_star=j_star))

    try:
        for a in agents:
            record(a)
        lockstep.learn(agents, steps, callback=record)
    finally:
        for a in agents:
            a.close()
    ex = exact_tops(P, R, mu0, gamma, lam, step=_exact_step(agents[0]))
    exact_gap = normalized_gap(P, R, mu0, gamma, lam, ex["pi"], J_star=j_star)
    mvpi_gap = normalized_gap(P, R, mu0, gamma, lam, exact_mvpi(P, R, mu0, gamma, lam)["pi"], J_star=j_star)
    out = [results[id(a)] for a in agents]
    for r in out:
        r.exact_gap, r.exact_mvpi_gap = exact_gap, mvpi_gap
    return out


def _exact_step(agent) -> float:
    # the logits of both energy actors move by step * A per iteration: eta (Eq. 11) or 1/beta (Eq. 12)
    return agent.cfg.npg_step if agent.spec.actor == "npg" else 1.0 / agent.cfg.ppo_beta


def _run(pack: list[tuple]) -> list[InstanceResult]:
    algo, lam, instance, _, kw = pack[0]
    return run_seeds(algo, lam, instance, [j[3] for j in pack], **kw)


def _packs(jobs: list[tuple], seeds_per_process: int) -> list[list[tuple]]:
    """The jobs of one (algo, lam, instance), at most ``seeds_per_process`` seeds to a pack."""
    groups: dict[tuple, list[tuple]] = {}
    for j in jobs:
        groups.setdefault(j[:3], []).append(j)
    return [g[i : i + seeds_per_process] for g in groups.values() for i in range(0, len(g), seeds_per_process)]


def _result_path(out_dir: Path, job: tuple) -> Path:
    algo, lam, instance, seed, kw = job
    flat = {k: v for k, v in kw.items() if k != "settings"} | dict(kw.get("settings") or {})
    tag = "_".join(f"{k}{v}" for k, v in sorted(flat.items()))
    return out_dir / f"{algo}_lam{lam:g}_mdp{instance}_s{seed}_{tag}.json"


def _saved(path: Path) -> InstanceResult | None:
    try:
        return InstanceResult(**json.loads(path.read_text()))
    except (OSError, ValueError, TypeError):
        return None  # missing or damaged: run it (again)


MAX_VERIFY_RUNS = 100_000  # runs one verify call may list


def run_many(
    algos: list[str],
    lams: list[float],
    instances: int,
    seeds: int = 1,
    workers: int | None = None,
    progress=None,
    out_dir: str | os.PathLike | None = None,
    seeds_per_process: int = 1,
    **kw,
) -> list[InstanceResult]:
    """All combinations, in worker processes (one torch thread each), the seeds of an instance up
    to ``seeds_per_process`` to a process, in lockstep (results as alone). With ``out_dir`` each
    result is written there as JSON as soon as it is done, and results already there are read
    instead of run again, so an interrupted study resumes."""
    from ..persist import atomic_write

    for name, v in (("instances", instances), ("seeds", seeds), ("seeds_per_process", seeds_per_process)):
        if not isinstance(v, int) or isinstance(v, bool) or v < 1:
            raise ValueError(f"{name} must be a positive integer, got {v!r}")
    total = len(algos) * len(lams) * instances * seeds  # counted before any job is listed
    if total > MAX_VERIFY_RUNS:
        raise ValueError(f"{len(algos)} algorithms x {len(lams)} lams x {instances} instances x {seeds} seeds is "
                         f"{total:,} runs, more than {MAX_VERIFY_RUNS:,}; lower --instances or --seeds")
    if not algos or not lams:
        raise ValueError("give at least one algorithm and one lam")
    jobs = [(a, l, i, s, kw) for a in algos for l in lams for i in range(instances) for s in range(seeds)]
    out: list[InstanceResult] = []
    todo = jobs
    if out_dir is not None:
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        saved = [_saved(_result_path(out_dir, j)) for j in jobs]
        out = [r for r in saved if r is not None]
        todo = [j for j, r in zip(jobs, saved) if r is None]
        for r in out:
            if progress:
                progress(r)

    def keep(pack: list[tuple], rs: list[InstanceResult]) -> None:
        for job, r in zip(pack, rs):
            out.append(r)
            if out_dir is not None:
                atomic_write(_result_path(out_dir, job), json.dumps(asdict(r)))
            if progress:
                progress(r)

    packs = _packs(todo, seeds_per_process)
    workers = workers or max(1, min(len(packs), os.cpu_count() or 1))
    if workers == 1 or len(packs) <= 1:
        for p in packs:
            keep(p, _run(p))
        return out
    with ProcessPoolExecutor(workers) as pool:
        for p, rs in zip(packs, pool.map(_run, packs)):
            keep(p, rs)
    return out


def summarize(results: list[InstanceResult], tol: float = 0.05) -> list[dict]:
    """One row per (algo, lam): share of runs within ``tol`` of the optimum, of the exact TOPS
    iteration and of the exact MVPI iteration, median gaps, and how often the exact TOPS iteration
    itself misses the optimum."""
    rows = []
    keys = sorted({(r.algo, r.lam) for r in results})
    for algo, lam in keys:
        rs = [r for r in results if r.algo == algo and r.lam == lam]
        final = np.array([r.final_gap for r in rs])
        exact = np.array([r.exact_gap for r in rs])
        exact_mvpi = np.array([r.exact_mvpi_gap for r in rs])
        rows.append({
            "algo": algo,
            "lam": lam,
            "runs": len(rs),
            "median_gap": float(np.median(final)),
            "share_gap_ok": float(np.mean(final <= tol)),
            "share_within_exact": float(np.mean(final - exact <= tol)),
            "share_within_exact_mvpi": float(np.mean(final - exact_mvpi <= tol)),
            "median_exact_gap": float(np.median(exact)),
            "exact_misses": float(np.mean(exact > tol)),
        })
    return rows


def plot(results: list[InstanceResult], path: str) -> None:
    """Median normalised gap against iterations per (algo, lam), log-log, with ``1/sqrt(K)``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lams = sorted({r.lam for r in results})
    fig, axes = plt.subplots(1, len(lams), figsize=(5 * len(lams), 4), squeeze=False)
    for ax, lam in zip(axes[0], lams):
        for algo in sorted({r.algo for r in results}):
            rs = [r for r in results if r.algo == algo and r.lam == lam]
            k = min(len(r.gaps) for r in rs)
            g = np.array([r.gaps[:k] for r in rs])
            it = np.arange(1, k + 1)
            med = np.median(g, 0)
            lo, hi = np.percentile(g, 25, 0), np.percentile(g, 75, 0)
            ax.plot(it, np.maximum(med, 1e-4), label=f"{algo} (median)")
            ax.fill_between(it, np.maximum(lo, 1e-4), np.maximum(hi, 1e-4), alpha=0.2)
            ex = np.median([r.exact_gap for r in rs])
            ax.axhline(max(ex, 1e-4), ls=":", lw=1, color="gray")
        ax.plot(it, 1 / np.sqrt(it), "k--", lw=1, label=r"$1/\sqrt{K}$")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("iteration K")
        ax.set_ylabel("normalised optimality gap")
        ax.set_title(f"lambda = {lam:g}  ({len(rs)} runs; dotted: exact iteration's end)")
        ax.legend(fontsize=8)
    fig.suptitle("TOPS on random MDPs: exact gap (J* - J(pi_K)) / (J* - J(uniform)); band: IQR")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
