"""NumPy twins of the networks and training kernels for the hot minibatch loops: the PPO surrogate
of both policies (Gaussian and energy-based), the energy PPO's regression (Eq. 12), the V critic's
regression and the Q critics' TD fits (TOPS, MVPI and VARAC's moment critics), and the forward
passes of the sampling and evaluation loops. The losses they minimise are ``tops.models.losses``,
the distributions ``tops.models.distributions``; here are the network's backward pass, gradient
clipping and Adam, each defined once.

A minibatch step of a 64x64 network on 64 rows is a few dozen tiny array operations. Through
torch autograd and ``torch.optim`` each one pays several microseconds of dispatch, and one
clipped-surrogate step of actor plus critic cost about 2.5 ms here; the same arithmetic written
out in NumPy costs a fraction of that. The kernels run on the *same* parameter memory as the
torch modules (NumPy views of each parameter, ``ParamViews``; no parameter is re-pointed), so
saving, loading, ``deepcopy``, the NPG actors and everything else keep using the torch modules
unchanged. The forward passes are the networks' own (``tops.models.nets``), on NumPy arrays.

These kernels are the only production path of those loops (so an agent's numerics and its
checkpoint format never depend on a switch). The engine was chosen by measurement: one PPO
minibatch step of a 64x64 policy and critic took about 150 us here on these kernels, 180 us
through ``torch.func`` with ``torch.compile`` (after 29 s of compilation cold, 4 s warm) and 900 us
in eager torch. ``tests/unit/test_fast.py`` holds torch reference losses and checks the kernels'
gradients against autograd and the optimiser against ``torch.optim.Adam``.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
import torch
from torch import nn

from .nets import (MLP, NUMPY, STACKED, TwoLayerReLU, mlp_forward, mlp_rest, project_to_ball, relu_forward,
                   relu_rest)


def clip_grad_norm(grads: list, max_norm: float | None) -> None:
    """Scale ``grads`` (NumPy arrays or torch tensors, in place) so that their joint norm is at
    most ``max_norm``, as ``torch.nn.utils.clip_grad_norm_`` does (``max_norm / (norm + 1e-6)``)."""
    if max_norm is None:
        return
    norm = float(sum(float((g * g).sum()) for g in grads)) ** 0.5
    coef = max_norm / (norm + 1e-6)
    if coef < 1.0:
        for g in grads:
            g *= coef


class ParamViews:
    """NumPy views of ``params``' own memory (``views``) and one flat float32 gradient buffer of
    the same layout (``grad``, with per-parameter ``grad_views``).

    Nothing is re-pointed: the views are re-read by ``refresh`` whenever a parameter's storage
    changed (a ``deepcopy`` of the module, ``.to()``, an assigned ``.data``), so a kernel always
    trains the module's own tensors. Every kernel entry point (``Trainer.fit``,
    ``Trainer.forward``, an actor's update) refreshes first."""

    def __init__(self, params: list[nn.Parameter]):
        self.params = list(params)
        self.slices, off = [], 0
        for p in self.params:
            self.slices.append(slice(off, off + p.numel()))
            off += p.numel()
        self.grad = np.zeros(off, np.float32)
        self.grad_views = [self.grad[s].reshape(p.shape) for s, p in zip(self.slices, self.params)]
        self._key: tuple[int, ...] | None = None
        self.views: list[np.ndarray] = []
        self.refresh()

    def __getstate__(self) -> dict:  # a copy (deepcopy, pickle) gets views of its own, never copies of views
        return {"params": self.params, "slices": self.slices, "grad": self.grad}

    def __setstate__(self, state: dict) -> None:
        self.params, self.slices, self.grad = state["params"], state["slices"], state["grad"]
        self.grad_views = [self.grad[s].reshape(p.shape) for s, p in zip(self.slices, self.params)]
        self._key, self.views = None, []

    def refresh(self) -> "ParamViews":
        key = tuple(p.data_ptr() for p in self.params)
        if key != self._key:
            for p in self.params:
                if p.dtype != torch.float32 or p.device.type != "cpu":
                    raise TypeError(f"the NumPy kernels train float32 CPU parameters; a parameter of shape "
                                    f"{tuple(p.shape)} is {p.dtype} on {p.device}")
            self.views = [p.detach().numpy() for p in self.params]
            self._key = key
        return self

    def clip_grad(self, max_norm: float | None) -> None:
        """``clip_grad_norm`` on the flat gradient."""
        clip_grad_norm([self.grad], max_norm)


