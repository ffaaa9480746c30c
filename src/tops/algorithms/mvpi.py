"""MVPI (Zhang et al. 2021), Algorithm 3: for each batch's fixed y, policy iteration to convergence."""

from __future__ import annotations

from ..objective import augmented_reward
from .tops import TOPS


class MVPI(TOPS):
    """Mean-Variance Policy Iteration, on-policy, with the same pieces as TOPS (Algorithm 3).

    Objective: the same ``J_lambda`` as TOPS. It differs from TOPS only in the inner loop: with
    ``y`` fixed from the batch (Eq. 10) it repeats the critic update (Eq. 13) and the actor step
    (Eq. 11 / 12) on that batch until the critic's estimate of the augmented objective ``J^y``
    improves by less than ``mvpi_tol`` (the gain of the last policy step, scored by the refitted
    critic) or ``mvpi_inner_iters`` rounds have run. No environment
    steps are taken in the inner loop, and none are counted there.
    """

    def update(self, batch) -> dict[str, float]:
        cfg = self.cfg
        self.y = self.estimate_y(batch)  # Eq. 10, fixed for the whole inner loop
        r_aug = augmented_reward(batch.rewards, self.y, cfg.lam)  # Eq. 9
        before = None
        gain = float("nan")
        for inner in range(1, cfg.mvpi_inner_iters + 1):
            critic_loss = self.critic.update(batch, r_aug, self.policy, self.gen)  # Eq. 13
            if before is not None:
                gain = self.critic.improvement(batch, self.policy, before, self.gen)
                if cfg.mvpi_tol is not None and gain < cfg.mvpi_tol:
                    break  # J^y stopped improving: the inner maximisation has converged
            before = self.critic.action_snapshot(batch.obs, self.policy, self.gen)
            signal = self.critic.signal(batch, r_aug, self.policy, self.gen)
            stats = self.actor.update(self.policy, batch, signal)  # Eq. 11 / Eq. 12
        return {"y": self.y, "critic_loss": critic_loss, "inner_iterations": inner, "last_gain": gain, **stats}
