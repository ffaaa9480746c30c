"""Function approximators: the over-parameterised two-layer ReLU network of the paper and a plain MLP.

Both map a batch of input vectors ``x`` of shape ``(..., in_dim)`` to ``(..., out_dim)``.
Every network exposes ``project()``, called after each optimiser step; for the two-layer network
it keeps the weights inside the ball ``D = {theta : ||theta - theta_init|| <= radius}`` (Sec. 2),
for the MLP it does nothing.

Each forward pass is written once (``relu_forward``, ``mlp_forward``: a first layer and the rest)
on primitives of an array backend: ``TORCH`` for the modules' ``forward`` (autograd, the NPG and
energy-policy updates), ``NUMPY`` for their NumPy twins (``tops.models.fast.NumpyNet``: the
sampling loop and the training kernels).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from ..config import CHOICES, MAX_LAYER_WEIGHTS

NET_KINDS = CHOICES["net"]  # "overparam", "mlp"


class TwoLayerReLU(nn.Module):
    """``f(x; theta) = m^-1/2 sum_v b_v ReLU(x . theta_v)`` (Eq. 4), only ``theta`` trained.

    ``theta_v ~ N(0, I/d)`` and ``b_v ~ Unif{-1, +1}`` (Eq. 5). With ``symmetric=True`` the second
    half of the neurons copies the first half with opposite output signs, so ``f == 0`` at
    initialisation (the usual doubling trick of the NTK literature): the policy starts exactly
    uniform and the critic at zero, and the features still span what the random ones span.
    ``input_bias`` appends a constant 1 to the input so the network is not forced through the
    origin (the paper's inputs are one-hot or normalised; harmless either way).
    """

    def __init__(
        self,
        in_dim: int,
        out_dim: int = 1,
        width: int = 256,
        radius: float | None = None,
        symmetric: bool = True,
        input_bias: bool = True,
        generator: torch.Generator | None = None,
    ) -> None:
        super().__init__()
        if width < 2 or (symmetric and width % 2):
            raise ValueError(f"width must be >= 2 (and even when symmetric), got {width}")
        if radius is not None and not radius > 0:
            raise ValueError(f"radius must be positive or None, got {radius}")
        self.in_dim, self.out_dim, self.width = in_dim, out_dim, width
        self.radius = radius
        self.input_bias = input_bias
        d = in_dim + int(input_bias)
        half = width // 2 if symmetric else width
        theta = torch.randn(half, d, generator=generator) / math.sqrt(d)
        b = torch.randint(0, 2, (half, out_dim), generator=generator).float() * 2 - 1
        if symmetric:
            theta = torch.cat([theta, theta])
            b = torch.cat([b, -b])
        self.theta = nn.Parameter(theta)
        self.register_buffer("theta_init", theta.clone())
        self.register_buffer("b", b / math.sqrt(width))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """``f(x; theta)`` of Eq. 4, ``(..., out_dim)``."""
        return relu_forward(x, self.theta, self.b, self.input_bias, TORCH)

    def project(self) -> None:
        """Project ``theta`` onto the ball of radius ``radius`` around its initialisation."""
        project_to_ball(self.theta.detach().numpy(), self.theta_init.numpy(), self.radius)

    def distance_from_init(self) -> float:
        """``||theta - theta_init||``: how far training moved the weights (``radius`` bounds it)."""
        return float((self.theta.detach() - self.theta_init).norm())


class MLP(nn.Module):
    """Tanh MLP with orthogonal initialisation (the released TOPS code and SB3 use 64x64)."""

    def __init__(
        self,
        in_dim: int,
        out_dim: int = 1,
        hidden: tuple[int, ...] = (64, 64),
        output_gain: float = 1.0,
        generator: torch.Generator | None = None,
    ) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        sizes = (in_dim, *hidden)
        for a, b in zip(sizes[:-1], sizes[1:]):
            layers += [nn.Linear(a, b), nn.Tanh()]
        layers.append(nn.Linear(sizes[-1], out_dim))
        self.body = nn.Sequential(*layers)
        gains = [math.sqrt(2)] * len(hidden) + [output_gain]
        linears = [m for m in self.body if isinstance(m, nn.Linear)]
        with torch.no_grad():
            for lin, gain in zip(linears, gains):
                _orthogonal_(lin.weight, gain, generator)
                lin.bias.zero_()
        self.in_dim, self.out_dim = in_dim, out_dim

    def layers(self) -> list[tuple[torch.Tensor, torch.Tensor]]:
        """``(weight, bias)`` of each linear layer, in order (tanh between them)."""
        return [(m.weight, m.bias) for m in self.body if isinstance(m, nn.Linear)]

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """The network's output at ``x``, ``(..., out_dim)``."""
        return mlp_forward(x, self.layers(), TORCH)

    def project(self) -> None:
        """Nothing: the MLP's weights are unconstrained."""
        return None


def _orthogonal_(w: torch.Tensor, gain: float, generator: torch.Generator | None) -> None:
    # nn.init.orthogonal_ takes a generator only in recent torch; do it by hand to stay seedable.
    rows, cols = w.shape
    a = torch.randn(max(rows, cols), min(rows, cols), generator=generator)
    q, r = torch.linalg.qr(a)
    q = q * torch.sign(torch.diagonal(r))
    if rows < cols:
        q = q.T
    w.copy_(gain * q[:rows, :cols])


def net_kwargs(cfg, output_gain: float) -> dict:
    """``build_net``'s keywords from a ``Config`` (the network settings), with ``output_gain``."""
    return dict(kind=cfg.net, width=cfg.width, hidden=cfg.hidden, radius=cfg.radius, output_gain=output_gain)


def build_net(
    kind: str,
    in_dim: int,
    out_dim: int,
    *,
    width: int,
    hidden: tuple[int, ...],
    radius: float | None,
    output_gain: float,
    generator: torch.Generator,
) -> nn.Module:
    """Build a network of the configured kind ("overparam" or "mlp"). The config bounds the weights
    between hidden layers; the input and output layers' sizes depend on the task, so they are
    bounded here, before anything is allocated."""
    first, last = (width, width) if kind == "overparam" else (hidden[0], hidden[-1])
    for layer, fan_in, fan_out in (("first", in_dim, first), ("last", last, out_dim)):
        if fan_in * fan_out > MAX_LAYER_WEIGHTS:
            raise ValueError(
                f"the network's {layer} layer would hold {fan_in:,} x {fan_out:,} = {fan_in * fan_out:,} weights "
                f"(more than {MAX_LAYER_WEIGHTS:,}, about {4 * MAX_LAYER_WEIGHTS // 2**20} MiB): its inputs are the "
                f"task's observation (with one-hot actions for a Q critic or a Discrete policy) and its outputs one "
                f"per action dimension; use a smaller observation encoding or a narrower "
                f"{'width' if kind == 'overparam' else 'hidden layer'}")
    if kind == "overparam":
        return TwoLayerReLU(in_dim, out_dim, width=width, radius=radius, generator=generator)
    if kind == "mlp":
        return MLP(in_dim, out_dim, hidden=hidden, output_gain=output_gain, generator=generator)
    raise ValueError(f"unknown network kind {kind!r}; accepted: {', '.join(NET_KINDS)}")


def joint_inputs(obs, eye):
    """``(..., d)`` states -> ``(..., A, d + A)``: every one-hot action (rows of ``eye``) beside
    its state; NumPy arrays or torch tensors (differentiable in ``obs``)."""
    xp = torch if isinstance(obs, torch.Tensor) else np
    lead, a = tuple(obs.shape[:-1]), eye.shape[0]
    return xp.concatenate([xp.broadcast_to(obs[..., None, :], (*lead, a, obs.shape[-1])),
                           xp.broadcast_to(eye, (*lead, a, a))], -1)


# --- the forward passes, once each -----------------------------------------------------------
def _numpy_linear(x: np.ndarray, w: np.ndarray, c: np.ndarray | None) -> np.ndarray:
    out = np.dot(x, w.T)  # np.dot: less call overhead than @ on the sampling loop's one-row batches
    if c is not None:
        out += c
    return out


def _with_one(x):
    """``x`` with a constant 1 appended to each input (the input bias of Eq. 4's network)."""
    if isinstance(x, torch.Tensor):
        return torch.cat([x, torch.ones_like(x[..., :1])], dim=-1)
    return np.concatenate([x, np.ones((*x.shape[:-1], 1), x.dtype)], -1)


BIG = 8192  # from this many elements an activation runs in torch's vectorised kernels


def _relu_inplace(z: np.ndarray) -> np.ndarray:
    # exact either way (a max per element); torch's kernel is about 4x NumPy's on large arrays
    if z.size >= BIG:
        torch.from_numpy(z).clamp_min_(0.0)
        return z
    return np.maximum(z, 0.0, out=z)


TORCH = SimpleNamespace(linear=F.linear, with_one=_with_one, matmul=torch.matmul, relu=torch.relu, tanh=torch.tanh)
NUMPY = SimpleNamespace(linear=_numpy_linear, with_one=_with_one, matmul=np.dot, relu=_relu_inplace,
                        tanh=lambda z: np.tanh(z, out=z))


def _stacked_linear(x: np.ndarray, w: np.ndarray, c: np.ndarray | None) -> np.ndarray:
    out = np.matmul(x, w.transpose(0, 2, 1))
    if c is not None:
        out += c[:, None, :]
    return out


STACKED = SimpleNamespace(linear=_stacked_linear, with_one=_with_one, matmul=np.matmul, relu=_relu_inplace,
                          tanh=NUMPY.tanh)
"""The primitives of each backend: ``linear(x, w, c) = x w^T + c``, ``with_one(x)`` (a constant
1 appended to each input), ``matmul`` and the activations. NUMPY's activations overwrite their
argument, which in the definitions below is always a pre-activation just computed (a ReLU's kept
``z`` then holds ``ReLU(z)``: the same sign pattern, all its backward pass reads). ``STACKED``
runs ``K`` networks of one shape at once (several seeds in lockstep, ``tops.runs.lockstep``): inputs
``(K, B, d)``, every weight stacked along a leading seed axis; each seed's slice is computed by
the same BLAS call on the same shapes as alone, so its numbers do not depend on ``K``."""


def relu_inputs(x, input_bias: bool, ops):
    """The network's input: ``x``, with a constant 1 appended under ``input_bias`` (its weights are
    ``theta``'s last column)."""
    return ops.with_one(x) if input_bias else x


def relu_rest(z, b, ops, keep: list | None = None):
    """Eq. 4 from the pre-activations on: ``m^-1/2 sum_v b_v ReLU(z_v)`` (``b`` holds the scale)."""
    if keep is not None:
        keep.append(z)
    return ops.matmul(ops.relu(z), b)


def relu_forward(x, theta, b, input_bias: bool, ops, keep: list | None = None):
    """``TwoLayerReLU``'s forward pass; ``keep`` collects what a backward pass needs (the input
    with its constant 1, ``z``)."""
    x = relu_inputs(x, input_bias, ops)
    if keep is not None:
        keep.append(x)
    return relu_rest(ops.linear(x, theta, None), b, ops, keep)


def mlp_rest(z, layers: list, ops, keep: list | None = None):
    """``MLP`` from the first layer's pre-activation on: tanh, then each further ``(weight, bias)``."""
    for w, c in layers:
        h = ops.tanh(z)
        if keep is not None:
            keep.append(h)
        z = ops.linear(h, w, c)
    return z


def mlp_forward(x, layers: list, ops, keep: list | None = None):
    """``MLP``'s forward pass over its ``(weight, bias)`` layers; ``keep`` collects each linear
    layer's input (what a backward pass needs)."""
    if keep is not None:
        keep.append(x)
    w, c = layers[0]
    return mlp_rest(ops.linear(x, w, c), layers[1:], ops, keep)


def project_to_ball(theta: np.ndarray, theta_init: np.ndarray, radius: float | None) -> None:
    """Project ``theta`` (in place) onto the ball ``D = {||theta - theta_init|| <= radius}`` (Sec. 2);
    ``radius=None``: no constraint. ``theta`` may be a view of a module's parameter memory."""
    if radius is None:
        return
    delta = theta - theta_init
    norm = float(np.sqrt((delta * delta).sum()))
    if norm > radius:
        theta[...] = theta_init + delta * (radius / norm)


def project_all(module: nn.Module) -> None:
    """Call ``project()`` on every sub-network that has one."""
    for m in module.modules():
        if m is not module and isinstance(m, (TwoLayerReLU, MLP)):
            m.project()
