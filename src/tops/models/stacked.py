"""The training kernels, over ``K`` networks of one architecture at once.

Every minibatch loop of training (the critics' fits, the energy PPO's regression, PPO's
surrogate epochs) runs here, for one run (``K = 1``) or for the runs of a lockstep loop
(``tops.models.batching``): a loop gathers its members' weights and Adam moments into stacked
working arrays (``Stack``), runs every minibatch step on them with one call per operation for
all members, and writes them back at its end. Each member's slice is computed by the same
operations on the same shapes whatever ``K`` is (BLAS per slice, reductions within a member),
so a run's numbers do not depend on the company it trains in.

The network's forward pass is ``tops.models.nets``' (``STACKED`` primitives); here are its
backward pass, gradient clipping (as ``torch.nn.utils.clip_grad_norm_``), Adam (as
``torch.optim.Adam``) and the projection onto the ball of Sec. 2, each defined once.
``tests/unit/test_fast.py`` checks them against autograd and ``torch.optim``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch

from . import batching
from .losses import squared_error
from .nets import BIG, STACKED, mlp_forward, project_to_ball, relu_forward, relu_inputs


IN_CACHE = 1 << 16  # hidden-layer elements of one member from which an inference pass goes member by member


class Stack:
    """The parameters, a gradient buffer and the Adam state of ``K`` trainers
    (``tops.models.fast.Trainer``) of one architecture, as stacked working arrays: ``flat``
    ``(K, P)`` with a view per parameter (``views``, ``(K, *shape)``), ``grad`` alike, Adam's
    moments, step counts and learning rates per member. ``scatter`` writes them back."""

    def __init__(self, trainers: list):
        self.trainers = list(trainers)
        first = trainers[0]
        for t in trainers:
            t.params.refresh()
        if len({tuple(p.shape for p in t.params.params) for t in trainers}) != 1:
            raise ValueError("the networks of one stacked kernel must share one architecture (kind, widths, inputs)")
        self.relu, self.n_net = first.net.relu, first.net.n
        self.slices = first.params.slices
        self.shapes = [tuple(p.shape) for p in first.params.params]
        self.flat = np.stack([np.concatenate([v.reshape(-1) for v in t.params.views]) for t in trainers])
        self.m = np.stack([t.opt.m for t in trainers])
        self.v = np.stack([t.opt.v for t in trainers])
        self.t = np.array([t.opt.t for t in trainers], np.int64)
        self.lr = np.array([t.opt.lr for t in trainers], np.float64)
        self.betas, self.eps = first.opt.betas, first.opt.eps
        if self.relu:
            self.b = np.stack([t.net.b for t in trainers])
            self.theta_init = np.stack([t.net.theta_init for t in trainers])
            self.bias, self.radius = first.net.bias, first.net.net.radius
        self._views()

    def _views(self) -> None:
        k = self.flat.shape[0]
        self.grad = np.zeros_like(self.flat)
        self.views = [self.flat[:, s].reshape(k, *shape) for s, shape in zip(self.slices, self.shapes)]
        self.grad_views = [self.grad[:, s].reshape(k, *shape) for s, shape in zip(self.slices, self.shapes)]

    def keep(self, mask: np.ndarray) -> None:
        """Write back the members where ``mask`` is False and go on with the others only."""
        leaving = [t for t, m in zip(self.trainers, mask) if not m]
        self._write([i for i, m in enumerate(mask) if not m], leaving)
        self.trainers = [t for t, m in zip(self.trainers, mask) if m]
        self.flat, self.m, self.v = self.flat[mask], self.m[mask], self.v[mask]
        self.t, self.lr = self.t[mask], self.lr[mask]
        if self.relu:
            self.b, self.theta_init = self.b[mask], self.theta_init[mask]
        self._views()

    def scatter(self) -> None:
        """Write every member's weights and Adam state back to its own trainer."""
        self._write(list(range(len(self.trainers))), self.trainers)

    def _write(self, rows: list[int], trainers: list) -> None:
        for k, t in zip(rows, trainers):
            for view, s, shape in zip(t.params.views, self.slices, self.shapes):
                view[...] = self.flat[k, s].reshape(shape)
            t.opt.m[:], t.opt.v[:], t.opt.t = self.m[k], self.v[k], int(self.t[k])

    # --- the network ------------------------------------------------------------------
    def inputs(self, x: np.ndarray) -> np.ndarray:
        """``x`` as the network reads it (with the input bias's constant 1 appended, for Eq. 4's
        network): a loop that passes the same rows many times prepares them once and passes
        ``prepared=True`` to ``forward``."""
        return relu_inputs(x, self.bias, STACKED) if self.relu else x

    def forward(self, x: np.ndarray, keep: list | None = None, prepared: bool = False) -> np.ndarray:
        """Each member's network on its inputs, ``(K, B, d) -> (K, B, out)`` (``prepared``: ``x``
        from ``inputs``); ``keep`` collects what ``backward`` needs. A pass that keeps nothing and
        whose hidden layer is large runs member by member: a member's intermediates stay in cache,
        where all members' together would not (the same calls per member, so the same numbers)."""
        k = x.shape[0]
        if keep is None and k > 1 and x.shape[1] * self.views[0].shape[1] >= IN_CACHE:
            return np.concatenate([self._forward(x[i : i + 1], slice(i, i + 1), None, prepared) for i in range(k)])
        return self._forward(x, slice(None), keep, prepared)

    def _forward(self, x: np.ndarray, rows: slice, keep: list | None, prepared: bool) -> np.ndarray:
        if self.relu:
            bias = self.bias and not prepared
            return relu_forward(x, self.views[0][rows], self.b[rows], bias, STACKED, keep)
        w = [v[rows] for v in self.views[: self.n_net]]
        return mlp_forward(x, list(zip(w[0::2], w[1::2])), STACKED, keep)

    def backward(self, cache: list, g_out: np.ndarray) -> None:
        """``d loss / d weights`` of each member into ``grad`` for ``g_out = d loss / d output``
        ``(K, B, out)`` (rows summed)."""
        if self.relu:
            x, z = cache  # x with its constant 1 (the bias column's input)
            b_t = self.b.transpose(0, 2, 1)
            # one output (a critic, an energy): the outer product as a broadcast, not a BLAS call
            gz = g_out * b_t if g_out.shape[-1] == 1 else np.matmul(g_out, b_t)
            gz = _relu_backward(gz, z)
            self.grad_views[0][...] = np.matmul(gz.transpose(0, 2, 1), x)
            return
        w, g, gz = self.views, self.grad_views, g_out
        for i in range(self.n_net - 2, -1, -2):
            h_in = cache[i // 2]
            g[i][...] = np.matmul(gz.transpose(0, 2, 1), h_in)
            g[i + 1][...] = gz.sum(1)
            if i:
                gz = np.matmul(gz, w[i]) * (1.0 - h_in * h_in)

    def split(self, flat: np.ndarray) -> list[np.ndarray]:
        """Views of a ``(K, P)`` array in this stack's layout, one ``(K, *shape)`` per parameter."""
        k = flat.shape[0]
        return [flat[:, s].reshape(k, *shape) for s, shape in zip(self.slices, self.shapes)]

    def jvp(self, cache: list, tangent: np.ndarray) -> np.ndarray:
        """``J t``: the derivative of each member's output at the inputs of ``cache`` along a
        direction ``tangent`` ``(K, P)`` of its weights (forward mode), ``(K, B, out)``;
        ``backward`` is its transpose."""
        t = self.split(tangent)
        if self.relu:
            x, z = cache
            dz = _relu_backward(np.matmul(x, t[0].transpose(0, 2, 1)), z)
            return np.matmul(dz, self.b)
        w, dz = self.views, None
        for i in range(0, self.n_net, 2):
            h_in = cache[i // 2]
            d_lin = np.matmul(h_in, t[i].transpose(0, 2, 1)) + t[i + 1][:, None, :]
            dz = d_lin if dz is None else np.matmul(dz * (1.0 - h_in * h_in), w[i].transpose(0, 2, 1)) + d_lin
        return dz

    # --- the step ---------------------------------------------------------------------
    def clip(self, max_norm: float | None) -> None:
        """Scale each member's gradient to a norm of at most ``max_norm`` (None: left as it is)."""
        clip_rows(self.grad, max_norm)

    def adam(self) -> None:
        """One ``torch.optim.Adam`` step (no weight decay, no amsgrad) of every member."""
        b1, b2 = self.betas
        g, m, v = self.grad, self.m, self.v
        self.t += 1
        m *= b1
        m += (1 - b1) * g
        v *= b2
        v += (1 - b2) * (g * g)
        step_size = (self.lr / (1 - b1**self.t))[:, None]
        tmp = np.sqrt(v)
        tmp /= np.sqrt(1 - b2**self.t)[:, None]
        tmp += self.eps
        np.divide(m, tmp, out=tmp)
        tmp *= step_size
        self.flat -= tmp

    def project(self, rows: np.ndarray | None = None) -> None:
        """``TwoLayerReLU.project`` of every member, or of the members where ``rows`` is True
        (Sec. 2's ball around the initialisation)."""
        if self.relu and self.radius is not None:
            k = self.flat.shape[0]
            delta = self.views[0] - self.theta_init
            norm = np.sqrt((delta * delta).reshape(k, -1).sum(1))
            # one pass for all members; those not clearly inside the ball take the member's own test
            near = norm >= self.radius * (1 - 1e-4)
            for i in np.flatnonzero(near if rows is None else near & rows):
                project_to_ball(self.views[0][i], self.theta_init[i], self.radius)

    def step(self, max_norm: float | None) -> None:
        """Clip, Adam, project: what follows every minibatch's backward pass."""
        self.clip(max_norm)
        self.adam()
        self.project()


def _relu_backward(g: np.ndarray, z: np.ndarray) -> np.ndarray:
    """``g`` where ``z > 0``, else 0 (``z`` holds ``ReLU(z)``: the same sign pattern); exact either
    way, torch's fused kernel on large arrays."""
    if g.size >= BIG:
        return torch.ops.aten.threshold_backward(torch.from_numpy(g), torch.from_numpy(z), 0.0).numpy()
    return g * (z > 0)


def clip_rows(grad: np.ndarray, max_norm: float | None) -> None:
    """Scale each row of ``grad`` ``(K, P)`` (a member's whole gradient), in place, to a norm of at
    most ``max_norm``, as ``torch.nn.utils.clip_grad_norm_`` does (``max_norm / (norm + 1e-6)``)."""
    if max_norm is None:
        return
    norm = np.sqrt((grad * grad).sum(1).astype(np.float64))
    coef = max_norm / (norm + 1e-6)
    over = coef < 1.0
    if over.any():
        grad[over] *= coef[over, None].astype(grad.dtype)


def permutations(generators: list[torch.Generator], n: int) -> np.ndarray:
    """One shuffle of ``n`` rows per member, each from its own generator, ``(K, n)``."""
    return np.stack([torch.randperm(n, generator=g).numpy() for g in generators])


def take(x: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Rows ``idx[k]`` of each member's ``x[k]``: ``(K, N, ...)``, ``(K, B)`` -> ``(K, B, ...)``."""
    k, n = x.shape[:2]
    # one np.take over the members' rows laid end to end: 4-25x NumPy's broadcast fancy index here
    rows = (idx + n * np.arange(k)[:, None]).reshape(-1)
    return np.take(x.reshape(k * n, -1), rows, axis=0).reshape(k, idx.shape[1], *x.shape[2:])


HOLDS = ("minibatch", "epoch")


@dataclass
class Bootstrap:
    """A bootstrapped TD target (semi-gradient TD, Eq. 13): ``base + coef * sum_j weights_j
    Q(inputs_j)`` for each row, ``inputs`` ``(N, J, d)`` the next state beside each of ``J``
    actions, ``weights`` ``(N, J)``, with ``Q`` the network being fit. ``hold`` says how long one
    evaluation of it stands: "minibatch" (re-evaluated with the current weights before every
    minibatch step) or "epoch" (at the start of every pass over the rows, fixed during it)."""

    base: np.ndarray
    coef: np.ndarray
    inputs: np.ndarray
    weights: np.ndarray
    hold: str = "minibatch"

    def __post_init__(self) -> None:
        if self.hold not in HOLDS:
            raise ValueError(f"Bootstrap hold must be one of {', '.join(HOLDS)}; got {self.hold!r}")


@dataclass
class Fit:
    """A minibatch regression of one trainer's network (one output) onto ``target``: ``epochs``
    shuffles of the rows of ``x`` (``(N, ..., d)``: every row may hold several inputs), drawn from
    ``generator``, in minibatches of ``size`` rows; one Adam step on ``squared_error`` per
    minibatch, gradients clipped to ``max_norm``."""

    trainer: object
    x: np.ndarray
    target: np.ndarray | Bootstrap
    size: int
    epochs: int
    generator: torch.Generator
    max_norm: float | None = None
    key: tuple = field(init=False)

    def __post_init__(self) -> None:
        boot = isinstance(self.target, Bootstrap)
        self.key = (tuple(p.shape for p in self.trainer.params.params), self.x.shape,
                    self.target.inputs.shape if boot else self.target.shape, self.size, self.epochs, self.max_norm,
                    self.target.hold if boot else None)


def fit(request: Fit) -> float:
    """Run ``request`` (batched with the other runs' of a lockstep loop); returns its mean loss."""
    return batching.run(fit_many, request.key, request)


def fit_many(requests: list[Fit]) -> list[float]:
    """``Fit`` requests of one shape, run together on stacked weights."""
    st = Stack([r.trainer for r in requests])
    first = requests[0]
    x = np.stack([r.x for r in requests])
    boot = isinstance(first.target, Bootstrap)
    hold = first.target.hold if boot else None
    if boot:
        base = np.stack([r.target.base for r in requests])
        coef = np.stack([r.target.coef for r in requests])
        inputs = np.stack([r.target.inputs for r in requests])
        weights = np.stack([r.target.weights for r in requests])
    else:
        target = np.stack([r.target for r in requests])
    x = st.inputs(x)  # once per fit, not once per minibatch
    if boot:
        inputs = st.inputs(inputs)
    k, n = x.shape[0], x.shape[1]
    size = min(first.size, n)

    def bootstrap(nxt, base_, coef_, weights_):
        """The target of rows whose next inputs are ``nxt`` ``(K, B, J, d)``, with the current weights."""
        rows = nxt.shape[1]
        q = st.forward(nxt.reshape(k, -1, nxt.shape[-1]), prepared=True)[..., 0].reshape(k, rows, -1)
        return base_ + coef_ * (q * weights_).sum(-1)

    losses = []
    for _ in range(first.epochs):
        if boot and hold == "epoch":  # the target of this pass, fixed while it runs
            target = bootstrap(inputs, base, coef, weights)
        # one gather per array and epoch; each minibatch is then a contiguous slice of it
        perm = permutations([r.generator for r in requests], n)
        xs = take(x, perm)
        per_step = boot and hold == "minibatch"
        if per_step:
            inputs_p, base_p, coef_p, weights_p = (take(v, perm) for v in (inputs, base, coef, weights))
        else:
            target_p = take(target, perm)
        for i in range(0, n - size + 1, size):
            mb = slice(i, i + size)
            if per_step:
                t = bootstrap(inputs_p[:, mb], base_p[:, mb], coef_p[:, mb], weights_p[:, mb])
            else:
                t = target_p[:, mb].reshape(k, -1)
            xb = xs[:, mb]
            cache: list = []
            out = st.forward(xb.reshape(k, -1, xb.shape[-1]), cache, prepared=True)
            loss, grad = squared_error(out[..., 0], t)  # Eq. 13 (semi-gradient: the target is fixed)
            st.backward(cache, grad[..., None])
            st.step(first.max_norm)
            losses.append(loss)
    st.scatter()
    if not losses:
        return [float("nan")] * k
    per_member = np.ascontiguousarray(np.array(losses).T)  # a member's mean must not depend on K
    return [float(v) for v in per_member.mean(1)]
