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

import numpy as np
import torch

from ..models import batching, fast, stacked
from ..models import distributions as D
from ..models.nets import joint_inputs
from ..models.policies import log_std_grad, log_std_rows
from ..train_stats import ActorStats
from .common import Anchor, anchor_of, conjugate_gradient, fisher_vector_product, policy_stats


class EnergyNPG:
    """Eq. 11 with ``pi ∝ exp(alpha f)``, ``alpha`` the paper's ``tau``.

    With features ``psi = grad f - E_pi grad f`` the update is
    ``alpha_{k+1} = alpha_k + eta`` and
    ``theta_{k+1} = theta_k + (eta / alpha_{k+1}) delta``, ``psi . delta ~ A - f_k`` (centred),
    which is Eq. 11's ``(tau_k theta_k + eta xi) / tau_{k+1}`` with ``xi = theta_k + delta``: to
    first order the logits move by exactly ``eta * A`` (a mirror-descent / soft policy iteration
    step) while ``f`` stays a bounded average of advantages, so ``theta`` stays near its
    initialisation where the network is nearly linear.

    The step runs on the stacked kernels, as ``GaussianNPG``'s does: the surrogate's gradient by
    ``Stack.backward`` through ``f`` at every ``(s, a)`` pair, the Fisher-vector product by
    ``fisher_vector_product`` with the softmax's metric (``softmax_metric``).
    """

    def __init__(self, policy, cfg):
        self.cfg = cfg
        self.trainer = fast.trainer(policy.f, 0.0)  # views only: no Adam here

    def anchor(self, policy, batch) -> Anchor:
        """The policy frozen at the batch, with no trust region of its own (``inf``)."""
        # every-action advantages, exact under the current policy: no ratio to correct and no
        # region of its own (MVPI's inner rounds take theirs from mvpi_max_kl)
        return anchor_of(policy, batch, math.inf)

    def update(self, policy, batch, adv: torch.Tensor, anchor: Anchor | None = None) -> ActorStats:
        """One step of Eq. 11 on ``adv`` (every action or the taken ones), ``alpha`` grown by
        ``npg_step``; the update is exact under the current policy, so ``anchor`` is not used."""
        cfg, obs = self.cfg, batch.obs
        alpha = float(policy.alpha)
        old = policy.snapshot(obs)
        st = stacked.Stack([self.trainer])
        x = joint_inputs(obs.numpy(), policy.eye.numpy())  # (B, A, d): every (s, a) pair
        rows, n_actions, d = x.shape
        cache: list = []
        f = st.forward(x.reshape(1, rows * n_actions, d), cache).reshape(rows, n_actions)
        pi = np.exp(D.log_softmax(alpha * f))
        f_c = f - (pi * f).sum(-1, keepdims=True)
        adv = adv.numpy()
        if adv.ndim == 2:  # every action, weighted by pi: the exact inner expectation
            c = adv - f_c
            w = pi * (c - (pi * c).sum(-1, keepdims=True))
        else:  # the paper's estimator over sampled (s_t, a_t)
            taken = batch.actions.numpy().astype(np.int64)
            w = np.zeros_like(pi)
            w[np.arange(rows), taken] = adv - f_c[np.arange(rows), taken]
        # d logp / d theta = alpha psi and the KL Hessian is alpha^2 E[psi psi^T]: both are divided
        # by alpha, so the least-squares problem (and its damping) is posed on f, independent of alpha
        st.backward(cache, ((w - pi * w.sum(-1, keepdims=True)) / rows).reshape(1, -1, 1).astype(np.float32))
        g = st.grad.copy()

        metric = softmax_metric(pi)

        def damped(v: np.ndarray) -> np.ndarray:
            return fisher_vector_product(st, cache, v, metric) + cfg.cg_damping * v

        delta = conjugate_gradient(damped, g, cfg.cg_iters)
        eta = cfg.npg_step
        st.flat += ((eta / (alpha + eta)) * delta).astype(st.flat.dtype)
        st.project()
        st.scatter()
        policy.alpha.fill_(alpha + eta)
        return policy_stats(policy, old, obs, alpha=alpha + eta)


def softmax_metric(pi: np.ndarray):
    """The Fisher metric of a softmax over ``f``'s outputs at the policy ``pi`` ``(B, A)``:
    ``u -> (diag(pi) - pi pi^T) u / B`` per state, on the ``(1, B * A, 1)`` outputs of a stacked
    pass over every ``(s, a)`` pair (``fisher_vector_product``'s ``metric``)."""
    rows = pi.shape[0]

    def metric(u: np.ndarray) -> np.ndarray:
        u = u.reshape(pi.shape)
        return (pi * (u - (pi * u).sum(-1, keepdims=True)) / rows).reshape(1, -1, 1)

    return metric


