"""The losses of the NumPy training kernels, each written out beside its gradient.

Each returns ``(loss, gradient)``, the gradient with respect to the loss's first argument; the
kernels chain it through the distribution (``tops.models.distributions``) and the network
(``tops.models.stacked``). Arguments may carry leading axes (the members of a stacked kernel):
the mean runs over the last axis, and the loss has the leading shape. ``tests/unit/test_losses.py`` checks every gradient against
autograd of the same loss.
"""

from __future__ import annotations

import numpy as np


def squared_error(pred: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``0.5 mean((pred - target)^2)``: the critics' TD regression (Eq. 13), the V critic's fit to
    its returns and the energy PPO's regression onto the KL-penalised maximiser (Eq. 12)."""
    err = (pred - target).astype(np.float32)
    n = err.shape[-1]
    return 0.5 * (err * err).sum(-1) / n, err / n


def clipped_surrogate(ratio: np.ndarray, adv: np.ndarray, clip_range: float) -> tuple[np.ndarray, np.ndarray]:
    """PPO's clipped surrogate (Schulman et al. 2017, as in the released code),
    ``-mean(min(r A, clip(r, 1 - eps, 1 + eps) A))``, and its gradient in the ratios ``r``: the
    gradient flows through whichever term is smaller (on a tie inside the clip range, both carry
    the same gradient)."""
    n = ratio.shape[-1]
    unclipped, clipped = ratio * adv, np.clip(ratio, 1 - clip_range, 1 + clip_range) * adv
    return -np.minimum(unclipped, clipped).mean(-1), np.where(unclipped <= clipped, -adv / n, 0.0)


def ratio_surrogate(ratio: np.ndarray, adv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``-mean(r A)``: the first term of the KL-penalised objective (Eq. 3); its penalty
    ``beta KL(pi_old || pi)`` is differentiated by the distribution (``*_kl_grad``)."""
    return -(ratio * adv).mean(-1), -adv / ratio.shape[-1]
