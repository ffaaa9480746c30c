"""What final.json records of a finished policy beyond its sampled evaluation: its action
probabilities on a small discrete task (``policy_table``), and, on tasks whose env can say so,
where it sits exactly over the env's randomness (``exact_point``)."""

from __future__ import annotations

import numpy as np

from ..agent import Agent
from ..envs.noise import add_noise


MAX_TABLE_STATES = 4096  # final.json keeps pi(a|s) of tasks with at most this many states


def policy_table(agent: Agent) -> list[list[float]] | None:
    """``pi(a|s)`` for every state, as nested lists, when observations and actions are both
    Discrete (and there are at most ``MAX_TABLE_STATES`` states); None otherwise."""
    obs = agent.obs_spec
    if not (obs.discrete and agent.act_spec.discrete) or obs.dim > MAX_TABLE_STATES:
        return None
    states = obs.start + np.arange(obs.dim)
    return agent.action_probabilities(states).tolist()


EXACT_DRAWS = 100_000  # policy actions per observation in an exact score


def exact_point(agent: Agent, draws: int = EXACT_DRAWS) -> dict | None:
    """Where the agent's policy sits, exactly over the env's randomness, for envs that can say
    (a ``policy_point(act, draws)`` method on the unwrapped env, such as the portfolio tasks):
    per-step ``step_mean`` / ``step_var`` under ``sigma_pi`` and the episode return's mean and
    std, averaged over ``draws`` of the policy's actions (and the run's action noise) from a
    generator of its own, so the agent's evaluation stream is untouched; with ``j_lambda`` and,
    where the env knows its optimum, the normalised ``gap``. Under ``deterministic`` the same for
    the policy's mean action (the task's action noise still added): the policy a user deploys,
    whose gap the policy's own spread does not inflate. None for other envs."""
    import torch

    from ..envs.factory import env_factory

    if not isinstance(agent.env, str):
        return None
    env = env_factory(agent.env, agent.cfg.env_kwargs)()
    try:
        point = getattr(env.unwrapped, "policy_point", None)
        if point is None:
            return None
        gen, noise = torch.Generator().manual_seed(0), np.random.default_rng(0)
        std = agent.cfg.action_noise

        def policy(deterministic: bool):
            def act(obs: np.ndarray) -> np.ndarray:
                a = agent.act(obs, deterministic=deterministic, generator=gen)
                return add_noise(a, noise, std) if std else a  # the env clips, as ActionNoise does
            return act

        out = _scored(point(policy(False), draws), env.unwrapped, agent.cfg.lam)
        # the mean action is one action per observation, unless the task's action noise spreads it
        out["deterministic"] = _scored(point(policy(True), draws if std else 1), env.unwrapped, agent.cfg.lam)
    finally:
        env.close()
    return out


def _scored(point: dict, env, lam: float) -> dict:
    """``point`` with its ``j_lambda`` (the per-step objective of section 2) at ``lam`` and, where
    ``env`` knows its optimum, its gap."""
    point["j_lambda"] = point["step_mean"] - lam * point["step_var"]
    gap = getattr(env, "objective_gap", None)
    if gap is not None and getattr(env, "exact_optimum", True):  # too many assets: no optimum, no gap
        point["gap"] = gap(lam, point["j_lambda"])
    return point
