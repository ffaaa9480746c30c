"""Building envs: a Gymnasium id or a callable -> one env, a vector of them, or their spaces.

A task is named by ``EnvSpec``: a Gymnasium id (``check_env_id`` refuses unknown ones with close
matches) or a zero-argument callable returning a ``gymnasium.Env``. ``action_noise`` is part of
the env (``ActionNoise``), and ``cfg.env_backend`` picks the vector (``VectorEnv`` or, for ids,
``EnvpoolVectorEnv``).
"""

from __future__ import annotations

import dataclasses
import difflib
from typing import Callable

import gymnasium as gym

from .envpool import EnvpoolVectorEnv
from .spaces import SpaceSpec, describe
from .noise import ActionNoise
from .vector import VectorEnv

EnvSpec = str | Callable[[], gym.Env]


def lean_spec(env_id: str) -> gym.envs.registration.EnvSpec:
    """``env_id``'s registered spec without the two pass-through wrappers ``gymnasium.make`` adds
    to every env: the passive checker (it checks the first ``reset`` and ``step`` only, then
    forwards each call) and order enforcing (an error on ``step`` before ``reset``, which tops'
    loops never do). Their indirection cost about a fifth of HalfCheetah-v5's step here; what the
    env computes is the same (``tests/unit/test_sampler.py``). The time limit and every wrapper
    the registration names are kept."""
    return dataclasses.replace(gym.spec(env_id), disable_env_checker=True, order_enforce=False)


_MAKE_KWARGS = ("max_episode_steps", "autoreset", "apply_api_compatibility", "disable_env_checker", "render_mode")


def _accepted_kwargs(spec) -> list[str]:
    """The keywords the env's constructor names (``gymnasium.make``'s own included); empty where
    they cannot be read."""
    import inspect

    try:
        creator = spec.entry_point if callable(spec.entry_point) else gym.envs.registration.load_env_creator(
            spec.entry_point)
        params = inspect.signature(creator).parameters.values()
    except (ValueError, TypeError, ImportError, AttributeError):
        return []
    named = [p.name for p in params if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]
    return list(dict.fromkeys(named + list(_MAKE_KWARGS)))


def _unknown_kwarg(exc: TypeError) -> str | None:
    """The keyword a constructor's ``TypeError`` says it does not take, if that is what it says."""
    import re

    m = re.search(r"unexpected keyword argument '(\w+)'", str(exc))
    return m.group(1) if m else None


def env_factory(env: EnvSpec, env_kwargs: dict, action_noise: float = 0.0) -> Callable[[], gym.Env]:
    """A zero-argument callable building one env: ``gymnasium.make`` of the id's ``lean_spec``,
    or the user's callable."""
    if isinstance(env, str):
        check_env_id(env)
        spec = lean_spec(env)

        def build() -> gym.Env:
            try:
                return gym.make(spec, **env_kwargs)
            except TypeError as exc:
                unknown = _unknown_kwarg(exc)
                if unknown is None or unknown not in env_kwargs:
                    raise
                accepted = _accepted_kwargs(spec)
                raise ValueError(f"{env} takes no keyword {unknown!r} (env_kwargs)"
                                 + (f"; its constructor names {', '.join(accepted)}" if accepted else "")) from None

    elif callable(env):
        if env_kwargs:
            raise ValueError("env_kwargs apply only when env is a Gymnasium id, not a callable")
        build = env
    else:
        raise ValueError(
            f"env must be a Gymnasium id (str) or a callable returning a gymnasium.Env, got {env!r}"
        )

    def make_one() -> gym.Env:
        e = build()
        if not isinstance(e, gym.Env):
            raise ValueError(f"the env callable returned {type(e).__name__}, not a gymnasium.Env")
        return ActionNoise(e, action_noise) if action_noise else e

    return make_one


def check_env_id(env_id: str) -> None:
    """Raise ``ValueError`` with close matches when ``env_id`` is not registered."""
    if env_id in gym.registry:
        return
    close = difflib.get_close_matches(env_id, list(gym.registry), n=5, cutoff=0.5)
    hint = f"; did you mean {', '.join(close)}?" if close else ""
    raise ValueError(f"unknown env id {env_id!r}{hint} (any id in gymnasium.registry is accepted)")


def make_vector_env(env: EnvSpec, cfg, n: int) -> VectorEnv | EnvpoolVectorEnv:
    """``n`` envs of ``env`` on ``cfg.env_backend``, with ``cfg``'s kwargs and action noise."""
    if cfg.env_backend == "envpool":
        return EnvpoolVectorEnv(env, n, cfg.env_kwargs, cfg.action_noise)
    return VectorEnv(env_factory(env, cfg.env_kwargs, cfg.action_noise), n)


def spaces_of(env: EnvSpec, cfg) -> tuple[SpaceSpec, SpaceSpec, int | None]:
    """Observation and action specs, and the episode length limit if the env declares one."""
    if cfg.env_backend == "envpool":
        pool = EnvpoolVectorEnv(env, 1, cfg.env_kwargs)
        try:
            horizon = getattr(pool.pool.spec.config, "max_episode_steps", None)
            return describe(pool.observation_space, "observation"), describe(pool.action_space, "action"), horizon
        finally:
            pool.close()
    e = env_factory(env, cfg.env_kwargs)()
    try:
        horizon = e.spec.max_episode_steps if e.spec is not None else None
        horizon = horizon or getattr(e.unwrapped, "max_episode_steps", None)
        return describe(e.observation_space, "observation"), describe(e.action_space, "action"), horizon
    finally:
        e.close()
