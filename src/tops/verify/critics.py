"""Known answers for a critic: what an algorithm's critic learns of a fixed policy on a small
exact MDP, against the exact values of the augmented MDP (Eq. 9; ``tops.tabular.exact``).
Imported on its own: it trains critics.

A critic can track the state value and still know nothing of the action, and the actor reads only
the action's part: the advantage ``Q~(s, a) - V~(s)``. At ``gamma = 0.99`` the advantages of a
random MDP are about 1% of the values (as on MuJoCo), so an error that is small beside ``V~`` can
swamp them. ``critic_fit`` measures both: the worst error of ``V~`` relative to its mean size, and
the advantage's correlation with the exact one over every state-action pair and its worst error
relative to the largest exact advantage.

The policy is the agent's initial one (any fixed stochastic policy would do), held fixed while the
critic alone is updated batch after batch as training would update it, with ``y`` the policy's
exact mean reward. For the V~ critic the advantage is the GAE advantage of the taken action,
averaged per state-action pair over the last ``average`` batches (the actor's signal on average).
VARAC's two moment critics, of ``r`` and ``r^2``, are combined as its actor combines them,
``(1 + 2 lam y) Q - lam W`` (Algorithm 4). Its return form's critics, of the return's mean and
variance given ``(s, a)``, are compared with the exact ones (``tops.tabular.second_moment_q``)
through the score its actor's signal is the advantage of at an episode's start
(``return_form_score``; ``y = E[G]``, exact for the exact score and from the critic for the fitted
one, as the algorithm estimates it): there ``V~`` stands for that score's policy average.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..agent import make
from ..models.critics import return_form_score
from ..objective import augmented_reward
from ..tabular import exact
from ..tabular.mdps import make_env_fn, random_mdp
from ..threads import limit_threads

MUJOCO_BATCHES = dict(n_envs=1, n_steps=2048, critic_epochs=10, critic_minibatch=256)
"""The critic's batch, epochs and minibatch in the MuJoCo studies (a batch of 2048 transitions)."""

MODES = {
    "Q~, expected target, per minibatch": ("tops-ppo", dict(critic="q", td_target="expected", td_hold="minibatch")),
    "Q~, sampled target, per minibatch": ("tops-ppo", dict(critic="q", td_target="sample", td_hold="minibatch")),
    "Q~, expected target, per epoch": ("tops-ppo", dict(critic="q", td_target="expected", td_hold="epoch")),
    "Q~, sampled target, per epoch": ("tops-ppo", dict(critic="q", td_target="sample", td_hold="epoch")),
    "Q~, lambda-return": ("tops-ppo", dict(critic="q", td_target="lambda")),
    "V~ (GAE)": ("tops-ppo", dict(critic="v")),
    "MVPI's Q~, per epoch": ("mvpi-npg", dict(critic="q", td_hold="epoch")),
    "VARAC's Q, W, per minibatch": ("varac-ppo", dict(critic="q", td_hold="minibatch")),
    "VARAC's Q, W, per epoch": ("varac-ppo", dict(critic="q", td_hold="epoch")),
    "VARAC's V critics": ("varac-ppo", dict(critic="v")),
    "VARAC's return form (E[G], Var[G]), per minibatch": ("varac-ppo", dict(varac_critics="return", td_hold="minibatch")),
    "VARAC's return form (E[G], Var[G]), per epoch": ("varac-ppo", dict(varac_critics="return", td_hold="epoch")),
}
"""Every critic mode by name: the algorithm and settings that give it."""


@dataclass(frozen=True)
class CriticFit:
    """How close a critic came: ``v_err`` (max |V - V*| / mean |V*|), ``a_corr`` (correlation of
    the advantage with the exact one over every state-action pair), ``a_err`` (max |A - A*| /
    max |A*|)."""

    v_err: float
    a_corr: float
    a_err: float


def _corr(a: np.ndarray, b: np.ndarray) -> float:
    a, b = a - a.mean(), b - b.mean()
    den = float(np.sqrt((a @ a) * (b @ b)))
    return float(a @ b) / den if den > 0 else float("nan")


