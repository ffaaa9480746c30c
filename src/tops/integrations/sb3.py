"""TOPS in Stable-Baselines3: any of its on-policy actor-critics (PPO, A2C) learns from the
augmented reward ``r~ = r - lam r^2 + 2 lam r y`` (Eq. 9) with ``y`` the mean raw reward of the
rollout it learns from (Eq. 10), which makes SB3's PPO TOPS-PPO with a V critic.

    from stable_baselines3 import PPO
    from . import sb3

    model = PPO("MlpPolicy", sb3.wrap(env, lam=1.0))
    model.learn(100_000, callback=sb3.TOPSCallback())

``wrap`` puts ``TOPSVecEnv`` around a (vector) env: the learner sees ``r~`` (times
``value_scale``, by default ``1 - gamma`` of the learner), and each step's
``info["raw_reward"]`` keeps the env's own reward. ``y`` is not known until a rollout ends, and
SB3 computes the rollout's advantages before it calls ``on_rollout_end``; so ``TOPSCallback``
collects the raw rewards during the rollout and, at its end, sets ``y`` to their mean, corrects
the buffer's rewards to that ``y`` (``r~`` is linear in ``y``: the correction is
``2 lam r (y_new - y_used)``, which leaves SB3's time-limit bootstrap in the stored reward
untouched) and computes the returns and advantages again, before any gradient step. Learning
therefore uses the ``y`` of the batch being learned from, as Algorithm 1 does.

Refused, because they break the definition: reward normalisation anywhere around the wrapper
(``VecNormalize(norm_reward=True)``: the variance term depends on the reward's scale), and
algorithms whose rollout loop is not SB3's ``OnPolicyAlgorithm.collect_rollouts`` with a
``RolloutBuffer`` (off-policy algorithms, sb3-contrib's recurrent or maskable variants).
``TOPSEvalCallback`` logs the risk metrics of ``tops evaluate`` to SB3's logger. The callback
keeps ``lam``, ``y`` and ``value_scale`` on the model (``model.tops``), which SB3's ``save``
stores; ``load(path, env)`` restores the model with its env wrapped at those values.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

try:
    from stable_baselines3 import A2C, PPO
    from stable_baselines3.common.buffers import RolloutBuffer
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecEnvWrapper, VecNormalize
except ImportError as exc:  # pragma: no cover - the message is the point
    raise ImportError("tops.integrations.sb3 needs Stable-Baselines3: pip install 'tops[sb3]'") from exc

from ..objective import augmented_reward, check_lam, check_number, episode_metrics, estimate_y
from ..sampling.checks import REWARD_RULE, bad_reward, rewards_ok
from ..sampling.evaluate import MAX_EPISODE_STEPS

SUPPORTED = (PPO, A2C)  # exactly these classes: a subclass may reorder the rollout's hooks


def _normalises_rewards(venv: Any) -> bool:
    return isinstance(venv, VecNormalize) and bool(venv.norm_reward)


def _chain(venv: Any) -> list:
    """``venv`` and every vector env it wraps, outermost first."""
    out = [venv]
    while isinstance(out[-1], VecEnvWrapper):
        out.append(out[-1].venv)
    return out


class TOPSVecEnv(VecEnvWrapper):
    """Reports ``r~ = r - lam r^2 + 2 lam r y`` (Eq. 9) at the current ``y``; ``info["raw_reward"]``
    holds each step's own reward. ``TOPSCallback`` sets ``y`` and corrects each rollout to its own
    ``y``; without it ``y`` stays at its start value (``y0``)."""

    def __init__(self, venv: VecEnv, lam: float, y0: float = 0.0, value_scale: float | str = "auto"):
        if not isinstance(venv, VecEnv):
            raise TypeError(f"TOPSVecEnv wraps a Stable-Baselines3 VecEnv, got {type(venv).__name__}; "
                            f"use tops.integrations.sb3.wrap(env, lam) for a gymnasium env")
        if any(_normalises_rewards(v) for v in _chain(venv)):
            raise ValueError("TOPSVecEnv refuses a VecNormalize with norm_reward=True inside it: the variance "
                             "term of r~ depends on the reward's scale; use VecNormalize(norm_reward=False)")
        if value_scale != "auto" and not (isinstance(value_scale, (int, float)) and not isinstance(value_scale, bool)
                                          and np.isfinite(value_scale) and value_scale > 0):
            raise ValueError(f"value_scale must be 'auto' (1 - gamma of the learner) or a positive number (1: r~ as "
                             f"it is; 1 - gamma: values on the scale of one reward), got {value_scale!r}")
        super().__init__(venv)
        self.lam = check_lam(lam)
        self.y = check_number("y0", y0)
        self.value_scale: float | None = None if value_scale == "auto" else float(value_scale)

    def reset(self):
        """Reset the wrapped VecEnv; returns its first observations."""
        return self.venv.reset()

    def step_wait(self):
        """The wrapped VecEnv's step with ``r~`` at the current ``y`` (times ``value_scale``) as the
        reward; each ``info["raw_reward"]`` holds the raw one."""
        if self.value_scale is None:
            raise RuntimeError("value_scale='auto' is 1 - gamma of the learner, set by TOPSCallback when training "
                               "starts; train with the callback, or give value_scale a number")
        obs, rewards, dones, infos = self.venv.step_wait()
        raw = np.asarray(rewards, np.float64)
        for info, r in zip(infos, raw):
            info["raw_reward"] = float(r)
        if not rewards_ok(raw):
            j, what = bad_reward(raw)
            raise ValueError(f"env {j} of the wrapped VecEnv returned {what}; {REWARD_RULE}")
        # value_scale multiplies r~ after it is formed from the raw reward: the objective is unchanged
        # (PPO standardises its advantages), only the values the critic must output shrink
        tilde = self.value_scale * augmented_reward(raw, self.y, self.lam)
        if not rewards_ok(tilde):  # r^2 of a large reward: SB3 stores rewards as float32
            j = bad_reward(tilde)[0]
            raise ValueError(f"env {j}'s reward {raw[j]!r} gives the augmented reward r~ = {tilde[j]!r} at lam="
                             f"{self.lam:g}, y={self.y:g}, beyond float32's range, where SB3 keeps rewards; tops "
                             f"never rescales rewards (the variance term depends on their scale): rescale the "
                             f"env's rewards yourself, or lower lam")
        return obs, tilde.astype(np.float32), dones, infos


def wrap(env: Any, lam: float, y0: float = 0.0, value_scale: float | str = "auto") -> TOPSVecEnv:
    """``TOPSVecEnv`` around ``env``: a VecEnv, or a gymnasium env, an env id or a function that
    makes an env (put in SB3's ``Monitor``, so SB3 logs the raw episode returns, and a
    ``DummyVecEnv``). ``value_scale`` multiplies the reported ``r~`` after it is formed: "auto"
    (the default) is ``1 - gamma`` of the learner, set by ``TOPSCallback``, which puts SB3's values
    on the scale of one reward, as tops' own critics learn them; 1 reports ``r~`` as it is. PPO
    and A2C standardise or scale-free their policy steps, so the policy's objective is the same;
    without the scale, SB3's value net lagged far behind the augmented values on Hopper-v5."""
    if isinstance(env, str):
        import gymnasium as gym

        env_id = env
        return TOPSVecEnv(DummyVecEnv([lambda: Monitor(gym.make(env_id))]), lam, y0, value_scale)
    if isinstance(env, VecEnv):
        return TOPSVecEnv(env, lam, y0, value_scale)
    if callable(env) and not hasattr(env, "step"):
        return TOPSVecEnv(DummyVecEnv([lambda: Monitor(env())]), lam, y0, value_scale)
    if hasattr(env, "step") and hasattr(env, "reset"):
        return TOPSVecEnv(DummyVecEnv([lambda: Monitor(env)]), lam, y0, value_scale)
    raise TypeError(f"wrap takes a VecEnv, a gymnasium env, an env id or a function that makes an env, got "
                    f"{type(env).__name__}")


