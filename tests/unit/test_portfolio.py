"""The portfolio tasks and their exact optima (tops.tasks.portfolio, tops.tasks.markowitz): the
solver against brute force on simplex grids, the closed form, the regime coupling, the envs'
rewards against the moments the solver assumes, and bad input."""

from __future__ import annotations

import itertools

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import tops  # noqa: F401  (registers the tasks)
from tops.tasks import markowitz as mk
from tops.tasks.portfolio import (CostlyPortfolioEnv, PortfolioEnv, RegimePortfolioEnv, action_to_weights,
                                  weights_to_action)

LAMS = [0.0, 0.3, 1.0, 3.0, 10.0]


def simplex_grid(n: int, k: int) -> np.ndarray:
    """Every point of the simplex in R^n with coordinates in multiples of 1/k."""
    pts = [c for c in itertools.product(range(k + 1), repeat=n - 1) if sum(c) <= k]
    return np.array([[*c, k - sum(c)] for c in pts], np.float64) / k


def random_market(rng, n: int):
    a = rng.normal(size=(n, n)) * rng.uniform(0.02, 0.2, n)
    return rng.uniform(0.0, 0.1, n), a @ a.T + 1e-4 * np.eye(n)


def markowitz_j(w, mu, sigma, lam):
    return w @ mu - lam * np.einsum("...i,ij,...j->...", w, sigma, w)


@pytest.mark.parametrize("seed", range(4))
def test_markowitz_beats_every_point_of_a_simplex_grid_and_the_grid_comes_close(seed):
    rng = np.random.default_rng(seed)
    mu, sigma = random_market(rng, 4)
    grid = simplex_grid(4, 40)
    for lam in LAMS:
        w = mk.markowitz(mu, sigma, lam)
        assert w.min() >= 0 and w.sum() == pytest.approx(1.0)
        best_grid = markowitz_j(grid, mu, sigma, lam).max()
        j = markowitz_j(w, mu, sigma, lam)
        assert j >= best_grid - 1e-12  # nothing on the grid is better
        # and it is the maximum (the certificate of a concave programme): the gradient equals one value
        # eta on the support and is at most eta off it
        grad = mu - 2 * lam * sigma @ w
        on = w > 1e-9
        eta = grad[on].mean()
        np.testing.assert_allclose(grad[on], eta, atol=1e-10)
        assert (grad[~on] <= eta + 1e-10).all()


def test_the_closed_form_is_the_optimum_where_no_weight_is_zero_and_not_elsewhere():
    env = PortfolioEnv()
    interior = mk.markowitz(env.mu, env.sigma, 10.0)
    assert interior.min() > 0
    np.testing.assert_allclose(mk.markowitz_closed_form(env.mu, env.sigma, 10.0), interior, atol=1e-10)
    corner = mk.markowitz(env.mu, env.sigma, 1.0)  # equities and bonds only
    assert (corner == 0).sum() == 2 and mk.markowitz_closed_form(env.mu, env.sigma, 1.0).min() < 0
    np.testing.assert_array_equal(mk.markowitz(env.mu, env.sigma, 0.0), np.eye(4)[0])  # the best mean


def regime_grid_best(mus, sigmas, d, lam, k):
    """Brute force: the best regime policy with every regime's weights on a simplex grid."""
    grid = simplex_grid(mus.shape[1], k)
    a = np.stack([grid @ mu for mu in mus])  # (regimes, points)
    second = np.stack([np.einsum("pi,ij,pj->p", grid, s, grid) for s in sigmas]) + a**2
    best = -np.inf
    for combo in itertools.product(range(len(grid)), repeat=len(mus) - 1):  # last regime vectorised
        idx = np.array(combo)
        m = sum(d[s] * a[s, idx[s]] for s in range(len(mus) - 1)) + d[-1] * a[-1]
        q = sum(d[s] * second[s, idx[s]] for s in range(len(mus) - 1)) + d[-1] * second[-1]
        best = max(best, float((m - lam * (q - m * m)).max()))
    return best


