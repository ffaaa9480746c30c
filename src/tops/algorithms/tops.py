"""TOPS, Algorithm 1: one critic update and one actor step per batch of transitions."""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch

from ..objective import augmented_reward, estimate_y, estimate_y_discounted
from ..train_stats import CriticActorStats, UpdateStats

if TYPE_CHECKING:
    from ..models.protocols import Actor, Critic, Policy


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
    """

    def __init__(self, policy: Policy, critic: Critic, actor: Actor, cfg, generator: torch.Generator):
        self.policy, self.critic, self.actor = policy, critic, actor
        self.cfg, self.gen = cfg, generator
        self.y = 0.0

    def estimate_y(self, batch) -> float:
        """The batch's ``y``: its mean reward (Eq. 10), or the discounted estimate for
        ``y_estimate="discounted"``."""
        if self.cfg.y_estimate == "discounted":
            return estimate_y_discounted(batch.rewards, batch.clock, batch.terminated, self.cfg.gamma)
        return estimate_y(batch.rewards)  # Eq. 10

    def update(self, batch) -> UpdateStats:
        """Algorithm 1 on one batch: ``y`` from it (Eq. 10), then ``step`` at that ``y``."""
        self.y = self.estimate_y(batch)
        return self.step(batch, self.y)

    def step(self, batch, y: float) -> CriticActorStats:
        """One critic update and one actor step on the augmented MDP of ``y``."""
        r_aug = augmented_reward(batch.rewards, y, self.cfg.lam)  # Eq. 9
        critic_loss = self.critic.update(batch, r_aug, self.policy, self.gen)  # Eq. 13
        signal = self.critic.signal(batch, y, self.cfg.lam, self.policy, self.gen)
        stats = self.actor.update(self.policy, batch, signal)  # Eq. 11 / Eq. 12
        return CriticActorStats(y=y, critic_loss=critic_loss, actor=stats)

    def state_dict(self) -> dict:
        """The dual variable ``y``, as checkpoints keep it."""
        return {"y": self.y}

    def load_state_dict(self, d: dict) -> None:
        """Restore ``y`` from a ``state_dict``."""
        self.y = float(d["y"])
