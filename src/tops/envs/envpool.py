"""The envpool backend (``env_backend="envpool"``): the ``VectorEnv`` interface on an envpool pool."""

from __future__ import annotations

import contextlib
import warnings

import numpy as np

from .noise import add_noise


def envpool_ids() -> list[str]:
    """Task ids the installed envpool provides (``ValueError`` when it is not installed)."""
    try:
        import envpool
    except ImportError as exc:
        raise ValueError("env_backend='envpool' needs envpool: pip install 'tops[envpool]'") from exc
    return list(envpool.list_all_envs())


@contextlib.contextmanager
def _quiet():
    """envpool builds its spaces lazily from float64 bounds, which trips Gymnasium's warning."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*precision lowered by casting", category=UserWarning)
        yield


class EnvpoolVectorEnv:
    """The ``VectorEnv`` interface on an envpool pool: the same tasks reimplemented in C++ and
    stepped without Python per env (about 1.5x the Gymnasium rate on Hopper-v5 with one env).

    envpool resets a finished env on the *next* step (returning a reward-0 "reset step"); here a
    finished env is reset explicitly in the step that ended it, which gives the SAME_STEP
    semantics of ``VectorEnv``. Its envs are seeded when the pool is built, so ``reset(seed=s)``
    rebuilds the pool (env ``i`` gets seed ``s + i``). ``action_noise`` is added here, from a
    generator seeded alike, since envpool envs cannot be wrapped.
    """

    def __init__(self, env_id: str, n: int, env_kwargs: dict, action_noise: float = 0.0):
        if not isinstance(env_id, str):
            raise ValueError("env_backend='envpool' takes a task id (str), not a callable")
        ids = envpool_ids()
        if env_id not in ids:
            raise ValueError(f"envpool has no task {env_id!r}; env_backend='envpool' accepts: {', '.join(ids)}")
        self.env_id, self.num_envs, self.env_kwargs = env_id, n, dict(env_kwargs)
        self.noise = float(action_noise)
        self.pool = self._make(0)
        with _quiet():
            self.observation_space, self.action_space = self.pool.observation_space, self.pool.action_space
        self.obs = np.zeros((n, *self.observation_space.shape), self.observation_space.dtype)
        self.rewards = np.zeros(n, np.float64)
        self.terminated = np.zeros(n, bool)
        self.truncated = np.zeros(n, bool)
        self.final_obs = np.zeros_like(self.obs)
        self.any_done = False
        self.ids = np.arange(n)
        self.rng = np.random.default_rng(0)

    def _make(self, seed: int):
        import envpool

        # envpool's seed is a C int and env i takes seed + i: tops' 63-bit stream seeds are folded
        # into that range (wider odds of two runs' streams meeting, about 2 n / 2**31 per pair)
        seed %= 2**31 - self.num_envs
        return envpool.make(self.env_id, env_type="gymnasium", num_envs=self.num_envs, seed=seed, **self.env_kwargs)

    def reset(self, seed: int | None = None) -> np.ndarray:
        """Reset every env; returns a copy of the first observations. A ``seed`` rebuilds the pool (env
        ``i`` gets ``seed + i``)."""
        if seed is not None:
            self.pool.close()
            self.pool = self._make(seed)
            self.rng = np.random.default_rng(seed)
        with _quiet():
            self.obs[:], _ = self.pool.reset()
        return self.obs.copy()

    def reset_one(self, i: int) -> np.ndarray:
        """Restart env ``i`` (a segment cut); returns its new first observation."""
        o, _ = self.pool.reset(np.array([i]))
        self.obs[i] = o[0]
        return self.obs[i]

    def step(self, actions, active: np.ndarray | None = None):
        """Step every env (or only the ``active`` ones), resetting finished ones in the same step;
        returns ``(obs, rewards, terminated, truncated, final_obs)`` as ``VectorEnv.step`` does."""
        ids = self.ids if active is None else np.flatnonzero(active)
        a = np.asarray(actions) if active is None else np.asarray(actions)[ids]
        if self.noise:  # MVPI's protocol, as ActionNoise does for Gymnasium envs
            a = add_noise(a, self.rng, self.noise, (self.action_space.low, self.action_space.high))
        o, r, te, tr, _ = self.pool.step(a) if active is None else self.pool.step(a, ids)
        self.rewards[ids], self.terminated[ids], self.truncated[ids] = r, te, tr
        done = te | tr
        self.any_done = bool(done.any())
        if self.any_done:
            o = np.array(o)
            ended = ids[done]
            self.final_obs[ended] = o[done]
            o[done], _ = self.pool.reset(ended)
        self.obs[ids] = o
        return self.obs, self.rewards, self.terminated, self.truncated, self.final_obs

    def state_dict(self) -> tuple[None, list[str]]:
        """An envpool pool's simulators cannot be saved: a resumed run restarts their episodes."""
        return None, ["envpool's envs (a pool's simulator states cannot be read out)"]

    def load_state_dict(self, state) -> None:
        """Refused: an envpool vector env saves no state to restore (``state_dict``)."""
        raise ValueError("an envpool vector env has no saved state to restore")

    def close(self) -> None:
        """Close the pool."""
        self.pool.close()
