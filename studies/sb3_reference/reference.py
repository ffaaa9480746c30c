"""Stable-Baselines3 PPO (its defaults) at a study's budget, evaluated exactly as tops runs are.

``reference_runs`` writes a sweep directory of SB3 PPO runs (``sweep.json``, ``runs/<name>/``
with config.json, evaluations.csv, timing.csv and final.json), so ``tops plot`` and the study
reports read it like any sweep; ``train_reference`` is one run. With ``tops=True`` SB3's PPO
learns through ``tops.integrations.sb3`` (the augmented reward at ``lam`` and ``TOPSCallback``),
which makes it TOPS-PPO with a V critic; its runs are labelled ``sb3-ppo-tops``.

Each run trains SB3's PPO on the task with the study's action noise in its env, and every
``eval_interval`` steps (at the first rollout boundary at or after it, as tops does) plays
``eval_episodes`` episodes through tops' own evaluation loop and metrics (same noise wrapper,
same per-env episode quotas, J_lambda at ``lam``) on the evaluation envs a tops run of that seed
uses (``tops.seeding``'s ``eval-rounds`` stream under ``seeding``), then ``final_episodes`` at
the end. Finished runs are skipped on a re-run; a killed run starts over.
"""

from __future__ import annotations

import contextlib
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


def evaluate_model(model, env_id: str, noise: float, episodes: int, seed: int, lam: float, gamma: float) -> dict:
    """tops' evaluation metrics of an SB3 model: ``episodes`` episodes on eval envs started at ``seed``."""
    import torch

    from tops.agent import MAX_EVAL_ENVS
    from tops.envs.factory import env_factory
    from tops.envs.spaces import describe
    from tops.envs.vector import VectorEnv
    from tops.objective import episode_metrics
    from tops.sampling.evaluate import run_episodes
    from tops.sampling.normalize import RunningNormalizer

    envs = VectorEnv(env_factory(env_id, {}, noise), min(episodes, MAX_EVAL_ENVS))
    try:
        obs_spec = describe(model.observation_space, "observation")  # the model's spaces are the env's
        act_spec = describe(model.action_space, "action")
        raw_obs = RunningNormalizer(obs_spec.dim, enabled=False)  # SB3's MlpPolicy sees raw observations
        rewards, term = run_episodes(envs, _SB3Policy(model), raw_obs, obs_spec, act_spec, episodes,
                                     False, torch.Generator().manual_seed(seed), seed=seed)
    finally:
        envs.close()
    return episode_metrics(rewards, term, lam, gamma)


def train_reference(job: dict) -> dict:
    """One SB3 run as ``job`` (a dict of ``reference_runs``) describes it, into ``job["run_dir"]``."""
    from tops.threads import one_thread

    one_thread()
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback

    from tops.envs.factory import env_factory
    from tops.seeding import stream_seed
    from tops.runs import rundir

    run_dir = Path(job["run_dir"])
    run_dir.mkdir(parents=True, exist_ok=True)

    rundir.write_config(run_dir, {"contender": job["label"], **job})
    rows: list = []
    timing: list = []
    t0 = time.perf_counter()

    def evaluate(model, kind: str, episodes: int) -> None:
        seed = stream_seed(job["seed"], "eval-rounds", job.get("seeding", "offset"), len(rows))  # as a tops run's
        m = evaluate_model(model, job["env"], job["action_noise"], episodes, seed, job["lam"], job["gamma"])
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
    # SB3 draws its actions and weights from its own seeding of job["seed"]
    extra = {} if job.get("max_grad_norm") is None else {"max_grad_norm": job["max_grad_norm"]}
    model = PPO("MlpPolicy", env, seed=job["seed"], device="cpu", verbose=0, gamma=job["gamma"], **extra)
    evaluate(model, "periodic", job["eval_episodes"])
    model.learn(job["steps"], callback=CallbackList(callbacks) if job["tops"] else callbacks[0])
    if rows[-1].step != model.num_timesteps:
        evaluate(model, "periodic", job["eval_episodes"])
    evaluate(model, "final", job["final_episodes"])
    rundir.write_final(run_dir, rows[-1])
    return {"name": run_dir.name, "return_mean": rows[-1].eval["return_mean"], "seconds": timing[-1][1]}


