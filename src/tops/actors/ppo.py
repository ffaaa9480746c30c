"""Proximal policy optimisation actors.

* ``EnergyPPO`` - neural PPO of Eq. 12 for the energy-based policy: regress ``f_theta`` by SGD
  onto the closed-form maximiser of the KL-penalised objective (Eq. 3),
  ``f* = (alpha_k f_k + A / beta) / alpha_{k+1}``, ``alpha_{k+1} = alpha_k + 1/beta``.
* ``SurrogatePPO`` - the clipped surrogate (Schulman et al. 2017, as in the released code) or the
  KL-penalty form of Eq. 3, for either policy (Gaussian or energy-based), on stacked NumPy kernels.
"""

from __future__ import annotations

import math

import numpy as np
import torch

from ..models import batching, fast, losses, stacked
from ..models import distributions as D
from ..models.nets import joint_inputs
from ..models.policies import GaussianPolicy, log_std_grad, log_std_rows
from ..train_stats import ActorStats
from .common import Anchor, anchor_of, policy_stats


class EnergyPPO:
    """Eq. 12 with ``pi ∝ exp(alpha f)`` (the paper's ``exp(f / tau)``, ``alpha = 1 / tau``).

    ``alpha_{k+1} f_{k+1} = alpha_k f_k + A / beta`` is the KL-penalised closed form (Eq. 3);
    the regression (``tops.models.stacked.fit``, ``losses.squared_error``) runs ``actor_epochs`` passes of
    Adam with step ``actor_lr / alpha_{k+1}``; growing ``alpha`` keeps the regression target a
    bounded average. With every-action advantages the regression covers every action of each
    sampled state; with taken-action advantages only the sampled pairs, as in the paper.
    """

    def __init__(self, policy, cfg, generator):
        self.cfg, self.gen = cfg, generator
        self.trainer = fast.trainer(policy.f, cfg.actor_lr)
        self.opt = self.trainer.opt

    def anchor(self, policy, batch) -> Anchor:
        """The policy frozen at the batch, with no trust region of its own (``inf``)."""
        # every-action advantages, exact under the current policy: no ratio to correct and no
        # region of its own (MVPI's inner rounds take theirs from mvpi_max_kl)
        return anchor_of(policy, batch, math.inf)

    def update(self, policy, batch, adv: torch.Tensor, anchor: Anchor | None = None) -> ActorStats:
        """One step of Eq. 12: ``f`` regressed onto the KL-penalised maximiser for ``adv``, ``alpha``
        grown by ``1 / ppo_beta``; exact under the current policy, so ``anchor`` is not used."""
        cfg, obs = self.cfg, batch.obs
        old = policy.snapshot(obs)
        alpha = float(policy.alpha)
        alpha_new = alpha + 1.0 / cfg.ppo_beta
        x = joint_inputs(obs.numpy(), policy.eye.numpy())  # (B, A, d): every (s, a) pair
        if adv.dim() == 1:  # the sampled pairs only
            x = x[np.arange(len(batch)), batch.actions.numpy().astype(np.int64)][:, None, :]
        rows, width, d = x.shape
        f_k = self.trainer.forward(x.reshape(rows * width, d)).reshape(rows, width)
        target = ((alpha * f_k + adv.numpy().reshape(rows, width) / cfg.ppo_beta) / alpha_new).astype(np.float32)  # Eq. 12
        # The target moves f by (A - f_k) / (beta alpha_{k+1}): shrinking with alpha, while the logits
        # amplify any fitting error by alpha. Scaling Adam's step by 1/alpha keeps the fit's relative
        # precision constant (a fixed step would leave noise of size lr * alpha in the logits).
        self.opt.lr = cfg.actor_lr / alpha_new
        stacked.fit(stacked.Fit(self.trainer, x, target, cfg.actor_minibatch, cfg.actor_epochs, self.gen))
        policy.alpha.fill_(alpha_new)
        return policy_stats(policy, old, obs, alpha=alpha_new)


