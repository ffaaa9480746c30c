"""One batch of transitions, as the sampler hands it to an algorithm."""

from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass
class Batch:
    """``T = n_steps * n_envs`` transitions, flattened time-major (index ``t * n_envs + e``).

    ``obs`` and ``next_obs`` are encoded (and normalised) network inputs. ``next_obs`` is always
    the true successor state, also at a truncation (Gymnasium's ``final_obs``), so critics bootstrap
    through time limits. ``terminated`` marks true terminations (no bootstrap); ``ends`` marks every
    place the sequence is cut (termination, truncation, or a segment boundary), which only matters
    to estimators that run along the sequence (GAE, Monte-Carlo returns). ``starts`` marks
    transitions whose ``obs`` is the first state of an episode (after any reset, cuts included).
    """

    obs: torch.Tensor
    actions: torch.Tensor
    rewards: torch.Tensor
    next_obs: torch.Tensor
    terminated: torch.Tensor
    ends: torch.Tensor
    n_envs: int
    starts: torch.Tensor | None = None
    clock: torch.Tensor | None = None
    """Time step ``t`` of each transition since its episode's start (carried across batches)."""
    past_return: torch.Tensor | None = None
    """``sum_{k<t} gamma^k r_k``: the discounted reward of the episode before each transition."""
    lam: torch.Tensor | None = None
    """The ``lam`` each transition was collected under, for an agent conditioned on it
    (``tops.conditioning``; its encoding is the last input of ``obs`` and ``next_obs``); None else."""

    def __len__(self) -> int:
        return self.rewards.shape[0]

    @property
    def n_steps(self) -> int:
        return len(self) // self.n_envs


def minibatches(n: int, size: int, epochs: int, generator: torch.Generator):
    """Index tensors of shuffled minibatches, ``epochs`` passes over ``n`` items."""
    size = min(size, n)
    for _ in range(epochs):
        perm = torch.randperm(n, generator=generator)
        for i in range(0, n - size + 1, size):
            yield perm[i : i + size]
