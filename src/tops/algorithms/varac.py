"""VARAC: variance-constrained actor-critic on the return (Algorithm 4; Zhong et al.)."""

from __future__ import annotations

from .tops import TOPS


class VARAC(TOPS):
    """Mean-variance of the return ``E[G] - lambda Var(G)`` with two critics (Algorithm 4).

    Critics ``Q`` (first moment of ``G``) and ``M`` (second moment) learnt by TD on the batch's
    transitions; ``y`` estimates ``E[G]`` as ``E_pi Q(s0, .)`` over the episode starts in the batch;
    the actor (NPG or PPO, as for TOPS) follows the advantage of ``(1 + 2 lambda y) Q - lambda M``.

    It needs whole trajectories: ``G`` is a property of an episode from its start state, so its
    streams must not be cut into segments shorter than an episode (``segment_length`` is refused)
    and episodes must start from the env's initial distribution.
    """

    def update(self, batch) -> dict[str, float]:
        critic_loss = self.critic.update(batch, batch.rewards, self.policy, self.gen)
        y = self.critic.start_value(batch, self.policy, self.gen)
        if y is not None:
            self.y = y
        signal = self.critic.signal(batch, self.y, self.cfg.lam, self.policy, self.gen)
        stats = self.actor.update(self.policy, batch, signal)
        return {"y": self.y, "critic_loss": critic_loss, **stats}
