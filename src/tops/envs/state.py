"""The state of a running env as plain data, so that a resumed run continues its episodes exactly.

``capture(env)`` walks the wrapper chain (``ActionNoise``, ``TimeLimit``, ..., the env itself)
and keeps each layer's attributes: numbers, strings, NumPy arrays, NumPy and ``random``
generators (their bit-generator states), containers of these, and MuJoCo's ``MjData`` (the whole
simulation, derived quantities and solver warm start included). Attributes that describe rather
than evolve (spaces, specs, the MuJoCo model, renderers, functions) are left out. Anything else
cannot be saved: ``capture`` names it in ``missing``, and a run resumed from such a state is not
exact (the run says so). ``restore(env, state)`` writes the values back in place, so references
other objects hold (a wrapper's view of the env's generator) stay valid.

Everything is stored as tensors and plain Python data, as model files must be (they are read
with ``weights_only=True``); the ``MjData`` bytes are read back by an unpickler that admits
``mujoco.MjData`` and nothing else.
"""

from __future__ import annotations

import io
import pickle
import random
import types
from typing import Any

import gymnasium as gym
import numpy as np
import torch

PASS_THROUGH = frozenset({"OrderEnforcing", "PassiveEnvChecker"})
SKIPPED_NAMES = frozenset({"env", "spec", "_cached_spec", "metadata", "_metadata", "render_mode"})


def _static_types() -> tuple[type, ...]:
    found: list[type] = [gym.spaces.Space, gym.envs.registration.EnvSpec, types.FunctionType, types.MethodType,
                         types.BuiltinFunctionType, types.ModuleType, type]
    try:
        import mujoco

        found.append(mujoco.MjModel)
        from gymnasium.envs.mujoco.mujoco_rendering import MujocoRenderer

        found.append(MujocoRenderer)
    except ImportError:  # no MuJoCo here: nothing of it to skip
        pass
    return tuple(found)


class Unsaveable(Exception):
    """A value of an env's state that cannot be saved; the message says what it is."""
    pass


def _mjdata_type():
    try:
        import mujoco
    except ImportError:
        return None
    return mujoco.MjData


def _array(a: np.ndarray) -> dict:
    a = np.ascontiguousarray(a)
    if a.dtype.hasobject:
        raise Unsaveable(f"an array of Python objects ({a.dtype})")
    return {"__ndarray__": torch.from_numpy(a.reshape(-1).view(np.uint8).copy()), "dtype": a.dtype.str,
            "shape": list(a.shape)}


def _encode(v: Any, static: tuple[type, ...]) -> Any:
    if v is None or isinstance(v, (bool, int, float, str, complex)):
        return v
    if isinstance(v, np.generic):
        return {"__npscalar__": _array(np.asarray(v))}
    if isinstance(v, np.ndarray):
        return _array(v)
    if isinstance(v, np.random.Generator):
        return {"__generator__": v.bit_generator.state}
    if isinstance(v, np.random.RandomState):
        return {"__randomstate__": v.get_state(legacy=False)}
    if isinstance(v, random.Random):
        return {"__random__": list(v.getstate()[1]), "version": v.getstate()[0], "gauss": v.getstate()[2]}
    mjdata = _mjdata_type()
    if mjdata is not None and isinstance(v, mjdata):
        return {"__mjdata__": torch.frombuffer(bytearray(pickle.dumps(v)), dtype=torch.uint8)}
    if isinstance(v, (list, tuple)):
        return {"__seq__": [_encode(x, static) for x in v], "tuple": isinstance(v, tuple)}
    if isinstance(v, dict):
        if not all(isinstance(k, (str, int)) for k in v):
            raise Unsaveable("a mapping with keys other than strings and integers")
        return {"__map__": [[k, _encode(x, static)] for k, x in v.items()]}
    raise Unsaveable(type(v).__name__)


def _layers(env: gym.Env) -> list[gym.Env]:
    out = [env]
    while isinstance(out[-1], gym.Wrapper):
        out.append(out[-1].env)
    return out


