"""Critics of the augmented MDP.

Values are ``(1 - gamma)``-normalised as in the paper (Sec. 2), so they live on the scale of one
reward whatever ``gamma`` is. The variants:

* ``QCritic`` (the paper's, the default): ``Q~(s, a)`` by semi-gradient TD on single transitions
  (Eq. 13); the actor's signal is the advantage ``Q(s, a) - E_{a'~pi} Q(s, a')``, an exact sum over
  actions for Discrete actions and a sample average for Box actions.
* ``VCritic`` (the released code's): ``V~(s)`` fit to GAE(lambda) returns of ``r~`` along rollout
  segments; the signal is the GAE advantage of the taken action.
* ``RewardMomentCritic`` (VARAC, Algorithm 4 as the TOPS paper writes it): two ``QCritic`` nets,
  one for the reward ``r`` and one for the squared reward ``r^2``.
* ``ReturnMomentCritic`` (VARAC's return form): ``E[G | s, a]`` and ``Var[G | s, a]``.

All bootstrap through truncations (``next_obs`` is the true successor) and never through a
termination. Every evaluation and fit runs on the NumPy kernels of ``tops.models.fast``; the actors get
their signal as a tensor.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from . import fast
from .stacked import Bootstrap, Fit, fit
from ..objective import augmented_reward
from ..sampling.batch import Batch
from .nets import build_net, joint_inputs


def _draw(policy, obs: np.ndarray, generator, draws: int | None = None) -> np.ndarray:
    """One action per state, or ``draws`` of them ``(draws, B, ...)`` from one policy forward pass."""
    with torch.no_grad():
        return policy.sample(torch.from_numpy(obs), generator, draws).numpy()


def _backward(now: np.ndarray, decay: np.ndarray, n_steps: int, n_envs: int) -> np.ndarray:
    """``x_t = now_t + decay_t x_{t+1}`` backwards along each env's sequence of a flattened
    time-major batch, ``x`` after the last step 0 (GAE, lambda-returns)."""
    now, decay = now.reshape(n_steps, n_envs), decay.reshape(n_steps, n_envs)
    out = np.empty_like(now)
    running = np.zeros(n_envs, now.dtype)
    for t in range(n_steps - 1, -1, -1):
        running = now[t] + decay[t] * running
        out[t] = running
    return out.reshape(-1)


def return_form_score(q, s, y: float, lam: float, past=0.0, decay=1.0):
    """The score whose advantage is VARAC's return-form signal at one step
    (``ReturnMomentCritic.signal``), from the return's mean ``q`` and variance ``s`` given
    ``(s, a)``: ``decay q - lam (past + decay q - y)^2 - lam decay^2 s``, with ``y = E[G]``,
    ``past`` the discounted reward before the step and ``decay = gamma^t`` (at ``t = 0``: 0 and 1)."""
    return decay * q - lam * (past + decay * q - y) ** 2 - lam * decay**2 * s


class QCritic(nn.Module):
    """``Q~_omega(s, a)`` on the same network family as the actor (Sec. 3.2, omega update).

    A Box action enters the network as the action the env executes: clipped to the action
    bounds and mapped into ``[-1, 1]`` (``encode_actions``). A Gaussian policy's raw draws can lie
    far outside the box, where a ReLU network extrapolates linearly; fed those, ``Q~`` left the
    range of ``r~`` by orders of magnitude, which a ``(1 - gamma)``-normalised value never can.
    """

    kind = "q"

    def __init__(self, obs_dim, action_spec, net_kwargs, cfg, generator: torch.Generator):
        super().__init__()
        self.discrete = action_spec.discrete
        self.n_actions = action_spec.dim
        self.obs_dim = obs_dim
        self.net = build_net(in_dim=obs_dim + action_spec.dim, out_dim=1, generator=generator, **net_kwargs)
        self.cfg = cfg
        self.eye = np.eye(action_spec.dim, dtype=np.float32) if self.discrete else None
        self.box = None
        if not self.discrete and action_spec.bounds is not None:
            low, high = action_spec.bounds
            if np.all(np.isfinite(low)) and np.all(np.isfinite(high)) and np.all(high > low):
                self.box = (low, high, (high + low) / 2, (high - low) / 2)
        self.fast = fast.trainer(self.net, cfg.critic_lr)
        self.opt = self.fast.opt

    # --- evaluation (NumPy in, NumPy out) ---------------------------------------------
    def encode_actions(self, actions: np.ndarray) -> np.ndarray:
        """Policy actions -> the critic's action input: one-hot (Discrete), or the executed action
        (clipped to the bounds) mapped into ``[-1, 1]`` (Box; unbounded boxes pass through)."""
        if self.discrete:
            return self.eye[np.asarray(actions, np.int64)]
        if self.box is None:
            return np.asarray(actions, np.float32)
        low, high, mid, half = self.box
        return ((np.clip(actions, low, high) - mid) / half).astype(np.float32)

    def q(self, obs: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """``Q(s, a)`` at the states ``obs`` and the policy's ``actions``, ``(B,)``."""
        return self.fast.forward(np.concatenate([obs, self.encode_actions(actions)], -1))[:, 0]

    def q_all(self, obs: np.ndarray) -> np.ndarray:
        """``Q(s, a)`` for every discrete action, ``(B, A)``."""
        b, a = obs.shape[0], self.n_actions
        return self.fast.forward(joint_inputs(obs, self.eye).reshape(b * a, -1)).reshape(b, a)

    def action_snapshot(self, obs: np.ndarray, policy, generator, single_sample: bool = False):
        """The policy's action distribution at ``obs``, frozen: ``("sample", a)`` (one draw),
        ``("probs", pi)`` (Discrete) or ``("draws", [a_1..a_K])`` (``critic_action_samples``)."""
        if single_sample:
            return "sample", _draw(policy, obs, generator)
        if self.discrete:
            with torch.no_grad():
                return "probs", policy.probs(torch.from_numpy(obs)).numpy()
        return "draws", list(_draw(policy, obs, generator, self.cfg.critic_action_samples))

    def snapshot_inputs(self, snap, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A snapshot's actions beside their states, ``(B, J, d)``, with their weights ``(B, J)``:
        ``E_{a~pi} Q(s, a) = sum_j w_j Q(s, a_j)`` (one draw, every discrete action weighted by
        ``pi``, or ``J`` draws weighted alike)."""
        kind, data = snap
        if kind == "probs":
            return joint_inputs(obs, self.eye), np.asarray(data, np.float32)
        draws = [data] if kind == "sample" else data
        inputs = np.stack([np.concatenate([obs, self.encode_actions(a)], -1) for a in draws], 1)
        return inputs, np.full(inputs.shape[:2], 1.0 / len(draws), np.float32)

    def value(self, snap, obs: np.ndarray, idx: np.ndarray | None = None) -> np.ndarray:
        """``Q(s, a)`` or ``E_{a~pi} Q(s, a)`` under a snapshot, on the snapshot's rows ``idx``."""
        kind, data = snap
        if idx is not None:
            data = data[idx] if kind != "draws" else [a[idx] for a in data]
        inputs, weights = self.snapshot_inputs((kind, data), obs)
        q = self.fast.forward(inputs.reshape(-1, inputs.shape[-1]))[:, 0].reshape(weights.shape)
        return (q * weights).sum(-1)

    def state_value(self, obs: np.ndarray, policy, generator) -> np.ndarray:
        """``E_{a~pi(s)} Q(s, a)``: exact for Discrete, ``critic_action_samples`` draws for Box."""
        return self.value(self.action_snapshot(obs, policy, generator), obs)

    def improvement(self, batch: Batch, policy, before, generator) -> float:
        """``mean_s E_pi Q(s, .) - E_before Q(s, .)`` under the current critic: the estimated gain
        of the last policy step (performance-difference form, so the critic's bias cancels)."""
        obs = batch.obs.numpy()
        now = self.action_snapshot(obs, policy, generator)
        return float((self.value(now, obs) - self.value(before, obs)).mean())

    # --- fitting ----------------------------------------------------------------------
    def next_actions(self, batch: Batch, policy, generator):
        """What the bootstrap needs at ``s'``, drawn once per update (the policy is fixed during
        it): ``a' ~ pi(s')`` (Alg. 1 line 7) or, for ``td_target="expected"``, ``pi(.|s')`` for
        Discrete actions / ``critic_action_samples`` draws for Box actions."""
        return self.action_snapshot(batch.next_obs.numpy(), policy, generator, self.cfg.td_target == "sample")

    def td_fit(self, batch: Batch, target: np.ndarray | Bootstrap, generator: torch.Generator) -> float:
        """Semi-gradient TD (Eq. 13): regress ``Q(s, a)`` on ``target``, a ``Bootstrap``
        re-evaluated with the weights being fit as often as ``td_hold`` says (or fixed returns)."""
        x = np.concatenate([batch.obs.numpy(), self.encode_actions(batch.actions.numpy())], -1)
        return fit(Fit(self.fast, x, target, self.cfg.critic_minibatch, self.cfg.critic_epochs, generator))

    def td_target(self, batch: Batch, rewards: np.ndarray, nxt) -> np.ndarray | Bootstrap:
        """Eq. 13's target ``(1-gamma) r + gamma Q(s', a')``, no bootstrap after a termination;
        the lambda-return for ``td_target="lambda"``."""
        gamma = self.cfg.gamma
        alive, next_obs = 1.0 - batch.terminated.numpy().astype(np.float64), batch.next_obs.numpy()
        if self.cfg.td_target == "lambda":
            return self.lambda_returns(batch, rewards, self.value(nxt, next_obs))
        inputs, weights = self.snapshot_inputs(nxt, next_obs)
        return Bootstrap((1.0 - gamma) * np.asarray(rewards, np.float64), gamma * alive, inputs, weights,
                         self.cfg.td_hold)

    def lambda_returns(self, batch: Batch, rewards: np.ndarray, boot: np.ndarray) -> np.ndarray:
        """``G_t = (1-gamma) r_t + gamma [(1 - lam) B_t + lam G_{t+1}]`` along each env's sequence
        with ``B_t = E_pi Q(s_{t+1}, .)``; ``G_{t+1}`` is replaced by ``B_t`` at every cut and at
        the batch's end, and nothing is bootstrapped after a termination."""
        gamma, lam = self.cfg.gamma, self.cfg.gae_lambda
        n, e = batch.n_steps, batch.n_envs
        alive = 1.0 - batch.terminated.numpy().astype(np.float64)
        carry = (1.0 - batch.ends.numpy().astype(np.float64)) * lam
        carry.reshape(n, e)[-1] = 0.0  # a view: nothing is carried past the batch's end
        now = (1.0 - gamma) * np.asarray(rewards, np.float64) + gamma * alive * (1.0 - carry) * boot
        return _backward(now, gamma * alive * carry, n, e)

    def update(self, batch: Batch, r_aug: torch.Tensor, policy, generator) -> float:
        """Eq. 13 on the batch's transitions with reward ``r_aug``."""
        nxt = self.next_actions(batch, policy, generator)
        return self.td_fit(batch, self.td_target(batch, r_aug.numpy(), nxt), generator)

    def advantage(self, batch: Batch, policy, generator, snap=None) -> np.ndarray:
        """``Q(s, a) - E_pi Q(s, .)``: ``(T, A)`` for Discrete actions (every action), ``(T,)`` else,
        ``E_pi`` under ``snap`` (``action_snapshot`` at the batch's states) or a fresh snapshot."""
        obs = batch.obs.numpy()
        if self.discrete:
            q = self.q_all(obs)
            with torch.no_grad():
                pi = policy.probs(batch.obs).numpy()
            return q - (pi * q).sum(-1, keepdims=True)
        snap = self.action_snapshot(obs, policy, generator) if snap is None else snap
        return self.q(obs, batch.actions.numpy()) - self.value(snap, obs)

    def signal(self, batch: Batch, y: float, lam: float, policy, generator) -> torch.Tensor:
        """The advantage ``Q~(s, a) - E_pi Q~(s, .)`` (``y`` and ``lam`` are in ``Q~`` already)."""
        return torch.from_numpy(self.advantage(batch, policy, generator).astype(np.float32))


class VCritic(nn.Module):
    """``V~(s)`` fit to GAE(lambda) returns of the augmented reward (the released code's critic)."""

    kind = "v"

    def __init__(self, obs_dim, action_spec, net_kwargs, cfg, generator: torch.Generator):
        super().__init__()
        self.net = build_net(in_dim=obs_dim, out_dim=1, generator=generator, **net_kwargs)
        self.cfg = cfg
        self.fast = fast.trainer(self.net, cfg.critic_lr)
        self.opt = self.fast.opt
        self._adv: np.ndarray | None = None

    def v(self, obs: np.ndarray) -> np.ndarray:
        """``V(s)`` at the states ``obs``, ``(B,)``."""
        return self.fast.forward(obs)[:, 0]

    def gae(self, batch: Batch, r_aug: torch.Tensor) -> np.ndarray:
        """GAE along each env's sequence; restarts at every cut, bootstraps from ``next_obs``."""
        gamma, lam = self.cfg.gamma, self.cfg.gae_lambda
        v, v_next = self.v(batch.obs.numpy()), self.v(batch.next_obs.numpy())
        delta = (1.0 - gamma) * r_aug.numpy() + gamma * (1.0 - batch.terminated.numpy()) * v_next - v
        decay = gamma * lam * (1.0 - batch.ends.numpy())
        return _backward(delta, decay, batch.n_steps, batch.n_envs)

    def update(self, batch: Batch, r_aug: torch.Tensor, policy, generator) -> float:
        """Fit ``V`` to the GAE(lambda) returns of ``r_aug``, keeping the advantages for ``signal``;
        returns the mean loss."""
        obs = batch.obs.numpy()
        adv = self.gae(batch, r_aug)
        returns = adv + self.v(obs)
        self._adv = adv
        return fit(Fit(self.fast, obs, returns, self.cfg.critic_minibatch, self.cfg.critic_epochs, generator,
                       self.cfg.max_grad_norm))

    def signal(self, batch: Batch, y: float, lam: float, policy, generator) -> torch.Tensor:
        """GAE advantages of the taken actions, computed before this batch's critic fit (on ``r~``
        of ``y`` and ``lam`` if no fit preceded)."""
        adv = self.gae(batch, augmented_reward(batch.rewards, y, lam)) if self._adv is None else self._adv
        self._adv = None
        return torch.from_numpy(adv.astype(np.float32))


class MomentCritic(nn.Module):
    """Two critics of one kind on the same inputs, VARAC's ``first`` and ``second`` critic, fit to
    moments of the raw reward (``update`` takes ``r``, not ``r~``); ``signal`` combines them for
    the dual variable ``y`` and the risk aversion ``lam``. ``cfg.critic`` names the kind:
    ``QCritic`` (Eq. 13, Algorithm 4) or ``VCritic`` (GAE, the released code's critic)."""

    def __init__(self, obs_dim, action_spec, net_kwargs, cfg, generator: torch.Generator):
        super().__init__()
        self.cfg = cfg
        self.discrete = action_spec.discrete
        self.first = CRITICS[cfg.critic](obs_dim, action_spec, net_kwargs, cfg, generator)
        self.second = CRITICS[cfg.critic](obs_dim, action_spec, net_kwargs, cfg, generator)


class RewardMomentCritic(MomentCritic):
    """VARAC's two critics as Algorithm 4 of the TOPS paper writes them: the value of the reward
    ``r`` and of the squared reward ``r^2``, each a ``QCritic`` fit by Eq. 13 (``critic="q"``) or a
    ``VCritic`` fit to GAE returns (``critic="v"``).

    With ``y`` the batch's mean reward (Alg. 4, line 5) the actor's signal is the advantage of
    ``(1 + 2 lam y) Q - lam W``. Since ``r~ = (1 + 2 lam y) r - lam r^2`` (Eq. 9) is linear in
    ``(r, r^2)`` and the critics are ``(1 - gamma)``-normalised alike, that combination is the value
    of ``r~`` itself (with V critics, GAE being linear in the reward, the same holds for the GAE
    advantages): the algorithm as written is TOPS with the critic split in two.
    """

    kind = "reward-moments"

    def update(self, batch: Batch, rewards: torch.Tensor, policy, generator) -> float:
        """Fit the critics of ``r`` and ``r^2`` to the raw ``rewards`` (Q critics share one draw of
        ``a'``); returns the sum of their losses."""
        r = rewards.numpy().astype(np.float64)
        if self.cfg.critic == "v":
            return (self.first.update(batch, torch.from_numpy(r), policy, generator)
                    + self.second.update(batch, torch.from_numpy(r * r), policy, generator))
        nxt = self.first.next_actions(batch, policy, generator)  # one a' for both critics
        loss_q = self.first.td_fit(batch, self.first.td_target(batch, r, nxt), generator)
        loss_w = self.second.td_fit(batch, self.second.td_target(batch, r * r, nxt), generator)
        return loss_q + loss_w

    def signal(self, batch: Batch, y: float, lam: float, policy, generator) -> torch.Tensor:
        """The advantage of ``(1 + 2 lam y) Q - lam W``: the two critics' advantages (GAE for V
        critics, against the same baseline draws for Q critics) combined."""
        if self.cfg.critic == "v":  # the GAE advantages of this batch's fits, of r and of r^2
            a_q = self.first.signal(batch, y, lam, policy, generator).numpy()
            a_w = self.second.signal(batch, y, lam, policy, generator).numpy()
        else:  # the same baseline draws for both critics
            snap = None if self.first.discrete else self.first.action_snapshot(batch.obs.numpy(), policy, generator)
            a_q = self.first.advantage(batch, policy, generator, snap)
            a_w = self.second.advantage(batch, policy, generator, snap)
        return torch.from_numpy(((1 + 2 * lam * y) * a_q - lam * a_w).astype(np.float32))


class ReturnMomentCritic(MomentCritic):
    """The return's mean and variance given ``(s, a)`` for VARAC's return form, each a ``QCritic`` net.

    ``Q(s, a) = E[G | s, a]`` obeys ``Q = r + gamma Q(s', a')`` and the return's variance
    ``S(s, a) = Var[G | s, a]`` the variance Bellman equation (Sobel 1982) ``S = E[delta^2 + gamma^2 S(s', a')]``
    with ``delta = r + gamma Q(s', a') - Q(s, a)`` (``G = r + gamma G'`` and ``G' - Q(s', a')`` has
    mean 0 given ``(s', a')``); both are learnt by TD on transitions, ``Q`` ``(1-gamma)``- and ``S``
    ``(1-gamma^2)``-normalised (the variance of a discounted sum of independent unit-variance
    rewards is ``1/(1-gamma^2)``), so both stay on the scale of one reward (``q_var`` undoes it).
    ``(1-gamma)^2`` would put ``S`` at about ``(1-gamma)/2`` of a reward's variance, below the
    precision of the fit at ``gamma = 0.99``.

    The second critic learns ``S``, not ``E[G^2] = S + Q^2``: the actor reads ``E[G^2]`` only
    through its differences across actions, of the size of an advantage times ``E[G]``, while
    ``E[G^2]`` itself is of the size ``E[G]^2``, ``1/(1-gamma)^2`` times a squared reward. A fit of
    ``E[G^2]`` accurate to a few per cent of its size left nothing of those differences at
    ``gamma = 0.99`` (docs/guide/algorithms.md, "Known answers for the critics").
    """

    kind = "return-moments"

    def update(self, batch: Batch, rewards: torch.Tensor, policy, generator) -> float:
        """Fit ``Q`` to the return's mean, then ``S`` to its variance with ``Q`` fixed, by TD on the
        raw ``rewards``; returns the sum of their losses."""
        g = self.cfg.gamma
        nxt = self.first.next_actions(batch, policy, generator)
        r = rewards.numpy().astype(np.float64)
        alive, obs, next_obs = (1.0 - batch.terminated.numpy().astype(np.float64), batch.obs.numpy(),
                                batch.next_obs.numpy())
        loss_q = self.first.td_fit(batch, self.first.td_target(batch, r, nxt), generator)
        inputs, weights = self.second.snapshot_inputs(nxt, next_obs)  # Q is fixed from here on
        q_next = self.first.fast.forward(inputs.reshape(-1, inputs.shape[-1]))[:, 0].reshape(weights.shape)
        delta = ((1 - g) * r - self.first.q(obs, batch.actions.numpy()))[:, None] + alive[:, None] * g * q_next
        second = Bootstrap((1 + g) / (1 - g) * (weights * delta**2).sum(-1), alive * g**2, inputs, weights,
                           self.cfg.td_hold)  # (1 - g^2) delta^2, delta unnormalised: (1 - g) delta here
        loss_s = self.second.td_fit(batch, second, generator)
        return loss_q + loss_s

    def q_var(self, obs: np.ndarray, actions: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Un-normalised ``(E[G | s, a], Var[G | s, a])`` at ``(obs, actions)``, or for every
        discrete action."""
        g = self.cfg.gamma
        if actions is None:
            q, s = self.first.q_all(obs), self.second.q_all(obs)
        else:
            q, s = self.first.q(obs, actions), self.second.q(obs, actions)
        return q.astype(np.float64) / (1 - g), s.astype(np.float64) / (1 - g * g)

    def start_value(self, batch: Batch, policy, generator) -> float | None:
        """``E[G]`` estimated as ``E_pi Q(s0, .)`` over the episode starts in the batch."""
        if batch.starts is None or not bool(batch.starts.any()):
            return None
        obs = batch.obs[batch.starts].numpy()
        return float(self.first.state_value(obs, policy, generator).mean()) / (1 - self.cfg.gamma)

    def signal(self, batch: Batch, y: float, lam: float, policy, generator) -> torch.Tensor:
        """The per-step policy-gradient signal of ``E[G] - lam Var(G)`` (Eq. 7) with ``y = E[G]``,
        as an advantage, scaled by ``(1-gamma)`` back to one reward's scale.

        ``grad E[G^2] = E[sum_t grad log pi_t (2 gamma^t C_t Q_t + gamma^{2t} M_t)]`` with ``C_t``
        the discounted reward collected before ``t`` (``G = C_t + gamma^t G_t``) and ``M_t = S_t +
        Q_t^2``, so step ``t``'s signal is ``gamma^t [(1 + 2 lam (y - C_t)) Q_t - lam gamma^t M_t]``,
        which is ``gamma^t Q_t - lam (C_t + gamma^t Q_t - y)^2 - lam gamma^{2t} S_t`` up to the
        action-free ``lam (C_t - y)^2``: the mean still to come, the squared deviation of the
        episode's expected return from the mean and the variance still to come, each of the size of
        the differences the actor reads. Both ``gamma^t`` matter here, unlike in a
        risk-neutral actor-critic that drops the state weight: a step late in the episode adds
        ``gamma^t`` to the mean but only ``gamma^(2t)`` to the variance, so without the weight late
        steps pull towards the risk-neutral policy. Without ``C_t`` and ``gamma^t`` the signal
        ``(1 + 2 lam y) Q - lam M`` is exact only at ``t = 0``; applied at every step it maximises a
        different objective (on a one-state task, the per-step ``J_lambda``)."""
        g, obs = self.cfg.gamma, batch.obs.numpy()
        c = batch.past_return.numpy().astype(np.float64)
        decay = g ** batch.clock.numpy().astype(np.float64)
        if self.discrete:
            c, decay = c[:, None], decay[:, None]

        def score(q, s):
            return (1 - g) * return_form_score(q, s, y, lam, c, decay)

        if self.discrete:
            sc = score(*self.q_var(obs))
            with torch.no_grad():
                pi = policy.probs(batch.obs).numpy()
            adv = sc - (pi * sc).sum(-1, keepdims=True)
        else:
            sc = score(*self.q_var(obs, batch.actions.numpy()))
            base = [score(*self.q_var(obs, a)) for a in _draw(policy, obs, generator, self.cfg.critic_action_samples)]
            adv = sc - np.mean(base, 0)
        return torch.from_numpy(adv.astype(np.float32))


CRITICS = {"q": QCritic, "v": VCritic}