def find_wrapper(venv: Any) -> TOPSVecEnv:
    """The ``TOPSVecEnv`` in ``venv``'s chain; refuses a chain without one, or one that rescales
    rewards around it."""
    chain = _chain(venv)
    found = [v for v in chain if isinstance(v, TOPSVecEnv)]
    if not found:
        raise ValueError("the model's env has no TOPSVecEnv: build it with tops.integrations.sb3.wrap(env, lam)")
    outer = chain[: chain.index(found[0])]
    if any(_normalises_rewards(v) for v in outer):
        raise ValueError("a VecNormalize with norm_reward=True wraps the TOPSVecEnv: it would rescale r~, whose "
                         "variance term depends on the reward's scale; use VecNormalize(norm_reward=False)")
    return found[0]


def wrapper_settings(wrapper: TOPSVecEnv) -> dict[str, float]:
    """What a model trained through ``wrapper`` keeps of it (``model.tops``, saved by SB3's
    ``save`` with the model's other attributes): ``lam``, the last ``y`` and ``value_scale``."""
    return {"lam": wrapper.lam, "y": wrapper.y, "value_scale": wrapper.value_scale}


def load(path: Any, env: Any = None, algo: type = PPO, **kwargs: Any):
    """An SB3 model saved after training with ``TOPSCallback`` (``algo.load(path, **kwargs)``),
    with ``env`` (as ``wrap`` takes it; None: no env) wrapped at the ``lam``, ``y`` and
    ``value_scale`` it was trained with, so a loaded model continues (or is evaluated) on the
    objective it learnt; a model saved without them is refused by name."""
    model = algo.load(path, **kwargs)
    settings = getattr(model, "tops", None)
    if not isinstance(settings, dict) or "lam" not in settings:
        raise ValueError(f"{path} holds no TOPS settings: it was not trained with tops.integrations.sb3's "
                         f"TOPSCallback (load it with {algo.__name__}.load and wrap its env with the lam it used)")
    if env is not None:
        model.set_env(wrap(env, settings["lam"], settings["y"], settings["value_scale"]))
    return model


