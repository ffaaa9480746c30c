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

import numpy as np
import torch
from torch import nn

from . import fast
from .batch import Batch
from .nets import build_net, joint_inputs_np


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
        self.fast = fast.trainer(self.net, cfg.critic_lr)  # the TD fit as a NumPy kernel
        self.opt = self.fast.opt if self.fast else torch.optim.Adam(self.net.parameters(), lr=cfg.critic_lr)

    def arrays(self, *tensors: torch.Tensor):
        """The tensors as the TD fit's target functions take them: NumPy views with the kernel."""
        return tuple(t.numpy() for t in tensors) if self.fast is not None else tensors

    def _np_inputs(self, obs: np.ndarray, actions: np.ndarray) -> np.ndarray:
        act = self.eye.numpy()[actions] if self.discrete else actions
        return np.concatenate([obs, act], -1)

    def _np_q(self, obs: np.ndarray, actions: np.ndarray) -> np.ndarray:
        return self.fast.net.forward(self._np_inputs(obs, actions))[0][:, 0]

    def _np_q_all(self, obs: np.ndarray) -> np.ndarray:
        b, a = obs.shape[0], self.n_actions
        x = joint_inputs_np(obs, self.eye.numpy()).reshape(b * a, -1)
        return self.fast.net.forward(x)[0].reshape(b, a)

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

    def next_actions(self, batch: Batch, policy, generator):
        """What the bootstrap needs at ``s'``, drawn once per update (the policy is fixed during
        it): ``a' ~ pi(s')`` (Alg. 1 line 7) or, for ``td_target="expected"``, ``pi(.|s')`` for
        Discrete actions / ``critic_action_samples`` draws for Box actions."""
        return self.action_snapshot(batch.next_obs, policy, generator, self.cfg.td_target == "sample")

    def action_snapshot(self, obs: torch.Tensor, policy, generator, single_sample: bool = False):
        """The policy's action distribution at ``obs``, frozen: probabilities or action draws."""
        with torch.no_grad():
            if single_sample:
                return "sample", policy.sample(obs, generator)
            if self.discrete:
                return "probs", policy.probs(obs)
            return "draws", [policy.sample(obs, generator) for _ in range(self.cfg.critic_action_samples)]

    def improvement(self, batch: Batch, policy, before, generator) -> float:
        """``mean_s E_pi Q(s, .) - E_before Q(s, .)`` under the current critic: the estimated gain
        of the last policy step (performance-difference form, so the critic's bias cancels)."""
        idx = torch.arange(len(batch))
        now = self.action_snapshot(batch.obs, policy, generator)
        return float((self.next_value(now, batch.obs, idx) - self.next_value(before, batch.obs, idx)).mean())

    def next_value(self, nxt, next_obs: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
        """``Q(s', a')`` or ``E_{a'~pi} Q(s', a')`` on the rows ``idx``, no gradient (NumPy in,
        NumPy out: the kernel's path)."""
        kind, data = nxt
        if isinstance(next_obs, np.ndarray):
            if kind == "sample":
                return self._np_q(next_obs, data.numpy()[idx])
            if kind == "probs":
                return (data.numpy()[idx] * self._np_q_all(next_obs)).sum(-1)
            qs = self.fast.net.forward_concat(next_obs, [a.numpy()[idx] for a in data])
            return np.mean(qs, 0)[:, 0]
        with torch.no_grad():
            if kind == "sample":
                return self.q(next_obs, data[idx])
            if kind == "probs":
                return (data[idx] * self.q_all(next_obs)).sum(-1)
            return torch.stack([self.q(next_obs, a[idx]) for a in data]).mean(0)

    def td_fit(self, batch: Batch, target_fn, generator: torch.Generator) -> float:
        """Semi-gradient TD: regress ``Q(s, a)`` on ``target_fn(idx)``, re-evaluated with the
        current weights at every minibatch."""
        if self.fast is not None:
            return self._td_fit_numpy(batch, target_fn, generator)
        losses = []
        for idx in minibatches(len(batch), self.cfg.critic_minibatch, self.cfg.critic_epochs, generator):
            target = target_fn(idx)
            loss = 0.5 * (self.q(batch.obs[idx], batch.actions[idx]) - target).pow(2).mean()
            self.opt.zero_grad(set_to_none=True)
            loss.backward()
            self.opt.step()
            self.net.project()
            losses.append(loss.detach())
        return float(torch.stack(losses).mean()) if losses else float("nan")

    def _td_fit_numpy(self, batch: Batch, target_fn, generator) -> float:
        x = self._np_inputs(batch.obs.numpy(), batch.actions.numpy())
        losses = []
        for idx in minibatches(len(batch), self.cfg.critic_minibatch, self.cfg.critic_epochs, generator):
            idx = idx.numpy()
            losses.append(self.fast.regress(x[idx], target_fn(idx)))
        return float(np.mean(losses)) if losses else float("nan")

    def update(self, batch: Batch, r_aug: torch.Tensor, policy, generator) -> float:
        """Eq. 13: target ``(1-gamma) r~ + gamma Q(s', a')``, no bootstrap after a termination."""
        gamma, nxt = self.cfg.gamma, self.next_actions(batch, policy, generator)
        r_aug, alive, next_obs = self.arrays(r_aug, 1.0 - batch.terminated, batch.next_obs)

        def target(idx):
            v_next = self.next_value(nxt, next_obs[idx], idx)
            return (1.0 - gamma) * r_aug[idx] + gamma * alive[idx] * v_next

        return self.td_fit(batch, target, generator)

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
        self.fast = fast.trainer(self.net, cfg.critic_lr)  # same loss, clipping and Adam, in NumPy
        self.opt = self.fast.opt if self.fast else torch.optim.Adam(self.net.parameters(), lr=cfg.critic_lr)
        self._adv: torch.Tensor | None = None

    def v(self, obs: torch.Tensor) -> torch.Tensor:
        return self.net(obs).squeeze(-1)

    def action_snapshot(self, obs: torch.Tensor, policy, generator, single_sample: bool = False):
        with torch.no_grad():
            return float(self.v(obs).mean())

    def improvement(self, batch: Batch, policy, before: float, generator) -> float:
        """Change of the fitted ``V`` since ``before`` (a V critic cannot score a past policy)."""
        return self.action_snapshot(batch.obs, policy, generator) - before

    def gae(self, batch: Batch, r_aug: torch.Tensor) -> torch.Tensor:
        """GAE along each env's sequence; restarts at every cut, bootstraps from ``next_obs``."""
        gamma, lam = self.cfg.gamma, self.cfg.gae_lambda
        with torch.no_grad():
            v, v_next = self.v(batch.obs), self.v(batch.next_obs)
        delta = (1.0 - gamma) * r_aug + gamma * (1.0 - batch.terminated) * v_next - v
        n, e = batch.n_steps, batch.n_envs
        delta = delta.view(n, e).numpy()
        decay = (gamma * lam * (1.0 - batch.ends)).view(n, e).numpy()
        adv = np.empty_like(delta)
        running = np.zeros(e, delta.dtype)
        for t in range(n - 1, -1, -1):  # NumPy: a torch call per step would cost more than the sum
            running = delta[t] + decay[t] * running
            adv[t] = running
        return torch.from_numpy(adv.reshape(-1))

    def update(self, batch: Batch, r_aug: torch.Tensor, policy, generator) -> float:
        adv = self.gae(batch, r_aug)
        with torch.no_grad():
            returns = adv + self.v(batch.obs)
        self._adv = adv
        if self.fast is None:
            return self._fit_torch(batch, returns, generator)
        obs, returns = batch.obs.numpy(), returns.numpy()
        losses = []
        for idx in minibatches(len(batch), self.cfg.critic_minibatch, self.cfg.critic_epochs, generator):
            idx = idx.numpy()
            losses.append(self.fast.regress(obs[idx], returns[idx], self.cfg.max_grad_norm))
        return float(np.mean(losses)) if losses else float("nan")

    def _fit_torch(self, batch: Batch, returns: torch.Tensor, generator) -> float:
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


class MomentCritic(nn.Module):
    """First and second moments of the return for VARAC (Algorithm 4), each a ``QCritic`` net.

    ``Q(s,a) = E[G | s,a]`` and ``M(s,a) = E[G^2 | s,a]`` obey
    ``Q = r + gamma Q(s',a')`` and ``M = r^2 + 2 gamma r Q(s',a') + gamma^2 M(s',a')``; both are
    learnt by TD on transitions, ``(1-gamma)``- and ``(1-gamma)^2``-normalised so they stay on
    the scale of one reward (``q_moments`` undoes it).
    """

    kind = "moments"

    def __init__(self, obs_dim, action_spec, net_kwargs, cfg, generator: torch.Generator):
        super().__init__()
        self.cfg = cfg
        self.first = QCritic(obs_dim, action_spec, net_kwargs, cfg, generator)
        self.second = QCritic(obs_dim, action_spec, net_kwargs, cfg, generator)
        self.discrete = action_spec.discrete

    def update(self, batch: Batch, rewards: torch.Tensor, policy, generator) -> float:
        g = self.cfg.gamma
        nxt = self.first.next_actions(batch, policy, generator)
        rewards, alive, next_obs = self.first.arrays(rewards, 1.0 - batch.terminated, batch.next_obs)

        def first_target(idx):
            q_next = self.first.next_value(nxt, next_obs[idx], idx)
            return (1 - g) * rewards[idx] + g * alive[idx] * q_next

        def second_target(idx):
            nobs = next_obs[idx]
            q_next = self.first.next_value(nxt, nobs, idx)
            m_next = self.second.next_value(nxt, nobs, idx)
            r = rewards[idx]
            return (1 - g) ** 2 * r**2 + alive[idx] * (2 * g * (1 - g) * r * q_next + g**2 * m_next)

        loss_q = self.first.td_fit(batch, first_target, generator)
        loss_m = self.second.td_fit(batch, second_target, generator)
        return loss_q + loss_m

    def q_moments(self, obs: torch.Tensor, actions: torch.Tensor | None = None):
        """Un-normalised ``(Q, M)`` at ``(obs, actions)``, or for every discrete action."""
        g = self.cfg.gamma
        with torch.no_grad():
            if actions is None:
                q, m = self.first.q_all(obs), self.second.q_all(obs)
            else:
                q, m = self.first.q(obs, actions), self.second.q(obs, actions)
        return q / (1 - g), m / (1 - g) ** 2

    def start_value(self, batch: Batch, policy, generator) -> float | None:
        """``E[G]`` estimated as ``E_pi Q(s0, .)`` over the episode starts in the batch."""
        if batch.starts is None or not bool(batch.starts.any()):
            return None
        obs = batch.obs[batch.starts]
        with torch.no_grad():
            v = self.first.state_value(obs, policy, generator, self.cfg.critic_action_samples)
        return float(v.mean()) / (1 - self.cfg.gamma)

    def signal(self, batch: Batch, y: float, lam: float, policy, generator) -> torch.Tensor:
        """Advantage of ``(1 + 2 lam y) Q - lam M`` (the gradient of ``E[G] - lam Var(G)`` with
        ``y = E[G]``), scaled by ``(1-gamma)`` back to one reward's scale."""
        g = self.cfg.gamma
        if self.discrete:
            q, m = self.q_moments(batch.obs)
            s = ((1 + 2 * lam * y) * q - lam * m) * (1 - g)
            return s - (policy.probs(batch.obs).detach() * s).sum(-1, keepdim=True)
        q, m = self.q_moments(batch.obs, batch.actions)
        s = ((1 + 2 * lam * y) * q - lam * m) * (1 - g)
        base = []
        with torch.no_grad():
            for _ in range(self.cfg.critic_action_samples):
                a = policy.sample(batch.obs, generator)
                qa, ma = self.q_moments(batch.obs, a)
                base.append(((1 + 2 * lam * y) * qa - lam * ma) * (1 - g))
        return s - torch.stack(base).mean(0)


CRITICS = {"q": QCritic, "v": VCritic}
