"""The pilot that chose how a conditioned agent draws and encodes lam: a few settings on the
portfolio task and on random MDPs, each trained with seeds in parallel processes, scored exactly
at every lam of the study (normalised gap of the mean action and of the stochastic policy).

    python -m studies.conditioned.pilot --out results/conditioned-pilot/pilot.jsonl
    python -m studies.conditioned.pilot --summary results/conditioned-pilot/*.jsonl

Each finished (setting, task, seed) is one JSON line of the output; a re-run skips the lines there.
"""

from __future__ import annotations

import argparse
import json
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

LAMS = (0.0, 0.3, 1.0, 3.0, 10.0)
PORTFOLIO = {"env": "tops/Portfolio-v0", "steps": 400_000,
             "settings": {"gamma": 0.9, "n_envs": 8, "n_steps": 256, "npg_max_kl": 0.05}}
TABULAR = {"env": "tops/RandomMDP-v0", "steps": 400_000, "settings": {"gamma": 0.9}}
VARIANTS = {  # what the pilot compares, on top of lam_range = (0, 10)
    "position, a lam per env": {},
    "position, one lam per batch": {"lam_groups": 1},
    "position, linear scale": {"lam_encoding": "linear"},
    "8 hats, a lam per env": {"lam_features": 8},
}


def score(agent, env_id: str, env_kwargs: dict) -> dict:
    """Normalised gaps at every lam of ``LAMS``: the mean action's (each state's likeliest, on a
    tabular task) and the stochastic policy's."""
    from tops.runs.exact_score import exact_point

    out = {}
    if env_id == TABULAR["env"]:
        import gymnasium as gym
        import numpy as np

        from tops.tabular import normalized_gap
        mdp = gym.make(env_id, **env_kwargs).unwrapped
        for lam in LAMS:
            pi = agent.action_probabilities(np.arange(mdp.P.shape[0]), lam=lam)
            greedy = np.eye(pi.shape[1])[pi.argmax(1)]
            args = (mdp.P, mdp.R, mdp.mu0, mdp.gamma, lam)
            out[str(lam)] = {"mean_action": normalized_gap(*args, greedy), "stochastic": normalized_gap(*args, pi)}
        return out
    for lam in LAMS:
        p = exact_point(agent, draws=20_000, lam=lam)
        out[str(lam)] = {"mean_action": p["deterministic"]["gap"], "stochastic": p["gap"]}
    return out


def one(job: dict) -> dict:
    import tops
    from tops.threads import one_thread

    one_thread()
    task = PORTFOLIO if job["task"] == "portfolio" else TABULAR
    kwargs = {"instance": job["instance"]} if job["task"] == "tabular" else {}
    settings = {**task["settings"], **VARIANTS[job["variant"]], "lam_range": (0.0, 10.0), "env_kwargs": kwargs}
    agent = tops.make(job["algo"], task["env"], seed=job["seed"], **settings)
    agent.learn(task["steps"])
    return {**job, "gaps": score(agent, task["env"], kwargs)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path)
    ap.add_argument("--summary", type=Path, nargs="*", help="print the table of these pilot files instead")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--instances", type=int, default=3)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--algo", default="tops-npg")
    ap.add_argument("--variants", nargs="*", default=list(VARIANTS), choices=list(VARIANTS))
    ap.add_argument("--tasks", nargs="*", default=["portfolio", "tabular"], choices=["portfolio", "tabular"])
    args = ap.parse_args()
    if args.summary:
        print(summary(args.summary), end="")
        return
    if args.out is None:
        ap.error("--out is needed to run the pilot")
    done = set()
    if args.out.exists():
        done = {json.dumps({k: r[k] for k in ("algo", "task", "variant", "instance", "seed")}, sort_keys=True)
                for r in map(json.loads, args.out.read_text().splitlines())}
    tasks = [t for t in (("portfolio", [0]), ("tabular", range(args.instances))) if t[0] in args.tasks]
    jobs = [{"algo": args.algo, "task": task, "variant": v, "instance": i, "seed": s}
            for v in args.variants for task, instances in tasks for i in instances for s in range(args.seeds)]
    jobs = [j for j in jobs if json.dumps(j, sort_keys=True) not in done]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    with ProcessPoolExecutor(args.workers) as pool, open(args.out, "a") as f:
        for r in pool.map(one, jobs):
            f.write(json.dumps(r) + "\n")
            f.flush()
            print(r["variant"], r["task"], r["instance"], r["seed"],
                  {lam: round(g["mean_action"], 3) for lam, g in r["gaps"].items()}, flush=True)


def summary(paths: list[Path]) -> str:
    """The pilot's table: per file, variant and task, the median over runs of the mean action's gap
    at each lam, the median of each run's worst lam, and the share of runs within 0.05 at every lam."""
    import numpy as np

    lines = ["| pilot | variant | task | runs | " + " | ".join(f"lam {lam:g}" for lam in LAMS) +
             " | worst lam (median) | runs within 0.05 at every lam |", "|---|---|---|---|" + "---|" * (len(LAMS) + 2)]
    for path in paths:
        rows = [json.loads(line) for line in Path(path).read_text().splitlines() if line.strip()]
        cells: dict[tuple, list] = {}
        for r in rows:
            cells.setdefault((r["variant"], r["task"]), []).append([r["gaps"][str(lam)]["mean_action"] for lam in LAMS])
        for (variant, task), gaps in cells.items():
            g = np.array(gaps)
            lines.append(f"| {Path(path).stem} | {variant} | {task} | {len(g)} | "
                         + " | ".join(f"{x:.3f}" for x in np.median(g, 0))
                         + f" | {np.median(g.max(1)):.3f} | {(g.max(1) <= 0.05).mean():.0%} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()
