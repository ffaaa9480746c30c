"""Learning tests with seeds and thresholds with margin.

The default suite runs small versions; ``pytest -m slow`` runs the issue-sized checks (the random
MDP family at 200k steps, InvertedPendulum-v5)."""

import numpy as np
import pytest
import torch

import tops
from tops.tasks.noisy_gain import NoisyGainEnv
from tops.runs import lockstep
from tops.verify import optimality as verify

GAMMA = 0.9


@pytest.mark.parametrize("algo", ["tops-npg", "tops-ppo"])
@pytest.mark.parametrize("lam, best", [(0.0, 0), (3.0, 1)])
def test_risk_chain_choice_flips_with_lambda(algo, lam, best):
    # a0 is a fair coin, a1 a sure loss with less volatility: a1 is optimal iff lam > (1+g)/g = 2.11
    agent = tops.make(algo, "tops/RiskChain-v0", gamma=GAMMA, lam=lam, seed=0).learn(40_000)
    p = agent.action_probabilities(np.array([0]))[0]
    assert p[best] > 0.9, p


@pytest.mark.parametrize("algo", ["tops-npg", "tops-ppo"])
def test_random_mdp_reaches_global_optimum(algo):
    res = verify.run_instance(algo, 1.0, instance=1001, steps=100_000)
    assert res.final_gap <= 0.05, res.final_gap
    assert res.gaps[-1] < 0.5 * res.gaps[0]


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["tops-npg", "tops-ppo"])
@pytest.mark.parametrize("lam", [0.0, 1.0])
def test_random_mdp_family_gap(algo, lam):
    results = [verify.run_instance(algo, lam, instance=2000 + i, seed=i) for i in range(10)]
    gaps = np.array([r.final_gap for r in results])
    assert np.mean(gaps <= 0.05) >= 0.9, gaps


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["tops-npg", "tops-ppo"])
def test_random_mdp_family_lam3_follows_exact_iteration(algo):
    # N(0,1) rewards: the exact iteration stalls at a local optimum on instances 2, 4 and 8 here
    results = [verify.run_instance(algo, 3.0, instance=i, seed=i, reward="normal") for i in range(10)]
    assert sum(r.exact_gap > 0.05 for r in results) >= 2  # the check does meet local optima
    diffs = np.array([r.final_gap - r.exact_gap for r in results])
    assert np.mean(diffs <= 0.05) >= 0.9, diffs


@pytest.mark.slow
@pytest.mark.parametrize("algo, critic, seed", [
    ("tops-ppo", "v", 0), ("tops-npg", "v", 0), ("tops-ppo", "q", 0), ("tops-npg", "q", 0),
    *[(algo, "q", seed) for algo in ("mvpi-npg", "mvpi-ppo") for seed in range(3)],
])
def test_inverted_pendulum(algo, critic, seed):
    agent = tops.make(algo, "InvertedPendulum-v5", lam=1.0, action_noise=0.1, critic=critic, seed=seed)
    best = 0.0
    while agent.num_timesteps < 200_000:
        agent.learn(10_000)
        best = max(best, agent.evaluate(20)["return_mean"])
        if best >= 900:
            break
    assert best >= 900, best


# NoisyGainEnv (tops.tasks.noisy_gain): one state, reward a (1 + eps); at lam = 2 and gamma = 0.9 the
# per-step J_lambda is maximised by the executed action 1 / (2 lam) = 0.25, the 50-step return's
# E[G] - lam Var(G) by S1 / (2 lam S2) = 0.473 (derived in the env's docstring).
GAIN_LAM, GAIN_GAMMA = 2.0, 0.9
_S1 = sum(GAIN_GAMMA**t for t in range(50))
_S2 = sum(GAIN_GAMMA ** (2 * t) for t in range(50))
GAIN_OPTIMUM = {"per-step": 1 / (2 * GAIN_LAM), "return": _S1 / (2 * GAIN_LAM * _S2)}


def _gain_check(algo, objective, steps, seeds=(0,), **settings):
    """Train ``seeds`` (more than one: in lockstep) and judge each against the derived optimum; the
    agents, trained."""
    from tops.tasks.noisy_gain import objectives as noisy_gain_objectives

    a_star = GAIN_OPTIMUM[objective]
    best = {"per-step": a_star - GAIN_LAM * a_star**2,
            "return": _S1 * a_star - GAIN_LAM * _S2 * a_star**2}[objective]
    agents = [tops.make(algo, NoisyGainEnv, lam=GAIN_LAM, gamma=GAIN_GAMMA, seed=s, **settings) for s in seeds]
    pick = 0 if objective == "per-step" else 1
    start = [noisy_gain_objectives(a, GAIN_LAM, GAIN_GAMMA)[pick] for a in agents]
    if len(agents) == 1:
        agents[0].learn(steps)
    else:
        lockstep.learn(agents, steps)
    for a, s0 in zip(agents, start):
        got = noisy_gain_objectives(a, GAIN_LAM, GAIN_GAMMA)[pick]
        mean = float(a.act(np.zeros((1, 1), np.float32), deterministic=True)[0, 0])
        assert abs(mean - a_star) <= 0.06, (a.cfg.seed, mean, a_star)
        assert (best - got) / (best - s0) <= 0.05, (a.cfg.seed, got, best, s0)
    return agents


