"""Critics of the augmented MDP.

Values are ``(1 - gamma)``-normalised as in the paper (Sec. 2), so they live on the scale of one
reward whatever ``gamma`` is. Two variants:

* ``QCritic`` (the paper's, the default): ``Q~(s, a)`` by semi-gradient TD on single transitions
  (Eq. 13); the actor's signal is the advantage ``Q(s, a) - E_{a'~pi} Q(s, a')``, an exact sum over
  actions for Discrete actions and a sample average for Box actions.
* ``VCritic`` (the released code's): ``V~(s)`` fit to GAE(lambda) returns of ``r~`` along rollout
  segments; the signal is the GAE advantage of the taken action.

Both bootstrap through truncations (``next_obs`` is the true successor) and never through a
termination.
"""

from __future__ import annotations

import torch
from torch import nn

from .batch import Batch
from .nets import build_net


def minibatches(n: int, size: int, epochs: int, generator: torch.Generator):
    """Index tensors of shuffled minibatches, ``epochs`` passes over ``n`` items."""
    size = min(size, n)
    for _ in range(epochs):
        perm = torch.randperm(n, generator=generator)
        for i in range(0, n - size + 1, size):
            yield perm[i : i + size]


class QCritic(nn.Module):
    """``Q~_omega(s, a)`` on the same network family as the actor (Sec. 3.2, omega update)."""

    kind = "q"

    def __init__(self, obs_dim, action_spec, net_kwargs, cfg, generator: torch.Generator):
        super().__init__()
        self.discrete = action_spec.discrete
        self.n_actions = action_spec.dim
        self.obs_dim = obs_dim
        self.net = build_net(in_dim=obs_dim + action_spec.dim, out_dim=1, generator=generator, **net_kwargs)
        self.register_buffer("eye", torch.eye(action_spec.dim) if self.discrete else torch.zeros(0))
        self.cfg = cfg
        self.opt = torch.optim.Adam(self.net.parameters(), lr=cfg.critic_lr)

    def _act_input(self, actions: torch.Tensor) -> torch.Tensor:
        return self.eye[actions.long()] if self.discrete else actions

    def q(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat([obs, self._act_input(actions)], -1)).squeeze(-1)

    def q_all(self, obs: torch.Tensor) -> torch.Tensor:
        """``Q(s, a)`` for every discrete action, ``(B, A)``."""
        b = obs.shape[0]
        x = torch.cat(
            [obs.unsqueeze(1).expand(b, self.n_actions, self.obs_dim), self.eye.expand(b, -1, -1)], -1
        )
        return self.net(x).squeeze(-1)

    def state_value(self, obs: torch.Tensor, policy, generator, samples: int) -> torch.Tensor:
        """``E_{a~pi(s)} Q(s, a)``: exact for Discrete, ``samples`` draws for Box."""
        if self.discrete:
            return (policy.probs(obs) * self.q_all(obs)).sum(-1)
        vals = [self.q(obs, policy.sample(obs, generator)) for _ in range(samples)]
        return torch.stack(vals).mean(0)

    def update(self, batch: Batch, r_aug: torch.Tensor, policy, generator) -> float:
        """Semi-gradient TD (Eq. 13): target ``(1-gamma) r~ + gamma Q(s', a')``, re-evaluated with
        the current weights at every minibatch."""
        cfg, gamma = self.cfg, self.cfg.gamma
        # a' is drawn once per batch (the policy is fixed during the critic update).
        if cfg.td_target == "sample":
            with torch.no_grad():
                next_a = policy.sample(batch.next_obs, generator)
            next_probs = None
        else:
            next_a = None
            with torch.no_grad():
                next_probs = policy.probs(batch.next_obs) if self.discrete else None
                next_a_samples = (
                    None
                    if self.discrete
                    else [policy.sample(batch.next_obs, generator) for _ in range(cfg.critic_action_samples)]
                )
        alive = 1.0 - batch.terminated
        losses = []
        for idx in minibatches(len(batch), cfg.critic_minibatch, cfg.critic_epochs, generator):
            nobs = batch.next_obs[idx]
            with torch.no_grad():
                if next_a is not None:
                    v_next = self.q(nobs, next_a[idx])
                elif self.discrete:
                    v_next = (next_probs[idx] * self.q_all(nobs)).sum(-1)
                else:
                    v_next = torch.stack([self.q(nobs, a[idx]) for a in next_a_samples]).mean(0)
                target = (1.0 - gamma) * r_aug[idx] + gamma * alive[idx] * v_next
            loss = 0.5 * (self.q(batch.obs[idx], batch.actions[idx]) - target).pow(2).mean()
            self.opt.zero_grad(set_to_none=True)
            loss.backward()
            self.opt.step()
            self.net.project()
            losses.append(loss.detach())
        return float(torch.stack(losses).mean()) if losses else float("nan")

    def signal(self, batch: Batch, r_aug: torch.Tensor, policy, generator) -> torch.Tensor:
        """Advantage for the actor: ``(T, A)`` for Discrete actions (every action), ``(T,)`` else."""
        with torch.no_grad():
            if self.discrete:
                q = self.q_all(batch.obs)
                return q - (policy.probs(batch.obs) * q).sum(-1, keepdim=True)
            v = self.state_value(batch.obs, policy, generator, self.cfg.critic_action_samples)
            return self.q(batch.obs, batch.actions) - v