class NumpyAdam:
    """``torch.optim.Adam`` (no weight decay, no amsgrad) on ``ParamViews``: flat moments, the
    step applied to each parameter's view.

    Its ``state_dict`` holds the step count and both moment vectors as tensors, so checkpoints
    keep it with ``weights_only`` loading."""

    def __init__(self, params: ParamViews, lr: float, betas=(0.9, 0.999), eps: float = 1e-8):
        self.p, self.lr, self.betas, self.eps = params, float(lr), betas, float(eps)
        self.m = np.zeros_like(params.grad)
        self.v = np.zeros_like(params.grad)
        self.t = 0
        self._tmp = np.empty_like(params.grad)

    def step(self) -> None:
        self.p.refresh()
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
        for view, s in zip(self.p.views, self.p.slices):
            view -= tmp[s].reshape(view.shape)

    def state_dict(self) -> dict:
        return {"kind": "numpy-adam", "t": self.t, "lr": self.lr,
                "m": torch.from_numpy(self.m.copy()), "v": torch.from_numpy(self.v.copy())}

    def load_state_dict(self, d: dict) -> None:
        """Load a ``state_dict``, or the equivalent state of a ``torch.optim.Adam`` over the same
        parameters in the same order (older tops trained the energy PPO's regression with it)."""
        if d.get("kind") != "numpy-adam":
            d = _from_torch_adam(d, self.p)
        self.t, self.lr = int(d["t"]), float(d["lr"])
        self.m[:] = d["m"].numpy()
        self.v[:] = d["v"].numpy()


def _from_torch_adam(d: dict, params: ParamViews) -> dict:
    """A ``torch.optim.Adam`` state over ``params`` as ``NumpyAdam``'s (flat moments, one step
    count); ValueError for anything else."""
    try:
        (group,) = d["param_groups"]
        ids, state = group["params"], d["state"]
        plain = "betas" in group and not (group.get("amsgrad") or group.get("weight_decay") or group.get("maximize"))
        if not plain or len(ids) != len(params.params):
            raise ValueError
        if not state:  # never stepped
            zeros = torch.zeros(params.grad.size)
            return {"t": 0, "lr": group["lr"], "m": zeros, "v": zeros}
        steps = {int(state[i]["step"]) for i in ids}
        if len(steps) != 1:
            raise ValueError
        m = torch.cat([state[i]["exp_avg"].reshape(-1) for i in ids])
        v = torch.cat([state[i]["exp_avg_sq"].reshape(-1) for i in ids])
        if m.numel() != params.grad.size:
            raise ValueError
        return {"t": steps.pop(), "lr": group["lr"], "m": m, "v": v}
    except (KeyError, TypeError, ValueError):
        raise ValueError("this optimiser state was written neither by tops.models.fast.NumpyAdam nor by a "
                         "plain torch.optim.Adam over the same parameters") from None


class NumpyNet:
    """A ``MLP`` or ``TwoLayerReLU`` on NumPy views of its parameters: its own forward pass
    (``tops.models.nets``) keeping what backward needs, and the backward pass, whose gradients go
    into ``ParamViews.grad_views``. ``params`` (default: views of the net's own parameters) may
    hold further parameters after the net's (a policy's log-std)."""

    def __init__(self, net: nn.Module, params: ParamViews | None = None):
        if not isinstance(net, (MLP, TwoLayerReLU)):
            raise TypeError(f"no NumPy twin of {type(net).__name__}; tops.models.nets builds MLP and TwoLayerReLU")
        self.net = net
        self.n = len(list(net.parameters()))
        self.params = params if params is not None else ParamViews(list(net.parameters()))
        self.relu = isinstance(net, TwoLayerReLU)
        if self.relu:
            self.b = net.b.numpy()
            self.theta_init = net.theta_init.numpy()
            self.bias = net.input_bias

    @property
    def w(self) -> list[np.ndarray]:
        return self.params.views[: self.n]

    @property
    def g(self) -> list[np.ndarray]:
        return self.params.grad_views[: self.n]

    def _layers(self, w: list[np.ndarray]) -> list[tuple[np.ndarray, np.ndarray]]:
        return list(zip(w[0::2], w[1::2]))

    def forward(self, x: np.ndarray):
        """``(net(x), cache)`` on the current views (refreshed by the caller's entry point)."""
        keep: list = []
        if self.relu:
            return relu_forward(x, self.w[0], self.b, self.bias, NUMPY, keep), keep
        return mlp_forward(x, self._layers(self.w), NUMPY, keep), keep

    def forward_concat(self, a: np.ndarray, bs: list[np.ndarray]) -> list[np.ndarray]:
        """``forward(concat(a, b))`` for each ``b``, computing ``a``'s share of the first layer once
        (a critic's state part, shared by several action draws)."""
        da, linear = a.shape[1], NUMPY.linear
        if self.relu:  # theta = [state part | action part | bias column]
            theta = self.w[0]
            base = linear(a, theta[:, :da], theta[:, -1] if self.bias else None)
            wb = theta[:, da : theta.shape[1] - int(self.bias)]
            return [relu_rest(base + linear(b, wb, None), self.b, NUMPY) for b in bs]
        (w0, c0), *rest = self._layers(self.w)
        base = linear(a, w0[:, :da], c0)
        return [mlp_rest(base + linear(b, w0[:, da:], None), rest, NUMPY) for b in bs]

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
        if self.relu:
            project_to_ball(self.w[0], self.theta_init, self.net.radius)


