"""Which Gymnasium spaces are supported, and how observations and actions become network inputs.

Observations: ``Box`` (flattened to float32) or ``Discrete`` (one-hot). Actions: ``Box``
(Gaussian policy) or ``Discrete`` (energy-based softmax policy). Anything else is refused with a
clear error at ``tops.make``. A space is also stored as a plain dict in checkpoints so a model can
be rebuilt without its env.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from gymnasium import spaces

SUPPORTED = "Box or Discrete"


@dataclass(frozen=True)
class SpaceSpec:
    """What the networks need to know about one space."""

    kind: str  # "box" or "discrete"
    dim: int  # flattened size (Box) or number of values (Discrete)
    shape: tuple[int, ...] = ()
    start: int = 0  # Discrete offset
    low: tuple[float, ...] | None = None
    high: tuple[float, ...] | None = None

    @property
    def discrete(self) -> bool:
        return self.kind == "discrete"

    @cached_property
    def bounds(self) -> tuple[np.ndarray, np.ndarray] | None:
        """``(low, high)`` as float32 arrays of the flattened space (Box only)."""
        if self.low is None:
            return None
        return np.asarray(self.low, np.float32), np.asarray(self.high, np.float32)

    def describe(self) -> str:
        """The space in words for messages: ``Discrete(n, start=s)`` or ``Box of shape (...)``."""
        if self.discrete:
            return f"Discrete({self.dim}, start={self.start})"
        return f"Box of shape {tuple(self.shape)}"

    def to_dict(self) -> dict:
        """The spec as a plain dict, as checkpoints store it (``from_dict`` reads it back)."""
        return {
            "kind": self.kind,
            "dim": int(self.dim),
            "shape": [int(x) for x in self.shape],
            "start": int(self.start),
            "low": None if self.low is None else [float(x) for x in self.low],
            "high": None if self.high is None else [float(x) for x in self.high],
        }

    @classmethod
    def from_dict(cls, d: dict) -> "SpaceSpec":
        return cls(
            kind=d["kind"],
            dim=int(d["dim"]),
            shape=tuple(d["shape"]),
            start=int(d["start"]),
            low=None if d["low"] is None else tuple(d["low"]),
            high=None if d["high"] is None else tuple(d["high"]),
        )


def describe(space: spaces.Space, role: str) -> SpaceSpec:
    """Turn a Gymnasium space into a ``SpaceSpec`` or raise ``ValueError`` naming what is accepted."""
    if isinstance(space, spaces.Discrete):
        return SpaceSpec("discrete", int(space.n), (), int(space.start))
    if isinstance(space, spaces.Box):
        if not np.issubdtype(space.dtype, np.floating) and role == "action":
            raise ValueError(f"unsupported {role} space {space}: a Box action space must be float")
        low = np.broadcast_to(space.low, space.shape).astype(np.float64).ravel()
        high = np.broadcast_to(space.high, space.shape).astype(np.float64).ravel()
        return SpaceSpec(
            "box", int(np.prod(space.shape)), tuple(space.shape), 0, tuple(low), tuple(high)
        )
    raise ValueError(
        f"unsupported {role} space {type(space).__name__} ({space}); tops accepts {SUPPORTED} "
        f"{role} spaces (wrap the env, e.g. with gymnasium.wrappers.FlattenObservation)"
    )


def encode_obs(obs: np.ndarray, spec: SpaceSpec) -> np.ndarray:
    """Batch of raw observations -> float32 array ``(batch, dim)`` (Discrete is one-hot)."""
    if spec.discrete:
        raw = np.asarray(obs)
        if raw.dtype.kind not in "iub" and not (raw.dtype.kind == "f" and np.array_equal(raw, np.floor(raw))):
            raise ValueError(f"a Discrete observation is a state index (an integer), got {raw.tolist()!r}")
        idx = raw.astype(np.int64).reshape(-1) - spec.start
        if idx.size and (idx.min() < 0 or idx.max() >= spec.dim):
            bad = int(raw.reshape(-1)[(idx < 0) | (idx >= spec.dim)][0])
            raise ValueError(f"state {bad!r} is outside the observation space Discrete({spec.dim}, start={spec.start}): "
                             f"states are {spec.start}..{spec.start + spec.dim - 1}")
        out = np.zeros((idx.shape[0], spec.dim), dtype=np.float32)
        out[np.arange(idx.shape[0]), idx] = 1.0
        return out
    obs = np.asarray(obs, dtype=np.float32)
    shape = tuple(spec.shape)
    if obs.shape[-len(shape):] != shape if shape else obs.ndim > 1:
        raise ValueError(f"an observation of shape {obs.shape[-len(shape):] if obs.ndim >= len(shape) else obs.shape} "
                         f"where the observation space has shape {shape} (a batch is (n, *{shape}))")
    return obs.reshape(obs.shape[0] if obs.ndim > len(spec.shape) else 1, spec.dim)


def encode_actions(actions: np.ndarray, spec: SpaceSpec) -> np.ndarray:
    """Env actions -> policy actions: Discrete offsets removed (int64), Box flattened (float32)."""
    if spec.discrete:
        return np.asarray(actions, dtype=np.int64).reshape(-1) - spec.start
    return np.asarray(actions, dtype=np.float32).reshape(-1, spec.dim)


def decode_actions(actions: np.ndarray, spec: SpaceSpec) -> np.ndarray:
    """Policy actions -> what the env's ``step`` takes (Box actions clipped to the bounds)."""
    if spec.discrete:
        return actions.astype(np.int64) + spec.start
    bounds = spec.bounds
    a = actions.astype(np.float32)
    if bounds is not None:
        np.minimum(np.maximum(a, bounds[0], out=a), bounds[1], out=a)
    return a.reshape((-1, *spec.shape))
