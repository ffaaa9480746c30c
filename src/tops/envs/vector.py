"""A lean vector of environments for the sampler and for evaluation.

Gymnasium's ``SyncVectorEnv`` merges every step's ``info`` dicts and copies observations through
its batching helpers; on a one-env MuJoCo task that bookkeeping cost as much as the physics. This
loop steps plain ``gymnasium.Env`` objects and keeps only what a sampler needs: observations,
rewards, ``terminated``/``truncated`` and, for an env whose episode ended, its true last
observation. Autoreset is SAME_STEP: the step that ends an episode already returns the next
episode's first observation, so every step is a real transition.
"""

from __future__ import annotations

from typing import Callable

import gymnasium as gym
import numpy as np
import torch

from .locomotion import stepper


class VectorEnv:
    """``n`` envs built by ``factory``, stepped in order. Seeding matches ``SyncVectorEnv``:
    ``reset(seed=s)`` seeds env ``i`` with ``s + i``."""

    def __init__(self, factory: Callable[[], gym.Env], n: int):
        if n < 1:
            raise ValueError(f"a vector env needs at least one env, got n={n}")
        self.envs = [factory() for _ in range(n)]
        self.num_envs = n
        self._lean_steps()
        space = self.envs[0].observation_space
        self.observation_space, self.action_space = space, self.envs[0].action_space
        self.obs = np.zeros((n, *space.shape), space.dtype)
        self.rewards = np.zeros(n, np.float64)
        self.terminated = np.zeros(n, bool)
        self.truncated = np.zeros(n, bool)
        self.final_obs = np.zeros_like(self.obs)  # rows valid where the episode just ended
        self.any_done = False  # whether any episode ended in the last step

    def _lean_steps(self) -> None:
        # the MuJoCo locomotion tasks' step without Gymnasium's bookkeeping, to the same numbers
        self.steps = [stepper(env) for env in self.envs]

    def reset(self, seed: int | None = None) -> np.ndarray:
        """Reset every env (env ``i`` seeded with ``seed + i``); returns a copy of the first
        observations."""
        for i, env in enumerate(self.envs):
            self.obs[i], _ = env.reset(seed=None if seed is None else seed + i)
        return self.obs.copy()

    def reset_one(self, i: int) -> np.ndarray:
        """Restart env ``i`` (a segment cut); returns its new first observation."""
        self.obs[i], _ = self.envs[i].reset()
        return self.obs[i]

    def step(self, actions, active: np.ndarray | None = None):
        """Step every env (or only the ``active`` ones; the others keep their last results).

        Returns views of internal buffers, valid until the next call:
        ``(obs, rewards, terminated, truncated, final_obs)``.
        """
        obs, rew, term, trunc, final = self.obs, self.rewards, self.terminated, self.truncated, self.final_obs
        self.any_done = False
        for i, (env, lean) in enumerate(zip(self.envs, self.steps)):
            if active is not None and not active[i]:
                continue
            try:  # free unless something raises
                if lean is None:
                    o, r, te, tr, _ = env.step(actions[i])
                else:
                    o, r, te, tr = lean(actions[i])
                try:
                    if r is None:  # NumPy would store it as NaN
                        raise TypeError
                    rew[i] = r
                except (TypeError, ValueError):  # only on a bad reward: the happy path pays nothing
                    raise ValueError(f"env {i} returned the reward {r!r}; a reward is one number (a float)") from None
                term[i], trunc[i] = te, tr
                if te or tr:
                    self.any_done = True
                    final[i] = o
                    o, _ = env.reset()
                try:
                    obs[i] = o
                except (TypeError, ValueError):
                    raise ValueError(f"env {i} returned an observation of shape {np.shape(o)} where its observation "
                                     f"space has shape {self.obs.shape[1:]}") from None
            except Exception as exc:
                exc.env_index = i  # which env failed: a lockstep loop names the run it belongs to
                raise
        return obs, rew, term, trunc, final

    def state_dict(self) -> tuple[dict, list[str]]:
        """``(state, missing)``: every env's running state (``tops.envs.state``) and the last
        observations; ``missing`` names what of it could not be saved."""
        from .state import capture

        envs, missing = [], []
        for i, env in enumerate(self.envs):
            st, miss = capture(env)
            envs.append(st)
            missing += [f"env {i}: {m}" for m in miss]
        return {"obs": torch.from_numpy(self.obs.copy()), "envs": envs}, missing

    def load_state_dict(self, state: dict) -> None:
        """Restore a ``state_dict`` of as many envs: each env's running state, the last observations."""
        from .state import restore

        if len(state["envs"]) != self.num_envs:
            raise ValueError(f"the saved state is of {len(state['envs'])} envs, this vector has {self.num_envs}")
        for env, st in zip(self.envs, state["envs"]):
            restore(env, st)
        self._lean_steps()  # over whatever the restore replaced
        self.obs[...] = state["obs"].numpy()

    def close(self) -> None:
        """Close every env."""
        for env in self.envs:
            env.close()


class _Concat:
    """Several vector envs stepped as one (``join`` of backends whose buffers cannot be shared):
    each steps in turn, the results concatenated."""

    def __init__(self, vectors: list):
        self.vectors, self.sizes = vectors, [v.num_envs for v in vectors]
        self.num_envs = sum(self.sizes)
        self.offsets = np.cumsum([0, *self.sizes])
        self.any_done = False

    def step(self, actions, active: np.ndarray | None = None):
        parts = []
        for v, a, b in zip(self.vectors, self.offsets[:-1], self.offsets[1:]):
            try:
                parts.append(v.step(actions[a:b], None if active is None else active[a:b]))
            except Exception as exc:  # as VectorEnv.step: the env's index in the whole vector
                exc.env_index = a + getattr(exc, "env_index", 0)
                raise
        self.any_done = any(v.any_done for v in self.vectors)
        return tuple(np.concatenate([p[j] for p in parts]) for j in range(5))

    def reset_one(self, i: int) -> np.ndarray:
        k = int(np.searchsorted(self.offsets, i, side="right")) - 1
        return self.vectors[k].reset_one(i - int(self.offsets[k]))


def join(vectors: list):
    """The vector envs of several runs stepped as one vector of all their envs, in order (run
    ``k``'s env ``i`` is env ``offset_k + i``): one Python call per step for every run in a
    lockstep loop. ``VectorEnv``s are merged in place: each member's buffers become views of the
    joined ones, so a member stays valid on its own (its saved state, a later solo run). Each
    env keeps its own seeding and random streams; one vector is returned as it is."""
    if len(vectors) == 1:
        return vectors[0]
    if not all(type(v) is VectorEnv for v in vectors):
        return _Concat(vectors)
    joined = VectorEnv.__new__(VectorEnv)
    joined.envs = [env for v in vectors for env in v.envs]
    joined.steps = [step for v in vectors for step in v.steps]
    joined.num_envs = len(joined.envs)
    joined.observation_space, joined.action_space = vectors[0].observation_space, vectors[0].action_space
    names = ("obs", "rewards", "terminated", "truncated", "final_obs")
    for name in names:
        setattr(joined, name, np.concatenate([getattr(v, name) for v in vectors]))
    joined.any_done = False
    start = 0
    for v in vectors:
        for name in names:
            setattr(v, name, getattr(joined, name)[start : start + v.num_envs])
        start += v.num_envs
    return joined