class SurrogatePPO:
    """Clipped surrogate (``ppo_loss="clip"``) or KL penalty ``beta KL(pi_old || pi)`` (``"kl"``).

    The minibatch loop (``surrogate_many``) runs on the stacked kernels of
    ``tops.models.stacked`` for both policies, with the loss's gradient in the log-probability
    written out once; each policy supplies its log-probability and its backward pass
    (``GaussianHeads``, ``EnergyHeads``). As in Stable-Baselines3, the ``target_kl`` stop is
    checked on each minibatch before its optimiser step.

    With an ``anchor`` (MVPI's inner rounds) the ratios, the clip, the KL penalty and the
    ``target_kl`` stop are measured from the policy that collected the batch, not from the policy
    at the start of this call: each round is then more epochs of one PPO update, importance-weighted
    to the sampling policy."""

    def __init__(self, policy, cfg, generator):
        self.cfg, self.gen, self.policy = cfg, generator, policy
        gaussian = isinstance(policy, GaussianPolicy)
        net = policy.mean if gaussian else policy.f
        self.trainer = fast.trainer(net, cfg.actor_lr, 1e-5, (policy.log_std,) if gaussian else ())
        self.opt = self.trainer.opt

    def anchor(self, policy, batch) -> Anchor:
        """The policy frozen at the batch, with ``1.5 target_kl`` (the ``target_kl`` stop's bound) as
        the trust region."""
        return anchor_of(policy, batch, 1.5 * self.cfg.target_kl)

    def update(self, policy, batch, adv: torch.Tensor, anchor: Anchor | None = None) -> ActorStats:
        """``actor_epochs`` of the surrogate on the taken actions' ``adv``, with ratios to ``anchor``
        (the policy at the start of this call when None)."""
        if adv.dim() == 2:  # every-action advantages: the surrogate needs the taken action's
            adv = adv.gather(-1, batch.actions.long().unsqueeze(-1)).squeeze(-1)
        if anchor is None:
            anchor = anchor_of(policy, batch, float("inf"))
        request = Surrogate(self, batch.obs.numpy(), batch.actions.numpy(), anchor.snapshot,
                            adv.numpy().astype(np.float32), anchor.logp.numpy())
        epochs, stopped = batching.run(surrogate_many, request.key, request)
        return policy_stats(policy, anchor.snapshot, batch.obs, actor_epochs_run=epochs, kl_stop=float(stopped))


class Surrogate:
    """One ``SurrogatePPO`` update's data: the batch, the anchor policy (its snapshot and
    log-probabilities of the taken actions) and the advantages."""

    def __init__(self, actor: SurrogatePPO, obs, actions, old, adv: np.ndarray, old_logp: np.ndarray):
        self.actor, self.obs, self.actions, self.adv, self.old_logp = actor, obs, actions, adv, old_logp
        self.old = (old[0].numpy(), old[1].numpy()) if isinstance(old, tuple) else old.numpy()
        cfg = actor.cfg
        self.key = (type(actor.policy).__name__, tuple(p.shape for p in actor.trainer.params.params), obs.shape,
                    cfg.actor_epochs, cfg.actor_minibatch, cfg.ppo_loss, cfg.clip_range, cfg.ppo_beta,
                    cfg.ent_coef, cfg.target_kl, cfg.max_grad_norm, cfg.normalize_advantage)


