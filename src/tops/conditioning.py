"""``lam`` as an input: one agent for a whole range of risk aversions.

A conditioned agent's policy and critic read an encoding of ``lam`` beside the observation, so
one model answers for every ``lam`` of its training range. During training every batch holds
``lam_groups`` values of ``lam``, drawn afresh per batch and stratified over the range (each env
holds one for the whole batch); each group's ``y`` is Eq. 10 on the transitions collected under
its ``lam``, and each transition's augmented reward is Eq. 9 at its own ``lam`` and ``y``, so one
update is a TOPS update for each of the batch's ``lam`` at once.

The encoding is by default one feature in ``[-1, 1]``: the position of ``lam`` in the range on the
scale of ``log(1 + lam)`` ("log") or of ``lam`` itself ("linear"); ``features = k > 1`` gives ``k``
hat functions over the range instead. A Gaussian policy's log-std reads the same inputs
(``tops.models.policies.GaussianPolicy``). docs/guide/conditioned.md describes the choices and
docs/studies/conditioned.md the pilot that made them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .objective import check_number

ENCODINGS = ("log", "linear")
FRONTIER_LAMS = (0.0, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0)
"""The ``lam`` at which a finished conditioned run scores its model (those inside its range, with the
range's ends): ``final.json``'s ``"frontier"``."""


def parse_range(value: Any) -> tuple[float, float]:
    """``lam_range`` as ``(low, high)``: two finite numbers with ``0 <= low < high``, given as a pair
    or as the text ``"low:high"`` (``--lam-range 0:10``); ``ValueError`` saying what is accepted."""
    given = value
    if isinstance(value, str):
        parts = value.split(":")
        try:
            value = [float(p) for p in parts] if len(parts) == 2 else None
        except ValueError:
            value = None
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise ValueError(f"lam_range must be two numbers low:high with 0 <= low < high (such as 0:10), got {given!r}")
    lo, hi = (check_number("lam_range", v, 0.0) for v in value)
    if not lo < hi:
        raise ValueError(f"lam_range must have low < high (such as 0:10), got {lo:g}:{hi:g}")
    return lo, hi


@dataclass(frozen=True)
class LamCondition:
    """A conditioned agent's range of ``lam``, its encoding and how many ``lam`` a batch holds."""

    low: float
    high: float
    encoding: str = "log"
    groups: int = 1
    features: int = 1
    """Inputs that encode ``lam``: 1, its position in the range; ``k > 1``, ``k`` hat functions
    on evenly spaced knots of the range (each lam a blend of its two nearest knots)."""

    def __post_init__(self):
        parse_range((self.low, self.high))
        if self.encoding not in ENCODINGS:
            raise ValueError(f"lam_encoding must be one of {', '.join(ENCODINGS)}, got {self.encoding!r}")
        if not isinstance(self.features, int) or self.features < 1:
            raise ValueError(f"lam_features must be a positive integer, got {self.features!r}")

    @classmethod
    def of(cls, cfg, n_envs: int | None = None) -> "LamCondition | None":
        """The condition of a completed config (None when it has no ``lam_range``)."""
        if cfg.lam_range is None:
            return None
        n_envs = cfg.n_envs if n_envs is None else n_envs
        groups = n_envs if cfg.lam_groups is None else cfg.lam_groups
        return cls(float(cfg.lam_range[0]), float(cfg.lam_range[1]), cfg.lam_encoding, groups, cfg.lam_features)

    def _scale(self, lam):
        return np.log1p(lam) if self.encoding == "log" else np.asarray(lam, dtype=float)

    def _unscale(self, s):
        return np.expm1(s) if self.encoding == "log" else s

    def check(self, lam: Any) -> float:
        """``lam`` as a float inside the range; ``ValueError`` naming the range otherwise (a
        conditioned model is not asked to extrapolate)."""
        value = check_number("lam", lam, 0.0)
        if not self.low <= value <= self.high:
            raise ValueError(f"lam={value:g} is outside the range this agent was trained on "
                             f"[{self.low:g}, {self.high:g}] (its lam_range); give a lam inside it")
        return value

    @property
    def width(self) -> int:
        """The number of inputs appended to the observation."""
        return self.features

    def encode(self, lam: Any) -> np.ndarray:
        """The network input of each ``lam`` (an array of them), ``(..., features)`` float32: its
        position ``2u - 1`` in ``[-1, 1]`` (one feature), or ``k`` hats ``max(0, 1 - |u (k-1) - j|)``."""
        lo, hi = self._scale(self.low), self._scale(self.high)
        u = (self._scale(np.asarray(lam, dtype=float)) - lo) / (hi - lo)
        if self.features == 1:
            return (2.0 * u - 1.0).astype(np.float32)[..., None]
        knots = np.arange(self.features)
        return np.maximum(0.0, 1.0 - np.abs(u[..., None] * (self.features - 1) - knots)).astype(np.float32)

    def draw(self, rng: np.random.Generator, n_envs: int) -> np.ndarray:
        """One ``lam`` per env for the next batch: ``groups`` values, one in each of ``groups``
        equal slices of the encoded range (in shuffled order), env ``i`` in group ``i % groups``."""
        g = min(self.groups, n_envs)
        u = (rng.permutation(g) + rng.random(g)) / g
        lo, hi = self._scale(self.low), self._scale(self.high)
        lam = np.clip(self._unscale(lo + u * (hi - lo)), self.low, self.high)
        return lam[np.arange(n_envs) % g]

    def frontier_lams(self) -> list[float]:
        """The ``lam`` a finished run scores its model at: the ends of the range and every one of
        ``FRONTIER_LAMS`` inside it."""
        inside = [x for x in FRONTIER_LAMS if self.low < x < self.high]
        return [self.low, *inside, self.high]


def group_estimates(lam: np.ndarray, estimate) -> np.ndarray:
    """Per transition, ``estimate(mask)`` over the transitions that share its ``lam`` (a batch's
    group): Eq. 10 per ``lam`` when ``estimate`` is the batch mean of the masked rewards."""
    out = np.empty(lam.shape, dtype=float)
    for value in np.unique(lam):
        mask = lam == value
        out[mask] = estimate(mask)
    return out