@pytest.mark.parametrize("algo, objective, settings", [
    ("tops-npg", "per-step", {}),
    pytest.param("varac-npg", "return", {"varac_critics": "return"}, marks=pytest.mark.slow),  # 100 s
])
def test_noisy_gain_risk_averse_optimum(algo, objective, settings):
    _gain_check(algo, objective, 100_000 if objective == "per-step" else 200_000, **settings)


@pytest.mark.slow
@pytest.mark.parametrize("algo, objective, settings", [
    ("tops-ppo", "per-step", {}), ("mvpi-npg", "per-step", {}), ("mvpi-ppo", "per-step", {}),
    ("mvpi-ppo", "per-step", {"critic": "v"}), ("varac-npg", "per-step", {}), ("varac-ppo", "per-step", {}),
    ("varac-ppo", "return", {"varac_critics": "return"}),
    pytest.param("mvp", "return", {}, marks=pytest.mark.xfail(
        strict=True, reason="MVP's spread barely shrinks in 200k steps (see docs/guide/algorithms.md)")),
])
def test_noisy_gain_risk_averse_optimum_every_algorithm(algo, objective, settings):
    _gain_check(algo, objective, 200_000, **settings)


@pytest.mark.slow
@pytest.mark.parametrize("algo, steps", [("tops-npg", 100_000), ("tops-ppo", 200_000)])  # the budgets of K = 1
def test_noisy_gain_optimum_with_ten_seeds_in_lockstep(algo, steps):
    # every seed of a ten-seed process reaches the optimum, and seed 0 is the run it is alone
    group = _gain_check(algo, "per-step", steps, seeds=range(10))
    alone = tops.make(algo, NoisyGainEnv, lam=GAIN_LAM, gamma=GAIN_GAMMA, seed=0).learn(steps)
    for k, v in alone.policy.state_dict().items():
        assert torch.equal(v, group[0].policy.state_dict()[k]), k


@pytest.mark.parametrize("algo", ["tops-npg", "tops-ppo", "mvpi-npg", "varac-npg", "mvp"])
def test_guarded_maze_risk_neutral_agents_take_the_short_path(algo):
    # at lam = 0 the short path through the guard zone is optimal for every objective: it reaches
    # the goal 4 steps sooner (E[R] 0.729 against 0.630) and its rare -20 costs only 0.02 per step
    from tops.tasks import maze

    kw = {"env_kwargs": {"restart": False, "horizon": 60}} if algo == "mvp" else {}
    agent = tops.make(algo, "tops/GuardedMaze-v0", gamma=0.95, lam=0.0, seed=0, **kw).learn(40_000)
    pi = agent.action_probabilities(np.arange(17))
    assert maze.route(pi) == "short"


@pytest.mark.slow  # 140 s; the exact search's escape is checked by tests/unit/test_tabular.py in the default suite
def test_global_tops_escapes_the_local_optimum_where_tops_stalls():
    # random instance 14 of the N(0, 1) family at lam = 3: the exact TOPS iteration stops at
    # normalised gap 0.45 (a policy optimal for the augmented MDP of its own y, not globally)
    # (its search takes 9 x 20 batches of 2048 steps, 368,640 steps, before TOPS proper)
    res = verify.run_instance("tops-global-npg", 3.0, 14, steps=450_000, reward="normal")
    assert res.exact_gap > 0.3
    assert res.final_gap <= 0.05, res.final_gap


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["tops-global-npg", "tops-global-ppo"])
@pytest.mark.parametrize("instance", [2, 4, 13, 14, 34])
def test_global_tops_reaches_the_optimum_on_stalling_instances(algo, instance):
    res = verify.run_instance(algo, 3.0, instance, steps=1_000_000, reward="normal")
    assert res.exact_gap > 0.05 and res.final_gap <= 0.05, (res.exact_gap, res.final_gap)


# tops/Portfolio-v0: the optimum of the per-step J_lambda is the Markowitz portfolio, computed
# exactly (tops.tasks.markowitz); at lam = 3 every asset class is held, at lam = 10 mostly cash.
# Near the optimum J is flat (quadratic in the Sigma-weighted distance), so weights are checked
# twice: coordinate by coordinate, and by the normalised gap of the policy's deterministic
# portfolio, (J* - J(w)) / (J* - J(equal weights)). Equal weights are 0.23 (lam 3) and 0.53
# (lam 10) off in the largest coordinate, with gap 1.
@pytest.mark.slow
@pytest.mark.parametrize("algo", ["tops-npg", "tops-ppo"])
@pytest.mark.parametrize("lam, weight_tol, gap_tol", [(3.0, 0.12, 0.1), (10.0, 0.3, 0.15)])
def test_portfolio_reaches_the_markowitz_weights(algo, lam, weight_tol, gap_tol):
    from tops.runs.exact_score import exact_point
    from tops.tasks.portfolio import PortfolioEnv, action_to_weights

    env = PortfolioEnv()
    best = env.optimum(lam)
    agent = tops.make(algo, "tops/Portfolio-v0", lam=lam, gamma=GAMMA, seed=0).learn(160_000)
    w = action_to_weights(agent.act(np.zeros(1, np.float32), deterministic=True))
    assert np.abs(w - best["weights"]).max() <= weight_tol, (w, best["weights"])
    assert env.objective_gap(lam, w @ env.mu - lam * w @ env.sigma @ w) <= gap_tol
    scored = exact_point(agent)  # the stochastic policy, its own randomness included, exact over returns
    assert 0 < scored["gap"] <= 0.35, scored
