"""The two action distributions, each computation written once.

* the diagonal Gaussian with a state-independent log-std (Box actions);
* the softmax over energies, ``pi(a|s) ∝ exp(alpha f(s, a))`` (Discrete actions, Sec. 2).

Each function runs on NumPy arrays (the sampling loop, the PPO kernels) and on torch tensors (the
modules, whose autograd the NPG actors differentiate): the arithmetic is the same, the module
(``_xp``) is picked from the argument. The gradients the NumPy kernels need are written out beside
the function they differentiate; ``tests/unit/test_distributions.py`` checks each against autograd.
"""

from __future__ import annotations

import math

import numpy as np
import torch

LOG_2PI = math.log(2 * math.pi)


def _xp(x):
    return torch if isinstance(x, torch.Tensor) else np


def _row_max(x):
    return x.max(-1, keepdim=True).values if isinstance(x, torch.Tensor) else x.max(-1, keepdims=True)


def _row_sum(x):
    return x.sum(-1, keepdim=True) if isinstance(x, torch.Tensor) else x.sum(-1, keepdims=True)


# --- diagonal Gaussian --------------------------------------------------------------------
def gaussian_z(actions, mean, log_std):
    """The standardised actions ``z = (a - mu) / std``."""
    return (actions - mean) * _xp(log_std).exp(-log_std)


def gaussian_log_prob(actions, mean, log_std):
    """``log N(a; mu, diag(std^2))`` per row, ``(B,)``."""
    return gaussian_log_prob_z(gaussian_z(actions, mean, log_std), log_std)


def gaussian_log_prob_z(z, log_std):
    """The same from the standardised actions ``z``."""
    return (-0.5 * z * z - log_std).sum(-1) - 0.5 * LOG_2PI * z.shape[-1]


def gaussian_log_prob_grad(z, log_std):
    """``d log p / d mu = z / std`` ``(B, d)`` and ``d log p / d log_std = z^2 - 1`` ``(B, d)``."""
    return z * np.exp(-log_std), z * z - 1.0


def gaussian_kl(mean0, log_std0, mean1, log_std1):
    """``KL(N0 || N1)`` per row, ``(B,)``, summed over the action dimensions."""
    xp = _xp(mean1)
    var0, var1 = xp.exp(2 * log_std0), xp.exp(2 * log_std1)
    diff = mean0 - mean1
    return (log_std1 - log_std0 + (var0 + diff * diff) / (2 * var1) - 0.5).sum(-1)


def gaussian_kl_grad(mean0, log_std0, mean1, log_std1):
    """``d KL(N0 || N1) / d mu1`` ``(B, d)`` and ``/ d log_std1`` ``(B, d)``, per row."""
    var1, diff = np.exp(2 * log_std1), mean0 - mean1
    return -diff / var1, 1.0 - (np.exp(2 * log_std0) + diff * diff) / var1


def gaussian_entropy(log_std):
    """The differential entropy, the same in every state: ``sum(log_std) + d (1 + log 2 pi) / 2``."""
    return (log_std + 0.5 * (1.0 + LOG_2PI)).sum(-1)


def gaussian_entropy_grad(log_std):
    """``d H / d log_std``: one per action dimension."""
    return np.ones_like(log_std)


def gaussian_sample(mean, log_std, noise):
    """``mu + std * noise`` for standard normal ``noise`` of ``mean``'s shape."""
    return mean + noise * _xp(log_std).exp(log_std)


# --- softmax over energies ----------------------------------------------------------------
def log_softmax(logits):
    """``log pi(.|s)`` ``(B, A)`` of logits ``(B, A)`` (shifted by each row's max: no overflow)."""
    xp = _xp(logits)
    shifted = logits - _row_max(logits)
    return shifted - xp.log(_row_sum(xp.exp(shifted)))


def log_softmax_grad(log_pi, taken, g_logp):
    """``d (sum_i g_i log pi(a_i|s_i)) / d logits`` ``(..., A)``: ``g_i (onehot(a_i) - pi_i)``
    (``taken`` and ``g_logp`` of shape ``(...)``)."""
    g = -g_logp[..., None] * np.exp(log_pi)
    at = taken[..., None]
    np.put_along_axis(g, at, np.take_along_axis(g, at, -1) + g_logp[..., None], -1)
    return g


def categorical_kl(log_pi0, log_pi1):
    """``KL(pi0 || pi1)`` per row, the exact sum over actions."""
    return (_xp(log_pi0).exp(log_pi0) * (log_pi0 - log_pi1)).sum(-1)


def categorical_kl_grad(log_pi0, log_pi1):
    """``d KL(pi0 || pi1) / d logits1`` ``(B, A)``: ``pi1 - pi0``."""
    return np.exp(log_pi1) - np.exp(log_pi0)


def categorical_entropy(log_pi):
    """``H(pi) = -sum_a pi log pi`` per row."""
    return -(_xp(log_pi).exp(log_pi) * log_pi).sum(-1)


def categorical_entropy_grad(log_pi):
    """``d H / d logits`` ``(B, A)``: ``-pi (log pi + H)``."""
    pi = np.exp(log_pi)
    return -pi * (log_pi + categorical_entropy(log_pi)[..., None])


def categorical_sample(logits, uniforms):
    """The inverse-CDF draw of ``softmax(logits)`` per row at ``uniforms`` in ``[0, 1)`` (logits
    ``(..., A)``, uniforms ``(...)``)."""
    xp = _xp(logits)
    cdf = xp.cumsum(xp.exp(logits - _row_max(logits)), -1)
    return (cdf < (uniforms * cdf[..., -1])[..., None]).sum(-1).clip(max=logits.shape[-1] - 1)
