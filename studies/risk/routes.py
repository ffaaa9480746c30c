"""What each tabular run of a lam sweep learned, in words: the guarded maze's route (short through
the guard zone, long around it, none) or RiskChain's choice at s0 (coin or sure loss), per
contender and lam, beside the exact optimum of each objective (docs/studies/risk.md;
``studies/risk/routes_table.py``).

The per-step objective J_lambda (TOPS, MVPI, VARAC's default form) is optimised exactly by
``tops.tabular.optimum``; MVP's return mean-variance E[G] - lam Var(G) is compared over the same
candidate routes (the deterministic route policies of each task), exactly by
``tops.tabular.return_moments``.
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np

from tops import tabular as T
from tops.tasks import maze as M
from tops.runs import rundir
from tops.runs import sweepdir

CHAIN = "tops/RiskChain-v0"
MAZE = "tops/GuardedMaze-v0"


def tasks() -> dict:
    """env -> (P, R, mu0, gamma, {route name: policy}, route-of-policy)"""
    chain = T.risk_chain(0.9)
    maze = M.guarded_maze()
    return {
        CHAIN: (*chain, 0.9, {"coin": np.eye(2)[np.zeros(4, int)], "sure loss": np.eye(2)[np.ones(4, int)]},
                lambda pi: "coin" if pi[0].argmax() == 0 else "sure loss"),
        MAZE: (*maze, 0.95, {"short": M.route_policy(M.SHORT_ROUTE), "long": M.route_policy(M.LONG_ROUTE),
                             "none": M.route_policy(M.STAY)}, M.route),
    }


def routes_report(sweep_dir) -> str:
    """The Markdown page: per task a table of lam x contender (each seed's route) beside the optima."""
    out: list[str] = []
    runs = sweepdir.read_sweep(sweep_dir)["runs"]
    defs = tasks()
    got: dict[tuple, list[str]] = defaultdict(list)
    for r in runs:
        run_dir = sweepdir.run_path(sweep_dir, r["name"])
        if r["env"] not in defs or rundir.result(run_dir, r.get("steps")).excluded is not None:
            continue
        pi = np.array(rundir.read_final(run_dir)["policy"])
        got[(r["env"], r.get("label") or r["algo"], float(r["settings"].get("lam", 1.0)))].append(defs[r["env"]][5](pi))
    for env, (P, R, mu0, gamma, routes, _) in defs.items():
        lams = sorted({k[2] for k in got if k[0] == env})
        algos = sorted({k[1] for k in got if k[0] == env})
        if not lams:
            continue
        per_step = {lam: defs[env][5](T.optimum(P, R, mu0, gamma, lam)[1]) for lam in lams}
        moments = {name: T.return_moments(P, R, mu0, gamma, pi) for name, pi in routes.items()}
        by_return = {lam: max(moments, key=lambda n: moments[n][0] - lam * moments[n][1]) for lam in lams}
        out.append(f"\n### {env}\n")
        out.append("| lam | " + " | ".join(algos) + " | optimum of J_lambda | best route for E[G] - lam Var(G) |")
        out.append("|---|" + "---|" * (len(algos) + 2))
        for lam in lams:
            cells = [", ".join(got.get((env, a, lam), [])) or "-" for a in algos]
            out.append(f"| {lam:g} | " + " | ".join(cells) + f" | {per_step[lam]} | {by_return[lam]} |")
    out.append("\nEach cell: what each seed's final policy does (its most likely action in each state).")

    return "\n".join(out)
