"""Stable-Baselines3 PPO (its defaults) at a study's budget, evaluated exactly as tops runs are.

    python scripts/sb3_reference.py --out results/reproduction/sb3 --seeds 2 3 4 5 6 --steps 300000 --workers 2
    python scripts/sb3_reference.py --tops --out results/sb3-tops/sb3 --envs InvertedPendulum-v5 Hopper-v5 \
        --seeds 2 3 4 --steps 300000 --workers 2

With ``--tops`` SB3's PPO learns through ``tops.integrations.sb3`` (the augmented reward at
``--lam`` and ``TOPSCallback``), which makes it TOPS-PPO with a V critic; its runs are labelled
``sb3-ppo-tops`` instead of ``sb3-ppo``.

Each run trains SB3's PPO on the task with the study's action noise in its env, and every
``--eval-interval`` steps (at the first rollout boundary at or after it, as tops does) plays
``--eval-episodes`` episodes through tops' own evaluation loop and metrics (same noise wrapper,
same per-env episode quotas, same evaluation seeds, J_lambda at ``--lam``), then
``--final-episodes`` at the end. The output is a sweep directory (``sweep.json``, ``runs/<name>/``
with config.json, evaluations.csv and final.json), so ``tops plot`` and the reproduction report
read it like any sweep. Finished runs are skipped on a re-run; a killed run starts over.
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

LABEL = "sb3-ppo"
TOPS_LABEL = "sb3-ppo-tops"


class _SB3Policy:
    """The part of a tops policy that ``tops.sampling.evaluate.run_episodes`` uses, backed by an SB3 model
    (stochastic actions, like tops' evaluation by default, drawn by SB3 itself)."""

    def __init__(self, model):
        self.model = model

    @staticmethod
    def stacked_actor(policies: list, deterministic: bool):
        def act(obs, noise=None):  # obs (K, B, obs_dim): one predict per model
            return np.stack([p.model.predict(o, deterministic=deterministic)[0] for p, o in zip(policies, obs)])

        return act

    def draw_noise(self, steps: int, n: int, generator):
        return np.zeros((steps, n))  # SB3 samples its own actions


def _evaluate(model, env_id: str, noise: float, episodes: int, seed: int, lam: float, gamma: float) -> dict:
    import torch

    from tops.sampling.evaluate import run_episodes
    from tops.objective import episode_metrics
    from tops.envs.factory import env_factory
    from tops.envs.spaces import describe
    from tops.envs.vector import VectorEnv
    from tops.sampling.normalize import RunningNormalizer

    envs = VectorEnv(env_factory(env_id, {}, noise), min(episodes, 10))
    try:
        obs_spec = describe(model.observation_space, "observation")  # the model's spaces are the env's
        act_spec = describe(model.action_space, "action")
        raw_obs = RunningNormalizer(obs_spec.dim, enabled=False)  # SB3's MlpPolicy sees raw observations
        rewards, term = run_episodes(envs, _SB3Policy(model), raw_obs, obs_spec, act_spec, episodes,
                                     False, torch.Generator().manual_seed(seed), seed=seed)
    finally:
        envs.close()
    return episode_metrics(rewards, term, lam, gamma)


def run(job: dict) -> dict:
    from tops.threads import one_thread

    one_thread()
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback

    from tops.envs.factory import env_factory
    from tops.experiments import rundir

    run_dir = Path(job["run_dir"])
    run_dir.mkdir(parents=True, exist_ok=True)
    from tops.persist import atomic_write

    atomic_write(run_dir / "config.json", json.dumps({"contender": job["label"], **job}, indent=2))
    rows: list = []
    timing: list = []
    t0 = time.perf_counter()

    def evaluate(model, kind: str, episodes: int) -> None:
        seed = job["seed"] + 10_000 + 7919 * len(rows)  # tops' evaluation seeds
        m = _evaluate(model, job["env"], job["action_noise"], episodes, seed, job["lam"], job["gamma"])
        rows.append(rundir.Row(model.num_timesteps, kind, eval=m))
        dt = time.perf_counter() - t0
        timing.append((model.num_timesteps, dt, model.num_timesteps / max(dt, 1e-9)))
        rundir.write_rows(run_dir, rows)
        rundir.write_timing(run_dir, timing)

    class Every(BaseCallback):
        def _on_step(self) -> bool:
            return True

        def _on_rollout_end(self) -> None:
            if self.num_timesteps // job["eval_interval"] > (rows[-1].step // job["eval_interval"]):
                evaluate(self.model, "periodic", job["eval_episodes"])

    env = env_factory(job["env"], {}, job["action_noise"])()
    callbacks = [Every()]
    if job["tops"]:
        from stable_baselines3.common.callbacks import CallbackList

        from tops.integrations import sb3

        env = sb3.wrap(env, lam=job["lam"], value_scale=job.get("value_scale") or 1.0)
        callbacks.insert(0, sb3.TOPSCallback())
    extra = {} if job.get("max_grad_norm") is None else {"max_grad_norm": job["max_grad_norm"]}
    model = PPO("MlpPolicy", env, seed=job["seed"], device="cpu", verbose=0, gamma=job["gamma"], **extra)
    evaluate(model, "periodic", job["eval_episodes"])
    model.learn(job["steps"], callback=CallbackList(callbacks) if job["tops"] else callbacks[0])
    if rows[-1].step != model.num_timesteps:
        evaluate(model, "periodic", job["eval_episodes"])
    evaluate(model, "final", job["final_episodes"])
    rundir.write_final(run_dir, rows[-1])
    return {"name": run_dir.name, "return_mean": rows[-1].eval["return_mean"], "seconds": timing[-1][1]}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, default=Path("results/reproduction/sb3"))
    p.add_argument("--envs", nargs="+", default=["HalfCheetah-v5", "Hopper-v5", "Swimmer-v5", "Walker2d-v5",
                                                  "InvertedPendulum-v5", "InvertedDoublePendulum-v5"])
    p.add_argument("--seeds", nargs="+", type=int, default=[2, 3, 4, 5, 6])
    p.add_argument("--steps", type=int, default=300_000)
    p.add_argument("--eval-interval", type=int, default=10_000)
    p.add_argument("--eval-episodes", type=int, default=10)
    p.add_argument("--final-episodes", type=int, default=100)
    p.add_argument("--action-noise", type=float, default=0.1)
    p.add_argument("--lam", type=float, default=1.0)
    p.add_argument("--gamma", type=float, default=0.99)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--tops", action="store_true",
                   help="learn from the augmented reward at --lam through tops.integrations.sb3 (TOPS-PPO, V critic)")
    p.add_argument("--max-grad-norm", type=float, default=None,
                   help="SB3 PPO's max_grad_norm instead of its default 0.5 (the label gains -mgn<value>)")
    p.add_argument("--value-scale", type=float, default=None,
                   help="with --tops, multiply r~ by this (1 - gamma: values on one reward's scale; label -vs<value>)")
    a = p.parse_args()
    label = ((TOPS_LABEL if a.tops else LABEL) + ("" if a.max_grad_norm is None else f"-mgn{a.max_grad_norm:g}")
             + ("" if a.value_scale is None else f"-vs{a.value_scale:g}"))
    from tops.persist import atomic_write

    jobs, runs = [], []
    for seed in a.seeds:  # seed by seed, as sweeps run
        for env in a.envs:
            name = f"{label}__{env}__s{seed}__{a.steps}"
            job = {"label": label, "tops": a.tops, "max_grad_norm": a.max_grad_norm, "value_scale": a.value_scale, "env": env, "seed": seed, "steps": a.steps, "eval_interval": a.eval_interval,
                   "eval_episodes": a.eval_episodes, "final_episodes": a.final_episodes,
                   "action_noise": a.action_noise, "lam": a.lam, "gamma": a.gamma,
                   "run_dir": str(a.out / "runs" / name)}
            settings = ({"action_noise": a.action_noise, "gamma": a.gamma} | ({"lam": a.lam} if a.tops else {})
                        | ({} if a.max_grad_norm is None else {"max_grad_norm": a.max_grad_norm})
                        | ({} if a.value_scale is None else {"value_scale": a.value_scale}))
            runs.append({"name": name, "algo": label, "label": label, "env": env, "seed": seed, "steps": a.steps,
                         "settings": settings, "grid_point": {}})
            if not (a.out / "runs" / name / "final.json").exists():
                jobs.append(job)
    (a.out / "runs").mkdir(parents=True, exist_ok=True)
    atomic_write(a.out / "sweep.json", json.dumps({"spec": {"name": label, **vars(a) | {"out": str(a.out)}},
                                                         "runs": runs}, indent=2))
    print(f"{len(runs)} runs: {len(runs) - len(jobs)} already done, {len(jobs)} to run", flush=True)
    with ProcessPoolExecutor(a.workers) as pool:
        for r in pool.map(run, jobs):
            print(f"{r['name']}: return {r['return_mean']:.0f} ({r['seconds']:.0f} s)", flush=True)


if __name__ == "__main__":
    main()