class GaussianNPG:
    """Natural gradient with a KL-sized step (Eq. 2, step ``sqrt(2 max_kl / s'Fs)``).

    With an ``anchor`` (MVPI's inner rounds on one batch) the surrogate is importance-weighted to
    the sampling policy, ``mean(pi / pi_anchor * A)``, and the trust region is centred there: the
    step is halved (up to ``BACKTRACK`` times) until ``KL(anchor || pi_new) <= max_kl`` and the
    surrogate improves, else not taken. Repeated rounds then solve the trust-region problem of one
    NPG step more exactly instead of walking away from the data.

    The step runs on the stacked kernels (``natural_step_many``), batched with the other runs of
    a lockstep loop: the Fisher-vector product is written out (``fisher_vector_product``),
    ``F v = J^T diag(1/std^2) J v / N`` over the mean's weights (``J`` the Jacobian of the mean,
    ``Stack.jvp`` and ``Stack.backward``) and ``2 v`` over the log-std, the Hessian of the mean ``KL(pi_old || pi)``
    at ``pi = pi_old``; ``tests/unit/test_npg.py`` checks it against the Fisher of Eq. 1."""

    BACKTRACK = 10

    def __init__(self, policy, cfg):
        self.cfg, self.lam_inputs = cfg, policy.lam_inputs
        self.trainer = fast.trainer(policy.mean, 0.0, extra=(policy.log_std,))  # views only: no Adam here

    def anchor(self, policy, batch) -> Anchor:
        """The policy frozen at the batch, with ``npg_max_kl`` as the trust region."""
        return anchor_of(policy, batch, self.cfg.npg_max_kl)

    def update(self, policy, batch, adv: torch.Tensor, anchor: Anchor | None = None) -> ActorStats:
        """One natural-gradient step of KL size ``npg_max_kl`` on the taken actions' ``adv``;
        with an ``anchor``, importance-weighted to it and backtracked into its trust region."""
        old = policy.snapshot(batch.obs)
        request = NaturalStep(self, batch.obs.numpy(), batch.actions.numpy(), adv.numpy().astype(np.float32), anchor)
        fraction = batching.run(natural_step_many, request.key, request)
        return policy_stats(policy, old, batch.obs, step_fraction=fraction)


class NaturalStep:
    """One ``GaussianNPG`` step's data: the batch, its advantages and the anchor (or None)."""

    def __init__(self, actor: GaussianNPG, obs: np.ndarray, actions: np.ndarray, adv: np.ndarray,
                 anchor: Anchor | None):
        self.actor, self.obs, self.actions, self.adv = actor, obs, actions, adv
        self.anchor = None if anchor is None else (anchor.snapshot[0].numpy(), anchor.snapshot[1].numpy(),
                                                   anchor.logp.numpy(), anchor.limit)
        cfg = actor.cfg
        self.key = (tuple(p.shape for p in actor.trainer.params.params), obs.shape, anchor is None,
                    cfg.cg_iters, cfg.cg_damping, cfg.npg_max_kl, actor.lam_inputs)


def natural_step_many(requests: list[NaturalStep]) -> list[float]:
    """``GaussianNPG`` steps of one shape; returns each one's step fraction (1 without an anchor,
    0 when no step was taken). One member at a time: its conjugate gradient's ``(2048, width)``
    intermediates stay in cache, which ten members' together do not (``benchmarks/update_cost.py``
    measures the difference), and a member's numbers are those of a stack of any size."""
    return [f for r in requests for f in _natural_step([r])]


