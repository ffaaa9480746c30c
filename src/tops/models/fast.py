"""NumPy twins of the networks for the hot loops, on the torch modules' own parameter memory.

``ParamViews`` are NumPy views of a module's parameters (no parameter is re-pointed, so saving,
loading, ``deepcopy``, the NPG actors and everything else keep using the torch modules
unchanged); ``NumpyNet`` runs the network's own forward pass (``tops.models.nets``) on them, for
the critics' evaluations; ``NumpyAdam`` holds a network's Adam state; ``Trainer`` bundles the
three for a network. The training steps themselves (backward pass, clipping, Adam, projection)
are ``tops.models.stacked``'s, over one run or the runs of a lockstep loop.

A minibatch step of a 64x64 network on 64 rows is a few dozen tiny array operations. Through
torch autograd and ``torch.optim`` each one pays several microseconds of dispatch, and one
clipped-surrogate step of actor plus critic cost about 2.5 ms here; the same arithmetic written
out in NumPy costs a fraction of that. The engine was chosen by measurement: one PPO minibatch
step of a 64x64 policy and critic took about 150 us here on NumPy kernels, 180 us through
``torch.func`` with ``torch.compile`` (after 29 s of compilation cold, 4 s warm) and 900 us in
eager torch. These kernels are the only production path of those loops (so an agent's numerics
and its checkpoint format never depend on a switch).
"""

from __future__ import annotations

from typing import Callable

import numpy as np
import torch
from torch import nn

from .nets import MLP, NUMPY, TwoLayerReLU, mlp_forward, relu_forward


class ParamViews:
    """NumPy views of ``params``' own memory (``views``) and their places in one flat vector
    (``slices``, the layout of ``NumpyAdam``'s moments and of a stacked kernel's rows).

    Nothing is re-pointed: the views are re-read by ``refresh`` whenever a parameter's storage
    changed (a ``deepcopy`` of the module, ``.to()``, an assigned ``.data``), so a kernel always
    trains the module's own tensors. Every kernel entry point refreshes first."""

    def __init__(self, params: list[nn.Parameter]):
        self.params = list(params)
        self.slices, off = [], 0
        for p in self.params:
            self.slices.append(slice(off, off + p.numel()))
            off += p.numel()
        self.size = off
        self._key: tuple[int, ...] | None = None
        self.views: list[np.ndarray] = []
        self.refresh()

    def __getstate__(self) -> dict:  # a copy (deepcopy, pickle) gets views of its own, never copies of views
        return {"params": self.params, "slices": self.slices, "size": self.size}

    def __setstate__(self, state: dict) -> None:
        self.params, self.slices = state["params"], state["slices"]
        self.size = state.get("size", sum(s.stop - s.start for s in self.slices))
        self._key, self.views = None, []

    def refresh(self) -> "ParamViews":
        """Re-read the views if a parameter's storage changed (float32 CPU ones only); returns self."""
        key = tuple(p.data_ptr() for p in self.params)
        if key != self._key:
            for p in self.params:
                if p.dtype != torch.float32 or p.device.type != "cpu":
                    raise TypeError(f"the NumPy kernels train float32 CPU parameters; a parameter of shape "
                                    f"{tuple(p.shape)} is {p.dtype} on {p.device}")
            self.views = [p.detach().numpy() for p in self.params]
            self._key = key
        return self


class NumpyAdam:
    """The state of ``torch.optim.Adam`` (no weight decay, no amsgrad) over ``ParamViews``: flat
    moments, one step count, the learning rate; ``tops.models.stacked.Stack.adam`` takes the steps.

    Its ``state_dict`` holds the step count and both moment vectors as tensors, so checkpoints
    keep it with ``weights_only`` loading."""

    def __init__(self, params: ParamViews, lr: float, betas=(0.9, 0.999), eps: float = 1e-8):
        self.p, self.lr, self.betas, self.eps = params, float(lr), betas, float(eps)
        self.m = np.zeros(params.size, np.float32)
        self.v = np.zeros(params.size, np.float32)
        self.t = 0

    def state_dict(self) -> dict:
        """The step count, learning rate and both moments (as tensors), as checkpoints keep them."""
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
            zeros = torch.zeros(params.size)
            return {"t": 0, "lr": group["lr"], "m": zeros, "v": zeros}
        steps = {int(state[i]["step"]) for i in ids}
        if len(steps) != 1:
            raise ValueError
        m = torch.cat([state[i]["exp_avg"].reshape(-1) for i in ids])
        v = torch.cat([state[i]["exp_avg_sq"].reshape(-1) for i in ids])
        if m.numel() != params.size:
            raise ValueError
        return {"t": steps.pop(), "lr": group["lr"], "m": m, "v": v}
    except (KeyError, TypeError, ValueError):
        raise ValueError("this optimiser state was written neither by tops.models.fast.NumpyAdam nor by a "
                         "plain torch.optim.Adam over the same parameters") from None


class NumpyNet:
    """A ``MLP`` or ``TwoLayerReLU`` on NumPy views of its parameters, running its own forward
    pass (``tops.models.nets``). ``params`` (default: views of the net's own parameters) may hold
    further parameters after the net's (a policy's log-std)."""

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

    def forward(self, x: np.ndarray) -> np.ndarray:
        """``net(x)`` on the current views (refreshed by the caller's entry point)."""
        if self.relu:
            return relu_forward(x, self.w[0], self.b, self.bias, NUMPY)
        return mlp_forward(x, list(zip(self.w[0::2], self.w[1::2])), NUMPY)


class Trainer:
    """What a kernelised update needs for ``net`` (plus ``extra`` parameters after its own, such
    as a policy's log-std): the parameters' views, the NumPy network and its Adam state."""

    def __init__(self, net: nn.Module, lr: float, eps: float = 1e-8, extra: tuple[nn.Parameter, ...] = ()):
        self.params = ParamViews([*net.parameters(), *extra])
        self.net = NumpyNet(net, self.params)
        self.opt = NumpyAdam(self.params, lr, eps=eps)

    def forward(self, x: np.ndarray) -> np.ndarray:
        """The network's output at ``x``."""
        self.params.refresh()
        return self.net.forward(x)


def stacked_function(nets: list[nn.Module]) -> Callable[[np.ndarray], np.ndarray]:
    """The forward pass of ``K`` networks of one architecture at once, ``(K, B, d) -> (K, B, out)``,
    on a copy of their weights now (``tops.models.stacked.Stack``'s, the training kernels' own),
    for the sampling and evaluation loops, whose weights are fixed while they run (``K = 1`` for
    one run)."""
    from .stacked import Stack  # the kernels build on this module's views

    return Stack([Trainer(n, 0.0) for n in nets]).forward


def trainer(net: nn.Module, lr: float, eps: float = 1e-8, extra: tuple[nn.Parameter, ...] = ()) -> Trainer:
    """A ``Trainer`` for ``net`` (any network ``tops.models.nets.build_net`` makes)."""
    if not isinstance(net, (MLP, TwoLayerReLU)):
        raise TypeError(f"no NumPy training kernel for {type(net).__name__}; tops.models.nets builds MLP and TwoLayerReLU")
    return Trainer(net, lr, eps, extra)