@pytest.mark.parametrize("seed", range(3))
def test_the_regime_optimum_beats_brute_force_on_a_small_grid(seed):
    rng = np.random.default_rng(seed)
    markets = [random_market(rng, 3) for _ in range(2)]
    mus, sigmas = np.stack([m for m, _ in markets]), np.stack([s for _, s in markets])
    d = np.array([0.6, 0.4])
    for lam in (0.0, 1.0, 5.0, 20.0):
        sol = mk.regime_optimum(mus, sigmas, d, lam)
        assert sol.j == pytest.approx(mk.regime_objective(sol.weights, mus, sigmas, d, lam), abs=1e-14)
        assert sol.y == pytest.approx(sol.mean) and sol.j == pytest.approx(sol.mean - lam * sol.var)
        brute = regime_grid_best(mus, sigmas, d, lam, 40)
        assert sol.j >= brute - 1e-12
        assert sol.j - brute <= 0.02 * (sol.j - mk.regime_objective(np.full((2, 3), 1 / 3), mus, sigmas, d, lam))


def test_the_default_regime_task_couples_the_regimes():
    env = RegimePortfolioEnv()
    brute = regime_grid_best(env.mus, env.sigmas, env.d, 10.0, 8)
    sol = env.optimum(10.0)
    assert sol["j"] >= brute - 1e-12
    per_regime = mk.per_regime_markowitz(env.mus, env.sigmas, 10.0)
    j_per_regime = mk.regime_objective(per_regime, env.mus, env.sigmas, env.d, 10.0)
    assert sol["j"] > j_per_regime + 1e-3  # per-regime Markowitz ignores the spread between regimes
    assert np.abs(sol["weights"] - per_regime).max() > 0.1


def test_portfolio_rewards_have_the_moments_the_solver_uses():
    env = PortfolioEnv(steps_per_year=12)
    env.reset(seed=0)
    w = mk.markowitz(env.mu, env.sigma, 3.0)
    a = weights_to_action(w)
    np.testing.assert_allclose(action_to_weights(a), w, atol=1e-12)
    r = np.array([env.step(a)[1] for _ in range(20_000)])
    mean, var = w @ env.mu, w @ env.sigma @ w
    assert abs(r.mean() - mean) < 4 * np.sqrt(var / r.size)
    assert abs(r.var() / var - 1) < 4 * np.sqrt(2 / r.size)
    point = env.policy_point(lambda obs: np.repeat(a[None], len(obs), 0), draws=10)
    assert point["step_mean"] == pytest.approx(mean) and point["step_var"] == pytest.approx(var)
    assert env.optimum(3.0)["j"] == pytest.approx(mean - 3.0 * var)


def test_regime_episodes_start_stationary_and_returns_have_the_exact_moments():
    env = RegimePortfolioEnv(horizon=10)
    sol = env.optimum(3.0)
    acts = weights_to_action(sol["weights"])
    returns, regimes = [], []
    obs, _ = env.reset(seed=1)
    for _ in range(3000):
        obs, _ = env.reset()
        g = 0.0
        for t in range(env.horizon):
            s = int(np.argmax(obs))
            regimes.append(s)
            obs, r, term, trunc, _ = env.step(acts[s])
            g += r
        assert trunc and not term
        returns.append(g)
    freq = np.bincount(regimes, minlength=3) / len(regimes)
    np.testing.assert_allclose(freq, env.d, atol=0.015)
    returns = np.array(returns)
    assert abs(returns.mean() - sol["return_mean"]) < 4 * sol["return_std"] / np.sqrt(returns.size)
    assert abs(returns.std() / sol["return_std"] - 1) < 0.05
    point = env.policy_point(lambda obs: acts[np.argmax(obs, 1)], draws=5)
    assert point["step_mean"] == pytest.approx(sol["mean"]) and point["step_var"] == pytest.approx(sol["var"])
    assert point["return_std"] == pytest.approx(sol["return_std"])


