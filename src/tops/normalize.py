"""Running observation normalisation; its statistics travel with the model."""

from __future__ import annotations

import numpy as np
import torch


class RunningNormalizer:
    """Running mean / variance (parallel Welford) with clipping. ``frozen`` stops updates."""

    def __init__(self, dim: int, clip: float = 10.0, enabled: bool = True):
        self.dim, self.clip, self.enabled = dim, clip, enabled
        self.mean = np.zeros(dim, np.float64)
        self.var = np.ones(dim, np.float64)
        self.count = 1e-4

    def update(self, x: np.ndarray) -> None:
        if not self.enabled:
            return
        x = np.asarray(x, np.float64).reshape(-1, self.dim)
        b_mean, b_var, b_count = x.mean(0), x.var(0), x.shape[0]
        delta = b_mean - self.mean
        total = self.count + b_count
        self.mean = self.mean + delta * b_count / total
        m2 = self.var * self.count + b_var * b_count + delta**2 * self.count * b_count / total
        self.var = m2 / total
        self.count = total

    def __call__(self, x: np.ndarray) -> np.ndarray:
        if not self.enabled:
            return x
        out = (x - self.mean) / np.sqrt(self.var + 1e-8)
        return np.clip(out, -self.clip, self.clip).astype(np.float32)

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