def critic_fit(algo: str, settings: dict[str, Any], mdp: int, *, batches: int = 40, average: int = 10,
               seed: int = 0, n_states: int = 6, n_actions: int = 3, gamma: float = 0.99,
               lam: float = 1.0) -> CriticFit:
    """``algo``'s critic (with ``settings`` over ``MUJOCO_BATCHES``) fit for ``batches`` batches to
    the agent's initial policy on ``random_mdp(n_states, n_actions, rng=mdp)``, against the exact
    answer (module docstring). Threads are limited as in ``Agent.learn`` (``tops.threads``): at a
    step size where the fit is unstable, the BLAS pools' summation order alone changes the answer."""
    with limit_threads():
        return _critic_fit(algo, settings, mdp, batches, average, seed, n_states, n_actions, gamma, lam)


def _critic_fit(algo, settings, mdp, batches, average, seed, n_states, n_actions, gamma, lam) -> CriticFit:
    if not isinstance(batches, int) or not isinstance(average, int) or not 0 < average <= batches:
        raise ValueError(f"batches and average must be integers with 0 < average <= batches, got {batches}, {average}")
    P, R, mu0 = random_mdp(n_states, n_actions, rng=mdp)
    agent = make(algo, make_env_fn(P, R, mu0, gamma), lam=lam, gamma=gamma, seed=seed,
                 **{**MUJOCO_BATCHES, **settings})
    if agent.critic is None:
        raise ValueError(f"{algo} has no critic to check")
    try:
        pi = agent.action_probabilities(range(n_states)).astype(np.float64)
        critic, moments, v_kind = agent.critic, algo.startswith("varac"), agent.cfg.critic == "v"
        returns = getattr(critic, "kind", None) == "return-moments"
        y = exact.reward_moments(P, R, mu0, gamma, pi)[0]
        if returns:  # the return form's answer: its t = 0 score of the exact mean and variance of G
            q1, m = exact.second_moment_q(P, R, gamma, pi)
            y_g = exact.return_moments(P, R, mu0, gamma, pi)[0]
            q_star = return_form_score(q1, m - q1**2, y_g, lam)
        else:
            q_star = exact.augmented_q(P, R, mu0, gamma, pi, lam, y)
        v_star = (pi * q_star).sum(1)
        a_star = q_star - v_star[:, None]
        gae_sum, gae_n = np.zeros_like(q_star), np.zeros_like(q_star)
        for b in range(batches):
            batch = agent.sampler.collect(agent.policy, agent.cfg.n_steps, agent.gen)
            rewards = batch.rewards if moments else augmented_reward(batch.rewards, y, lam)  # Eq. 9
            critic.update(batch, rewards, agent.policy, agent.gen)
            if v_kind and b >= batches - average:
                adv = critic.signal(batch, y, lam, agent.policy, agent.gen).numpy()
                cells = (batch.obs.numpy().argmax(1), batch.actions.numpy().astype(np.int64))
                np.add.at(gae_sum, cells, adv)
                np.add.at(gae_n, cells, 1)
        states = np.eye(n_states, dtype=np.float32)
        combine = (lambda f, s: (1 + 2 * lam * y) * f - lam * s) if moments else None  # noqa: E731
        if returns:  # y as the algorithm takes it: E_pi Q(s0, .) of its own critic, s0 ~ mu0
            q_fit, s_fit = critic.q_var(states)
            q = return_form_score(q_fit, s_fit, float(mu0 @ (pi * q_fit).sum(1)), lam)
            v = (pi * q).sum(1)
            adv = q - v[:, None]
        elif v_kind:
            v = combine(critic.first.v(states), critic.second.v(states)) if moments else critic.v(states)
            adv = gae_sum / np.maximum(gae_n, 1)
        else:
            q = combine(critic.first.q_all(states), critic.second.q_all(states)) if moments else critic.q_all(states)
            v = (pi * q).sum(1)
            adv = q - v[:, None]
    finally:
        agent.close()
    return CriticFit(float(np.abs(v - v_star).max() / np.abs(v_star).mean()), _corr(adv.ravel(), a_star.ravel()),
                     float(np.abs(adv - a_star).max() / np.abs(a_star).max()))
