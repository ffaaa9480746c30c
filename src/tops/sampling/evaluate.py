"""Evaluation: whole episodes on separate envs, frozen observation statistics, raw rewards."""

from __future__ import annotations


import numpy as np
import torch

from ..envs.spaces import decode_actions, encode_obs
from ..envs.vector import join
from .normalize import Stacked
from .checks import OBS_RULE, REWARD_RULE, RunFailure, bad_obs, bad_reward, obs_ok, rewards_ok

MAX_EPISODE_STEPS = 100_000  # an evaluation episode is refused beyond this many steps
NOISE_BLOCK = 256  # evaluation draws the noise of this many steps at a time


def run_episodes(
    envs,
    policy,
    normalizer,
    obs_spec,
    act_spec,
    episodes: int,
    deterministic: bool,
    generator: torch.Generator,
    seed: int | None = None,
    max_steps: int | None = None,
    features: np.ndarray | None = None,
) -> tuple[list[np.ndarray], list[bool]]:
    """Play ``episodes`` complete episodes on a ``tops.envs.vector.VectorEnv``, one policy call per
    step for all envs (``run_episodes_many`` of one run)."""
    return run_episodes_many([envs], [policy], [normalizer], obs_spec, act_spec, episodes, deterministic,
                             [generator], [seed], max_steps, None if features is None else [features])[0]


def run_episodes_many(
    envs: list,
    policies: list,
    normalizers: list,
    obs_spec,
    act_spec,
    episodes: int,
    deterministic: bool,
    generators: list[torch.Generator],
    seeds: list[int | None],
    max_steps: int | None = None,
    features: list[np.ndarray] | None = None,
) -> list[tuple[list[np.ndarray], list[bool]]]:
    """``episodes`` complete episodes of each run, the runs stepped in lockstep (one policy call
    and one env call per step for all); run ``k`` plays ``policies[k]`` on ``envs[k]`` (reset with
    ``seeds[k]``) at noise from ``generators[k]``, so its episodes are those it plays alone.

    Each env is given a fixed quota of episodes before any is played, so short episodes are not
    over-represented (the bias of "stop after the first N episodes to finish"); an env that has
    met its quota stops stepping. Returns, per run, the raw per-step rewards of each episode and
    whether it ended by termination. An episode longer than ``max_steps`` is refused (an env with
    no time limit would keep evaluation going for ever). ``features``: per run, the inputs that
    follow the observation in every state its policy reads (a conditioned agent's encoded ``lam``,
    ``tops.conditioning``).
    """
    max_steps = MAX_EPISODE_STEPS if max_steps is None else max_steps
    kk, n = len(envs), envs[0].num_envs
    if any(v.num_envs != n for v in envs):
        raise ValueError("runs evaluated in lockstep need the same number of eval envs")
    quota = np.full(n, episodes // n)
    quota[: episodes % n] += 1
    quota = np.tile(quota, kk)
    raw = np.concatenate([v.reset(seed=s) for v, s in zip(envs, seeds)])
    joined = join(envs)
    norm = Stacked(normalizers)
    act = type(policies[0]).stacked_actor(policies, deterministic)
    extra = None if features is None else np.broadcast_to(np.stack(features)[:, None, :], (kk, n, len(features[0])))
    noise, step = None, 0
    active = quota > 0
    rewards = np.zeros((kk * n, 1024))
    length = np.zeros(kk * n, np.int64)
    out: list[tuple[list[np.ndarray], list[bool]]] = [([], []) for _ in range(kk)]
    done_count = np.zeros(kk * n, np.int64)
    while active.any():
        if not deterministic and step % NOISE_BLOCK == 0:
            # a run draws only while it plays: its generator advances as it would alone
            playing = active.reshape(kk, n).any(1)
            fresh = [p.draw_noise(NOISE_BLOCK, n, g) if on else None
                     for p, g, on in zip(policies, generators, playing)]
            if noise is None:
                like = next(f for f in fresh if f is not None)
                noise = np.zeros((NOISE_BLOCK, kk, *like.shape[1:]), like.dtype)
            for k, f in enumerate(fresh):
                if f is not None:
                    noise[:, k] = f
        x = encode_obs(raw, obs_spec)
        if not obs_ok(x):
            j = bad_obs(x)
            raise RunFailure(f"eval env {_name(j, n, kk)} returned a non-finite observation {raw[j].tolist()!r} after "
                             f"{length[j]} steps of an evaluation episode; {OBS_RULE}", j // n)
        if length.max() >= max_steps:
            raise RunFailure(f"eval env {_name(int(length.argmax()), n, kk)} has not ended an evaluation episode in "
                             f"{max_steps} steps; evaluation needs episodes that end: give the env a time limit "
                             f"(env_kwargs max_episode_steps, or gymnasium.wrappers.TimeLimit)", int(length.argmax()) // n)
        inputs = norm(x.reshape(kk, n, -1))
        if extra is not None:
            inputs = np.concatenate([inputs, extra], -1)
        a = act(inputs, None if noise is None else noise[step % NOISE_BLOCK])
        step += 1
        raw, r, term, trunc, _ = joined.step(decode_actions(a.reshape(kk * n, *a.shape[2:]), act_spec), active)
        if not rewards_ok(r):  # the check training makes; an idle env's reward was checked when it stepped
            j, what = bad_reward(r)
            raise RunFailure(f"eval env {_name(j, n, kk)} returned {what} at step {length[j] + 1} of an evaluation "
                             f"episode; {REWARD_RULE}", j // n)
        if length.max() >= rewards.shape[1]:
            rewards = np.concatenate([rewards, np.zeros_like(rewards)], 1)
        rewards[active, length[active]] = r[active]
        length[active] += 1
        for j in np.flatnonzero(active & (term | trunc)):
            out[j // n][0].append(rewards[j, : length[j]].copy())
            out[j // n][1].append(bool(term[j]))
            length[j] = 0
            done_count[j] += 1
            active[j] = done_count[j] < quota[j]
    return out


def _name(j: int, n: int, runs: int) -> str:
    return str(j) if runs == 1 else f"{j % n} of run {j // n}"
