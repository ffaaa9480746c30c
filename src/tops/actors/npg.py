"""Natural policy gradient actors.

* ``EnergyNPG`` - neural NPG of Eq. 11 for the energy-based policy: the natural-gradient direction
  is the least-squares fit of the critic's advantage by centred features (compatible function
  approximation, solved by conjugate gradient on the Fisher), and the temperature grows by the step
  size each iteration, ``tau_{k+1} = tau_k + eta``.
* ``GaussianNPG`` - NPG for the Gaussian policy as in the released code: CG on Fisher-vector
  products and a step of KL size ``max_kl`` (``sqrt(2 delta / s'Fs)``).
"""

from __future__ import annotations

import math

import torch

from ..models.nets import project_all
from .common import Anchor, add_to_params, anchor_of, conjugate_gradient, fisher_vector_product, flat_grad, policy_stats


class EnergyNPG:
    """Eq. 11 with ``pi ∝ exp(alpha f)``, ``alpha`` the paper's ``tau``.

    With features ``psi = grad f - E_pi grad f`` the update is
    ``alpha_{k+1} = alpha_k + eta`` and
    ``theta_{k+1} = theta_k + (eta / alpha_{k+1}) delta``, ``psi . delta ~ A - f_k`` (centred),
    which is Eq. 11's ``(tau_k theta_k + eta xi) / tau_{k+1}`` with ``xi = theta_k + delta``: to
    first order the logits move by exactly ``eta * A`` (a mirror-descent / soft policy iteration
    step) while ``f`` stays a bounded average of advantages, so ``theta`` stays near its
    initialisation where the network is nearly linear.
    """

    def __init__(self, policy, cfg):
        self.cfg = cfg
        self.params = [p for p in policy.parameters() if p.requires_grad]

    def anchor(self, policy, batch) -> Anchor:
        # every-action advantages, exact under the current policy: no ratio to correct and no
        # region of its own (MVPI's inner rounds take theirs from mvpi_max_kl)
        return anchor_of(policy, batch, math.inf)

    def update(self, policy, batch, adv: torch.Tensor, anchor: Anchor | None = None) -> dict[str, float]:
        cfg, obs = self.cfg, batch.obs
        alpha = float(policy.alpha)
        old = policy.snapshot(obs)
        pi = old.exp()
        with torch.no_grad():
            f_c = policy.energies(obs)
            f_c = f_c - (pi * f_c).sum(-1, keepdim=True)
        logp = policy.log_probs(obs)
        if adv.dim() == 2:  # every action, weighted by pi: the exact inner expectation
            c = adv - f_c
            c = c - (pi * c).sum(-1, keepdim=True)
            surrogate = (pi * c * logp).sum(-1).mean()
        else:  # the paper's estimator over sampled (s_t, a_t)
            a = batch.actions.long().unsqueeze(-1)
            c = adv - f_c.gather(-1, a).squeeze(-1)
            surrogate = (c * logp.gather(-1, a).squeeze(-1)).mean()
        # grad log pi = alpha * psi, and the KL Hessian is alpha^2 E[psi psi^T]: divide both out so
        # the least-squares problem (and its damping) is posed on f, independent of alpha.
        g = flat_grad(surrogate, self.params) / alpha
        fvp = fisher_vector_product(policy, old, obs, self.params)
        delta = conjugate_gradient(
            lambda v: fvp(v) / alpha**2 + cfg.cg_damping * v, g, cfg.cg_iters
        )
        eta = cfg.npg_step
        add_to_params(self.params, (eta / (alpha + eta)) * delta)
        policy.alpha.fill_(alpha + eta)
        project_all(policy)
        return policy_stats(policy, old, obs) | {"alpha": alpha + eta}


class GaussianNPG:
    """Natural gradient with a KL-sized step (Eq. 2, step ``sqrt(2 max_kl / s'Fs)``).

    With an ``anchor`` (MVPI's inner rounds on one batch) the surrogate is importance-weighted to
    the sampling policy, ``mean(pi / pi_anchor * A)``, and the trust region is centred there: the
    step is halved (up to ``BACKTRACK`` times) until ``KL(anchor || pi_new) <= max_kl`` and the
    surrogate improves, else not taken. Repeated rounds then solve the trust-region problem of one
    NPG step more exactly instead of walking away from the data."""

    BACKTRACK = 10

    def __init__(self, policy, cfg):
        self.cfg = cfg
        self.params = [p for p in policy.parameters() if p.requires_grad]

    def anchor(self, policy, batch) -> Anchor:
        return anchor_of(policy, batch, self.cfg.npg_max_kl)

    def update(self, policy, batch, adv: torch.Tensor, anchor: Anchor | None = None) -> dict[str, float]:
        cfg, obs = self.cfg, batch.obs
        old = policy.snapshot(obs)
        if anchor is None:
            surrogate = (adv * policy.log_prob(obs, batch.actions)).mean()
        else:
            surrogate = (adv * torch.exp(policy.log_prob(obs, batch.actions) - anchor.logp)).mean()
        g = flat_grad(surrogate, self.params)
        fvp = fisher_vector_product(policy, old, obs, self.params)
        damped = lambda v: fvp(v) + cfg.cg_damping * v  # noqa: E731
        s = conjugate_gradient(damped, g, cfg.cg_iters)
        shs = float(s @ damped(s))
        if not (shs > 0 and torch.isfinite(s).all()):
            return policy_stats(policy, old, obs) | {"step_fraction": 0.0}
        step = (2.0 * cfg.npg_max_kl / shs) ** 0.5 * s
        if anchor is None:
            add_to_params(self.params, step)
            project_all(policy)
            return policy_stats(policy, old, obs) | {"step_fraction": 1.0}
        return self._backtrack(policy, batch, adv, anchor, step, float(surrogate.detach()), old)

    def _backtrack(self, policy, batch, adv, anchor: Anchor, step, surrogate0: float, old) -> dict[str, float]:
        obs = batch.obs
        start = [p.detach().clone() for p in self.params]
        fraction = 1.0
        for _ in range(self.BACKTRACK):
            add_to_params(self.params, fraction * step)
            project_all(policy)
            with torch.no_grad():
                gain = float((adv * torch.exp(policy.log_prob(obs, batch.actions) - anchor.logp)).mean()) - surrogate0
            if anchor.kl(policy, obs) <= anchor.limit and gain > 0:
                return policy_stats(policy, old, obs) | {"step_fraction": fraction}
            with torch.no_grad():
                for p, p0 in zip(self.params, start):
                    p.copy_(p0)
            fraction *= 0.5
        return policy_stats(policy, old, obs) | {"step_fraction": 0.0}
