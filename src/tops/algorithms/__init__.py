"""The registry of algorithms: one entry per name, each a thin composition of shared pieces.

An entry names the algorithm class, its actor family and the factories of its critic and actor,
the settings it fixes, its own defaults, and the settings that apply to it (any other explicitly
given setting is refused). ``AlgoSpec.config`` turns a user's settings into a ``Config``,
``AlgoSpec.complete`` fills and checks it for an env's spaces, and ``AlgoSpec.build`` wires the
policy, critic, actor and algorithm.
"""

from __future__ import annotations

import dataclasses
import difflib
from dataclasses import dataclass, field
from typing import Any, Callable

from ..actors import EnergyNPG, EnergyPPO, GaussianNPG, SurrogatePPO
from ..actors.pg import EpisodicPG
from ..conditioning import LamCondition
from ..config import (Config, check_names, check_types, config_from_settings, resolve, settings_for, unused_settings,
                      validate)
from ..models.critics import CRITICS, ReturnMomentCritic, RewardMomentCritic
from ..models.nets import net_kwargs
from ..models.policies import EnergyPolicy, build_policy
from .protocols import Actor, Critic, Policy
from .global_tops import GlobalTOPS
from .mvp import MVP
from .mvpi import MVPI
from .tops import TOPS
from .varac import VARAC

# --- component factories ---------------------------------------------------------------
CriticFactory = Callable[[int, Any, Config, Any], "Critic | None"]  # (obs_dim, act_spec, cfg, generator)
ActorFactory = Callable[[Policy, Config, Any], Actor]  # (policy, cfg, generator)


def configured_critic(obs_dim: int, act_spec, cfg: Config, generator) -> Critic:
    """The critic ``cfg.critic`` names: ``Q~`` by TD (Eq. 13) or ``V~`` by GAE."""
    return CRITICS[cfg.critic](obs_dim, act_spec, net_kwargs(cfg, 1.0), cfg, generator)


def moment_critics(obs_dim: int, act_spec, cfg: Config, generator) -> Critic:
    """VARAC's two critics, of ``r`` and ``r^2`` or of the mean and variance of ``G`` (``cfg.varac_critics``)."""
    pair = RewardMomentCritic if cfg.varac_critics == "reward" else ReturnMomentCritic
    return pair(obs_dim, act_spec, net_kwargs(cfg, 1.0), cfg, generator)


def npg_actor(policy: Policy, cfg: Config, generator) -> Actor:
    """Eq. 11 for the energy policy (Discrete actions), the KL-sized Gaussian NPG step else."""
    return (EnergyNPG if isinstance(policy, EnergyPolicy) else GaussianNPG)(policy, cfg)


def ppo_actor(policy: Policy, cfg: Config, generator) -> Actor:
    """Eq. 12's regression (``ppo_loss="regression"``) or the clipped / KL-penalised surrogate."""
    return (EnergyPPO if cfg.ppo_loss == "regression" else SurrogatePPO)(policy, cfg, generator)


def pg_actor(policy: Policy, cfg: Config, generator) -> Actor:
    """MVP's episodic policy gradient (RMSprop)."""
    return EpisodicPG(policy, cfg)


ACTORS: dict[str, ActorFactory] = {"npg": npg_actor, "ppo": ppo_actor, "pg": pg_actor}


