"""TOPS, Algorithm 1: one critic update and one actor step per batch of transitions."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import torch

from ..conditioning import group_estimates
from ..objective import augmented_reward, estimate_y, estimate_y_discounted
from ..train_stats import CriticActorStats, UpdateStats

if TYPE_CHECKING:
    from .protocols import Actor, Critic, Policy


class Algorithm:
    """What every registered algorithm class offers the agent besides ``update``."""

    @classmethod
    def configure(cls, cfg):
        """Fill and check the settings this algorithm alone interprets (returns the Config)."""
        return cfg

    @classmethod
    def needs_trajectories(cls, cfg) -> bool:
        """Whether the algorithm needs whole episodes (``segment_length`` must not cut them)."""
        return False


class TOPS(Algorithm):
    """Transition-based vOlatility-controlled Policy Search (Algorithm 1).

    Objective: ``J_lambda(pi) = E[R] - lambda Var(R)`` of the per-step reward ``R`` under the
    occupancy ``sigma_pi``, in its Fenchel form (Eq. 8). Per batch of transitions (any mix of
    segments or restarts): ``y = mean(r)`` (Eq. 10), augmented reward ``r~`` (Eq. 9), one critic
    update of ``Q~`` by TD (Eq. 13) and one NPG (Eq. 11) or PPO (Eq. 12) actor step.

    With ``lam_range`` (``tops.conditioning``) the batch holds several ``lam``, each transition's
    in ``batch.lam``: ``y`` is Eq. 10 per ``lam`` and ``r~`` Eq. 9 at each transition's own ``lam``
    and ``y``; critic and policy read ``lam`` in their input, so the same steps serve every ``lam``.
    """

    def __init__(self, policy: Policy, critic: Critic, actor: Actor, cfg, generator: torch.Generator):
        self.policy, self.critic, self.actor = policy, critic, actor
        self.cfg, self.gen = cfg, generator
        self.y = 0.0

    def estimate_y(self, batch, mask=None) -> float:
        """The batch's ``y`` (of the transitions of ``mask`` only, where given): its mean reward
        (Eq. 10), or the discounted estimate for ``y_estimate="discounted"``."""
        part = (lambda x: x) if mask is None else (lambda x: x.numpy()[mask])  # noqa: E731
        if self.cfg.y_estimate == "discounted":
            return estimate_y_discounted(part(batch.rewards), part(batch.clock), part(batch.terminated), self.cfg.gamma)
        return estimate_y(part(batch.rewards))  # Eq. 10

    def update(self, batch) -> UpdateStats:
        """Algorithm 1 on one batch: ``y`` from it (Eq. 10), then ``step`` at that ``y``; with
        several ``lam`` in the batch, one ``y`` per ``lam``."""
        if batch.lam is None:
            self.y = self.estimate_y(batch)
            return self.step(batch, self.y)
        lam = batch.lam.numpy()
        y = group_estimates(lam, lambda mask: self.estimate_y(batch, mask))  # Eq. 10 per lam
        self.y = float(np.mean(np.unique(y)))  # the statistics' y: the mean over the batch's lam
        return self.step(batch, y, lam)

    def step(self, batch, y, lam=None) -> CriticActorStats:
        """One critic update and one actor step on the augmented MDP of ``y`` and ``lam`` (numbers,
        or one per transition; ``lam`` defaults to the config's)."""
        if lam is None:
            lam = self.cfg.lam
        else:  # one per transition, in the rewards' precision as a single lam and y would be
            lam, y = (torch.as_tensor(x, dtype=batch.rewards.dtype) for x in (lam, y))
        r_aug = augmented_reward(batch.rewards, y, lam)  # Eq. 9
        critic_loss = self.critic.update(batch, r_aug, self.policy, self.gen)  # Eq. 13
        signal = self.critic.signal(batch, y, lam, self.policy, self.gen)
        stats = self.actor.update(self.policy, batch, signal)  # Eq. 11 / Eq. 12
        return CriticActorStats(y=self.y, critic_loss=critic_loss, actor=stats)

    def state_dict(self) -> dict:
        """The dual variable ``y``, as checkpoints keep it."""
        return {"y": self.y}

    def load_state_dict(self, d: dict) -> None:
        """Restore ``y`` from a ``state_dict``."""
        self.y = float(d["y"])
