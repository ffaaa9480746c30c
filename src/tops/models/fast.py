"""NumPy training kernels for the hot minibatch loops: the PPO surrogate of the Gaussian policy,
the V critic's regression and the Q critics' TD fits (TOPS, MVPI and VARAC's moment critics).

A minibatch step of a 64x64 network on 64 rows is a few dozen tiny array operations. Through
torch autograd and ``torch.optim`` each one pays several microseconds of dispatch, and one
clipped-surrogate step of actor plus critic cost about 2.5 ms here; the same arithmetic written
out in NumPy costs a fraction of that. The kernels run on the *same* parameter memory as the
torch modules (the parameters are re-pointed into one flat buffer, which the NumPy views share),
so saving, loading, the NPG actors and everything else keep using the torch modules unchanged.

These kernels are the only production path of those loops (so an agent's numerics and its
checkpoint format never depend on a switch); ``tests/test_fast.py`` holds torch reference losses
and checks the kernels' gradients against autograd and the optimiser against ``torch.optim.Adam``.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import nn

from .nets import MLP, TwoLayerReLU

LOG_2PI = math.log(2 * math.pi)


class FlatParams:
    """Re-points ``params`` into one contiguous float32 buffer: ``flat`` (and ``views``) are
    NumPy views of the torch parameters' memory, ``grad`` a gradient buffer of the same layout."""

    def __init__(self, params: list[nn.Parameter]):
        total = sum(p.numel() for p in params)
        buf = torch.empty(total, dtype=torch.float32)
        self.slices, off = [], 0
        with torch.no_grad():
            for p in params:
                k = p.numel()
                buf[off : off + k].copy_(p.reshape(-1))
                p.data = buf[off : off + k].view_as(p)
                self.slices.append(slice(off, off + k))
                off += k
        self.params = params
        self.flat = buf.numpy()
        self.grad = np.zeros_like(self.flat)
        self.views = [self.flat[s].reshape(p.shape) for s, p in zip(self.slices, params)]
        self.grad_views = [self.grad[s].reshape(p.shape) for s, p in zip(self.slices, params)]

    def clip_grad(self, max_norm: float | None) -> None:
        """``nn.utils.clip_grad_norm_`` on the flat gradient."""
        if max_norm is None:
            return
        norm = float(np.sqrt(self.grad @ self.grad))
        coef = max_norm / (norm + 1e-6)
        if coef < 1.0:
            self.grad *= coef


class NumpyAdam:
    """``torch.optim.Adam`` (no weight decay, no amsgrad) on a ``FlatParams`` buffer.

    Its ``state_dict`` holds the step count and both moment vectors as tensors, so checkpoints
    keep it with ``weights_only`` loading."""

    def __init__(self, flat: FlatParams, lr: float, betas=(0.9, 0.999), eps: float = 1e-8):
        self.p, self.lr, self.betas, self.eps = flat, float(lr), betas, float(eps)
        self.m = np.zeros_like(flat.flat)
        self.v = np.zeros_like(flat.flat)
        self.t = 0
        self._tmp = np.empty_like(flat.flat)

    def step(self) -> None:
        b1, b2 = self.betas
        g, m, v, tmp = self.p.grad, self.m, self.v, self._tmp
        self.t += 1
        m *= b1
        m += (1 - b1) * g
        v *= b2
        np.multiply(g, g, out=tmp)
        tmp *= 1 - b2
        v += tmp
        step_size = self.lr / (1 - b1**self.t)
        np.sqrt(v, out=tmp)
        tmp /= np.sqrt(1 - b2**self.t)
        tmp += self.eps
        np.divide(m, tmp, out=tmp)
        tmp *= step_size
        self.p.flat -= tmp

    def state_dict(self) -> dict:
        return {"kind": "numpy-adam", "t": self.t, "lr": self.lr,
                "m": torch.from_numpy(self.m.copy()), "v": torch.from_numpy(self.v.copy())}

    def load_state_dict(self, d: dict) -> None:
        if d.get("kind") != "numpy-adam":
            raise ValueError("this optimiser state was not written by tops.models.fast.NumpyAdam")
        self.t, self.lr = int(d["t"]), float(d["lr"])
        self.m[:] = d["m"].numpy()
        self.v[:] = d["v"].numpy()


