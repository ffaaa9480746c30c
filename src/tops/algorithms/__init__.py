"""The registry of algorithms: one entry per name, each a thin composition of shared pieces.

An entry names the algorithm class, its actor family, its critic, the settings it fixes, its own
defaults, and the settings that apply to it (any other explicitly given setting is refused).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from .mvp import MVP
from .mvpi import MVPI
from .tops import TOPS
from .varac import VARAC

COMMON = frozenset({
    "n_envs", "n_steps", "segment_length", "action_noise", "normalize_obs", "obs_clip", "env_kwargs", "env_backend",
    "net", "width", "hidden", "radius", "log_std_init", "eval_episodes", "eval_deterministic", "eval_lam",
})
CRITIC = frozenset({"critic", "critic_lr", "critic_epochs", "critic_minibatch", "td_target",
                    "critic_action_samples", "gae_lambda", "max_grad_norm"})
MOMENT_CRITIC = frozenset({"critic_lr", "critic_epochs", "critic_minibatch", "td_target",
                           "critic_action_samples", "varac_critics", "y_estimate"})
NPG = frozenset({"npg_step", "npg_max_kl", "cg_iters", "cg_damping"})
PPO = frozenset({"ppo_loss", "ppo_beta", "actor_lr", "actor_epochs", "actor_minibatch", "clip_range",
                 "target_kl", "normalize_advantage", "ent_coef", "max_grad_norm"})
Y_ESTIMATE = frozenset({"y_estimate"})  # risk-averse only: at lam = 0, y multiplies nothing
MVPI_LOOP = frozenset({"mvpi_inner", "mvpi_inner_iters", "mvpi_tol"})
EPISODIC_PG = frozenset({"actor_lr", "ent_coef", "max_grad_norm"})


@dataclass(frozen=True)
class AlgoSpec:
    """How a registered name is built."""

    name: str
    cls: type
    actor: str  # "npg", "ppo" or "pg"
    accepts: frozenset[str]
    critic: str | None = "config"  # "config": cfg.critic; "moments": VARAC's pair; None: no critic
    fixed: dict[str, Any] = field(default_factory=dict)
    defaults: dict[str, Any] = field(default_factory=dict)
    summary: str = ""
    paper: str = ""

    @property
    def doc(self) -> str:
        return f"{self.name}: {self.summary} [{self.paper}]\n\n{self.cls.__doc__}"


REGISTRY: dict[str, AlgoSpec] = {}


def register(spec: AlgoSpec) -> None:
    REGISTRY[spec.name] = spec


_TOPS = "Transition-based vOlatility-controlled Policy Search (the paper, Alg. 1)"
_MVPI = "Zhang et al., Mean-Variance Policy Iteration, AAMAS 2021 (the paper's Alg. 3)"
_VARAC = "Zhong et al., variance-constrained actor-critic (the paper's Alg. 4)"
_MVP = "Xie et al., A Block Coordinate Ascent Algorithm for Mean-Variance Optimization, NeurIPS 2018"

for actor, group, eq in (("npg", NPG, "Eq. 11"), ("ppo", PPO, "Eq. 12")):
    register(AlgoSpec(f"tops-{actor}", TOPS, actor, COMMON | CRITIC | Y_ESTIMATE | group,
                      summary=f"TOPS, J_lambda of per-step reward, neural {actor.upper()} ({eq})", paper=_TOPS))
    register(AlgoSpec(actor, TOPS, actor, COMMON | CRITIC | group, fixed={"lam": 0.0},
                      summary=f"risk-neutral {actor.upper()} (tops-{actor} with lam = 0)", paper=_TOPS))
    register(AlgoSpec(f"mvpi-{actor}", MVPI, actor, COMMON | CRITIC | Y_ESTIMATE | group | MVPI_LOOP,
                      summary=f"MVPI, J_lambda with policy iteration per fixed y, {actor.upper()} actor",
                      paper=_MVPI))
    register(AlgoSpec(f"varac-{actor}", VARAC, actor, COMMON | MOMENT_CRITIC | group, critic="moments",
                      summary=f"VARAC, critics of r and r^2 (or of G and G^2), {actor.upper()} actor",
                      paper=_VARAC))
register(AlgoSpec("mvp", MVP, "pg", COMMON | EPISODIC_PG, critic=None,
                  defaults={"n_envs": 16, "n_steps": 32, "actor_lr": 7e-4, "ent_coef": 0.01},
                  summary="MVP, E[G] - lam Var(G) by block coordinate ascent on whole episodes",
                  paper=_MVP))
