"""One agent conditioned on lam learns the optimum of every lam of its range, on tasks whose optimum
is computed exactly here, for both actors. ``pytest -m slow`` runs random MDPs too."""

import numpy as np
import pytest

import tops
from tops.tabular import normalized_gap, optimum, random_mdp, reward_moments, risk_chain

GAMMA = 0.9
LAMS = (0.0, 0.3, 1.0, 3.0, 10.0)


def _gaps_and_variances(agent, P, R, mu0):
    """Each lam's exact gap (stochastic policy and greedy policy) and the greedy policy's per-step variance."""
    out = []
    for lam in LAMS:
        pi = agent.action_probabilities(np.arange(P.shape[0]), lam=lam)
        greedy = np.eye(pi.shape[1])[pi.argmax(1)]
        out.append((normalized_gap(P, R, mu0, GAMMA, lam, pi), normalized_gap(P, R, mu0, GAMMA, lam, greedy),
                    reward_moments(P, R, mu0, GAMMA, greedy)[1]))
    return np.array(out)


@pytest.mark.parametrize("algo", ["tops-npg", "tops-ppo"])
@pytest.mark.parametrize("seed", [0, 1])
def test_one_risk_chain_agent_takes_the_fair_coin_below_the_switch_and_the_sure_loss_above(algo, seed):
    P, R, mu0 = risk_chain(GAMMA)
    best = [int(np.asarray(optimum(P, R, mu0, GAMMA, lam)[1])[0].argmax()) for lam in LAMS]
    assert best == [0, 0, 0, 1, 1]  # the coin up to lam = (1 + g) / g = 2.11, the sure loss above
    agent = tops.make(algo, "tops/RiskChain-v0", gamma=GAMMA, lam_range=(0, 10), seed=seed).learn(50_000)
    got = [int(agent.action_probabilities(np.array([0]), lam=lam)[0].argmax()) for lam in LAMS]
    assert got == best
    res = _gaps_and_variances(agent, P, R, mu0)
    assert res[:, 0].max() <= 0.05, res[:, 0]  # the stochastic policy within 0.05 of J* at every lam
    assert np.all(np.diff(res[:, 2]) <= 1e-9), res[:, 2]  # less risk at a larger lam, as the optimum


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["tops-npg", "tops-ppo"])
def test_one_agent_per_random_mdp_is_near_the_optimum_at_every_lam(algo):
    worst = []
    for instance in range(3):
        P, R, mu0 = random_mdp(6, 3, rng=instance)
        agent = tops.make(algo, "tops/RandomMDP-v0", gamma=GAMMA, lam_range=(0, 10), seed=instance,
                          env_kwargs={"instance": instance}).learn(400_000)
        worst.append(_gaps_and_variances(agent, P, R, mu0)[:, 1].max())
    assert max(worst) <= 0.05, worst
