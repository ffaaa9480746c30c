"""What a training iteration reports, typed: an actor update's ``ActorStats``, an algorithm
update's ``UpdateStats`` (a subclass per kind of update), and the training episodes that ended
in the batch (``EpisodeStats``). ``as_dict`` flattens one into the ``train/<name>`` statistics a
run logs (fields that do not apply, None, are left out); ``TRAIN_FIELDS``, the statistics
evaluations.csv puts first and a format-1 file names bare, is derived from the fields marked
``leading``."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any


def leading(default: Any = dataclasses.MISSING) -> Any:
    """A field logged among the first columns of evaluations.csv (``TRAIN_FIELDS``)."""
    return field(default=default, metadata={"leading": True})


class Flat:
    """Flattened in field order: a nested stats object's fields in its place, None left out."""

    def as_dict(self) -> dict[str, float]:
        """``name -> value`` in field order, a nested stats object's in its place, None left out."""
        out: dict[str, float] = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, Flat):
                out.update(value.as_dict())
            elif value is not None:
                out[f.name] = value
        return out


@dataclass(frozen=True)
class ActorStats(Flat):
    """One actor update."""

    kl: float | None = leading(None)
    """Mean KL from the policy before the update to the one after, over the batch's states."""
    entropy: float | None = leading(None)
    """Mean entropy of the updated policy over the batch's states."""
    alpha: float | None = None
    """The energy policy's temperature after the step (EnergyNPG, EnergyPPO)."""
    step_fraction: float | None = None
    """The share of the natural-gradient step kept by the KL line search (GaussianNPG)."""
    actor_epochs_run: int | None = None
    """Epochs the PPO surrogate ran before ``target_kl`` stopped it, or all of them."""
    kl_stop: float | None = None
    """1.0 where ``target_kl`` stopped the PPO epochs early, else 0.0."""


@dataclass(frozen=True)
class UpdateStats(Flat):
    """One algorithm update."""

    y: float = leading()
    """The dual variable the update used (Eq. 8; MVP's running estimate)."""


@dataclass(frozen=True)
class CriticActorStats(UpdateStats):
    """A critic update then an actor step (TOPS, VARAC, the risk-neutral references)."""

    critic_loss: float = leading()
    """The critic's mean loss over its last epoch."""
    actor: ActorStats = field(default_factory=ActorStats)


@dataclass(frozen=True)
class MVPIStats(CriticActorStats):
    """MVPI's inner loop at a fixed ``y``."""

    inner_iterations: int = 0
    """Rounds of critic update and actor step run at this ``y``."""
    last_gain: float = float("nan")
    """The last round's improvement of ``J^y`` (NaN after one round)."""
    kl_to_sampling: float = float("nan")
    """KL from the sampling policy to the policy after the loop (NaN without a trust region)."""


@dataclass(frozen=True)
class FreshMVPIStats(CriticActorStats):
    """MVPI with ``mvpi_inner="fresh"``: one round per batch, ``y`` held over several batches."""

    kl_since_y: float | None = None
    """KL from the policy where ``y`` was set to the current one (with ``mvpi_max_kl`` only)."""
    inner_rounds_left: float = 0.0
    """Batches left at this ``y``."""


@dataclass(frozen=True)
class SearchStats(CriticActorStats):
    """A step of the global variants' search over ``y``."""

    candidate: float = 0.0
    """Index of the candidate ``y`` this batch trained at."""


@dataclass(frozen=True)
class EpisodicStats(UpdateStats):
    """MVP's update on the batch's whole episodes."""

    batch_episodes: float = 0.0
    """Whole episodes in the batch (none: no update)."""
    batch_discounted_return: float | None = None
    """Their mean discounted return."""
    actor: ActorStats | None = None


@dataclass(frozen=True)
class EpisodeStats(Flat):
    """The training episodes that ended in the last batch."""

    episode_return_mean: float = leading()
    """Their mean undiscounted return."""
    episodes: float = leading()
    """How many ended."""


def _leading_fields(*classes: type) -> tuple[str, ...]:
    names: list[str] = []
    for cls in classes:
        for f in dataclasses.fields(cls):
            if f.metadata.get("leading") and f.name not in names:
                names.append(f.name)
    return tuple(names)


TRAIN_FIELDS = _leading_fields(CriticActorStats, ActorStats, EpisodeStats)
"""The training statistics evaluations.csv logs first, in this order (then the others, sorted)."""
