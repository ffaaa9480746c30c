"""``tops.make``, ``tops.load`` and the ``Agent`` they return."""

from __future__ import annotations

import os
import warnings
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch

from .algorithms import lookup
from .algorithms.snapshot import optimizers_of
from .conditioning import LamCondition
from .config import Config
from .envs.factory import EnvSpec, make_vector_env, spaces_of
from .envs.spaces import SpaceSpec, decode_actions, describe, encode_obs
from .objective import check_lam, episode_metrics
from .persist import read_model, write_model
from .sampling.evaluate import run_episodes
from .sampling.normalize import RunningNormalizer
from .sampling.sampler import Sampler
from .seeding import stream_seed
from .train_stats import EpisodeStats

MAX_EVAL_ENVS = 10  # evaluation runs up to this many envs side by side


class Agent:
    """A policy, its critic, its actor update and its sampler, trained by ``learn``.

    Build one with ``tops.make``; restore one with ``tops.load``.
    """

    def __init__(
        self,
        cfg: Config,
        obs_spec: SpaceSpec,
        act_spec: SpaceSpec,
        env: EnvSpec | None,
    ):
        self.spec = lookup(cfg.algo)
        self.cfg, self.obs_spec, self.act_spec = cfg, obs_spec, act_spec
        self.env = env
        self.env_id = env if isinstance(env, str) else None
        torch.manual_seed(self.stream_seed("torch"))  # anything that draws from torch's global RNG
        self.gen = torch.Generator().manual_seed(self.stream_seed("policy"))
        self.eval_gen = torch.Generator().manual_seed(self.stream_seed("eval-actions"))
        self.policy, self.critic, self.actor, self.algorithm = self.spec.build(obs_spec, act_spec, cfg, self.gen)
        self.condition = LamCondition.of(cfg)  # lam as an input (tops.conditioning), or None
        self.lam_rng = None if self.condition is None else np.random.default_rng(self.stream_seed("lam-draws"))
        self.normalizer = RunningNormalizer(obs_spec.dim, cfg.obs_clip, bool(cfg.normalize_obs))
        self.num_timesteps = 0
        self.iterations = 0
        self.last_stats: dict[str, float] = {}
        self._sampler: Sampler | None = None
        self._sampler_state: dict | None = None  # a restored agent's running episodes, until they resume
        self.resume_gaps: list[str] = []  # what the last saved state could not hold (see ``state``)
        self._eval_envs = None

    def stream_seed(self, stream: str, index: int = 0) -> int:
        """Where this run's random ``stream`` starts (``tops.seeding``)."""
        return stream_seed(self.cfg.seed, stream, self.cfg.seeding, index)

    # --- training ---------------------------------------------------------------------
    def _vector_env(self, n: int):
        """``n`` envs side by side, on the configured backend."""
        if self.env is None:
            raise RuntimeError(
                "this agent has no env (it was loaded from a model saved with a callable env): "
                "pass env= to tops.load to train or evaluate it"
            )
        envs = make_vector_env(self.env, self.cfg, n)
        have = {"observation": describe(envs.observation_space, "observation"),
                "action": describe(envs.action_space, "action")}
        for role, spec in (("observation", self.obs_spec), ("action", self.act_spec)):
            if have[role] != spec:
                envs.close()
                raise ValueError(f"this agent was built for the {role} space {spec.describe()}; the env "
                                 f"{self.env!r} has {have[role].describe()}: give the env it was trained on")
        return envs

    @property
    def sampler(self) -> Sampler:
        if self._sampler is None:
            self._sampler = Sampler(
                self._vector_env(self.cfg.n_envs), self.obs_spec, self.act_spec, self.normalizer,
                self.cfg.segment_length, seed=self.stream_seed("train-envs", self.iterations), gamma=self.cfg.gamma,
                segment_cut=self.cfg.segment_cut, state=self._sampler_state, condition=self.condition,
                lam_rng=self.lam_rng,
            )
            self._sampler_state = None
        return self._sampler

    def learn(self, total_steps: int, callback: Callable[["Agent"], Any] | None = None,
              progress_bar: bool = False) -> "Agent":
        """Train for ``total_steps`` more environment steps (rounded up to whole batches).

        A second call continues where the first stopped. ``callback(agent)`` runs after every
        iteration; returning ``False`` stops training. ``progress_bar``: a bar of the steps (to the
        whole batch where training ends) with the latest training episodes' mean return, as
        Stable-Baselines3's ``learn(..., progress_bar=True)``.
        """
        if not isinstance(total_steps, int) or isinstance(total_steps, bool) or total_steps < 0:
            raise ValueError(f"total_steps must be a non-negative integer, got {total_steps!r}")
        from .threads import limit_threads

        target = self.num_timesteps + total_steps
        self.warn_if_inside_search(target)
        batch = self.cfg.n_envs * self.cfg.n_steps
        bar = None
        if progress_bar:
            from tqdm import tqdm

            bar = tqdm(total=-(-total_steps // batch) * batch, unit="step", dynamic_ncols=True)
        try:
            with limit_threads():  # one thread unless the user chose otherwise (tops.threads)
                while self.num_timesteps < target:
                    self.train_on(self.sampler.collect(self.policy, self.cfg.n_steps, self.gen))
                    if bar is not None:
                        bar.update(batch)
                        if "episode_return_mean" in self.last_stats:
                            bar.set_postfix(ret=f"{self.last_stats['episode_return_mean']:.3g}")
                    if callback is not None and callback(self) is False:
                        break
        finally:
            if bar is not None:
                bar.close()
        return self

    def train_on(self, batch) -> None:
        """One iteration on a batch this agent's sampler collected (``learn``'s step, and a
        lockstep loop's, ``tops.runs.lockstep``)."""
        self.num_timesteps += len(batch)
        self.iterations += 1
        self.last_stats = merge_stats(self.algorithm.update(batch).as_dict(), self._training_episodes())
        self._check_finite(f"after iteration {self.iterations} (step {self.num_timesteps})")

    def warn_if_inside_search(self, target: int) -> None:
        """Once per agent, the algorithm's word on a budget too short for its schedule (the global
        variants' search over y)."""
        notice = getattr(self.algorithm, "budget_warning", None)
        if notice is None or getattr(self, "_warned_search", False):
            return
        message = notice(target, self.cfg.n_steps * self.cfg.n_envs)
        if message:
            self._warned_search = True
            warnings.warn(message, stacklevel=3)

    def non_finite(self) -> list[str]:
        """Names of the weights (policy, critic) that hold NaN or inf."""
        nets = {"policy": self.policy, **({"critic": self.critic} if self.critic is not None else {})}
        return [f"{n}.{k}" for n, m in nets.items() for k, p in m.state_dict().items()
                if p.is_floating_point() and not bool(torch.isfinite(p).all())]

    def _check_finite(self, when: str) -> None:
        bad = self.non_finite()
        if bad:
            raise ValueError(
                f"training diverged {when}: non-finite weights in {', '.join(bad[:4])}"
                f"{' ...' if len(bad) > 4 else ''}; nothing was saved from this state (lower the learning "
                f"rates or step sizes, or check the env's rewards and observations)"
            )

    def _training_episodes(self) -> dict[str, float]:
        """Mean return and count of the training episodes that ended in the last batch."""
        done = self.sampler.pop_finished()
        if not done:
            return {}
        return EpisodeStats(float(np.mean([d[0] for d in done])), float(len(done))).as_dict()

    # --- acting -----------------------------------------------------------------------
    def policy_input(self, obs, lam: float | None = None) -> torch.Tensor:
        """What the policy reads for a batch of raw observations (or a single one, as a batch of
        one): encoded and normalised with the agent's current statistics, ``(batch, d)``, followed
        for a conditioned agent by the encoded ``lam`` (``lam_features``)."""
        return self._encode(obs, lam)[0]

    def lam_features(self, lam: float | None) -> np.ndarray | None:
        """The inputs that follow the observation at ``lam`` (None: the config's ``lam``): its
        encoding for an agent conditioned on ``lam`` (``lam`` must lie in its ``lam_range``), None
        for an agent of one ``lam``, which refuses any other."""
        if self.condition is None:
            if lam is not None and check_lam(lam) != self.cfg.lam:
                raise ValueError(f"this agent was trained for lam={self.cfg.lam:g} alone (it has no lam_range), so "
                                 f"it cannot act at lam={lam:g}; train one agent for a range of lam with "
                                 f"lam_range=(low, high) (tops train --lam-range low:high)")
            return None
        return self.condition.encode(self.condition.check(self.cfg.lam if lam is None else lam))

    def _encode(self, obs, lam: float | None = None) -> tuple[torch.Tensor, bool]:
        features = self.lam_features(lam)
        obs = np.asarray(obs)
        single = obs.shape == tuple(self.obs_spec.shape) if not self.obs_spec.discrete else obs.ndim == 0
        x = encode_obs(obs[None] if single else obs, self.obs_spec)
        if not np.isfinite(x).all():
            raise ValueError(f"observations must be finite numbers; got {obs.tolist()!r}")
        x = self.normalizer(x)
        if features is not None:
            x = np.concatenate([x, np.broadcast_to(features, (len(x), len(features)))], -1)
        return torch.from_numpy(x), single

    def act(self, obs, deterministic: bool = False, generator: torch.Generator | None = None,
            lam: float | None = None) -> np.ndarray:
        """Actions for a batch of raw observations (a single observation gives a single action),
        drawn from ``generator`` if given, else from the agent's evaluation stream; a conditioned
        agent acts at ``lam`` (default: its config's ``lam``)."""
        x, single = self._encode(obs, lam)
        with torch.no_grad():
            a = self.policy.mode(x) if deterministic else self.policy.sample(
                x, self.eval_gen if generator is None else generator)
        out = decode_actions(a.numpy(), self.act_spec)
        return out[0] if single else out

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = False):
        """``act`` with Stable-Baselines3's signature and return: ``(actions, None)``, for code
        written for SB3 models (``state`` and ``episode_start`` are for recurrent policies, which
        tops has none of, and must stay None)."""
        if state is not None:
            raise ValueError("tops policies are not recurrent: predict takes no state (give state=None)")
        return self.act(observation, deterministic=deterministic), None

    def action_probabilities(self, obs, lam: float | None = None) -> np.ndarray:
        """``pi(a|s)`` as ``(batch, n_actions)`` for Discrete action spaces (at ``lam``, for a
        conditioned agent)."""
        if not self.act_spec.discrete:
            raise ValueError("action_probabilities is defined for Discrete action spaces only")
        x, single = self._encode(obs, lam)
        with torch.no_grad():
            p = torch.softmax(self.policy.logits(x).double(), -1).numpy()
        return p[0] if single else p

    def evaluate(
        self, episodes: int | None = None, deterministic: bool | None = None, seed: int | None = None,
        lam: float | None = None,
    ) -> dict[str, float]:
        """Metrics over whole episodes on separate eval envs (frozen normalisation, raw rewards).

        ``seed`` reseeds the eval envs; by default the first call seeds them and later calls
        continue their random streams. ``lam``: a conditioned agent acts at it and is scored at it
        (default: its config's ``lam``)."""
        from .threads import limit_threads

        features = self.lam_features(lam)
        episodes, det, seed = self.eval_setup(episodes, deterministic, seed)
        with limit_threads():  # evaluation only reads the normaliser: frozen by construction
            rewards, terminated = run_episodes(
                self._eval_envs, self.policy, self.normalizer, self.obs_spec, self.act_spec, episodes,
                det, self.eval_gen, seed=seed, features=features,
            )
        return self.eval_metrics(rewards, terminated, None if self.condition is None else lam)

    def evaluate_lams(self, lams: list, episodes: int | None = None, deterministic: bool | None = None,
                      seed: int | None = None) -> list[dict[str, float]]:
        """``evaluate`` at each of ``lams`` on common random numbers: the eval envs reseeded with
        ``seed`` (default: the seed a first ``evaluate`` takes) and the action draws started from the
        same generator state for every ``lam``, so the results differ only by ``lam`` and each is
        what ``evaluate`` gives at that ``lam`` alone from the same state. ``None`` in ``lams`` is
        the config's ``lam``; the generator is left where the last evaluation left it."""
        if seed is None:
            n = episodes if isinstance(episodes, int) and episodes > 0 else self.cfg.eval_episodes
            seed = self.first_eval_seed(n)
        start = self.eval_gen.get_state()
        out = []
        for lam in lams:
            self.eval_gen.set_state(start)
            out.append(self.evaluate(episodes, deterministic, seed=seed, lam=lam))
        return out

    @property
    def eval_envs(self):
        """The vector env of the last ``eval_setup`` (None before any): the envs it evaluates on."""
        return self._eval_envs

    def first_eval_seed(self, episodes: int) -> int:
        """The seed a new set of eval envs for ``episodes`` episodes (one env each, at most
        ``MAX_EVAL_ENVS``) starts from when no seed is given."""
        return self.stream_seed("eval-envs", min(episodes, MAX_EVAL_ENVS))

    def eval_setup(self, episodes: int | None, deterministic: bool | None, seed: int | None
                   ) -> tuple[int, bool, int | None]:
        """``evaluate``'s arguments checked and resolved, and its eval envs made ready:
        ``(episodes, deterministic, seed)``."""
        episodes = self.cfg.eval_episodes if episodes is None else episodes
        det = self.cfg.eval_deterministic if deterministic is None else deterministic
        if not isinstance(episodes, int) or isinstance(episodes, bool) or episodes < 1:
            raise ValueError(f"episodes must be a positive integer, got {episodes!r}")
        n = min(episodes, MAX_EVAL_ENVS)
        if self._eval_envs is None or self._eval_envs.num_envs != n:
            self._eval_envs = self._vector_env(n)
            if seed is None:  # a new set of eval envs starts from a seed of its own
                seed = self.first_eval_seed(episodes)
        return episodes, det, seed

    def eval_metrics(self, rewards: list[np.ndarray], terminated: list[bool], lam: float | None = None
                     ) -> dict[str, float]:
        """The metrics of evaluation episodes (raw rewards) at ``lam`` where a conditioned agent
        played them at it, else at the configured ``lam`` (``eval_lam`` where set)."""
        if lam is None:
            lam = self.cfg.lam if self.cfg.eval_lam is None else self.cfg.eval_lam
        return episode_metrics(rewards, terminated, lam, self.cfg.gamma)

    # --- persistence ------------------------------------------------------------------
    def _optimizers(self) -> dict[str, torch.optim.Optimizer]:
        """Every optimiser of the actor and critic(s), by a stable name."""
        return optimizers_of(self.actor, self.critic)

    def state(self) -> dict:
        """Everything needed to continue training exactly: weights, optimisers, normaliser
        statistics, the algorithm's own variables (``y``, open episodes), step counters, every
        RNG state, the last training statistics, and the training envs' running episodes
        (``tops.envs.state``). What of the envs could not be saved is listed in
        ``resume_gaps`` (and under ``"resume_gaps"``): an agent restored from such a state
        restarts those envs' episodes, so it continues close to, not exactly as, the original."""
        sampler, self.resume_gaps = self._sampler.state_dict() if self._sampler is not None else (None, [])
        return {
            "sampler": sampler if sampler is not None and sampler["envs"] is not None else None,
            "resume_gaps": list(self.resume_gaps),
            "last_stats": dict(self.last_stats),
            "policy": self.policy.state_dict(),
            "critic": self.critic.state_dict() if self.critic is not None else {},
            "optimizers": {k: o.state_dict() for k, o in self._optimizers().items()},
            "normalizer": self.normalizer.state_dict(),
            "algorithm": self.algorithm.state_dict(),
            "num_timesteps": self.num_timesteps,
            "iterations": self.iterations,
            "rng": {"train": self.gen.get_state(), "eval": self.eval_gen.get_state(), "torch": torch.get_rng_state(),
                    **({} if self.lam_rng is None else {"lam": self.lam_rng.bit_generator.state})},
        }

    def load_state(self, st: dict) -> None:
        """Restore a ``state()`` (``st``); the training envs continue from the saved episodes (at once
        for a live agent, else once its sampler is built)."""
        self.policy.load_state_dict(st["policy"])
        if self.critic is not None:
            self.critic.load_state_dict(st["critic"])
        for k, o in self._optimizers().items():
            if k in st.get("optimizers", {}):
                try:
                    o.load_state_dict(st["optimizers"][k])
                except ValueError:  # written by the torch loops older tops could switch to
                    warnings.warn(f"the {k} optimiser state in this file has another format; its "
                                  "moment estimates restart (weights and everything else are restored)",
                                  stacklevel=3)
        self.normalizer.load_state_dict(st["normalizer"])
        self.algorithm.load_state_dict(st["algorithm"])
        self.num_timesteps, self.iterations = int(st["num_timesteps"]), int(st["iterations"])
        if "rng" in st:
            self.gen.set_state(st["rng"]["train"])
            self.eval_gen.set_state(st["rng"]["eval"])
            if "torch" in st["rng"]:
                torch.set_rng_state(st["rng"]["torch"])
            if self.lam_rng is not None and "lam" in st["rng"]:
                self.lam_rng.bit_generator.state = st["rng"]["lam"]
        self.last_stats = {k: float(v) for k, v in st.get("last_stats", {}).items()}
        self.resume_gaps = list(st.get("resume_gaps", []))
        if self._sampler is not None:  # a live agent: its envs continue from the saved episodes
            if st.get("sampler") is not None:
                self._sampler.load_state_dict(st["sampler"])
        else:
            self._sampler_state = st.get("sampler")

    def save(self, path: str | os.PathLike, extra: dict | None = None) -> Path:
        """Write the model (config, spaces, full state) atomically; ``extra`` is stored beside it
        (a run's evaluation history). A model with non-finite weights is refused, never written."""
        self._check_finite(f"by step {self.num_timesteps}")
        return write_model(path, config=self.cfg.to_dict(), env_id=self.env_id, obs_spec=self.obs_spec.to_dict(),
                           act_spec=self.act_spec.to_dict(), state=self.state(), extra=extra or {})

    def close(self) -> None:
        """Close the training and evaluation envs."""
        for v in (self._sampler.envs if self._sampler else None, self._eval_envs):
            if v is not None:
                v.close()


def merge_stats(*parts: dict[str, float]) -> dict[str, float]:
    """Training statistics from several sources, refused where two of them name the same one
    (neither may silently replace the other)."""
    out: dict[str, float] = {}
    for part in parts:
        clash = sorted(set(out) & set(part))
        if clash:
            raise ValueError(f"two sources report the training statistic(s) {', '.join(clash)}")
        out.update(part)
    return out


def make(
    algo: str,
    env: EnvSpec,
    *,
    lam: float | None = None,
    gamma: float = 0.99,
    seed: int = 0,
    **settings: Any,
) -> Agent:
    """Build an agent of a registered algorithm for a Gymnasium id or env-building callable.

    ``lam`` defaults to 1.0 (``npg``/``ppo`` fix it at 0).
    Any ``Config`` field may be given as a keyword; unknown or inconsistent ones raise
    ``ValueError`` naming the accepted values.
    """
    cfg, obs_spec, act_spec = configure(algo, env, lam=lam, gamma=gamma, seed=seed, **settings)
    return Agent(cfg, obs_spec, act_spec, env)


def configure(
    algo: str,
    env: EnvSpec,
    *,
    lam: float | None = None,
    gamma: float = 0.99,
    seed: int = 0,
    **settings: Any,
) -> tuple[Config, SpaceSpec, SpaceSpec]:
    """The completed ``Config`` that ``make`` would build an agent of (every default resolved for
    the env's spaces), with the env's observation and action specs; builds one env, no agent."""
    spec = lookup(algo)
    cfg = spec.config(lam, gamma, seed, settings)  # checked before the env is built from env_kwargs
    obs_spec, act_spec, horizon = spaces_of(env, cfg)
    return spec.complete(cfg, obs_spec, act_spec, horizon), obs_spec, act_spec


def load(path: str | os.PathLike, env: EnvSpec | None = None) -> Agent:
    """Rebuild an agent saved by ``Agent.save`` (loaded with ``weights_only=True``)."""
    return agent_from_payload(read_model(path), env)


def agent_from_payload(payload: dict, env: EnvSpec | None = None) -> Agent:
    """The agent a model file's payload (``read_model``) describes, on ``env`` or its recorded env id."""
    cfg = Config.from_dict(payload["config"])
    agent = Agent(
        cfg,
        SpaceSpec.from_dict(payload["obs_spec"]),
        SpaceSpec.from_dict(payload["act_spec"]),
        env if env is not None else payload["env_id"],
    )
    agent.load_state(payload["state"])
    return agent
