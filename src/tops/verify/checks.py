"""Two exact checks on the random-MDP family (``random_mdp``), each a table.

``global_gaps`` / ``global_table``: exact TOPS against exact global TOPS (``exact_tops``,
``exact_global_tops``), how often each stops short of the global optimum and what the search
costs in exact policy steps (docs/studies/global-tops.md). ``baseline_check`` / ``baseline_table``: the
sampled baselines on small MDPs: mvpi-npg's normalised ``J_lambda`` gap to the global optimum, and
for varac-npg, varac-ppo (return form) and mvp their own objective ``E[G] - lam Var(G)``, exact,
against the uniform policy's (docs/studies/verify.md).
"""

from __future__ import annotations

import numpy as np

from .. import tabular as T
from ..tabular.mdps import make_env_fn, random_mdp

BASELINE_GAMMA = 0.9
BASELINE_INSTANCE_OFFSETS = {"mvpi-npg": 5000}
"""Instance numbers of ``baseline_check``: ``offset + i``, 4000 unless named here."""


def global_gaps(instances: int, lam: float, gamma: float = 0.9, reward: str = "normal",
                iterations: int = 1000) -> dict:
    """Per instance ``0..instances-1`` (6 states, 3 actions), both methods' normalised gaps
    ``(J* - J) / (J* - J(uniform))`` and the global search's cost in exact policy steps."""
    plain, glob, costs = [], [], []
    for i in range(instances):
        P, R, mu0 = random_mdp(6, 3, rng=i, reward=reward)
        j_star, _ = T.optimum(P, R, mu0, gamma, lam)
        ex = T.exact_tops(P, R, mu0, gamma, lam, iterations)
        gl = T.exact_global_tops(P, R, mu0, gamma, lam, iterations)
        plain.append(T.normalized_gap(P, R, mu0, gamma, lam, ex["pi"], J_star=j_star))
        glob.append(T.normalized_gap(P, R, mu0, gamma, lam, gl["pi"], J_star=j_star))
        costs.append(gl["cost"])
    return {"plain": np.array(plain), "global": np.array(glob), "cost": costs, "iterations": iterations,
            "lam": lam, "gamma": gamma, "reward": reward}


def global_table(gaps: dict, tol: float = 0.01) -> str:
    """The markdown table of ``global_gaps``; a "miss" is a gap above ``tol``."""
    plain, glob = gaps["plain"], gaps["global"]
    stall = plain > tol
    lines = [f"random 6x3 MDPs, R ~ {gaps['reward']}, lam = {gaps['lam']:g}, gamma = {gaps['gamma']:g}, "
             f"{len(plain)} instances; normalised gap (J* - J) / (J* - J(uniform)); 'miss': gap > {tol:g}\n",
             "| method | exact policy steps | misses | gap > 0.05 | median gap | max gap | max gap where exact_tops misses |",
             "|---|---|---|---|---|---|---|"]
    for name, g, cost in (("exact_tops", plain, gaps["iterations"]), ("exact_global_tops", glob, gaps["cost"][0])):
        worst = g[stall].max() if stall.any() else float("nan")
        lines.append(f"| {name} | {cost} | {int((g > tol).sum())} | {int((g > 0.05).sum())} | {np.median(g):.2g} | "
                     f"{g.max():.2g} | {worst:.2g} |")
    return "\n".join(lines)


def global_figure(gaps: dict, path: str, tol: float = 0.01) -> None:
    """Both gaps per instance, instances sorted by exact TOPS' gap."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plain, glob = gaps["plain"], gaps["global"]
    order = np.argsort(-plain)
    fig, ax = plt.subplots(figsize=(8, 3.6))
    ax.semilogy(np.maximum(plain[order], 1e-9), ".", label=f"exact_tops ({gaps['iterations']} steps)")
    ax.semilogy(np.maximum(glob[order], 1e-9), "x", ms=4, label=f"exact_global_tops ({gaps['cost'][0]} steps)")
    ax.axhline(tol, color="gray", ls=":", lw=1)
    ax.set_xlabel("instance (sorted by exact_tops' gap)")
    ax.set_ylabel("normalised gap (floor 1e-9)")
    ax.set_title(f"lam = {gaps['lam']:g}, R ~ {gaps['reward']}: {int((plain > tol).sum())} of {len(plain)} "
                 f"instances stall plainly")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def baseline_check(algo: str, lam: float, instance: int, steps: int) -> tuple:
    """``(algo, lam, instance, measure, value, passed)`` of one sampled run (seed = instance)."""
    from .. import make
    from ..threads import one_thread
    from . import optimality as verify

    one_thread()
    if algo.startswith("mvpi"):
        r = verify.run_instance(algo, lam, instance, seed=instance, steps=steps)
        return algo, lam, instance, "gap", r.final_gap, r.final_gap <= 0.05
    P, R, mu0 = random_mdp(6, 3, rng=instance)
    env = make_env_fn(P, R, mu0, BASELINE_GAMMA, max_episode_steps=50, restart=False)
    kw = {"varac_critics": "return"} if algo.startswith("varac") else {}  # the objective checked below
    agent = make(algo, env, gamma=BASELINE_GAMMA, lam=lam, seed=instance, **kw).learn(steps)

    def objective(pi):
        eg, vg = T.return_moments(P, R, mu0, BASELINE_GAMMA, pi)
        return eg - lam * vg

    gain = objective(agent.action_probabilities(np.arange(6))) - objective(np.full((6, 3), 1 / 3))
    agent.close()
    return algo, lam, instance, "gain over uniform", float(gain), bool(gain > 0)


def baseline_table(results: list[tuple]) -> str:
    """Per algorithm and ``lam``: runs, the share passing, the median value."""
    lines = ["algo        lam  runs  share passing  median value"]
    for algo in dict.fromkeys(r[0] for r in results):
        for lam in dict.fromkeys(r[1] for r in results if r[0] == algo):
            rs = [r for r in results if r[0] == algo and r[1] == lam]
            lines.append(f"{algo:10s} {lam:4g} {len(rs):5d} {np.mean([r[5] for r in rs]):14.0%} "
                         f"{np.median([r[4] for r in rs]):13.4f}")
    return "\n".join(lines)
