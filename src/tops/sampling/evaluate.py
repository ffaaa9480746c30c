"""Evaluation: whole episodes on separate envs, frozen observation statistics, raw rewards."""

from __future__ import annotations

import math

import numpy as np
import torch

from ..envs.spaces import decode_actions, encode_obs

MAX_EPISODE_STEPS = 100_000  # an evaluation episode is refused beyond this many steps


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
) -> tuple[list[np.ndarray], list[bool]]:
    """Play ``episodes`` complete episodes on a ``tops.envs.vector.VectorEnv``, one policy call per
    step for all envs.

    Each env is given a fixed quota of episodes before any is played, so short episodes are not
    over-represented (the bias of "stop after the first N episodes to finish"); an env that has
    met its quota stops stepping. Returns the raw per-step rewards of each episode and whether it
    ended by termination. An episode longer than ``max_steps`` is refused (an env with no time
    limit would keep evaluation going for ever).
    """
    max_steps = MAX_EPISODE_STEPS if max_steps is None else max_steps
    n = envs.num_envs
    quota = np.full(n, episodes // n)
    quota[: episodes % n] += 1
    raw = envs.reset(seed=seed)
    act = policy.numpy_actor(deterministic)
    noise, step = None, 0
    active = quota > 0
    rewards = np.zeros((n, 1024))
    length = np.zeros(n, np.int64)
    out_rewards: list[np.ndarray] = []
    out_term: list[bool] = []
    done_count = np.zeros(n, np.int64)
    while active.any():
        if not deterministic and step % 256 == 0:  # draw the noise of 256 steps at a time
            noise = policy.draw_noise(256, n, generator)
        x = encode_obs(raw, obs_spec)
        if not math.isfinite(float(x.sum())):  # one sum per step; the rows only if it fails
            i = int(np.flatnonzero(~np.isfinite(x).all(1))[0])
            raise ValueError(f"eval env {i} returned a non-finite observation {raw[i].tolist()!r} after "
                             f"{length[i]} steps of an evaluation episode; observations must be finite numbers")
        if length.max() >= max_steps:
            raise ValueError(f"eval env {int(length.argmax())} has not ended an evaluation episode in {max_steps} "
                             f"steps; evaluation needs episodes that end: give the env a time limit "
                             f"(env_kwargs max_episode_steps, or gymnasium.wrappers.TimeLimit)")
        a = act(normalizer(x), None if noise is None else noise[step % 256])
        step += 1
        raw, r, term, trunc, _ = envs.step(decode_actions(a, act_spec), active)
        if length.max() >= rewards.shape[1]:
            rewards = np.concatenate([rewards, np.zeros_like(rewards)], 1)
        rewards[active, length[active]] = r[active]
        length[active] += 1
        for i in np.flatnonzero(active & (term | trunc)):
            out_rewards.append(rewards[i, : length[i]].copy())
            out_term.append(bool(term[i]))
            length[i] = 0
            done_count[i] += 1
            active[i] = done_count[i] < quota[i]
    return out_rewards, out_term