class NumpyNet:
    """Forward (keeping what backward needs) and backward of a ``MLP`` or ``TwoLayerReLU`` on
    the NumPy views of its parameters; gradients go into ``FlatParams.grad_views``."""

    def __init__(self, net: nn.Module, views: list[np.ndarray], grad_views: list[np.ndarray]):
        self.net, self.w, self.g = net, views, grad_views
        self.relu = isinstance(net, TwoLayerReLU)
        if self.relu:
            self.b = net.b.numpy()
            self.theta_init = net.theta_init.numpy()
            self.bias = net.input_bias

    def forward(self, x: np.ndarray):
        if self.relu:
            theta = self.w[0]
            z = x @ theta[:, :-1].T + theta[:, -1] if self.bias else x @ theta.T
            h = np.maximum(z, 0.0)
            return h @ self.b, (x, z)
        hs = [x]
        w = self.w
        for i in range(0, len(w) - 2, 2):
            z = hs[-1] @ w[i].T
            z += w[i + 1]
            hs.append(np.tanh(z, out=z))
        return hs[-1] @ w[-2].T + w[-1], hs

    def forward_concat(self, a: np.ndarray, bs: list[np.ndarray]) -> list[np.ndarray]:
        """``forward(concat(a, b))`` for each ``b``, computing ``a``'s share of the first layer once
        (a critic's state part, shared by several action draws)."""
        w0 = self.w[0]
        da = a.shape[1]
        base = np.dot(a, w0[:, :da].T)
        if self.relu:
            if self.bias:
                base += w0[:, -1]
            wb = w0[:, da : w0.shape[1] - int(self.bias)].T
            return [np.dot(np.maximum(base + np.dot(b, wb), 0.0), self.b) for b in bs]
        base += self.w[1]
        wb, out = w0[:, da:].T, []
        for b in bs:
            h = np.tanh(base + np.dot(b, wb))
            for i in range(2, len(self.w) - 2, 2):
                h = np.tanh(np.dot(h, self.w[i].T) + self.w[i + 1])
            out.append(np.dot(h, self.w[-2].T) + self.w[-1])
        return out

    def backward(self, cache, g_out: np.ndarray) -> None:
        """Write ``d loss / d params`` for ``g_out = d loss / d output`` (rows summed)."""
        if self.relu:
            x, z = cache
            gz = (g_out @ self.b.T) * (z > 0)
            gt = self.g[0]
            if self.bias:
                np.matmul(gz.T, x, out=gt[:, :-1])
                gt[:, -1] = gz.sum(0)
            else:
                np.matmul(gz.T, x, out=gt)
            return
        hs, w, g = cache, self.w, self.g
        gz = g_out
        for i in range(len(w) - 2, -1, -2):
            h_in = hs[i // 2]
            np.matmul(gz.T, h_in, out=g[i])
            g[i + 1][:] = gz.sum(0)
            if i:
                gz = (gz @ w[i]) * (1.0 - h_in * h_in)

    def project(self) -> None:
        """``TwoLayerReLU.project`` on the views."""
        if not self.relu or self.net.radius is None:
            return
        theta = self.w[0]
        delta = theta - self.theta_init
        norm = float(np.sqrt((delta * delta).sum()))
        if norm > self.net.radius:
            theta[:] = self.theta_init + delta * (self.net.radius / norm)


class Trainer:
    """What a kernelised update needs for ``net`` (plus ``extra`` parameters after its own, such
    as a policy's log-std): the shared flat buffer, the NumPy network and its Adam."""

    def __init__(self, net: nn.Module, lr: float, eps: float = 1e-8, extra: tuple[nn.Parameter, ...] = ()):
        n_own = len(list(net.parameters()))
        self.flat = FlatParams([*net.parameters(), *extra])
        self.net = NumpyNet(net, self.flat.views[:n_own], self.flat.grad_views[:n_own])
        self.opt = NumpyAdam(self.flat, lr, eps=eps)

    def regress(self, x: np.ndarray, target: np.ndarray, max_norm: float | None = None) -> float:
        """One step on ``0.5 * mean((net(x) - target)^2)`` (one output); returns the loss."""
        out, cache = self.net.forward(x)
        err = (out[:, 0] - target).astype(np.float32)
        self.net.backward(cache, (err / err.shape[0])[:, None])
        self.flat.clip_grad(max_norm)
        self.opt.step()
        self.net.project()
        return 0.5 * float(err @ err) / err.shape[0]


def trainer(net: nn.Module, lr: float, eps: float = 1e-8, extra: tuple[nn.Parameter, ...] = ()) -> Trainer:
    """A ``Trainer`` for ``net`` (any network ``tops.models.nets.build_net`` makes)."""
    if not isinstance(net, (MLP, TwoLayerReLU)):
        raise TypeError(f"no NumPy training kernel for {type(net).__name__}; tops.models.nets builds MLP and TwoLayerReLU")
    return Trainer(net, lr, eps, extra)
