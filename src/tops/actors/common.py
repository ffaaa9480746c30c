"""Pieces shared by the actor updates: the Fisher-vector product, conjugate gradient, the anchor
of MVPI's inner rounds and the statistics of a step."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
import torch

from ..train_stats import ActorStats


def fisher_vector_product(st, cache: list, v: np.ndarray, metric: Callable[[np.ndarray], np.ndarray],
                          extra: np.ndarray | None = None) -> np.ndarray:
    """``F v`` for each member's direction ``v`` ``(K, P)``: the Hessian of the mean
    ``KL(pi_old || pi)`` at ``pi = pi_old`` (the Fisher information of Eq. 1) of a policy whose
    network ``st`` (a ``Stack``) computed its output at the states of ``cache``. It is
    ``J^T M J v``: the network's forward-mode derivative along ``v`` (``Stack.jvp``), weighed by
    the Fisher ``metric`` of the policy's output (the Gaussian mean's ``diag(1 / std^2)``, the
    softmax's ``diag(pi) - pi pi^T``, each over the batch's mean), then back through the network
    (``Stack.backward``); ``extra``: the product's part in parameters outside the network (the
    Gaussian log-std's ``2 v``), written into the last parameter's rows."""
    st.backward(cache, metric(st.jvp(cache, v)).astype(np.float32))
    if extra is not None:
        st.grad_views[-1][...] = extra
    return st.grad.copy()


def conjugate_gradient(matvec: Callable[[np.ndarray], np.ndarray], b: np.ndarray, iters: int,
                       tol: float = 1e-10) -> np.ndarray:
    """Solve ``A_k x_k = b_k`` for each row ``k`` of ``b`` ``(K, P)``, each ``A_k`` symmetric
    positive-definite and given only by ``matvec``, ``(K, P) -> (K, P)`` row by row (a stack of
    runs' Fisher matrices). A row stops once its residual is below ``tol``; each row's numbers are
    those of its system solved alone."""
    x = np.zeros_like(b)
    r, p = b.copy(), b.copy()
    rr = _dots(r, r)
    for _ in range(iters):
        go = np.flatnonzero(rr > tol)
        if not go.size:
            break
        ap = matvec(p)[go]
        alpha = rr[go] / _dots(p[go], ap)
        x[go] += (alpha[:, None] * p[go]).astype(b.dtype)
        r[go] -= (alpha[:, None] * ap).astype(b.dtype)
        rr_new = _dots(r[go], r[go])
        p[go] = r[go] + ((rr_new / rr[go])[:, None] * p[go]).astype(b.dtype)
        rr[go] = rr_new
    return x


def _dots(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot products, accumulated in float64."""
    return (a.astype(np.float64) * b.astype(np.float64)).sum(1)


def policy_stats(policy, old, obs: torch.Tensor, **more: float) -> ActorStats:
    """The KL from ``old`` to ``policy`` and ``policy``'s entropy on ``obs``, with an actor's own ``more``."""
    with torch.no_grad():
        return ActorStats(kl=float(policy.kl(old, obs)), entropy=float(policy.entropy(obs).mean()), **more)


@dataclass
class Anchor:
    """The policy that collected a batch, frozen: MVPI's inner rounds on that batch take their
    probability ratios and their trust region from it rather than from the previous round."""

    snapshot: Any  # the distribution's parameters at the batch's states (``policy.snapshot``)
    logp: torch.Tensor  # log-probabilities of the batch's actions
    limit: float  # the trust region: the largest mean KL(anchor || pi) over the batch's states

    def kl(self, policy, obs: torch.Tensor) -> float:
        """Mean ``KL(anchor || policy)`` over the states ``obs``: how far ``policy`` has moved."""
        with torch.no_grad():
            return float(policy.kl(self.snapshot, obs))


def anchor_of(policy, batch, limit: float) -> Anchor:
    """``policy`` frozen at ``batch``'s states and actions, with the trust region ``limit``."""
    with torch.no_grad():
        return Anchor(policy.snapshot(batch.obs), policy.log_prob(batch.obs, batch.actions), float(limit))
