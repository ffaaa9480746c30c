"""Proximal policy optimisation actors.

* ``EnergyPPO`` - neural PPO of Eq. 12 for the energy-based policy: regress ``f_theta`` by SGD
  onto the closed-form maximiser of the KL-penalised objective (Eq. 3),
  ``f* = (alpha_k f_k + A / beta) / alpha_{k+1}``, ``alpha_{k+1} = alpha_k + 1/beta``.
* ``SurrogatePPO`` - the clipped surrogate (Schulman et al. 2017, as in the released code) or the
  KL-penalty form of Eq. 3, for any policy (Gaussian or energy-based).
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from ..models import fast
from ..models.nets import project_all
from ..models.policies import GaussianPolicy
from ..sampling.batch import minibatches
from .common import Anchor, anchor_of, policy_stats


class EnergyPPO:
    """Eq. 12 with ``pi ∝ exp(alpha f)`` (the paper's ``exp(f / tau)``, ``alpha = 1 / tau``).

    ``alpha_{k+1} f_{k+1} = alpha_k f_k + A / beta`` is the KL-penalised closed form (Eq. 3);
    the regression runs ``actor_epochs`` passes of Adam with step ``actor_lr / alpha_{k+1}``;
    growing ``alpha`` keeps the regression target a bounded average. With every-action advantages
    the regression covers every action of each sampled state; with taken-action advantages only
    the sampled pairs, as in the paper.
    """

    def __init__(self, policy, cfg, generator):
        self.cfg, self.gen = cfg, generator
        self.opt = torch.optim.Adam(policy.parameters(), lr=cfg.actor_lr)

    def anchor(self, policy, batch) -> None:
        return None  # every-action advantages: exact under the current policy, no ratio to correct

    def update(self, policy, batch, adv: torch.Tensor, anchor: None = None) -> dict[str, float]:
        cfg, obs = self.cfg, batch.obs
        old = policy.snapshot(obs)
        alpha = float(policy.alpha)
        alpha_new = alpha + 1.0 / cfg.ppo_beta
        with torch.no_grad():
            f_k = policy.energies(obs)
            if adv.dim() == 1:
                f_k = f_k.gather(-1, batch.actions.long().unsqueeze(-1)).squeeze(-1)
            target = (alpha * f_k + adv / cfg.ppo_beta) / alpha_new  # Eq. 12
        # The target moves f by (A - f_k) / (beta alpha_{k+1}): shrinking with alpha, while the logits
        # amplify any fitting error by alpha. Scaling Adam's step by 1/alpha keeps the fit's relative
        # precision constant (a fixed step would leave noise of size lr * alpha in the logits).
        for group in self.opt.param_groups:
            group["lr"] = cfg.actor_lr / alpha_new
        for idx in minibatches(len(batch), cfg.actor_minibatch, cfg.actor_epochs, self.gen):
            pred = policy.energies(obs[idx])
            if adv.dim() == 1:
                pred = pred.gather(-1, batch.actions[idx].long().unsqueeze(-1)).squeeze(-1)
            loss = (pred - target[idx]).pow(2).mean()
            self.opt.zero_grad(set_to_none=True)
            loss.backward()
            self.opt.step()
            project_all(policy)
        policy.alpha.fill_(alpha_new)
        return policy_stats(policy, old, obs) | {"alpha": alpha_new}


class SurrogatePPO:
    """Clipped surrogate (``ppo_loss="clip"``) or KL penalty ``beta KL(pi_old || pi)`` (``"kl"``).

    For the Gaussian policy the minibatch loop runs as a NumPy kernel (``tops.models.fast``): the same
    loss, gradient, clipping and Adam step, without per-operation torch dispatch; the energy policy
    runs the same loop in torch (``surrogate_epochs``). As in Stable-Baselines3, the ``target_kl``
    stop is checked on each minibatch before its optimiser step.

    With an ``anchor`` (MVPI's inner rounds) the ratios, the clip, the KL penalty and the
    ``target_kl`` stop are measured from the policy that collected the batch, not from the policy
    at the start of this call: each round is then more epochs of one PPO update, importance-weighted
    to the sampling policy."""

    def __init__(self, policy, cfg, generator):
        self.cfg, self.gen = cfg, generator
        if isinstance(policy, GaussianPolicy):
            self.fast = fast.trainer(policy.mean, cfg.actor_lr, 1e-5, (policy.log_std,))
            self.opt = self.fast.opt
        else:
            self.fast = None
            self.opt = torch.optim.Adam(policy.parameters(), lr=cfg.actor_lr, eps=1e-5)

    def anchor(self, policy, batch) -> Anchor:
        return anchor_of(policy, batch, 1.5 * self.cfg.target_kl)

    def update(self, policy, batch, adv: torch.Tensor, anchor: Anchor | None = None) -> dict[str, float]:
        obs, actions = batch.obs, batch.actions
        if adv.dim() == 2:  # every-action advantages: the surrogate needs the taken action's
            adv = adv.gather(-1, actions.long().unsqueeze(-1)).squeeze(-1)
        if anchor is None:
            anchor = anchor_of(policy, batch, float("inf"))
        if self.fast is not None:
            epochs, stopped = self._gaussian_numpy(batch, adv, anchor.snapshot, anchor.logp)
        else:
            epochs, stopped = surrogate_epochs(policy, self.opt, self.cfg, self.gen, batch, adv, anchor.snapshot,
                                               anchor.logp)
        return policy_stats(policy, anchor.snapshot, obs) | {"actor_epochs_run": epochs, "kl_stop": float(stopped)}

    def _gaussian_numpy(self, batch, adv, old, old_logp) -> tuple[int, bool]:
        """``surrogate_epochs`` for ``GaussianPolicy``, with the gradients written out:
        ``d logp / d mu = z / std`` and ``d logp / d log_std = z^2 - 1`` for ``z = (a - mu) / std``."""
        cfg, net, params = self.cfg, self.fast.net, self.fast.params.refresh()
        obs, actions = batch.obs.numpy(), batch.actions.numpy()
        adv, old_logp = adv.numpy().astype(np.float32), old_logp.numpy()
        mu0, var0 = old[0].numpy(), np.exp(2 * old[1].numpy())
        log_std, g_log_std = params.views[-1], params.grad_views[-1]
        lo, hi = 1 - cfg.clip_range, 1 + cfg.clip_range
        for epoch in range(1, cfg.actor_epochs + 1):
            for idx in minibatches(len(batch), cfg.actor_minibatch, 1, self.gen):
                idx = idx.numpy()
                a = adv[idx]
                if cfg.normalize_advantage and a.size > 1:
                    a = (a - a.mean()) / (a.std(ddof=1) + 1e-8)
                mu, cache = net.forward(obs[idx])
                inv_std = np.exp(-log_std)
                z = (actions[idx] - mu) * inv_std
                log_ratio = (-0.5 * z * z - log_std).sum(1) - (old_logp[idx] + 0.5 * fast.LOG_2PI * z.shape[1])
                ratio = np.exp(log_ratio)
                if cfg.target_kl is not None and float(((ratio - 1) - log_ratio).mean()) > 1.5 * cfg.target_kl:
                    return epoch, True
                n = a.shape[0]
                if cfg.ppo_loss == "clip":
                    # min(r a, clip(r) a): the gradient flows through whichever is smaller
                    # (on a tie, inside the clip range, both branches carry the same gradient)
                    g_ratio = np.where(ratio * a <= np.clip(ratio, lo, hi) * a, -a / n, 0.0)
                    g_mu_kl = g_ls_kl = 0.0
                else:  # Eq. 3: d/d mu and d/d log_std of beta * mean KL(old || new)
                    var1 = np.exp(2 * log_std)
                    diff = mu0[idx] - mu
                    g_mu_kl = -(cfg.ppo_beta / n) * diff / var1
                    g_ls_kl = (cfg.ppo_beta / n) * (1.0 - (var0 + diff * diff) / var1).sum(0)
                    g_ratio = -a / n
                g_logp = (g_ratio * ratio)[:, None]
                net.backward(cache, (g_logp * z * inv_std + g_mu_kl).astype(np.float32))
                g_log_std[:] = (g_logp * (z * z - 1.0)).sum(0) + g_ls_kl - cfg.ent_coef
                params.clip_grad(cfg.max_grad_norm)
                self.opt.step()
                net.project()
        return cfg.actor_epochs, False


def surrogate_epochs(policy, opt, cfg, generator, batch, adv, old, old_logp) -> tuple[int, bool]:
    """``actor_epochs`` passes of minibatch Adam steps on the clipped (or KL-penalised, Eq. 3)
    surrogate with ratios to ``old_logp``; returns the epochs run and whether ``target_kl``
    stopped them (checked before a minibatch's step, as in Stable-Baselines3)."""
    obs, actions = batch.obs, batch.actions
    for epoch in range(1, cfg.actor_epochs + 1):
        for idx in minibatches(len(batch), cfg.actor_minibatch, 1, generator):
            a = adv[idx]
            if cfg.normalize_advantage and a.numel() > 1:
                a = (a - a.mean()) / (a.std() + 1e-8)
            log_ratio = policy.log_prob(obs[idx], actions[idx]) - old_logp[idx]
            if cfg.target_kl is not None:
                with torch.no_grad():
                    approx_kl = float(((log_ratio.exp() - 1) - log_ratio).mean())
                if approx_kl > 1.5 * cfg.target_kl:
                    return epoch, True
            ratio = torch.exp(log_ratio)
            if cfg.ppo_loss == "clip":
                clipped = torch.clamp(ratio, 1 - cfg.clip_range, 1 + cfg.clip_range)
                loss = -torch.min(ratio * a, clipped * a).mean()
            else:  # Eq. 3
                sub = old[idx] if isinstance(old, torch.Tensor) else (old[0][idx], old[1])
                loss = -(ratio * a).mean() + cfg.ppo_beta * policy.kl(sub, obs[idx])
            if cfg.ent_coef:
                loss = loss - cfg.ent_coef * policy.entropy(obs[idx]).mean()
            opt.zero_grad(set_to_none=True)
            loss.backward()
            nn.utils.clip_grad_norm_(policy.parameters(), cfg.max_grad_norm)
            opt.step()
            project_all(policy)
    return cfg.actor_epochs, False