class TOPSCallback(BaseCallback):
    """Sets ``y`` (Eq. 10) from each rollout's raw rewards and makes that rollout's rewards,
    returns and advantages those of its own ``y`` before SB3 learns from it. ``y`` is logged as
    ``tops/y``."""

    def __init__(self, verbose: int = 0):
        super().__init__(verbose)
        self.wrapper: TOPSVecEnv | None = None
        self.raw: list[np.ndarray] = []

    def _on_training_start(self) -> None:
        if type(self.model) not in SUPPORTED:
            raise ValueError(f"TOPSCallback works with Stable-Baselines3's PPO and A2C, whose rollout ends in "
                             f"the order it relies on; got {type(self.model).__name__}")
        if type(self.model.rollout_buffer) is not RolloutBuffer:
            raise ValueError(f"TOPSCallback needs SB3's RolloutBuffer, got {type(self.model.rollout_buffer).__name__} "
                             f"(Dict observations are not supported)")
        self.wrapper = find_wrapper(self.training_env)
        if self.wrapper.value_scale is None:  # "auto": values on the scale of one reward, as tops' critics'
            gamma = float(self.model.gamma)
            self.wrapper.value_scale = 1.0 - gamma if gamma < 1.0 else 1.0
        self.model.tops = wrapper_settings(self.wrapper)

    def _on_rollout_start(self) -> None:
        self.raw = []

    def _on_step(self) -> bool:
        self.raw.append(np.array([info["raw_reward"] for info in self.locals["infos"]], np.float64))
        return True

    def _on_rollout_end(self) -> None:
        buf, w = self.model.rollout_buffer, self.wrapper
        raw = np.stack(self.raw)  # (n_steps, n_envs), the buffer's layout
        if raw.shape != buf.rewards.shape:
            raise RuntimeError(f"TOPSCallback saw {raw.shape} rewards for a rollout buffer of {buf.rewards.shape}")
        y = estimate_y(raw)  # Eq. 10: the mean raw reward of the batch being learned from
        buf.rewards += (w.value_scale * 2.0 * w.lam * raw * (y - w.y)).astype(buf.rewards.dtype)  # Eq. 9 at the new y
        buf.compute_returns_and_advantage(last_values=self.locals["values"], dones=self.locals["dones"])
        w.y = y
        self.model.tops = wrapper_settings(w)  # saved with the model (model.save), read back by load
        self.logger.record("tops/y", y)


