"""Running observation normalisation; its statistics travel with the model.

The arithmetic is written once, on arrays with a leading axis of runs (``welford``,
``normalize``): a ``RunningNormalizer`` is the one-run case, ``Stacked`` holds the statistics of
several runs trained in lockstep (``tops.runs.lockstep``), each run's numbers the same as alone.
"""

from __future__ import annotations

import numpy as np
import torch

SCALE_EPS = 1e-8  # 1 / sqrt(var + eps): a constant feature stays finite


def welford(mean: np.ndarray, var: np.ndarray, count: np.ndarray, x: np.ndarray):
    """Parallel Welford: statistics ``(K, d)``, ``(K, d)``, ``(K, 1)`` merged with a batch
    ``x`` ``(K, n, d)`` of each run; returns the new ``(mean, var, count)``."""
    n = x.shape[-2]
    total = count + n
    if n == 1:  # the sampler's every step with one env a run: the same numbers without the means
        delta = x[:, 0, :] - mean
        m2 = var * count + delta * delta * (count / total)  # the batch's own variance is 0
        return mean + delta * (1 / total), m2 / total, total
    b_mean = x.mean(-2)
    delta = b_mean - mean
    b_var = ((x - b_mean[:, None, :]) ** 2).mean(-2)
    m2 = var * count + b_var * n + delta * delta * (count * n / total)
    return mean + delta * (n / total), m2 / total, total


def normalize(x: np.ndarray, mean: np.ndarray, scale: np.ndarray, clip: float) -> np.ndarray:
    """``clip((x - mean) * scale)`` as a new float32 array (``mean`` and ``scale`` broadcast
    against ``x``)."""
    out = ((x - mean) * scale).astype(np.float32)
    return np.clip(out, -clip, clip, out=out)


class RunningNormalizer:
    """Running mean / variance (parallel Welford) with clipping. Statistics move only in
    ``update`` (the sampler calls it on training observations; evaluation only calls the
    normaliser, so it is frozen there by construction)."""

    def __init__(self, dim: int, clip: float = 10.0, enabled: bool = True):
        self.dim, self.clip, self.enabled = dim, clip, enabled
        self.mean = np.zeros(dim, np.float64)
        self.var = np.ones(dim, np.float64)
        self.count = 1e-4
        self._scale: np.ndarray | None = None  # 1 / std, recomputed after an update

    def update(self, x: np.ndarray) -> None:
        """Merge the observations ``x`` into the running statistics (nothing when disabled)."""
        if not self.enabled:
            return
        x = np.asarray(x, np.float64).reshape(1, -1, self.dim)
        mean, var, count = welford(self.mean[None], self.var[None], np.array([[self.count]]), x)
        self.mean, self.var, self.count = mean[0], var[0], float(count[0, 0])
        self._scale = None

    @property
    def scale(self) -> np.ndarray:
        if self._scale is None:
            self._scale = 1.0 / np.sqrt(self.var + SCALE_EPS)
        return self._scale

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Normalised float32 copy of ``x`` (always a new array, also when disabled)."""
        if not self.enabled:
            return np.array(x, np.float32)
        return normalize(x, self.mean, self.scale, self.clip)

    def state_dict(self) -> dict:
        """The statistics and settings, as checkpoints keep them."""
        return {
            "mean": torch.from_numpy(self.mean.copy()),
            "var": torch.from_numpy(self.var.copy()),
            "count": float(self.count),
            "clip": float(self.clip),
            "enabled": bool(self.enabled),
        }

    def load_state_dict(self, d: dict) -> None:
        """Restore a ``state_dict``."""
        self.mean = d["mean"].numpy().astype(np.float64).copy()
        self.var = d["var"].numpy().astype(np.float64).copy()
        self.count, self.clip, self.enabled = float(d["count"]), float(d["clip"]), bool(d["enabled"])
        self._scale = None


class Stacked:
    """The normalisers of ``K`` runs as stacked arrays, for a lockstep loop: ``update`` and the
    call take ``(K, n, d)``; ``write_back`` returns the statistics to each run's normaliser."""

    def __init__(self, normalizers: list[RunningNormalizer]):
        first = normalizers[0]
        if any((n.enabled, n.clip, n.dim) != (first.enabled, first.clip, first.dim) for n in normalizers):
            raise ValueError("runs in lockstep need normalisers of one kind (enabled, clip and dimension)")
        self.members, self.enabled, self.clip = normalizers, first.enabled, first.clip
        self.mean = np.stack([n.mean for n in normalizers])
        self.var = np.stack([n.var for n in normalizers])
        self.count = np.array([[n.count] for n in normalizers])
        self._scale: np.ndarray | None = None

    def update(self, x: np.ndarray) -> None:
        """Merge each run's observations of ``x`` ``(K, n, d)`` into its statistics (nothing when
        disabled)."""
        if self.enabled:
            self.mean, self.var, self.count = welford(self.mean, self.var, self.count, np.asarray(x, np.float64))
            self._scale = None

    def __call__(self, x: np.ndarray, k: int | None = None) -> np.ndarray:
        """``x`` ``(K, n, d)`` normalised by each run's statistics (or ``(n, d)`` by run ``k``'s)."""
        if not self.enabled:
            return np.array(x, np.float32)
        if self._scale is None:
            self._scale = 1.0 / np.sqrt(self.var + SCALE_EPS)
        if k is not None:
            return normalize(x, self.mean[k], self._scale[k], self.clip)
        return normalize(x, self.mean[:, None, :], self._scale[:, None, :], self.clip)

    def write_back(self) -> None:
        """Copy each run's statistics back into its own normaliser."""
        for k, n in enumerate(self.members):
            if self.enabled:
                n.mean, n.var, n.count = self.mean[k].copy(), self.var[k].copy(), float(self.count[k, 0])
                n._scale = None