def surrogate_many(requests: list[Surrogate]) -> list[tuple[int, bool]]:
    """``actor_epochs`` passes of minibatch Adam steps on the clipped (or KL-penalised, Eq. 3)
    surrogate with ratios to each request's ``old_logp``, for requests of one shape on stacked
    weights; returns each one's epochs run and whether ``target_kl`` stopped it (checked before a
    minibatch's step, as in Stable-Baselines3)."""
    cfg = requests[0].actor.cfg
    heads = (GaussianHeads if isinstance(requests[0].actor.policy, GaussianPolicy) else EnergyHeads)(requests)
    adv, old_logp = np.stack([r.adv for r in requests]), np.stack([r.old_logp for r in requests])
    live = np.arange(len(requests))  # the requests still stepping (the arrays hold their rows only)
    result: list[tuple[int, bool] | None] = [None] * len(requests)
    n = adv.shape[1]
    size = min(cfg.actor_minibatch, n)
    for epoch in range(1, cfg.actor_epochs + 1):
        # one gather per array and epoch; each minibatch is then a contiguous slice of it
        perm = stacked.permutations([requests[k].actor.gen for k in live], n)
        heads.shuffle(perm)
        adv_p, old_logp_p = stacked.take(adv, perm), stacked.take(old_logp, perm)
        for i in range(0, n - size + 1, size):
            rows = slice(i, i + size)
            a = adv_p[:, rows]
            if cfg.normalize_advantage and size > 1:
                a = (a - a.mean(-1, keepdims=True)) / (a.std(-1, ddof=1, keepdims=True) + 1e-8)
            logp, state = heads.log_prob(rows)
            log_ratio = logp - old_logp_p[:, rows]
            ratio = np.exp(log_ratio)
            if cfg.target_kl is not None:
                stop = ((ratio - 1) - log_ratio).mean(-1) > 1.5 * cfg.target_kl
                if stop.any():
                    for k in live[stop]:
                        result[k] = (epoch, True)
                    go = ~stop
                    live, a, ratio = live[go], a[go], ratio[go]
                    adv, old_logp, adv_p, old_logp_p = adv[go], old_logp[go], adv_p[go], old_logp_p[go]
                    state = heads.keep(go, state)
                    if not live.size:
                        return result
            if cfg.ppo_loss == "clip":
                _, g_ratio = losses.clipped_surrogate(ratio, a, cfg.clip_range)
            else:  # Eq. 3: -mean(r a) + beta mean KL(old || new); the KL's gradient is the heads'
                _, g_ratio = losses.ratio_surrogate(ratio, a)
            # d ratio / d logp = ratio
            heads.backward(state, g_ratio * ratio, cfg.ppo_beta / size if cfg.ppo_loss == "kl" else 0.0, cfg.ent_coef)
            heads.stack.step(cfg.max_grad_norm)
    heads.stack.scatter()
    for k in live:
        result[k] = (cfg.actor_epochs, False)
    return result


class _Heads:
    """The requests' policies on one ``tops.models.stacked.Stack``, with their batches stacked."""

    per_member: tuple[str, ...] = ("obs", "actions")  # arrays with a row per member
    per_sample: tuple[str, ...] = ("obs", "actions")  # of those, the ones with a row per sample

    def __init__(self, requests: list[Surrogate]):
        self.stack = stacked.Stack([r.actor.trainer for r in requests])
        self.obs = np.stack([r.obs for r in requests])
        self.actions = np.stack([r.actions for r in requests])
        self.shuffled: dict[str, np.ndarray] = {}

    def shuffle(self, perm: np.ndarray) -> None:
        """Gather the per-sample arrays in each member's epoch order ``perm``; ``log_prob`` and
        ``backward`` then read contiguous slices of them."""
        self.shuffled = {name: stacked.take(getattr(self, name), perm) for name in self.per_sample}

    def keep(self, go: np.ndarray, state: tuple) -> tuple:
        """Drop the members where ``go`` is False (their weights written back)."""
        self.stack.keep(go)
        for name in self.per_member:
            setattr(self, name, getattr(self, name)[go])
        self.shuffled = {name: v[go] for name, v in self.shuffled.items()}
        return tuple(x if isinstance(x, slice) else x[go] if isinstance(x, np.ndarray) else [c[go] for c in x]
                     for x in state)