@dataclass(frozen=True)
class AlgoSpec:
    """How a registered name is built."""

    name: str
    cls: type
    actor: str  # the actor family, "npg", "ppo" or "pg" (keys of ACTORS and of a sweep's scale_grid)
    accepts: frozenset[str]  # the settings that apply (config.settings_for)
    critic: CriticFactory | None = configured_critic  # None: the algorithm has no critic
    fixed: dict[str, Any] = field(default_factory=dict)
    defaults: dict[str, Any] = field(default_factory=dict)
    summary: str = ""
    paper: str = ""

    @property
    def doc(self) -> str:
        return f"{self.name}: {self.summary} [{self.paper}]\n\n{self.cls.__doc__}"

    def resolved_lam(self, lam: float | None) -> float:
        """The ``lam`` a run of this algorithm has: the one it fixes (``npg``, ``ppo``: 0), else
        the given one, else the default 1 (the one place that default is applied)."""
        fixed_lam = self.fixed.get("lam")
        if fixed_lam is not None and lam is not None and lam != fixed_lam:
            raise ValueError(f"{self.name} fixes lam={fixed_lam} (risk-neutral); got lam={lam}")
        return fixed_lam if fixed_lam is not None else (1.0 if lam is None else lam)

    def config(self, lam: float | None, gamma: float, seed: int, settings: dict[str, Any]) -> Config:
        """The ``Config`` of explicitly given settings: names checked (close matches suggested),
        settings that do not apply refused, this algorithm's defaults and fixed values applied,
        types checked (before any env is built from ``env_kwargs``)."""
        check_names(settings)
        if lam is None and settings.get("lam_range") is not None and "lam_range" in self.accepts:
            from ..conditioning import parse_range

            lo, hi = parse_range(settings["lam_range"])
            lam = min(max(1.0, lo), hi)  # evaluated at lam = 1, or at the end of the range nearer to it
        lam = self.resolved_lam(lam)
        not_applicable = sorted(k for k in settings if k not in self.accepts)
        if not_applicable:
            raise ValueError(
                f"setting {', '.join(not_applicable)} does not apply to {self.name}; it accepts: "
                f"{', '.join(sorted(self.accepts))}"
            )
        cfg = config_from_settings(algo=self.name, lam=lam, gamma=gamma, seed=seed, **{**self.defaults, **settings})
        check_types(cfg)
        return cfg

    def complete(self, cfg: Config, obs_spec, act_spec, horizon: int | None) -> Config:
        """``cfg`` for an env's spaces (and episode limit ``horizon``): the space-dependent
        defaults filled, every setting checked, the algorithm's own settings configured."""
        cfg = resolve(cfg, act_spec.discrete)
        if cfg.normalize_obs is None:
            cfg = dataclasses.replace(cfg, normalize_obs=not obs_spec.discrete)
        validate(cfg, act_spec.discrete)
        cfg = self.cls.configure(cfg)
        if self.cls.needs_trajectories(cfg) and cfg.segment_length is not None and (
            horizon is None or cfg.segment_length < horizon
        ):
            raise ValueError(
                f"{self.name} learns from whole trajectories: segment_length={cfg.segment_length} would cut "
                f"episodes (this env's episodes last up to {horizon or 'an unknown number of'} steps); "
                f"leave segment_length unset, or use tops-npg / tops-ppo, which learn from transitions"
            )
        return cfg

    def record(self, cfg: Config, discrete_actions: bool) -> dict[str, Any]:
        """What a run of the completed ``cfg`` records as its settings (config.json): the
        algorithm, ``lam``, ``gamma``, ``seed`` and every setting that applied, none that did not
        (``unused_settings``). ``Config.from_dict`` of it configures the same agent."""
        skip = unused_settings(cfg, discrete_actions, self.actor)
        return {k: v for k, v in cfg.to_dict().items()
                if k in ("algo", "lam", "gamma", "seed") or (k in self.accepts and k not in skip)}

    def build(self, obs_spec, act_spec, cfg: Config, generator) -> tuple[Policy, Critic | None, Actor, Any]:
        """The policy, critic, actor and algorithm of a completed ``cfg``, drawing their initial
        weights from ``generator`` in that order; with ``lam_range`` both networks read the encoded
        ``lam`` after the observation (``tops.conditioning``)."""
        cond = LamCondition.of(cfg)
        in_dim = obs_spec.dim + (cond.width if cond is not None else 0)
        policy = build_policy(in_dim, act_spec, cfg, generator, cond.width if cond is not None else 0)
        critic = self.critic(in_dim, act_spec, cfg, generator) if self.critic is not None else None
        actor = ACTORS[self.actor](policy, cfg, generator)
        return policy, critic, actor, self.cls(policy, critic, actor, cfg, generator)


REGISTRY: dict[str, AlgoSpec] = {}


def register(spec: AlgoSpec) -> None:
    """Add ``spec`` to ``REGISTRY`` under its name."""
    REGISTRY[spec.name] = spec


def lookup(algo: str) -> AlgoSpec:
    """The registry entry of ``algo``; ``ValueError`` with close matches if there is none."""
    if algo not in REGISTRY:
        close = difflib.get_close_matches(algo, list(REGISTRY), n=3)
        hint = f" (did you mean {', '.join(close)}?)" if close else ""
        raise ValueError(f"unknown algorithm {algo!r}{hint}; registered: {', '.join(REGISTRY)}")
    return REGISTRY[algo]


_TOPS = "Transition-based vOlatility-controlled Policy Search (the paper, Alg. 1)"
_MVPI = "Zhang et al., Mean-Variance Policy Iteration, AAMAS 2021 (the paper's Alg. 3)"
_VARAC = "Zhong et al., variance-constrained actor-critic (the paper's Alg. 4)"
_MVP = "Xie et al., A Block Coordinate Ascent Algorithm for Mean-Variance Optimization, NeurIPS 2018"

for actor, eq in (("npg", "Eq. 11"), ("ppo", "Eq. 12")):
    register(AlgoSpec(f"tops-{actor}", TOPS, actor, settings_for("common", "critic", "risk", actor, "conditioned"),
                      summary=f"TOPS, J_lambda of per-step reward, neural {actor.upper()} ({eq})", paper=_TOPS))
    register(AlgoSpec(f"tops-global-{actor}", GlobalTOPS, actor, settings_for("common", "critic", "risk", actor, "global"),
                      summary=f"TOPS after a search over y for the global optimum, neural {actor.upper()}",
                      paper="beyond the paper: a search over the Fenchel variable of Eq. 8"))
    register(AlgoSpec(actor, TOPS, actor, settings_for("common", "critic", actor), fixed={"lam": 0.0},
                      summary=f"risk-neutral {actor.upper()} (tops-{actor} with lam = 0)", paper=_TOPS))
    register(AlgoSpec(f"mvpi-{actor}", MVPI, actor, settings_for("common", "critic", "risk", actor, "mvpi"),
                      summary=f"MVPI, J_lambda with policy iteration per fixed y, {actor.upper()} actor",
                      paper=_MVPI))
    register(AlgoSpec(f"varac-{actor}", VARAC, actor, settings_for("common", "moments", actor), critic=moment_critics,
                      defaults={"critic": "q"},
                      summary=f"VARAC, critics of r and r^2 (or of the mean and variance of G), {actor.upper()} actor",
                      paper=_VARAC))
register(AlgoSpec("mvp", MVP, "pg", settings_for("common", "pg"), critic=None,
                  defaults={"n_envs": 16, "n_steps": 32, "actor_lr": 7e-4, "ent_coef": 0.01},
                  summary="MVP, E[G] - lam Var(G) by block coordinate ascent on whole episodes",
                  paper=_MVP))