class VCritic(nn.Module):
    """``V~(s)`` fit to GAE(lambda) returns of the augmented reward (the released code's critic)."""

    kind = "v"

    def __init__(self, obs_dim, action_spec, net_kwargs, cfg, generator: torch.Generator):
        super().__init__()
        self.net = build_net(in_dim=obs_dim, out_dim=1, generator=generator, **net_kwargs)
        self.cfg = cfg
        self.opt = torch.optim.Adam(self.net.parameters(), lr=cfg.critic_lr)
        self._adv: torch.Tensor | None = None

    def v(self, obs: torch.Tensor) -> torch.Tensor:
        return self.net(obs).squeeze(-1)

    def gae(self, batch: Batch, r_aug: torch.Tensor) -> torch.Tensor:
        """GAE along each env's sequence; restarts at every cut, bootstraps from ``next_obs``."""
        gamma, lam = self.cfg.gamma, self.cfg.gae_lambda
        with torch.no_grad():
            v, v_next = self.v(batch.obs), self.v(batch.next_obs)
        delta = (1.0 - gamma) * r_aug + gamma * (1.0 - batch.terminated) * v_next - v
        n, e = batch.n_steps, batch.n_envs
        delta, cont = delta.view(n, e), (1.0 - batch.ends).view(n, e)
        adv = torch.zeros_like(delta)
        running = torch.zeros(e)
        for t in range(n - 1, -1, -1):
            running = delta[t] + gamma * lam * cont[t] * running
            adv[t] = running
        return adv.reshape(-1)

    def update(self, batch: Batch, r_aug: torch.Tensor, policy, generator) -> float:
        adv = self.gae(batch, r_aug)
        with torch.no_grad():
            returns = adv + self.v(batch.obs)
        self._adv = adv
        losses = []
        for idx in minibatches(len(batch), self.cfg.critic_minibatch, self.cfg.critic_epochs, generator):
            loss = 0.5 * (self.v(batch.obs[idx]) - returns[idx]).pow(2).mean()
            self.opt.zero_grad(set_to_none=True)
            loss.backward()
            nn.utils.clip_grad_norm_(self.net.parameters(), self.cfg.max_grad_norm)
            self.opt.step()
            self.net.project()
            losses.append(loss.detach())
        return float(torch.stack(losses).mean()) if losses else float("nan")

    def signal(self, batch: Batch, r_aug: torch.Tensor, policy, generator) -> torch.Tensor:
        """GAE advantages of the taken actions, computed before this batch's critic fit."""
        if self._adv is None:
            self._adv = self.gae(batch, r_aug)
        adv, self._adv = self._adv, None
        return adv


CRITICS = {"q": QCritic, "v": VCritic}