def reference_runs(out: str | Path, envs: list[str], seeds: list[int], steps: int, *, eval_interval: int = 10_000,
                   eval_episodes: int = 10, final_episodes: int = 100, action_noise: float = 0.1, lam: float = 1.0,
                   gamma: float = 0.99, tops: bool = False, max_grad_norm: float | None = None,
                   value_scale: float | None = None, seeding: str = "independent", workers: int = 1,
                   report=print) -> list[dict]:
    """SB3 PPO on every env and seed into the sweep directory ``out`` (finished runs skipped).
    ``max_grad_norm`` replaces SB3's default 0.5 (the label gains ``-mgn<value>``); with ``tops``,
    ``value_scale`` multiplies ``r~`` (label ``-vs<value>``). ``seeding``: the evaluation envs'
    seeding scheme of the tops runs compared with ("offset" for runs made before 2026-12-23)."""
    from tops.runs import rundir, sweepdir
    from tops.seeding import SCHEMES

    if seeding not in SCHEMES:
        raise ValueError(f"seeding must be one of {', '.join(SCHEMES)}, got {seeding!r}")
    if value_scale is not None and not tops:
        raise ValueError("value_scale scales the augmented reward: it needs tops=True")
    out = Path(out)
    if sweepdir.has_sweep(out):  # its finished runs are skipped: they must have been evaluated alike
        was = sweepdir.read_sweep(out)["spec"].get("seeding", "offset")
        if was != seeding:
            raise ValueError(f"the runs in {out} were evaluated under seeding={was!r}; give seeding={was!r} "
                             f"to add to them, or another directory")
    label = ((TOPS_LABEL if tops else LABEL) + ("" if max_grad_norm is None else f"-mgn{max_grad_norm:g}")
             + ("" if value_scale is None else f"-vs{value_scale:g}"))
    jobs, runs = [], []
    for seed in seeds:  # seed by seed, as sweeps run
        for env in envs:
            name = f"{label}__{env}__s{seed}__{steps}"
            job = {"label": label, "tops": tops, "max_grad_norm": max_grad_norm, "value_scale": value_scale,
                   "env": env, "seed": seed, "steps": steps, "eval_interval": eval_interval,
                   "eval_episodes": eval_episodes, "final_episodes": final_episodes, "action_noise": action_noise,
                   "lam": lam, "gamma": gamma, "seeding": seeding, "run_dir": str(sweepdir.run_path(out, name))}
            settings = ({"action_noise": action_noise, "gamma": gamma, "seeding": seeding}
                        | ({"lam": lam} if tops else {})
                        | ({} if max_grad_norm is None else {"max_grad_norm": max_grad_norm})
                        | ({} if value_scale is None else {"value_scale": value_scale}))
            runs.append({"name": name, "algo": label, "label": label, "env": env, "seed": seed, "steps": steps,
                         "settings": settings, "grid_point": {}})
            if not rundir.is_finished(sweepdir.run_path(out, name)):
                jobs.append(job)
    spec = {"name": label, "envs": envs, "seeds": seeds, "steps": steps, "eval_interval": eval_interval,
            "eval_episodes": eval_episodes, "final_episodes": final_episodes, "action_noise": action_noise,
            "lam": lam, "gamma": gamma, "tops": tops, "max_grad_norm": max_grad_norm, "value_scale": value_scale,
            "seeding": seeding, "out": str(out)}
    sweepdir.write_sweep(out, {"spec": spec, "runs": runs})
    report(f"{len(runs)} runs: {len(runs) - len(jobs)} already done, {len(jobs)} to run")
    done = []
    with ProcessPoolExecutor(workers) if workers > 1 else contextlib.nullcontext() as pool:
        for r in (pool.map if pool is not None else map)(train_reference, jobs):
            report(f"{r['name']}: return {r['return_mean']:.0f} ({r['seconds']:.0f} s)")
            done.append(r)
    return done


def gradient_split(env_id: str, lam: float, steps: int, seed: int, action_noise: float = 0.1) -> tuple[list, float]:
    """How SB3 PPO's one clipped gradient splits between its policy and value losses, with the
    TOPS wrapper (``lam > 0``) or without: after each rollout, on one minibatch of 64, the norms of
    the clipped-surrogate gradient, of 0.5 x the value loss's and of their sum (what SB3 clips to
    ``max_grad_norm``), and the spread of the rollout's returns. Returns the rows
    ``(step, policy, value, joint, returns_std)`` and SB3's ``max_grad_norm``."""
    import torch as th
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    from tops.envs.factory import env_factory
    from tops.integrations import sb3
    from tops.threads import one_thread

    one_thread()
    make = env_factory(env_id, {}, action_noise)
    env = sb3.wrap(make(), lam=lam, value_scale=1.0) if lam else DummyVecEnv([lambda: Monitor(make())])
    rows: list[tuple] = []

    class Split(BaseCallback):
        def _on_step(self) -> bool:
            return True

        def _on_rollout_end(self) -> None:
            m = self.model
            buf = m.rollout_buffer
            data = next(buf.get(64))
            pol = m.policy
            values, logp, _ = pol.evaluate_actions(data.observations, data.actions)
            adv = (data.advantages - data.advantages.mean()) / (data.advantages.std() + 1e-8)
            ratio = th.exp(logp - data.old_log_prob)
            clip = m.clip_range(m._current_progress_remaining)
            pg = -th.min(adv * ratio, adv * th.clamp(ratio, 1 - clip, 1 + clip)).mean()
            vf = 0.5 * ((data.returns - values.flatten()) ** 2).mean()  # SB3's vf_coef
            norms = []
            for loss in (pg, vf, pg + vf):
                pol.optimizer.zero_grad()
                loss.backward(retain_graph=True)
                norms.append(float(th.sqrt(sum((p.grad**2).sum() for p in pol.parameters() if p.grad is not None))))
            pol.optimizer.zero_grad()
            rows.append((m.num_timesteps, *norms, float(buf.returns.std())))

    model = PPO("MlpPolicy", env, seed=seed, device="cpu", verbose=0)
    model.learn(steps, callback=[sb3.TOPSCallback(), Split()] if lam else Split())
    return rows, float(model.max_grad_norm)


def split_lines(env_id: str, lam: float, rows: list, max_grad_norm: float) -> list[str]:
    """``gradient_split``'s rows as text, with SB3's clip factor and the policy gradient after it."""
    lines = []
    for t, p, v, total, rs in rows:
        factor = min(1.0, max_grad_norm / total)  # SB3 scales the joint gradient by this
        lines.append(f"{env_id} lam={lam:g} step={t} policy_grad={p:.3g} value_grad={v:.3g} joint={total:.3g} "
                     f"clip_factor={factor:.3g} policy_grad_after_clip={factor * p:.3g} returns_std={rs:.3g}")
    return lines