def capture(env: gym.Env) -> tuple[list[dict], list[str]]:
    """``(state, missing)``: every layer's evolving attributes, and the ``Layer.attribute (type)``
    of those that cannot be saved."""
    static = _static_types()
    state, missing = [], []
    for layer in _layers(env):
        attrs = {}
        for name, value in vars(layer).items():
            if name in SKIPPED_NAMES or isinstance(value, static):
                continue
            try:
                attrs[name] = _encode(value, static)
            except Unsaveable as exc:
                missing.append(f"{type(layer).__name__}.{name} ({exc})")
        state.append({"type": type(layer).__name__, "attrs": attrs})
    return state, missing


class _MjDataOnly(pickle.Unpickler):
    def find_class(self, module: str, name: str):
        if (module, name) == ("mujoco._structs", "MjData"):
            return _mjdata_type()
        raise pickle.UnpicklingError(f"a saved env state may hold mujoco.MjData only, not {module}.{name}")


def _decode(v: Any, current: Any) -> Any:
    if not isinstance(v, dict):
        return v
    if "__ndarray__" in v:
        raw = v["__ndarray__"].numpy().tobytes()
        return np.frombuffer(raw, dtype=np.dtype(v["dtype"])).reshape(v["shape"]).copy()
    if "__npscalar__" in v:
        return _decode(v["__npscalar__"], None)[()]
    if "__seq__" in v:
        items = [_decode(x, None) for x in v["__seq__"]]
        return tuple(items) if v["tuple"] else items
    if "__map__" in v:
        return {k: _decode(x, None) for k, x in v["__map__"]}
    if "__random__" in v:
        r = current if isinstance(current, random.Random) else random.Random()
        r.setstate((v["version"], tuple(v["__random__"]), v["gauss"]))
        return r
    if "__generator__" in v:
        g = current if isinstance(current, np.random.Generator) else np.random.default_rng()
        if g.bit_generator.state["bit_generator"] != v["__generator__"]["bit_generator"]:
            g = np.random.Generator(getattr(np.random, v["__generator__"]["bit_generator"])())
        g.bit_generator.state = v["__generator__"]
        return g
    if "__randomstate__" in v:
        r = current if isinstance(current, np.random.RandomState) else np.random.RandomState()
        r.set_state(v["__randomstate__"])
        return r
    if "__mjdata__" in v:
        import mujoco

        saved = _MjDataOnly(io.BytesIO(v["__mjdata__"].numpy().tobytes())).load()
        if isinstance(current, mujoco.MjData):
            mujoco.mj_copyData(current, current.model, saved)  # in place: the env's model keeps its data
            return current
        return saved
    raise ValueError(f"not a saved env value: keys {sorted(v)}")


def restore(env: gym.Env, state: list[dict]) -> None:
    """Write a ``capture``d state back into an env built the same way; ``ValueError`` where the
    env's wrapper chain differs from the saved one."""
    layers = _layers(env)
    kinds = {type(x).__name__ for x in layers}
    # a state saved before tops built ids without gym.make's pass-through wrappers: they hold
    # nothing of the episode (``tops.envs.factory.lean_spec``)
    state = [s for s in state if s["type"] not in PASS_THROUGH or s["type"] in kinds]
    if [type(x).__name__ for x in layers] != [s["type"] for s in state]:
        raise ValueError(f"the saved env state is of the wrapper chain {[s['type'] for s in state]}, this env is "
                         f"{[type(x).__name__ for x in layers]}")
    for layer, saved in zip(layers, state):
        for name, value in saved["attrs"].items():
            current = getattr(layer, name, None) if name in vars(layer) else None
            new = _decode(value, current)
            if isinstance(current, np.ndarray) and isinstance(new, np.ndarray) and current.shape == new.shape \
                    and current.dtype == new.dtype and current.flags.writeable:
                current[...] = new  # in place: views of it stay valid
            elif new is not current:
                setattr(layer, name, new)
