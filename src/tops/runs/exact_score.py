"""What final.json records of a finished policy beyond its sampled evaluation: its action
probabilities on a small discrete task (``policy_table``), and, on tasks whose env can say so,
where it sits exactly over the env's randomness (``exact_point``)."""

from __future__ import annotations

import numpy as np

from ..agent import Agent
from ..envs.noise import add_noise


MAX_TABLE_STATES = 4096  # final.json keeps pi(a|s) of tasks with at most this many states


def policy_table(agent: Agent, lam: float | None = None) -> list[list[float]] | None:
    """``pi(a|s)`` for every state (at ``lam``, for a conditioned agent), as nested lists, when
    observations and actions are both Discrete (and there are at most ``MAX_TABLE_STATES``
    states); None otherwise."""
    obs = agent.obs_spec
    if not (obs.discrete and agent.act_spec.discrete) or obs.dim > MAX_TABLE_STATES:
        return None
    states = obs.start + np.arange(obs.dim)
    return agent.action_probabilities(states, lam).tolist()


EXACT_DRAWS = 100_000  # policy actions per observation in an exact score


def exact_point(agent: Agent, draws: int = EXACT_DRAWS, lam: float | None = None) -> dict | None:
    """Where the agent's policy sits, exactly over the env's randomness, for envs that can say
    (a ``policy_point(act, draws)`` method on the unwrapped env, such as the portfolio tasks):
    per-step ``step_mean`` / ``step_var`` under ``sigma_pi`` and the episode return's mean and
    std, averaged over ``draws`` of the policy's actions (and the run's action noise) from a
    generator of its own, so the agent's evaluation stream is untouched; with ``j_lambda`` and,
    where the env knows its optimum, the normalised ``gap``. Under ``deterministic`` the same for
    the policy's mean action (the task's action noise still added): the policy a user deploys,
    whose gap the policy's own spread does not inflate. A conditioned agent acts and is scored at
    ``lam`` (default: its config's). None for other envs."""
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
                a = agent.act(obs, deterministic=deterministic, generator=gen, lam=lam)
                return add_noise(a, noise, std) if std else a  # the env clips, as ActionNoise does
            return act

        at = agent.cfg.lam if lam is None else lam
        out = _scored(point(policy(False), draws), env.unwrapped, at)
        # the mean action is one action per observation, unless the task's action noise spreads it
        out["deterministic"] = _scored(point(policy(True), draws if std else 1), env.unwrapped, at)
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


def frontier_record(agent: Agent, episodes: int, seed: int | None) -> list[dict] | None:
    """A conditioned agent's final model at each ``lam`` of ``condition.frontier_lams()``: the
    evaluation's metrics over ``episodes`` episodes (none when 0) on common random numbers
    (``Agent.evaluate_lams``: eval envs reseeded with ``seed`` and the same action draws for every
    ``lam``), and where the task allows, the policy table and the exact score at that ``lam``
    (final.json's ``"frontier"``). None for an agent of one ``lam``."""
    if agent.condition is None:
        return None
    lams = agent.condition.frontier_lams()
    metrics = agent.evaluate_lams(lams, episodes, seed=seed) if episodes else [None] * len(lams)
    out = []
    for lam, m in zip(lams, metrics):
        point: dict = {"lam": lam}
        if m is not None:
            point["metrics"] = m
        table, exact = policy_table(agent, lam), exact_point(agent, lam=lam)
        if table is not None:
            point["policy"] = table
        if exact is not None:
            point["exact"] = exact
        out.append(point)
    return out