def _natural_step(requests: list[NaturalStep]) -> list[float]:
    cfg, k = requests[0].actor.cfg, requests[0].actor.lam_inputs
    st = stacked.Stack([r.actor.trainer for r in requests])
    obs, actions = np.stack([r.obs for r in requests]), np.stack([r.actions for r in requests])
    adv = np.stack([r.adv for r in requests])
    anchored = requests[0].anchor is not None
    n = adv.shape[1]
    cache: list = []
    mu = st.forward(obs, cache)
    log_std = log_std_rows(st.views[-1], obs, k).copy()
    z = D.gaussian_z(actions, mu, log_std)
    if anchored:
        mu_a, ls_a, logp_a, limit = (np.stack([r.anchor[i] for r in requests]) for i in range(4))
        ratio = np.exp(D.gaussian_log_prob_z(z, log_std) - logp_a)
        surrogate0 = (adv * ratio).mean(1)  # Eq. 2's surrogate, importance-weighted to the anchor
        w = adv * ratio
    else:
        w = adv  # d/d logp of mean(A logp)
    d_mu, d_log_std = D.gaussian_log_prob_grad(z, log_std)
    g = _gradient(st, cache, (w / n)[..., None] * d_mu, log_std_grad((w / n)[..., None] * d_log_std, obs, k))
    fisher = gaussian_fisher(st, cache, obs, log_std, k)

    def damped_fisher(v: np.ndarray) -> np.ndarray:  # the KL Hessian at pi_old
        return fisher(v) + cfg.cg_damping * v

    s = conjugate_gradient(damped_fisher, g, cfg.cg_iters)
    shs = (s.astype(np.float64) * damped_fisher(s)).sum(1)
    ok = (shs > 0) & np.isfinite(s).all(1)
    step = (np.sqrt(2.0 * cfg.npg_max_kl / np.where(ok, shs, 1.0))[:, None] * s).astype(s.dtype)
    fraction = np.where(ok, 1.0, 0.0)
    if not anchored:
        st.flat[ok] += step[ok]
        st.project(ok)
    else:
        fraction = _backtrack(st, obs, actions, adv, (mu_a, ls_a, logp_a, limit), step, surrogate0, ok,
                              GaussianNPG.BACKTRACK, k)
    st.scatter()
    return [float(f) for f in fraction]


def gaussian_fisher(st, cache: list, obs: np.ndarray, log_std: np.ndarray, lam_inputs: int):
    """``v -> F v``: the Hessian of the mean ``KL(pi_old || pi)`` at ``pi = pi_old`` over the
    Gaussian policies' weights, the network ``st`` having run at ``obs`` ``(K, N, d)`` (``cache``),
    with log-std ``log_std`` at those states (``log_std_rows``). Over the mean's weights it is
    ``J^T diag(1/std^2) J / N``; over the log-std ``2 v``, or for a log-std that reads ``lam_inputs``
    inputs ``phi``, the mean over states of ``2 [1, phi] [1, phi]^T v``."""
    n = obs.shape[1]
    inv_var = np.exp(-2.0 * log_std) / n

    def log_std_block(v: np.ndarray) -> np.ndarray:
        if not lam_inputs:
            return 2.0 * v
        return log_std_grad(2.0 * log_std_rows(v, obs, lam_inputs) / n, obs, lam_inputs)

    return lambda v: fisher_vector_product(st, cache, v, lambda u: u * inv_var, log_std_block(st.split(v)[-1]))


def _gradient(st, cache: list, g_mu: np.ndarray, g_log_std: np.ndarray) -> np.ndarray:
    """``(K, P)``: the weights' gradient for ``d/d mu = g_mu`` (rows summed) and ``d/d log_std``."""
    st.backward(cache, g_mu.astype(np.float32))
    st.grad_views[-1][...] = g_log_std
    return st.grad.copy()


def _backtrack(st, obs, actions, adv, anchor, step, surrogate0, ok, tries: int, k: int) -> np.ndarray:
    """Halve each member's step from ``start + step`` until ``KL(anchor || pi) <= limit`` and the
    importance-weighted surrogate gains; members that never get there stay at ``start``."""
    mu_a, ls_a, logp_a, limit = anchor
    start = st.flat.copy()
    fraction = np.ones(len(ok))
    searching = ok.copy()
    for _ in range(tries):
        if not searching.any():
            break
        st.flat[searching] = start[searching] + (fraction[searching, None] * step[searching]).astype(step.dtype)
        st.project(searching)
        mu = st.forward(obs)
        log_std = log_std_rows(st.views[-1], obs, k)
        logp = D.gaussian_log_prob_z(D.gaussian_z(actions, mu, log_std), log_std)
        gain = (adv * np.exp(logp - logp_a)).mean(1) - surrogate0
        kl = D.gaussian_kl(mu_a, ls_a if k else ls_a[:, None, :], mu, log_std).mean(1)
        accepted = searching & (kl <= limit) & (gain > 0)
        searching &= ~accepted
        st.flat[searching] = start[searching]
        fraction[searching] *= 0.5
    fraction[searching | ~ok] = 0.0
    return fraction