class TOPSEvalCallback(BaseCallback):
    """Every ``eval_freq`` steps, ``n_eval_episodes`` episodes of the model on ``eval_env`` (a
    gymnasium env, or an SB3 VecEnv of one env; raw rewards, also through a ``TOPSVecEnv``) and the
    risk metrics ``tops evaluate`` reports, logged as ``tops_eval/<metric>``: every metric of
    ``tops evaluate`` (``tops.objective.METRIC_NAMES``: return mean and variance,
    ``j_lambda_sigma``, the per-step objective under the discounted occupancy, CVaR 10%, failure
    rate, ...). Actions are sampled from the policy, as ``tops evaluate`` and ``Agent.evaluate``
    do (``deterministic=True``: the policy's mode)."""

    def __init__(self, eval_env: Any, lam: float, gamma: float, eval_freq: int = 10_000, n_eval_episodes: int = 20,
                 deterministic: bool = False, seed: int | None = 0, verbose: int = 0):
        super().__init__(verbose)
        if not all(isinstance(v, int) and v >= 1 for v in (eval_freq, n_eval_episodes)):
            raise ValueError(f"eval_freq and n_eval_episodes must be positive integers, got {eval_freq!r}, "
                             f"{n_eval_episodes!r}")
        if isinstance(eval_env, VecEnv) and eval_env.num_envs != 1:
            raise ValueError(f"TOPSEvalCallback plays one episode at a time: give a VecEnv of one env, got "
                             f"{eval_env.num_envs}")
        if isinstance(eval_env, str):  # an id, as SB3's own callbacks do not take; made here
            eval_env = gym.make(eval_env)
        if not isinstance(eval_env, (VecEnv, gym.Env)):
            raise TypeError(f"eval_env must be a gymnasium env, an env id or an SB3 VecEnv of one env, got "
                            f"{type(eval_env).__name__}")
        gamma = check_number("gamma", gamma)
        if not 0 < gamma < 1:
            raise ValueError(f"gamma must be in (0, 1), got {gamma!r}")
        self.eval_env, self.lam, self.gamma = eval_env, check_lam(lam), gamma
        self.eval_freq, self.n_eval_episodes = eval_freq, n_eval_episodes
        self.deterministic, self.seed = deterministic, seed
        self.last: dict[str, float] = {}
        self._next = eval_freq

    def evaluate(self) -> dict[str, float]:
        """The metrics of ``n_eval_episodes`` episodes of the model now."""
        play = self._vec_episode if isinstance(self.eval_env, VecEnv) else self._episode
        episodes = [play(None if self.seed is None else self.seed + i) for i in range(self.n_eval_episodes)]
        return episode_metrics([e for e, _ in episodes], [t for _, t in episodes], self.lam, self.gamma)

    def _episode(self, seed: int | None) -> tuple[np.ndarray, bool]:
        obs, _ = self.eval_env.reset(seed=seed)
        ep, done, term = [], False, False
        while not done:
            self._check_length(len(ep))
            action, _ = self.model.predict(obs, deterministic=self.deterministic)
            obs, r, term, trunc, _ = self.eval_env.step(action)
            ep.append(float(r))
            done = term or trunc
        return np.array(ep), bool(term)

    @staticmethod
    def _check_length(steps: int) -> None:
        """The cap of tops' own evaluation: an episode that has not ended by then never will."""
        if steps >= MAX_EPISODE_STEPS:
            raise ValueError(f"eval_env has not ended an evaluation episode in {MAX_EPISODE_STEPS} steps; evaluation "
                             f"needs episodes that end: give the env a time limit (gymnasium.wrappers.TimeLimit)")

    def _vec_episode(self, seed: int | None) -> tuple[np.ndarray, bool]:
        env = self.eval_env
        if seed is not None:
            env.seed(seed)
        obs, ep = env.reset(), []
        while True:
            self._check_length(len(ep))
            action, _ = self.model.predict(obs, deterministic=self.deterministic)
            obs, rewards, dones, infos = env.step(action)
            ep.append(float(infos[0].get("raw_reward", rewards[0])))  # raw, also through a TOPSVecEnv
            if dones[0]:  # the VecEnv has already reset: the episode's end is in the info
                return np.array(ep), not infos[0].get("TimeLimit.truncated", False)

    def _on_step(self) -> bool:
        if self.num_timesteps >= self._next:
            self._next += self.eval_freq
            self.last = self.evaluate()
            for k, v in self.last.items():
                self.logger.record(f"tops_eval/{k}", v)
        return True
