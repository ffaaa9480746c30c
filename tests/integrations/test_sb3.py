"""tops.integrations.sb3: Stable-Baselines3's PPO learning from the augmented reward of its own
rollout's y (Eq. 9-10), the guards, and the optimum it reaches on a task with a derived answer."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

sb3_lib = pytest.importorskip("stable_baselines3")

import tops  # noqa: E402
from stable_baselines3 import PPO, SAC  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize  # noqa: E402
from tests.helpers import count_env  # noqa: E402
from tops.tasks.noisy_gain import NoisyGainEnv  # noqa: E402
from tops.integrations import sb3  # noqa: E402

LAM = 0.5


def _rollouts(monkeypatch, algo_kwargs=None, n_envs=2, rollouts=3, value_scale=1.0):
    """Train PPO on a counting env (one terminating at 5, one cut by a time limit at 7: rewards that differ a
    lot between steps) and record, at each call of ``train`` (after the rollout, before any
    gradient step), what the buffer holds and what the env reported."""
    env = sb3.wrap(DummyVecEnv([count_env(terminate_at=5 + 3 * i, max_steps=7) for i in range(n_envs)]), lam=LAM,
                   value_scale=value_scale)

    class Recording(sb3.TOPSCallback):  # which steps SB3 bootstraps at a time limit
        def _on_rollout_start(self):
            super()._on_rollout_start()
            self.truncated = []

        def _on_step(self):
            self.truncated.append(np.array([bool(d and i.get("TimeLimit.truncated", False))
                                            for d, i in zip(self.locals["dones"], self.locals["infos"])]))
            return super()._on_step()

    cb = Recording()
    seen = []
    real = PPO.train

    def train(self):
        buf = self.rollout_buffer
        adv = buf.advantages.copy()
        buf.compute_returns_and_advantage(last_values=cb.locals["values"], dones=cb.locals["dones"])
        seen.append({"raw": np.stack(cb.raw), "rewards": buf.rewards.copy(), "y": cb.wrapper.y,
                     "adv": adv, "adv_again": buf.advantages.copy(),
                     "truncated": np.stack(cb.truncated)})
        return real(self)

    monkeypatch.setattr(PPO, "train", train)
    model = PPO("MlpPolicy", env, n_steps=16, batch_size=16, n_epochs=1, seed=0, **(algo_kwargs or {}))
    model.learn(16 * n_envs * rollouts, callback=cb)
    return seen


def test_y_is_the_mean_raw_reward_of_the_rollout_being_learned_from(monkeypatch):
    seen = _rollouts(monkeypatch)
    assert len(seen) == 3
    ys = [s["y"] for s in seen]
    for s in seen:
        assert s["y"] == pytest.approx(s["raw"].mean())  # Eq. 10 on this rollout, not the previous one
        want = tops.augmented_reward(s["raw"], s["y"], LAM)  # Eq. 9 at that y
        plain = ~s["truncated"]  # SB3 adds gamma V(s_T) to the reward of a time-limit step
        np.testing.assert_allclose(s["rewards"][plain], want[plain], rtol=1e-6, atol=1e-5)
        assert np.array_equal(s["adv"], s["adv_again"])  # the advantages are those of these rewards
    assert len(set(np.round(ys, 6))) > 1  # the rollouts differ, so a y one rollout late would show


@pytest.mark.parametrize("value_scale, gamma, scale", [(0.01, 0.99, 0.01), ("auto", 0.9, 0.1), ("auto", 0.99, 0.01)])
def test_a_value_scale_multiplies_the_augmented_reward_and_leaves_y_alone(monkeypatch, value_scale, gamma, scale):
    # "auto" (the default) is 1 - gamma of the learner, set when training starts
    seen = _rollouts(monkeypatch, algo_kwargs={"gamma": gamma}, value_scale=value_scale)
    for s in seen:
        assert s["y"] == pytest.approx(s["raw"].mean())  # y of the raw rewards, as without a scale
        want = scale * tops.augmented_reward(s["raw"], s["y"], LAM)
        plain = ~s["truncated"]
        np.testing.assert_allclose(s["rewards"][plain], want[plain], rtol=1e-5, atol=1e-7)


def test_bad_value_scales_are_refused_and_auto_needs_the_callback():
    for bad in (0.0, -1.0, float("nan"), True, "one"):
        with pytest.raises(ValueError, match="value_scale must be 'auto'.*or a positive number"):
            sb3.wrap(DummyVecEnv([count_env(max_steps=7)]), lam=1.0, value_scale=bad)
    env = sb3.wrap(DummyVecEnv([count_env(max_steps=7)]), lam=1.0)
    env.reset()
    with pytest.raises(RuntimeError, match="set by TOPSCallback when training starts"):
        env.step(np.zeros((1, 1), np.float32))
    assert sb3.wrap(DummyVecEnv([count_env(max_steps=7)]), lam=1.0, value_scale=1).value_scale == 1.0


def test_augmented_reward_and_batch_y_are_public_and_are_the_ones_tops_uses():
    from tops import objective

    assert tops.augmented_reward is objective.augmented_reward and tops.batch_y is objective.estimate_y
    r = np.array([1.0, -2.0, 0.5])
    assert tops.batch_y(r) == pytest.approx(r.mean())
    np.testing.assert_allclose(tops.augmented_reward(r, 0.3, 2.0), r - 2.0 * r**2 + 2 * 2.0 * r * 0.3)


def test_reward_scaling_and_other_algorithms_are_refused():
    venv = DummyVecEnv([count_env(max_steps=7)])
    with pytest.raises(ValueError, match="norm_reward=True inside"):
        sb3.wrap(VecNormalize(venv, norm_reward=True), lam=1.0)
    sb3.wrap(VecNormalize(DummyVecEnv([count_env(max_steps=7)]), norm_obs=True, norm_reward=False), lam=1.0)
    outer = VecNormalize(sb3.wrap(DummyVecEnv([count_env(max_steps=7)]), lam=1.0), norm_reward=True)
    with pytest.raises(ValueError, match="wraps the TOPSVecEnv"):
        PPO("MlpPolicy", outer, n_steps=16, batch_size=16).learn(16, callback=sb3.TOPSCallback())
    with pytest.raises(ValueError, match="no TOPSVecEnv"):
        PPO("MlpPolicy", DummyVecEnv([count_env(max_steps=7)]), n_steps=16, batch_size=16).learn(
            16, callback=sb3.TOPSCallback())
    box = sb3.wrap(DummyVecEnv([lambda: gym.wrappers.TimeLimit(NoisyGainEnv(), 50)]), lam=1.0)
    with pytest.raises(ValueError, match="PPO and A2C.*got SAC"):
        SAC("MlpPolicy", box, learning_starts=0).learn(8, callback=sb3.TOPSCallback())
    with pytest.raises(ValueError, match="lam must be"):
        sb3.wrap(DummyVecEnv([count_env(max_steps=7)]), lam=-1.0)
    with pytest.raises(TypeError, match="VecEnv, a gymnasium env, an env id"):
        sb3.wrap(3, lam=1.0)


def test_the_eval_callback_logs_the_metrics_of_tops_evaluate():
    env = sb3.wrap(lambda: gym.wrappers.TimeLimit(NoisyGainEnv(), 50), lam=1.0)
    ev = sb3.TOPSEvalCallback(gym.wrappers.TimeLimit(NoisyGainEnv(), 50), lam=1.0, gamma=0.9, eval_freq=64,
                              n_eval_episodes=3)
    PPO("MlpPolicy", env, n_steps=64, batch_size=64, n_epochs=1, seed=0).learn(128, callback=[sb3.TOPSCallback(), ev])
    assert set(ev.last) == set(tops.objective.METRIC_NAMES) and ev.last["episodes"] == 3
    assert ev.last["return_mean"] != 0.0 and np.isfinite(ev.last["j_lambda_sigma"])


# NoisyGainEnv (tops.tasks.noisy_gain): the per-step J_lambda at lam = 2 is maximised by the executed
# action 1 / (2 lam) = 0.25; the risk-neutral optimum is the corner 1.
@pytest.mark.slow
@pytest.mark.parametrize("lam, target, tol", [(2.0, 0.25, 0.06), (0.0, 1.0, 0.1)])
def test_sb3_ppo_with_the_wrapper_reaches_the_risk_averse_optimum(lam, target, tol):
    make = lambda: gym.wrappers.TimeLimit(NoisyGainEnv(), 50)  # noqa: E731
    env = sb3.wrap(make, lam=lam) if lam else DummyVecEnv([make])
    model = PPO("MlpPolicy", env, gamma=0.9, seed=0)
    model.learn(200_000, callback=sb3.TOPSCallback() if lam else None)
    mean = float(model.predict(np.zeros(1, np.float32), deterministic=True)[0][0])
    assert abs(np.clip(mean, -1, 1) - target) <= tol, mean


def test_lam_y_and_the_value_scale_are_saved_with_the_model_and_restored_on_load(tmp_path):
    env = sb3.wrap(DummyVecEnv([count_env(terminate_at=5, max_steps=7)]), lam=0.7)
    model = PPO("MlpPolicy", env, n_steps=16, batch_size=16, n_epochs=1, gamma=0.9, seed=0)
    model.learn(32, callback=sb3.TOPSCallback())
    trained = sb3.find_wrapper(model.get_env())
    assert model.tops == {"lam": 0.7, "y": trained.y, "value_scale": pytest.approx(0.1)}
    model.save(tmp_path / "m.zip")
    loaded = sb3.load(tmp_path / "m.zip", DummyVecEnv([count_env(terminate_at=5, max_steps=7)]))
    w = sb3.find_wrapper(loaded.get_env())
    assert (w.lam, w.y, w.value_scale) == (0.7, trained.y, pytest.approx(0.1))
    obs = loaded.get_env().reset()
    np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0])
    assert sb3.load(tmp_path / "m.zip").get_env() is None  # no env given: none attached
    PPO("MlpPolicy", DummyVecEnv([count_env(terminate_at=5, max_steps=7)]), n_steps=16, batch_size=16).save(tmp_path / "plain")
    with pytest.raises(ValueError, match="holds no TOPS settings"):
        sb3.load(tmp_path / "plain.zip", env)


def test_the_eval_callback_samples_by_default_and_plays_a_vecenv_as_the_env_itself():
    make = lambda: gym.wrappers.TimeLimit(NoisyGainEnv(), 50)  # noqa: E731
    model = PPO("MlpPolicy", sb3.wrap(make, lam=1.0), n_steps=64, batch_size=64, n_epochs=1, seed=0)
    model.learn(64, callback=sb3.TOPSCallback())
    assert sb3.TOPSEvalCallback(make(), lam=1.0, gamma=0.9).deterministic is False  # as tops evaluate
    got = {}
    for name, env in (("gym", make()), ("vec", DummyVecEnv([make])), ("tops", sb3.wrap(make, lam=1.0, value_scale=1.0))):
        ev = sb3.TOPSEvalCallback(env, lam=1.0, gamma=0.9, n_eval_episodes=3, deterministic=True)
        ev.init_callback(model)
        got[name] = ev.evaluate()
    assert got["gym"]["episodes"] == 3 and got["gym"]["failure_rate"] == 0.0  # time limits, not failures
    # the same episodes, seeded alike (a VecEnv keeps rewards in float32); raw rewards through the wrapper
    assert got["vec"] == pytest.approx(got["gym"], rel=1e-6)
    assert got["tops"] == pytest.approx(got["gym"], rel=1e-6)
    with pytest.raises(ValueError, match="a VecEnv of one env"):
        sb3.TOPSEvalCallback(DummyVecEnv([make, make]), lam=1.0, gamma=0.9)