class Trainer:
    """What a kernelised update needs for ``net`` (plus ``extra`` parameters after its own, such
    as a policy's log-std): the parameters' views, the NumPy network and its Adam."""

    def __init__(self, net: nn.Module, lr: float, eps: float = 1e-8, extra: tuple[nn.Parameter, ...] = ()):
        self.params = ParamViews([*net.parameters(), *extra])
        self.net = NumpyNet(net, self.params)
        self.opt = NumpyAdam(self.params, lr, eps=eps)

    def forward(self, x: np.ndarray) -> np.ndarray:
        """The network's output at ``x``."""
        self.params.refresh()
        return self.net.forward(x)[0]

    def forward_concat(self, a: np.ndarray, bs: list[np.ndarray]) -> list[np.ndarray]:
        self.params.refresh()
        return self.net.forward_concat(a, bs)

    def fit(self, x: np.ndarray, target: np.ndarray, loss_fn: Callable, max_norm: float | None = None) -> float:
        """One Adam step on ``loss_fn(net(x), target)`` (one output; ``loss_fn`` returns the loss
        and its gradient in the prediction, as ``tops.models.losses`` does); returns the loss."""
        self.params.refresh()
        out, cache = self.net.forward(x)
        loss, grad = loss_fn(out[:, 0], target)
        self.net.backward(cache, grad[:, None])
        self.params.clip_grad(max_norm)
        self.opt.step()
        self.net.project()
        return loss


def stacked_function(nets: list[nn.Module]) -> Callable[[np.ndarray], np.ndarray]:
    """The forward pass of ``K`` networks of one architecture at once, ``(K, B, d) -> (K, B, out)``,
    on a copy of their weights now, stacked along a leading axis (the sampling and evaluation
    loops, whose weights are fixed while they run; ``K = 1`` for one run)."""
    twins = [NumpyNet(n) for n in nets]
    shapes = {tuple(w.shape for w in t.w) for t in twins}
    if len(shapes) != 1 or len({t.relu for t in twins}) != 1:
        raise ValueError("networks stepped in lockstep must share one architecture (kind, widths, inputs)")
    stack = lambda i: np.stack([t.w[i] for t in twins])  # noqa: E731
    if twins[0].relu:
        theta, b, bias = stack(0), np.stack([t.b for t in twins]), twins[0].bias
        return lambda x: relu_forward(x, theta, b, bias, STACKED)
    layers = [(stack(i), stack(i + 1)) for i in range(0, twins[0].n, 2)]
    return lambda x: mlp_forward(x, layers, STACKED)


def trainer(net: nn.Module, lr: float, eps: float = 1e-8, extra: tuple[nn.Parameter, ...] = ()) -> Trainer:
    """A ``Trainer`` for ``net`` (any network ``tops.models.nets.build_net`` makes)."""
    if not isinstance(net, (MLP, TwoLayerReLU)):
        raise TypeError(f"no NumPy training kernel for {type(net).__name__}; tops.models.nets builds MLP and TwoLayerReLU")
    return Trainer(net, lr, eps, extra)
