"""Running observation normalisation; its statistics travel with the model."""

from __future__ import annotations

import numpy as np
import torch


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
        if not self.enabled:
            return
        x = np.asarray(x, np.float64).reshape(-1, self.dim)
        b_count = x.shape[0]
        total = self.count + b_count
        if b_count == 1:  # the one-env sampling loop: skip the batch moments
            delta = x[0] - self.mean
            m2 = self.var * self.count + delta * delta * (self.count / total)
        else:
            b_mean = x.mean(0)
            delta = b_mean - self.mean
            b_var = ((x - b_mean) ** 2).mean(0)
            m2 = self.var * self.count + b_var * b_count + delta * delta * (self.count * b_count / total)
        self.mean = self.mean + delta * (b_count / total)
        self.var = m2 / total
        self.count = total
        self._scale = None

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Normalised float32 copy of ``x`` (always a new array, also when disabled)."""
        if not self.enabled:
            return np.array(x, np.float32)
        if self._scale is None:
            self._scale = 1.0 / np.sqrt(self.var + 1e-8)
        out = ((x - self.mean) * self._scale).astype(np.float32)
        return np.clip(out, -self.clip, self.clip, out=out)

    def state_dict(self) -> dict:
        return {
            "mean": torch.from_numpy(self.mean.copy()),
            "var": torch.from_numpy(self.var.copy()),
            "count": float(self.count),
            "clip": float(self.clip),
            "enabled": bool(self.enabled),
        }

    def load_state_dict(self, d: dict) -> None:
        self.mean = d["mean"].numpy().astype(np.float64).copy()
        self.var = d["var"].numpy().astype(np.float64).copy()
        self.count, self.clip, self.enabled = float(d["count"]), float(d["clip"]), bool(d["enabled"])
        self._scale = None
