"""tops.integrations.sb3 checks its arguments as tops' own settings are checked, and caps its
evaluation episodes as tops' own evaluation does."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv  # noqa: E402
from tests.helpers import count_env  # noqa: E402
from tops.integrations import sb3  # noqa: E402
from tops.sampling.evaluate import MAX_EPISODE_STEPS  # noqa: E402


@pytest.mark.parametrize("kwargs, words", [
    ({"lam": "1"}, "lam must be a real number >= 0, got '1'"),
    ({"lam": True}, "lam must be a real number"),
    ({"lam": -1.0}, "lam must be a finite number >= 0"),
    ({"lam": float("nan")}, "lam must be a finite number >= 0"),
    ({"lam": 1.0, "y0": float("nan")}, "y0 must be a finite number"),
    ({"lam": 1.0, "y0": "0"}, "y0 must be a real number"),
])
def test_wrap_refuses_what_is_no_lam_or_y0(kwargs, words):
    with pytest.raises(ValueError, match=words.replace("(", "\\(").replace(")", "\\)")):
        sb3.wrap("CartPole-v1", **kwargs)


def test_numpy_numbers_are_numbers():
    env = sb3.wrap("CartPole-v1", lam=np.float32(1.0), y0=np.float64(0.5))
    assert (env.lam, env.y) == (1.0, 0.5) and type(env.lam) is float


@pytest.mark.parametrize("reward, words", [(1e30, "augmented reward r~ = "), (float("nan"), "non-finite reward nan"),
                                           (1e39, "non-finite reward inf")])  # SB3's float32 buffer made it inf
def test_a_reward_sb3_cannot_store_is_refused_by_name(reward, words):
    env = sb3.wrap(DummyVecEnv([count_env(max_steps=5, reward=reward)]), lam=1.0, value_scale=1.0)
    env.reset()
    with pytest.raises(ValueError, match=words.replace("(", "\\(")):
        env.step(np.array([0]))


def test_the_eval_callback_takes_an_env_id_and_checks_gamma():
    cb = sb3.TOPSEvalCallback("CartPole-v1", lam=1.0, gamma=0.99)
    assert isinstance(cb.eval_env, gym.Env)
    for gamma in (1.0, 0.0, "0.9", float("nan")):
        with pytest.raises(ValueError, match="gamma must be"):
            sb3.TOPSEvalCallback("CartPole-v1", lam=1.0, gamma=gamma)
    with pytest.raises(TypeError, match="eval_env must be a gymnasium env, an env id or an SB3 VecEnv"):
        sb3.TOPSEvalCallback(42, lam=1.0, gamma=0.99)


class NeverEnds(gym.Env):
    observation_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
    action_space = gym.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(1, np.float32), {}

    def step(self, action):
        return np.zeros(1, np.float32), 0.0, False, False, {}


@pytest.mark.parametrize("vec", [False, True])
def test_an_eval_env_that_never_ends_is_refused_after_tops_own_cap(monkeypatch, vec):
    monkeypatch.setattr(sb3, "MAX_EPISODE_STEPS", 300)  # the cap is tops' (100,000); smaller here for speed
    env = DummyVecEnv([NeverEnds]) if vec else NeverEnds()
    cb = sb3.TOPSEvalCallback(env, lam=1.0, gamma=0.99, n_eval_episodes=1)
    cb.init_callback(PPO("MlpPolicy", DummyVecEnv([NeverEnds]), n_steps=64, batch_size=64))
    with pytest.raises(ValueError, match="has not ended an evaluation episode in 300 steps"):
        cb.evaluate()
    assert sb3.MAX_EPISODE_STEPS != MAX_EPISODE_STEPS  # the patch took: the module reads its cap at call time
