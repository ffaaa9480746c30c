"""Actor updates. Each takes ``(policy, batch, signal)`` and returns training statistics.

``signal`` is the critic's advantage, ``(T, A)`` (every discrete action) or ``(T,)`` (taken action).
"""

from .npg import EnergyNPG, GaussianNPG
from .ppo import EnergyPPO, SurrogatePPO

__all__ = ["EnergyNPG", "GaussianNPG", "EnergyPPO", "SurrogatePPO"]
