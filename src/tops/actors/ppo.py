"""Proximal policy optimisation actors.

* ``EnergyPPO`` - neural PPO of Eq. 12 for the energy-based policy: regress ``f_theta`` by SGD
  onto the closed-form maximiser of the KL-penalised objective (Eq. 3),
  ``f* = (alpha_k f_k + A / beta) / alpha_{k+1}``, ``alpha_{k+1} = alpha_k + 1/beta``.
* ``SurrogatePPO`` - the clipped surrogate (Schulman et al. 2017, as in the released code) or the
  KL-penalty form of Eq. 3, for either policy (Gaussian or energy-based), on NumPy kernels.
"""

from __future__ import annotations

import math

import numpy as np
import torch

from ..models import distributions as D
from ..models import fast, losses
from ..models.nets import joint_inputs
from ..models.policies import GaussianPolicy
from ..sampling.batch import minibatches
from .common import Anchor, anchor_of, policy_stats


class EnergyPPO:
    """Eq. 12 with ``pi ∝ exp(alpha f)`` (the paper's ``exp(f / tau)``, ``alpha = 1 / tau``).

    ``alpha_{k+1} f_{k+1} = alpha_k f_k + A / beta`` is the KL-penalised closed form (Eq. 3);
    the regression (``losses.squared_error`` on the NumPy kernel) runs ``actor_epochs`` passes of
    Adam with step ``actor_lr / alpha_{k+1}``; growing ``alpha`` keeps the regression target a
    bounded average. With every-action advantages the regression covers every action of each
    sampled state; with taken-action advantages only the sampled pairs, as in the paper.
    """

    def __init__(self, policy, cfg, generator):
        self.cfg, self.gen = cfg, generator
        self.trainer = fast.trainer(policy.f, cfg.actor_lr)
        self.opt = self.trainer.opt

    def anchor(self, policy, batch) -> Anchor:
        # every-action advantages, exact under the current policy: no ratio to correct and no
        # region of its own (MVPI's inner rounds take theirs from mvpi_max_kl)
        return anchor_of(policy, batch, math.inf)

    def update(self, policy, batch, adv: torch.Tensor, anchor: Anchor | None = None) -> dict[str, float]:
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
        for idx in minibatches(len(batch), cfg.actor_minibatch, cfg.actor_epochs, self.gen):
            idx = idx.numpy()
            self.trainer.fit(x[idx].reshape(-1, d), target[idx].reshape(-1), losses.squared_error)
        policy.alpha.fill_(alpha_new)
        return policy_stats(policy, old, obs) | {"alpha": alpha_new}


class SurrogatePPO:
    """Clipped surrogate (``ppo_loss="clip"``) or KL penalty ``beta KL(pi_old || pi)`` (``"kl"``).

    The minibatch loop (``surrogate_epochs``) runs as a NumPy kernel (``tops.models.fast``) for
    both policies, with the loss's gradient in the log-probability written out once; each policy
    supplies its log-probability and its backward pass (``GaussianHead``, ``EnergyHead``). As in
    Stable-Baselines3, the ``target_kl`` stop is checked on each minibatch before its optimiser step.

    With an ``anchor`` (MVPI's inner rounds) the ratios, the clip, the KL penalty and the
    ``target_kl`` stop are measured from the policy that collected the batch, not from the policy
    at the start of this call: each round is then more epochs of one PPO update, importance-weighted
    to the sampling policy."""

    def __init__(self, policy, cfg, generator):
        self.cfg, self.gen = cfg, generator
        self.head = (GaussianHead if isinstance(policy, GaussianPolicy) else EnergyHead)(policy, cfg.actor_lr)
        self.opt = self.head.trainer.opt

    def anchor(self, policy, batch) -> Anchor:
        return anchor_of(policy, batch, 1.5 * self.cfg.target_kl)

    def update(self, policy, batch, adv: torch.Tensor, anchor: Anchor | None = None) -> dict[str, float]:
        if adv.dim() == 2:  # every-action advantages: the surrogate needs the taken action's
            adv = adv.gather(-1, batch.actions.long().unsqueeze(-1)).squeeze(-1)
        if anchor is None:
            anchor = anchor_of(policy, batch, float("inf"))
        self.head.begin(batch, anchor.snapshot)
        epochs, stopped = surrogate_epochs(self.head, self.opt, self.cfg, self.gen, len(batch),
                                           adv.numpy().astype(np.float32), anchor.logp.numpy())
        return policy_stats(policy, anchor.snapshot, batch.obs) | {"actor_epochs_run": epochs, "kl_stop": float(stopped)}


