"""Gymnasium's MuJoCo locomotion steps without their Python bookkeeping, to the same numbers.

On Hopper-v5 about 60 of the 137 microseconds of ``env.step`` here are Python around the
physics: properties re-read every step, the healthy test computed twice, ``np.clip`` and
``np.all`` wrappers, an ``info`` dict that ``VectorEnv`` throws away, the time-limit and
action-noise wrappers' calls. ``stepper`` gives, for an env whose chain it recognises, a step
function that does the same work in fewer calls: the same ``mj_step`` and
``mj_rnePostConstraint`` on the env's own model and data, the same observation, reward and
termination by the same floating-point operations in the same order (read from the env's own
attributes, so its constructor arguments hold), the time limit's counter advanced as the
wrapper advances it, and the action noise drawn from the same generator. The env object stays
Gymnasium's: its ``reset``, seeding, spaces and saved state are untouched.
``tests/unit/test_locomotion.py`` steps each task both ways side by side through terminations,
truncations and resets and finds the same values bit for bit.

Recognised: ``HalfCheetahEnv``, ``HopperEnv`` and ``Walker2dEnv`` of Gymnasium's v5 modules
(those exact classes, no subclass), without rendering, inside a ``TimeLimit``, optionally inside
tops' ``ActionNoise``, with no other wrapper. Anything else steps through ``env.step``.

The lean step re-implements private physics: it reads nine private attributes of Gymnasium's
envs and repeats their reward and termination logic. A release that changed that logic but kept
the names would give silently wrong numbers, so the lean step is used only with the Gymnasium and
MuJoCo versions the side-by-side test verified (``VERIFIED``); with any other, every env steps
through ``env.step`` and one warning says so. ``TOPS_LEAN_STEP=0`` in the environment turns it off.
"""

from __future__ import annotations

import os
import warnings
from importlib import metadata
from typing import Callable

import gymnasium as gym
import numpy as np

from .noise import ActionNoise

Step = Callable[[np.ndarray], tuple[np.ndarray, float, bool, bool]]


def _classes() -> dict[type, str]:
    try:
        from gymnasium.envs.mujoco.half_cheetah_v5 import HalfCheetahEnv
        from gymnasium.envs.mujoco.hopper_v5 import HopperEnv
        from gymnasium.envs.mujoco.walker2d_v5 import Walker2dEnv
    except Exception:  # MuJoCo or its Gymnasium envs missing: nothing to recognise
        return {}
    return {HalfCheetahEnv: "cheetah", HopperEnv: "hopper", Walker2dEnv: "walker"}


VERIFIED = {"gymnasium": ("1.4.0",), "mujoco": ("4.2.0",)}
"""The versions ``tests/unit/test_locomotion.py`` found the lean step bit for bit equal to
``env.step`` with: add a version here only after that test passes under it."""
OFF = "TOPS_LEAN_STEP"
_warned: set[str] = set()


def unverified() -> list[str]:
    """The installed packages of ``VERIFIED`` whose version the lean step was not verified with."""
    out = []
    for name, versions in VERIFIED.items():
        try:
            have = metadata.version(name)
        except metadata.PackageNotFoundError:
            have = "not installed"
        if have not in versions:
            out.append(f"{name} {have} (verified: {', '.join(versions)})")
    return out


def enabled() -> bool:
    """Whether the lean step may be used: not turned off (``TOPS_LEAN_STEP=0``), and the installed
    Gymnasium and MuJoCo are versions it was verified with (else one warning per process)."""
    if os.environ.get(OFF, "1").strip() == "0":
        return False
    off = unverified()
    if off:
        key = "; ".join(off)
        if key not in _warned:
            _warned.add(key)
            warnings.warn(f"tops steps MuJoCo locomotion envs through env.step: its lean step was verified with "
                          f"other versions than {key}", stacklevel=3)
        return False
    return True


def stepper(env: gym.Env, verified_only: bool = True) -> Step | None:
    """A step function ``action -> (obs, reward, terminated, truncated)`` for ``env`` (what
    ``env.step`` returns, without ``info``), or None when ``env`` is not a recognised chain or the
    lean step is not ``enabled`` (``verified_only=False``: whatever the versions, for the test
    that verifies them)."""
    noise, inner = (env, env.env) if type(env) is ActionNoise else (None, env)
    if type(inner) is not gym.wrappers.TimeLimit:
        return None
    base = inner.env
    kind = _classes().get(type(base))
    if kind is None or base.render_mode is not None or (verified_only and not enabled()):
        return None
    physics = _physics(base, kind)
    limit = inner

    def step(action):
        if noise is not None:
            action = noise.action(action)
        obs, reward, terminated = physics(action)
        limit._elapsed_steps += 1
        return obs, reward, terminated, limit._elapsed_steps >= limit._max_episode_steps

    return step


def _physics(env, kind: str):
    """The base env's ``step`` as a closure over its model, data and settings."""
    import mujoco  # only here: a base install without MuJoCo imports tops

    model, data, frame_skip = env.model, env.data, env.frame_skip
    dt = env.dt  # the property's product, once (the model's timestep does not change)
    qpos, qvel, ctrl = data.qpos, data.qvel, data.ctrl
    nu = model.nu
    mj_step, post = mujoco.mj_step, mujoco.mj_rnePostConstraint
    add_reduce = np.add.reduce
    skip = 1 if env._exclude_current_positions_from_observation else 0
    forward_w, ctrl_w = env._forward_reward_weight, env._ctrl_cost_weight
    walking = kind != "cheetah"
    if walking:
        healthy_r, terminate = env._healthy_reward, env._terminate_when_unhealthy
        min_z, max_z = env._healthy_z_range
        min_angle, max_angle = env._healthy_angle_range
        state_range = env._healthy_state_range if kind == "hopper" else None

    def healthy() -> bool:
        z, angle = qpos[1], qpos[2]
        ok = min_z < z < max_z and min_angle < angle < max_angle
        if ok and state_range is not None:  # Hopper: every state but the first two within range
            state = np.concatenate((qpos, qvel))[2:]
            ok = bool(((state_range[0] < state) & (state < state_range[1])).all())
        return ok

    shape = (nu,)

    def physics(action):
        if getattr(action, "shape", None) != shape and np.shape(action) != shape:
            raise ValueError(f"Action dimension mismatch. Expected {shape}, found {np.shape(action)}")
        x_before = qpos[0]
        ctrl[:] = action
        mj_step(model, data, frame_skip)  # positional: the binding's keyword parsing costs more
        post(model, data)
        x_velocity = (qpos[0] - x_before) / dt
        velocity = qvel
        if walking:  # np.clip(v, -10, 10)'s values, without its wrapper
            velocity = np.minimum(np.maximum(qvel, -10.0), 10.0)
        obs = np.concatenate((qpos[skip:], velocity))
        ctrl_cost = ctrl_w * add_reduce(np.square(action))  # np.sum's reduction, without its wrapper
        if not walking:
            return obs, forward_w * x_velocity - ctrl_cost, False
        ok = healthy()
        reward = forward_w * x_velocity + ok * healthy_r - ctrl_cost
        return obs, reward, (not ok) and terminate

    return physics
