"""The registry of algorithms: one entry per name, each a thin composition of shared pieces."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from .tops import TOPS


@dataclass(frozen=True)
class AlgoSpec:
    """How a registered name is built: the algorithm class, its actor family and fixed settings."""

    name: str
    cls: type
    actor: str  # "npg" or "ppo"
    fixed: dict[str, Any] = field(default_factory=dict)
    summary: str = ""

    @property
    def __doc__(self) -> str:  # type: ignore[override]
        return f"{self.name}: {self.summary}\n\n{self.cls.__doc__}"


REGISTRY: dict[str, AlgoSpec] = {}


def register(spec: AlgoSpec) -> None:
    REGISTRY[spec.name] = spec


register(AlgoSpec("tops-npg", TOPS, "npg", summary="TOPS with the neural NPG actor (Alg. 1, Eq. 11)"))
register(AlgoSpec("tops-ppo", TOPS, "ppo", summary="TOPS with the neural PPO actor (Alg. 1, Eq. 12)"))
register(AlgoSpec("npg", TOPS, "npg", {"lam": 0.0}, summary="risk-neutral NPG (TOPS-NPG with lam = 0)"))
register(AlgoSpec("ppo", TOPS, "ppo", {"lam": 0.0}, summary="risk-neutral PPO (TOPS-PPO with lam = 0)"))
