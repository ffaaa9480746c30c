"""VARAC: variance-constrained actor-critic (Algorithm 4; Zhong et al.)."""

from __future__ import annotations

from ..train_stats import CriticActorStats, UpdateStats
from .tops import TOPS


class VARAC(TOPS):
    """Two critics and one actor step per batch (Algorithm 4), in one of two forms
    (``varac_critics``):

    * "reward" (the default, Algorithm 4 as the TOPS paper writes it): critics ``Q`` of the reward
      and ``W`` of the squared reward, both by Eq. 13 on transitions (``critic="q"``, the default)
      or both ``V`` critics fit to GAE returns (``critic="v"``); ``y`` is the batch's mean
      reward (line 5) and the actor follows the advantage of ``(1 + 2 lambda y) Q - lambda W``.
      Objective: ``J_lambda``, like TOPS; since ``r~ = (1 + 2 lambda y) r - lambda r^2``, it is TOPS
      with the critic of ``r~`` split into the critics of ``r`` and ``r^2``. Learns from
      transitions.
    * "return": the mean-variance of the return ``E[G] - lambda Var(G)``: critics
      ``Q = E[G | s, a]`` and ``S = Var[G | s, a]`` by TD, ``y = E[G]`` as ``E_pi Q(s0, .)`` over the
      batch's episode starts, signal ``(1 + 2 lambda y) Q - lambda M`` with ``M = S + Q^2 = E[G^2 | s, a]``
      (exact only at ``t = 0``: see ``ReturnMomentCritic.signal``). It needs whole trajectories: ``G`` is a property of an episode
      from its start, so ``segment_length`` must not cut episodes.
    """

    @classmethod
    def configure(cls, cfg):
        if cfg.varac_critics == "return" and cfg.critic != "q":
            raise ValueError("varac_critics='return' learns Var[G | s, a] by its own TD recursion, which needs "
                             f"Q critics: critic={cfg.critic!r} is accepted with varac_critics='reward' only")
        if cfg.varac_critics == "return" and cfg.y_estimate != "batch":
            raise ValueError("y_estimate applies to varac_critics='reward'; the return form's y is E[G] "
                             "from the episode starts")
        if cfg.varac_critics == "return" and cfg.td_target == "lambda":
            raise ValueError("td_target='lambda' applies to varac_critics='reward'; the return form's "
                             "second-moment critic has only its one-step target: use 'expected' or 'sample'")
        return cfg

    @classmethod
    def needs_trajectories(cls, cfg) -> bool:
        return cfg.varac_critics == "return"

    def update(self, batch) -> UpdateStats:
        """Algorithm 4 on one batch: both critics fit to the raw reward, ``y`` (the batch's mean reward
        or ``E[G]`` from the episode starts), then one actor step on the critics' combined signal."""
        if self.cfg.varac_critics == "reward":
            self.y = self.estimate_y(batch)  # Alg. 4, line 5
        critic_loss = self.critic.update(batch, batch.rewards, self.policy, self.gen)
        if self.cfg.varac_critics == "return":
            y = self.critic.start_value(batch, self.policy, self.gen)
            if y is not None:
                self.y = y
        signal = self.critic.signal(batch, self.y, self.cfg.lam, self.policy, self.gen)
        stats = self.actor.update(self.policy, batch, signal)
        return CriticActorStats(y=self.y, critic_loss=critic_loss, actor=stats)