class GaussianHeads(_Heads):
    """``log pi(a|s)`` of diagonal Gaussians and its backward pass on stacked weights
    (``tops.models.distributions``' log-probability, KL and entropy with their gradients)."""

    per_member = ("obs", "actions", "mu0", "log_std0")
    per_sample = ("obs", "actions", "mu0")

    def __init__(self, requests: list[Surrogate]):
        super().__init__(requests)
        self.k = requests[0].actor.policy.lam_inputs  # a conditioned policy's log-std reads lam (policies.py)
        self.mu0 = np.stack([r.old[0] for r in requests])
        self.log_std0 = np.stack([r.old[1] for r in requests])
        if self.k:  # one per state, shuffled with the states
            self.per_sample = (*self.per_sample, "log_std0")
        else:
            self.log_std0 = self.log_std0[:, None, :]

    def log_prob(self, rows: slice):
        """``log pi(a|s)`` on the minibatch ``rows`` of the epoch's order (``shuffle``)."""
        cache: list = []
        obs = self.shuffled["obs"][:, rows]
        mu = self.stack.forward(obs, cache)
        log_std = log_std_rows(self.stack.views[-1], obs, self.k)
        z = D.gaussian_z(self.shuffled["actions"][:, rows], mu, log_std)
        return D.gaussian_log_prob_z(z, log_std), (rows, mu, z, cache)

    def backward(self, state, g_logp: np.ndarray, kl_coef: float, ent_coef: float) -> None:
        """Gradients of ``sum(g_logp * logp) + kl_coef * sum KL(old || new) - ent_coef * mean H``."""
        rows, mu, z, cache = state
        obs = self.shuffled["obs"][:, rows]
        log_std = log_std_rows(self.stack.views[-1], obs, self.k)
        g = g_logp[..., None]
        d_mu, d_log_std = D.gaussian_log_prob_grad(z, log_std)
        g_mu = g * d_mu
        if not self.k:  # H is the same in every state
            g_log_std = (g * d_log_std).sum(1) - ent_coef * D.gaussian_entropy_grad(log_std[:, 0])
        else:  # the mean entropy over the minibatch's states
            g_log_std = log_std_grad(g * d_log_std - ent_coef / z.shape[1] * D.gaussian_entropy_grad(log_std), obs,
                                     self.k)
        if kl_coef:
            log_std0 = self.shuffled["log_std0"][:, rows] if self.k else self.log_std0
            k_mu, k_log_std = D.gaussian_kl_grad(self.shuffled["mu0"][:, rows], log_std0, mu, log_std)
            g_mu = g_mu + kl_coef * k_mu
            g_log_std = g_log_std + kl_coef * log_std_grad(k_log_std, obs, self.k)
        self.stack.backward(cache, g_mu.astype(np.float32))
        self.stack.grad_views[-1][...] = g_log_std


class EnergyHeads(_Heads):
    """``log pi(a|s)`` of energy policies, ``log_softmax(alpha f(s, .))[a]``, and its backward
    pass on stacked weights (``tops.models.distributions``' softmax, KL and entropy gradients)."""

    per_member = ("obs", "actions", "alpha", "log_p0")
    per_sample = ("obs", "actions", "log_p0")

    def __init__(self, requests: list[Surrogate]):
        super().__init__(requests)
        self.alpha = np.stack([r.actor.policy.alpha.numpy() for r in requests])[:, None, None]
        self.eye = requests[0].actor.policy.eye.numpy()
        self.log_p0 = np.stack([r.old for r in requests])
        self.actions = self.actions.astype(np.int64)

    def log_prob(self, rows: slice):
        """``log pi(a|s)`` on the minibatch ``rows`` of the epoch's order (``shuffle``)."""
        n_actions = self.eye.shape[0]
        obs = self.shuffled["obs"][:, rows]
        k, b = obs.shape[:2]
        cache: list = []
        x = joint_inputs(obs, self.eye).reshape(k, b * n_actions, -1)
        log_pi = D.log_softmax(self.alpha * self.stack.forward(x, cache).reshape(k, b, n_actions))
        taken = self.shuffled["actions"][:, rows]
        return np.take_along_axis(log_pi, taken[..., None], -1)[..., 0], (rows, log_pi, taken, cache)

    def backward(self, state, g_logp: np.ndarray, kl_coef: float, ent_coef: float) -> None:
        """Gradients of ``sum(g_logp * logp) + kl_coef * sum KL(old || new) - ent_coef * mean H``."""
        rows, log_pi, taken, cache = state
        g = D.log_softmax_grad(log_pi, taken, g_logp)
        if kl_coef:
            g += kl_coef * D.categorical_kl_grad(self.shuffled["log_p0"][:, rows], log_pi)
        if ent_coef:
            g -= (ent_coef / taken.shape[1]) * D.categorical_entropy_grad(log_pi)
        k = g.shape[0]
        self.stack.backward(cache, (self.alpha * g).reshape(k, -1, 1).astype(np.float32))