def surrogate_epochs(head, opt, cfg, generator, n_rows: int, adv: np.ndarray, old_logp: np.ndarray) -> tuple[int, bool]:
    """``actor_epochs`` passes of minibatch Adam steps on the clipped (or KL-penalised, Eq. 3)
    surrogate with ratios to ``old_logp``; returns the epochs run and whether ``target_kl``
    stopped them (checked before a minibatch's step, as in Stable-Baselines3)."""
    for epoch in range(1, cfg.actor_epochs + 1):
        for idx in minibatches(n_rows, cfg.actor_minibatch, 1, generator):
            idx = idx.numpy()
            a = adv[idx]
            if cfg.normalize_advantage and a.size > 1:
                a = (a - a.mean()) / (a.std(ddof=1) + 1e-8)
            logp, state = head.log_prob(idx)
            log_ratio = logp - old_logp[idx]
            ratio = np.exp(log_ratio)
            if cfg.target_kl is not None and float(((ratio - 1) - log_ratio).mean()) > 1.5 * cfg.target_kl:
                return epoch, True
            n = a.shape[0]
            if cfg.ppo_loss == "clip":
                _, g_ratio = losses.clipped_surrogate(ratio, a, cfg.clip_range)
            else:  # Eq. 3: -mean(r a) + beta mean KL(old || new); the KL's gradient is the head's
                _, g_ratio = losses.ratio_surrogate(ratio, a)
            # d ratio / d logp = ratio
            head.backward(state, g_ratio * ratio, cfg.ppo_beta / n if cfg.ppo_loss == "kl" else 0.0, cfg.ent_coef)
            head.trainer.params.clip_grad(cfg.max_grad_norm)
            opt.step()
            head.trainer.net.project()
    return cfg.actor_epochs, False


class GaussianHead:
    """``log pi(a|s)`` of the diagonal Gaussian and its backward pass on the NumPy kernel
    (``tops.models.distributions``' log-probability, KL and entropy with their gradients)."""

    def __init__(self, policy: GaussianPolicy, lr: float):
        self.trainer = fast.trainer(policy.mean, lr, 1e-5, (policy.log_std,))

    def begin(self, batch, old) -> None:
        """The batch and the anchor policy's ``(mean, log_std)`` for this update."""
        params = self.trainer.params.refresh()
        self.log_std, self.g_log_std = params.views[-1], params.grad_views[-1]
        self.obs, self.actions = batch.obs.numpy(), batch.actions.numpy()
        self.mu0, self.log_std0 = old[0].numpy(), old[1].numpy()

    def log_prob(self, idx: np.ndarray):
        mu, cache = self.trainer.net.forward(self.obs[idx])
        z = D.gaussian_z(self.actions[idx], mu, self.log_std)
        return D.gaussian_log_prob_z(z, self.log_std), (idx, mu, cache, z)

    def backward(self, state, g_logp: np.ndarray, kl_coef: float, ent_coef: float) -> None:
        """Gradients of ``sum(g_logp * logp) + kl_coef * sum KL(old || new) - ent_coef * mean H``."""
        idx, mu, cache, z = state
        g = g_logp[:, None]
        d_mu, d_log_std = D.gaussian_log_prob_grad(z, self.log_std)
        g_mu = g * d_mu
        g_log_std = (g * d_log_std).sum(0) - ent_coef * D.gaussian_entropy_grad(self.log_std)  # H: same in every state
        if kl_coef:
            k_mu, k_log_std = D.gaussian_kl_grad(self.mu0[idx], self.log_std0, mu, self.log_std)
            g_mu = g_mu + kl_coef * k_mu
            g_log_std = g_log_std + kl_coef * k_log_std.sum(0)
        self.trainer.net.backward(cache, g_mu.astype(np.float32))
        self.g_log_std[:] = g_log_std


class EnergyHead:
    """``log pi(a|s)`` of the energy policy, ``log_softmax(alpha f(s, .))[a]``, and its backward
    pass on the NumPy kernel (``tops.models.distributions``' softmax, KL and entropy gradients)."""

    def __init__(self, policy, lr: float):
        self.policy = policy
        self.trainer = fast.trainer(policy.f, lr, 1e-5)

    def begin(self, batch, old) -> None:
        """The batch and the anchor policy's log-probabilities ``(B, A)`` for this update."""
        self.trainer.params.refresh()
        self.alpha, self.eye = float(self.policy.alpha), self.policy.eye.numpy()
        self.obs, self.actions = batch.obs.numpy(), batch.actions.numpy().astype(np.int64)
        self.log_p0 = old.numpy()

    def log_prob(self, idx: np.ndarray):
        n, n_actions = idx.size, self.eye.shape[0]
        f, cache = self.trainer.net.forward(joint_inputs(self.obs[idx], self.eye).reshape(n * n_actions, -1))
        log_pi = D.log_softmax(self.alpha * f.reshape(n, n_actions))
        rows, taken = np.arange(n), self.actions[idx]
        return log_pi[rows, taken], (idx, cache, log_pi, rows, taken)

    def backward(self, state, g_logp: np.ndarray, kl_coef: float, ent_coef: float) -> None:
        """Gradients of ``sum(g_logp * logp) + kl_coef * sum KL(old || new) - ent_coef * mean H``."""
        idx, cache, log_pi, rows, taken = state
        g = D.log_softmax_grad(log_pi, rows, taken, g_logp)
        if kl_coef:
            g += kl_coef * D.categorical_kl_grad(self.log_p0[idx], log_pi)
        if ent_coef:
            g -= (ent_coef / rows.size) * D.categorical_entropy_grad(log_pi)
        self.trainer.net.backward(cache, (self.alpha * g).reshape(-1, 1).astype(np.float32))
