"""tops.models.losses: each loss against its written-out torch form, each gradient against autograd."""

import numpy as np
import torch

from tops.models import losses

RNG = np.random.default_rng(0)


def test_squared_error_and_its_gradient():
    pred, target = RNG.standard_normal(9).astype(np.float32), RNG.standard_normal(9).astype(np.float32)
    p = torch.tensor(pred, requires_grad=True)
    ref = 0.5 * ((p - torch.tensor(target)) ** 2).mean()
    ref.backward()
    loss, grad = losses.squared_error(pred, target)
    np.testing.assert_allclose(loss, float(ref), rtol=1e-6)
    np.testing.assert_allclose(grad, p.grad.numpy(), rtol=1e-6)


def test_clipped_surrogate_and_its_gradient_in_the_ratio():
    ratio = np.exp(0.4 * RNG.standard_normal(64))
    ratio = ratio[np.abs(np.abs(ratio - 1) - 0.2) > 1e-3]  # no ratio on a clip boundary (a kink)
    adv = RNG.standard_normal(ratio.shape[0])
    r = torch.tensor(ratio, requires_grad=True)
    a = torch.tensor(adv)
    ref = -torch.min(r * a, torch.clamp(r, 0.8, 1.2) * a).mean()
    ref.backward()
    loss, grad = losses.clipped_surrogate(ratio, adv, 0.2)
    np.testing.assert_allclose(loss, float(ref), rtol=1e-12)
    np.testing.assert_allclose(grad, r.grad.numpy(), rtol=1e-12)
    assert (grad == 0).any() and (grad != 0).any()  # both branches were exercised


def test_ratio_surrogate_and_its_gradient():
    ratio, adv = np.exp(RNG.standard_normal(10)), RNG.standard_normal(10)
    r = torch.tensor(ratio, requires_grad=True)
    ref = -(r * torch.tensor(adv)).mean()
    ref.backward()
    loss, grad = losses.ratio_surrogate(ratio, adv)
    np.testing.assert_allclose(loss, float(ref), rtol=1e-12)
    np.testing.assert_allclose(grad, r.grad.numpy(), rtol=1e-12)
