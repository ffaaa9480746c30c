"""The lean locomotion steps (``tops.envs.locomotion``) against Gymnasium's own ``env.step``."""

import os
import warnings

import gymnasium as gym
import numpy as np
import pytest

if not os.environ.get("CI"):  # CI must run the side-by-side test that guards the lean step
    pytest.importorskip("mujoco")

from tops.envs.factory import ActionNoise, env_factory, lean_spec  # noqa: E402
from tops.envs.locomotion import stepper  # noqa: E402
from tops.envs.vector import VectorEnv  # noqa: E402


@pytest.fixture(autouse=True)
def verified_here(monkeypatch):
    """These tests verify the lean step under the installed versions, whichever they are: the
    guard that keeps it to verified versions in use is tested on its own below."""
    from importlib import metadata

    from tops.envs import locomotion

    monkeypatch.setattr(locomotion, "VERIFIED", {n: (metadata.version(n),) for n in locomotion.VERIFIED})

CASES = [
    ("HalfCheetah-v5", {}),
    ("Hopper-v5", {}),
    ("Walker2d-v5", {}),
    # the constructor's settings are the env's own: read from it, not assumed
    ("Hopper-v5", {"exclude_current_positions_from_observation": False, "ctrl_cost_weight": 0.3,
                   "healthy_reward": 0.5, "healthy_state_range": (-50.0, 50.0), "terminate_when_unhealthy": False}),
    ("Walker2d-v5", {"forward_reward_weight": 2.0, "healthy_z_range": (0.5, 2.0),
                     "healthy_angle_range": (-2.0, 2.0), "terminate_when_unhealthy": False,
                     "max_episode_steps": 60}),
    ("HalfCheetah-v5", {"forward_reward_weight": 0.5, "max_episode_steps": 40}),
]


def _pair(env_id, kwargs, noise):
    build = env_factory(env_id, kwargs, noise)
    return build(), build()


@pytest.mark.parametrize("noise", [0.0, 0.1])
@pytest.mark.parametrize("env_id,kwargs", CASES)
def test_the_lean_step_is_gymnasiums_step_bit_for_bit(env_id, kwargs, noise):
    ref, lean = _pair(env_id, kwargs, noise)
    step = stepper(lean, verified_only=False)  # verifies the installed versions, whichever they are
    assert step is not None
    ref.reset(seed=7)
    lean.reset(seed=7)
    rng = np.random.default_rng(0)
    # actions beyond the bounds too: the noise wrapper clips, the physics clamps
    actions = rng.uniform(-1.5, 1.5, (1500, ref.action_space.shape[0])).astype(ref.action_space.dtype)
    ends = {"terminated": 0, "truncated": 0}
    for a in actions:
        o1, r1, te1, tr1, _ = ref.step(a)
        o2, r2, te2, tr2 = step(a)
        assert o1.dtype == o2.dtype and np.array_equal(o1, o2)
        assert type(r2) is type(r1) and r1 == r2
        assert bool(te1) == bool(te2) and bool(tr1) == bool(tr2)
        if te1 or tr1:
            ends["terminated" if te1 else "truncated"] += 1
            assert np.array_equal(ref.reset()[0], lean.reset()[0])
    # the cases reach the ends they are about
    if env_id != "HalfCheetah-v5" and kwargs.get("terminate_when_unhealthy", True):
        assert ends["terminated"] > 0
    if "max_episode_steps" in kwargs or env_id == "HalfCheetah-v5":
        assert ends["truncated"] > 0


def test_a_wrong_action_shape_is_refused_as_gymnasium_refuses_it():
    env = env_factory("Hopper-v5", {}, 0.0)()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="Action dimension mismatch"):
        stepper(env)(np.zeros(4))


def test_chains_it_does_not_know_step_through_gymnasium():
    from gymnasium.envs.mujoco.hopper_v5 import HopperEnv

    class MyHopper(HopperEnv):
        pass

    assert stepper(gym.make("Hopper-v5")) is None  # the passive checker and order enforcing
    assert stepper(gym.make(lean_spec("CartPole-v1"))) is None
    assert stepper(gym.make(lean_spec("Hopper-v5"), render_mode="rgb_array")) is None
    assert stepper(gym.wrappers.TimeLimit(MyHopper(), 100)) is None  # a subclass may step otherwise
    inner = gym.wrappers.ClipAction(gym.make(lean_spec("Hopper-v5")))
    assert stepper(inner) is None and stepper(ActionNoise(inner, 0.1)) is None
    assert stepper(gym.make(lean_spec("Hopper-v5"))) is not None
    assert stepper(ActionNoise(gym.make(lean_spec("Hopper-v5")), 0.1)) is not None


def test_a_vector_env_steps_lean_and_its_restored_state_goes_on_the_same():
    build = env_factory("Hopper-v5", {}, 0.1)
    vec, ref = VectorEnv(build, 2), VectorEnv(build, 2)
    ref.steps = [None, None]  # Gymnasium's step
    assert all(s is not None for s in vec.steps)
    vec.reset(seed=3)
    ref.reset(seed=3)
    rng = np.random.default_rng(1)
    for t in range(300):
        a = rng.uniform(-1, 1, (2, 3)).astype(np.float32)
        (*got, final), (*want, ref_final) = vec.step(a), ref.step(a)
        for x, y in zip(got, want):
            assert np.array_equal(x, y)
        ended = got[2] | got[3]
        assert np.array_equal(final[ended], ref_final[ended])
        if t == 150:
            state, missing = vec.state_dict()
            assert not missing
            fresh = VectorEnv(build, 2)
            fresh.load_state_dict(state)
            vec = fresh


def test_action_noise_clips_as_np_clip():
    env = ActionNoise(gym.make(lean_spec("Hopper-v5")), 0.5)
    twin = ActionNoise(gym.make(lean_spec("Hopper-v5")), 0.5)
    env.reset(seed=4)
    twin.reset(seed=4)
    rng = np.random.default_rng(2)
    for _ in range(200):
        a = rng.uniform(-1.2, 1.2, 3).astype(np.float32)
        noisy = a + twin.np_random.normal(0.0, 0.5, size=3)
        want = np.clip(noisy, twin.action_space.low, twin.action_space.high).astype(np.float32)
        got = env.action(a)
        assert got.dtype == want.dtype and np.array_equal(got, want)


def test_the_lean_step_is_used_only_with_the_versions_it_was_verified_with(monkeypatch):
    from tops.envs import locomotion

    env = gym.make(lean_spec("Hopper-v5"))
    cartpole = gym.make(lean_spec("CartPole-v1"))
    monkeypatch.setattr(locomotion, "VERIFIED", {"gymnasium": ("0.0.1",), "mujoco": locomotion.VERIFIED["mujoco"]})
    monkeypatch.setattr(locomotion, "_warned", set())
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        assert stepper(cartpole) is None and not said  # nothing to warn of where no lean step applies
        assert stepper(env) is None and stepper(env) is None
        assert stepper(env, verified_only=False) is not None
    assert len(said) == 1 and "verified: 0.0.1" in str(said[0].message)  # once per process
    vec = VectorEnv(lambda: gym.make(lean_spec("Hopper-v5")), 2)
    assert vec.steps == [None, None]  # every env falls back to env.step


def test_an_environment_variable_turns_the_lean_step_off(monkeypatch):
    env = gym.make(lean_spec("Hopper-v5"))
    assert stepper(env) is not None  # under versions it was verified with
    monkeypatch.setenv("TOPS_LEAN_STEP", "0")
    assert stepper(env) is None
