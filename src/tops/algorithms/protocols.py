"""The interfaces an algorithm is composed of: a ``Policy``, a ``Critic`` of it and an ``Actor``
that updates it (``typing.Protocol``: the classes of ``tops.models`` and ``tops.actors`` satisfy
them structurally, without inheriting).

The algorithms of ``tops.algorithms`` call only what is declared here, plus what they state they
need beyond it (MVPI's batch form asks the Q critic for ``action_snapshot`` and ``improvement``;
VARAC's return form asks its critic for ``start_value``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Callable, Protocol, runtime_checkable

import numpy as np
import torch

if TYPE_CHECKING:
    from ..actors.common import Anchor
    from ..sampling.batch import Batch
    from ..train_stats import ActorStats


@runtime_checkable
class Policy(Protocol):
    """A distribution over actions given encoded observations ``(B, obs_dim)`` (an ``nn.Module``:
    its ``parameters`` and ``state_dict`` are the actor's and the checkpoint's)."""

    def sample(self, obs: torch.Tensor, generator: torch.Generator | None = None, /) -> torch.Tensor:
        """One action per state, drawn with ``generator``."""

    def mode(self, obs: torch.Tensor, /) -> torch.Tensor:
        """The deterministic action of each state (the distribution's mode)."""

    def log_prob(self, obs: torch.Tensor, actions: torch.Tensor, /) -> torch.Tensor:
        """``log pi(a|s)`` of ``actions`` at the states ``obs``, ``(B,)``."""

    def entropy(self, obs: torch.Tensor, /) -> torch.Tensor:
        """The entropy of ``pi(.|s)`` at each state, ``(B,)``."""

    def snapshot(self, obs: torch.Tensor, /) -> Any:
        """The distribution's parameters at ``obs``, detached: the ``old`` of ``kl``."""

    def kl(self, old: Any, obs: torch.Tensor, /) -> torch.Tensor:
        """Mean ``KL(old || pi)`` over the states ``obs``."""

    def draw_noise(self, steps: int, batch: int, generator: torch.Generator | None, /) -> np.ndarray:
        """The randomness of ``steps`` calls of ``stacked_actor`` on ``batch`` states, drawn at once."""

    @staticmethod
    def stacked_actor(policies: list, deterministic: bool, /) -> Callable[[np.ndarray, np.ndarray | None], np.ndarray]:
        """The same sampling rule in NumPy for the sampling and evaluation loops, for ``K``
        policies of one architecture at once: observations ``(K, B, obs_dim)``, noise and actions
        with the same two leading axes."""


@runtime_checkable
class Critic(Protocol):
    """What an actor learns from: fit on a batch, then the per-step signal of the objective.

    ``rewards`` is what the critic is fit to: the augmented reward ``r~`` (Eq. 9) for the Q and V
    critics of TOPS and MVPI, the raw reward ``r`` for VARAC's moment critics, which learn moments
    of ``r`` (or of ``G``) and combine them only in ``signal``. ``signal`` takes the dual variable
    ``y`` and the risk aversion ``lam`` for that reason; a critic fit to ``r~`` has them built in
    already and ignores them."""

    def update(self, batch: Batch, rewards: torch.Tensor, policy: Policy, generator: torch.Generator, /) -> float:
        """Fit on ``batch`` with per-step ``rewards``; returns the mean loss."""

    def signal(self, batch: Batch, y: float, lam: float, policy: Policy, generator: torch.Generator, /
               ) -> torch.Tensor:
        """The actor's signal, an advantage: ``(T, A)`` for every discrete action or ``(T,)``
        for the taken ones."""


@runtime_checkable
class Actor(Protocol):
    """One policy update from a batch and the critic's signal."""

    def anchor(self, policy: Policy, batch: Any, /) -> Anchor | None:
        """The sampling policy frozen, for MVPI's inner rounds on one batch (``None``: the actor's
        update is exact under the current policy and needs none)."""

    def update(self, policy: Policy, batch: Any, signal: torch.Tensor, anchor: Anchor | None = None, /
               ) -> ActorStats:
        """Update ``policy`` in place; returns its statistics (``tops.train_stats.ActorStats``). ``batch`` is a ``Batch`` of
        transitions, or (``EpisodicPG``) the episodes completed in it, with one weight per episode
        as ``signal``."""