def test_a_policys_own_randomness_only_adds_variance():
    env = PortfolioEnv()
    best = env.optimum(3.0)
    a = weights_to_action(best["weights"])
    rng = np.random.default_rng(0)
    noisy = env.policy_point(lambda obs: a + rng.normal(0, 0.3, (len(obs), 4)), draws=50_000)
    assert noisy["step_mean"] - 3.0 * noisy["step_var"] < best["j"] - 1e-4
    assert env.objective_gap(3.0, best["j"]) == pytest.approx(0.0, abs=1e-12)
    assert env.objective_gap(3.0, env.naive_j(3.0)) == pytest.approx(1.0)


def test_costly_portfolio_charges_turnover_and_drifts_holdings():
    env, twin = CostlyPortfolioEnv(cost=0.01), CostlyPortfolioEnv(cost=0.01)
    obs, _ = env.reset(seed=0)
    twin.reset(seed=0)
    np.testing.assert_array_equal(obs, [0, 0, 0, 1])  # starts in cash
    w = np.full(4, 0.25)
    obs, reward, _, _, info = env.step(weights_to_action(w))
    r = twin._draw(twin.mu, twin._chol)  # the same draw of asset returns
    assert info["turnover"] == pytest.approx(1.5)  # from all cash to a quarter each
    assert reward == pytest.approx(w @ r - 0.01 * 1.5)
    np.testing.assert_allclose(obs, w * (1 + r) / (1 + w @ r), rtol=1e-6)  # the holdings drift
    _, _, _, _, info = env.step(weights_to_action(obs.astype(np.float64)))
    assert info["turnover"] < 1e-6  # holding still costs nothing
    assert env.optimum(3.0)["bound"] and env.policy_point is None


def test_costly_portfolio_reward_is_return_minus_cost():
    a, b = CostlyPortfolioEnv(cost=0.02), PortfolioEnv()
    a.reset(seed=3)
    b.reset(seed=3)
    act = weights_to_action(np.array([0.5, 0.5, 0.0, 0.0]))
    _, ra, _, _, info = a.step(act)
    _, rb, _, _, _ = b.step(act)  # same draw of returns
    assert ra == pytest.approx(rb - 0.02 * info["turnover"]) and info["turnover"] == pytest.approx(2.0)


@pytest.mark.parametrize("env_id", ["tops/Portfolio-v0", "tops/RegimePortfolio-v0", "tops/CostlyPortfolio-v0"])
def test_the_tasks_are_registered_and_pass_gymnasiums_checker(env_id):
    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    steps = 0
    while True:
        obs, r, term, trunc, _ = env.step(env.action_space.sample())
        steps += 1
        assert np.isfinite(r) and env.observation_space.contains(obs)
        if term or trunc:
            break
    assert steps == 40 and trunc and not term


def test_equal_weights_for_an_all_minus_one_action_and_scale_invariance():
    np.testing.assert_allclose(action_to_weights(-np.ones(4)), np.full(4, 0.25))
    np.testing.assert_allclose(action_to_weights([1.0, -1.0, -1.0, -1.0]), [1, 0, 0, 0])
    np.testing.assert_allclose(action_to_weights([3.0, -5.0, 0.0, 0.0]), [0.5, 0, 0.25, 0.25])  # clipped first


def test_bad_settings_and_actions_are_refused_with_what_is_accepted():
    with pytest.raises(ValueError, match="steps_per_year must be a positive number"):
        PortfolioEnv(steps_per_year=0)
    with pytest.raises(ValueError, match="horizon must be a positive integer"):
        PortfolioEnv(horizon=0)
    with pytest.raises(ValueError, match="cost is the fraction of turnover"):
        CostlyPortfolioEnv(cost=1.5)
    with pytest.raises(ValueError, match="row-stochastic"):
        RegimePortfolioEnv(transition=np.full((3, 3), 0.5))
    with pytest.raises(ValueError, match="positive semi-definite"):  # a correlation matrix no returns have
        PortfolioEnv(corr=np.where(np.eye(4) > 0, 1.0, -0.9))
    with pytest.raises(ValueError, match="lam must be"):
        mk.markowitz(np.zeros(2), np.eye(2), -1.0)
    env = PortfolioEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="4 finite numbers"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match="4 finite numbers"):
        env.step(np.array([np.nan, 0, 0, 0]))
