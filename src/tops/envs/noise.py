"""Action noise as part of the environment (MVPI's protocol): its own module, so that the vector
env's lean steps (``tops.envs.locomotion``) and the env factory both read it without importing
each other."""

from __future__ import annotations

import gymnasium as gym
import numpy as np


def add_noise(action, rng: np.random.Generator, std: float, bounds=None, dtype=None) -> np.ndarray:
    """``action + N(0, std^2)`` drawn from ``rng``, clipped to ``bounds = (low, high)`` where given
    (np.clip's values, without its wrapper: this runs every env step) and cast to ``dtype``."""
    noisy = action + rng.normal(0.0, std, size=np.shape(action))
    if bounds is not None:
        noisy = np.minimum(np.maximum(noisy, bounds[0], out=noisy), bounds[1], out=noisy)
    return noisy if dtype is None else noisy.astype(dtype)


class ActionNoise(gym.ActionWrapper):
    """Adds ``N(0, std^2)`` to every Box action, then clips to the bounds (MVPI's protocol).

    The noise is part of the environment: it is drawn from the env's own seeded RNG and the agent
    stores the action it chose, not the noisy one.
    """

    def __init__(self, env: gym.Env, std: float):
        super().__init__(env)
        if not isinstance(env.action_space, gym.spaces.Box):
            raise ValueError("action_noise applies to Box action spaces only")
        self.std = float(std)
        self._box = env.action_space  # without the wrappers' property chain: this runs every env step

    def action(self, action):
        """The chosen action plus ``N(0, std^2)`` from the env's RNG, clipped to the bounds."""
        box = self._box
        return add_noise(action, self.np_random, self.std, (box.low, box.high), box.dtype)
