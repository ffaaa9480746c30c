"""Evaluation: whole episodes on separate envs, frozen observation statistics, raw rewards."""

from __future__ import annotations

import numpy as np
import torch

from .spaces import decode_actions, encode_obs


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
) -> tuple[list[np.ndarray], list[bool]]:
    """Play ``episodes`` complete episodes on a vector env (SAME_STEP autoreset).

    Each env is given a fixed quota of episodes before any is played, so short episodes are not
    over-represented (the bias of "stop after the first N episodes to finish"). Returns the raw
    per-step rewards of each episode and whether it ended by termination.
    """
    n = envs.num_envs
    quota = np.full(n, episodes // n)
    quota[: episodes % n] += 1
    raw, _ = envs.reset(seed=seed)
    rewards: list[list[float]] = [[] for _ in range(n)]
    out_rewards: list[np.ndarray] = []
    out_term: list[bool] = []
    done_count = np.zeros(n, np.int64)
    while (done_count < quota).any():
        x = torch.from_numpy(normalizer(encode_obs(raw, obs_spec)))
        with torch.no_grad():
            a = policy.mode(x) if deterministic else policy.sample(x, generator)
        raw, r, term, trunc, _ = envs.step(decode_actions(a.numpy(), act_spec))
        for i in range(n):
            if done_count[i] >= quota[i]:
                continue
            rewards[i].append(float(r[i]))
            if term[i] or trunc[i]:
                out_rewards.append(np.asarray(rewards[i]))
                out_term.append(bool(term[i]))
                rewards[i] = []
                done_count[i] += 1
    return out_rewards, out_term
