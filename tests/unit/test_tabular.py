"""Exact tabular tools against Monte Carlo, brute force, closed forms and each other."""

import pickle

import gymnasium as gym
import numpy as np
import pytest

from tops import tabular as T

GAMMA = 0.9


def _random_policy(rng, n_states, n_actions):
    return rng.dirichlet(np.ones(n_actions), size=n_states)


def _sample(cdf, u):
    """Vectorised inverse-CDF draw: rows of ``cdf`` against uniforms ``u``."""
    return np.minimum((cdf < u[:, None]).sum(axis=1), cdf.shape[1] - 1)


def _mc_returns(P, R, pi, gamma, s0, a0, rng, horizon):
    """Discounted returns of trajectories starting at states ``s0`` with first actions ``a0``."""
    pi_cdf, p_cdf = np.cumsum(pi, axis=1), np.cumsum(P, axis=2)
    s, a = s0.copy(), a0.copy()
    g = np.zeros(s.size)
    for t in range(horizon):
        g += gamma**t * R[s, a]
        s = _sample(p_cdf[s, a], rng.random(s.size))
        a = _sample(pi_cdf[s], rng.random(s.size))
    return g


# --------------------------------------------------------------------------- exact vs Monte Carlo


def test_occupancy_sums_to_one_and_matches_env_frequencies():
    rng = np.random.default_rng(0)
    P, R, mu0 = T.random_mdp(5, 3, rng=1)
    pi = _random_policy(rng, 5, 3)
    sigma = T.occupancy(P, mu0, GAMMA, pi)
    assert sigma.shape == (5, 3) and np.all(sigma >= 0)
    assert sigma.sum() == pytest.approx(1.0, abs=1e-12)

    env = T.TabularMDPEnv(P, R, mu0, GAMMA)
    state, _ = env.reset(seed=2)
    n = 50_000
    counts = np.zeros((5, 3))
    pi_cdf = np.cumsum(pi, axis=1)
    for u in rng.random(n):
        action = min(int(np.searchsorted(pi_cdf[state], u, side="right")), 2)
        counts[state, action] += 1
        state, _, terminated, truncated, _ = env.step(action)
        assert not terminated
        if truncated:
            state, _ = env.reset()
    tv = 0.5 * np.abs(counts / n - sigma).sum()
    assert tv < 0.02


def test_return_moments_match_monte_carlo():
    rng = np.random.default_rng(3)
    P, R, mu0 = T.random_mdp(4, 2, rng=4, reward="normal")
    pi = _random_policy(rng, 4, 2)
    mean, var = T.return_moments(P, R, mu0, GAMMA, pi)
    n = 40_000
    s0 = _sample(np.cumsum(mu0)[None].repeat(n, 0), rng.random(n))
    a0 = _sample(np.cumsum(pi, axis=1)[s0], rng.random(n))
    g = _mc_returns(P, R, pi, GAMMA, s0, a0, rng, horizon=300)
    se_mean = g.std() / np.sqrt(n)
    se_var = np.sqrt(np.mean((g - g.mean()) ** 4) - g.var() ** 2) / np.sqrt(n)
    assert abs(g.mean() - mean) < 4 * se_mean
    assert abs(g.var() - var) < 4 * se_var
    # E[G] = E[R] / (1 - gamma) (paper §2)
    assert mean == pytest.approx(T.reward_moments(P, R, mu0, GAMMA, pi)[0] / (1 - GAMMA))


def test_second_moment_q_matches_monte_carlo():
    rng = np.random.default_rng(5)
    P, R, mu0 = T.random_mdp(3, 2, rng=6, reward="normal")
    pi = _random_policy(rng, 3, 2)
    q1, m = T.second_moment_q(P, R, GAMMA, pi)
    per_pair = 8_000
    s0 = np.repeat(np.arange(3), 2 * per_pair)
    a0 = np.tile(np.repeat(np.arange(2), per_pair), 3)
    g = _mc_returns(P, R, pi, GAMMA, s0, a0, rng, horizon=300).reshape(3, 2, per_pair)
    se1 = g.std(axis=2) / np.sqrt(per_pair)
    se2 = (g**2).std(axis=2) / np.sqrt(per_pair)
    assert np.all(np.abs(g.mean(axis=2) - q1) < 4 * se1)
    assert np.all(np.abs((g**2).mean(axis=2) - m) < 4 * se2)
    # The variance part is large enough here for the check to tell M from Q1^2.
    assert np.all(m - q1**2 > 8 * se2)
    # The first moment is the un-normalised plain Q.
    np.testing.assert_allclose(q1 * (1 - GAMMA), T.q_values(P, R, GAMMA, pi), atol=1e-12)


# --------------------------------------------------------------------------- exact identities


def test_values_satisfy_bellman_and_fenchel_identity():
    rng = np.random.default_rng(7)
    P, R, mu0 = T.random_mdp(5, 3, rng=8, reward="normal")
    pi = _random_policy(rng, 5, 3)
    q = T.q_values(P, R, GAMMA, pi)
    np.testing.assert_allclose(q, (1 - GAMMA) * R + GAMMA * P @ np.sum(pi * q, axis=1), atol=1e-12)
    lam = 1.3
    mean, var = T.reward_moments(P, R, mu0, GAMMA, pi)
    # With normalised values, mu0 . V~ = E_sigma[r~]; at y = E[R] Eq. 8 gives J_lambda.
    q_aug = T.augmented_q(P, R, mu0, GAMMA, pi, lam, mean)
    j_fenchel = mu0 @ np.sum(pi * q_aug, axis=1) - lam * mean**2
    assert j_fenchel == pytest.approx(T.j_lambda(P, R, mu0, GAMMA, pi, lam), abs=1e-12)
    assert T.j_lambda(P, R, mu0, GAMMA, pi, lam) == pytest.approx(mean - lam * var)
    # Any other y gives a lower bound (Eq. 8 is concave in y).
    for y in (mean - 0.5, mean + 0.2):
        q_y = T.augmented_q(P, R, mu0, GAMMA, pi, lam, y)
        assert mu0 @ np.sum(pi * q_y, axis=1) - lam * y**2 < j_fenchel


def test_lemma1_lower_bound():
    # Lemma 1: J_{lam/(1-g)}(pi) / (1-g) <= E[G] - lam Var(G).
    rng = np.random.default_rng(9)
    for trial in range(40):
        gamma = (0.5, 0.9, 0.99)[trial % 3]
        P, R, mu0 = T.random_mdp(5, 3, rng=rng, reward=("uniform", "normal")[trial % 2])
        pi = _random_policy(rng, 5, 3)
        for lam in (0.1, 1.0, 3.0):
            bound = T.j_lambda(P, R, mu0, gamma, pi, lam / (1 - gamma)) / (1 - gamma)
            mean, var = T.return_moments(P, R, mu0, gamma, pi)
            assert bound <= mean - lam * var + 1e-9


# --------------------------------------------------------------------------- the global optimum


def test_enumeration_matches_brute_force_loop():
    P, R, mu0 = T.random_mdp(4, 3, rng=10, reward="normal")
    lam = 1.0
    j_star, pi_star = T.optimum(P, R, mu0, GAMMA, lam, method="enumerate")
    policies = list(T.deterministic_policies(4, 3))
    assert len(policies) == 3**4
    values = [T.j_lambda(P, R, mu0, GAMMA, pi, lam) for pi in policies]
    assert j_star == pytest.approx(max(values), abs=1e-12)
    np.testing.assert_array_equal(pi_star, policies[int(np.argmax(values))])
    assert T.j_lambda(P, R, mu0, GAMMA, pi_star, lam) == pytest.approx(j_star, abs=1e-12)
    # No stochastic policy beats it.
    rng = np.random.default_rng(11)
    for _ in range(200):
        assert T.j_lambda(P, R, mu0, GAMMA, _random_policy(rng, 4, 3), lam) <= j_star + 1e-12


@pytest.mark.parametrize("lam", [0.0, 1.0, 3.0])
def test_enumerate_equals_ygrid(lam):
    for seed in range(20):
        P, R, mu0 = T.random_mdp(6, 3, rng=100 + seed, reward=("uniform", "normal")[seed % 2])
        j_enum, pi_enum = T.optimum(P, R, mu0, GAMMA, lam, method="enumerate")
        j_grid, pi_grid = T.optimum(P, R, mu0, GAMMA, lam, method="ygrid")
        assert j_grid == pytest.approx(j_enum, abs=1e-10), seed
        assert T.j_lambda(P, R, mu0, GAMMA, pi_grid, lam) == pytest.approx(j_grid, abs=1e-12)


def test_auto_enumerates_large_action_spaces_too():
    P, R, mu0 = T.random_mdp(10, 3, rng=12, reward="normal")  # 3**10 = 59049 policies
    j_auto, _ = T.optimum(P, R, mu0, GAMMA, 1.0)
    j_grid, _ = T.optimum(P, R, mu0, GAMMA, 1.0, method="ygrid")
    assert j_auto == pytest.approx(j_grid, abs=1e-10)


# --------------------------------------------------------------------------- exact TOPS


def test_exact_tops_risk_neutral_converges():
    for seed in range(10):
        P, R, mu0 = T.random_mdp(6, 3, rng=200 + seed, reward=("uniform", "normal")[seed % 2])
        out = T.exact_tops(P, R, mu0, GAMMA, 0.0, iterations=200, step=20.0)
        assert out["j"].shape == (201,) and out["y"].shape == (201,)
        assert T.normalized_gap(P, R, mu0, GAMMA, 0.0, out["pi"]) < 1e-3
        # Exact NPG on the plain MDP improves monotonically.
        assert np.all(np.diff(out["j"]) >= -1e-12)


def test_exact_tops_bookkeeping():
    P, R, mu0 = T.random_mdp(4, 2, rng=13)
    out = T.exact_tops(P, R, mu0, GAMMA, 1.0, iterations=5, step=0.5)
    uniform = np.full((4, 2), 0.5)
    assert out["j"][0] == pytest.approx(T.j_lambda(P, R, mu0, GAMMA, uniform, 1.0))
    assert out["y"][0] == pytest.approx(T.reward_moments(P, R, mu0, GAMMA, uniform)[0])
    assert out["j"][-1] == pytest.approx(T.j_lambda(P, R, mu0, GAMMA, out["pi"], 1.0))
    pi = np.exp(out["logits"]) / np.exp(out["logits"]).sum(axis=1, keepdims=True)
    np.testing.assert_allclose(out["pi"], pi)
    zero = T.exact_tops(P, R, mu0, GAMMA, 1.0, iterations=0, logits0=np.ones((4, 2)))
    np.testing.assert_allclose(zero["pi"], uniform)


def test_normalized_gap_ends():
    P, R, mu0 = T.random_mdp(4, 2, rng=14)
    j_star, pi_star = T.optimum(P, R, mu0, GAMMA, 1.0)
    assert T.normalized_gap(P, R, mu0, GAMMA, 1.0, pi_star) == pytest.approx(0.0, abs=1e-12)
    uniform = np.full((4, 2), 0.5)
    assert T.normalized_gap(P, R, mu0, GAMMA, 1.0, uniform, J_star=j_star) == pytest.approx(1.0)
    # All actions alike: the uniform policy is optimal and the gap is defined as 0.
    flat = np.ones((4, 2))
    assert T.normalized_gap(P[:, :1].repeat(2, 1), flat, mu0, GAMMA, 1.0, uniform) == 0.0


# --------------------------------------------------------------------------- RiskChain


@pytest.mark.parametrize("gamma", [0.9, 0.99])
def test_risk_chain_closed_forms(gamma):
    P, R, mu0 = T.risk_chain(gamma)
    always = {a: np.eye(2)[np.full(4, a)] for a in (0, 1)}
    m0, v0 = T.reward_moments(P, R, mu0, gamma, always[0])
    m1, v1 = T.reward_moments(P, R, mu0, gamma, always[1])
    # nu(s0) = 1 / (1 + gamma); a0 is a fair coin, a1 a sure -1 (see risk_chain).
    assert (m0, v0) == pytest.approx((0.0, gamma / (1 + gamma)), abs=1e-12)
    assert (m1, v1) == pytest.approx((-gamma / (1 + gamma), gamma / (1 + gamma) ** 2), abs=1e-12)


@pytest.mark.parametrize("gamma", [0.9, 0.99])
def test_risk_chain_optimum_switches_at_threshold(gamma):
    P, R, mu0 = T.risk_chain(gamma)
    threshold = (1 + gamma) / gamma
    for lam, action in [(0.0, 0), (1.0, 0), (threshold - 1e-3, 0), (threshold + 1e-3, 1), (5.0, 1)]:
        for method in ("enumerate", "ygrid"):
            _, pi_star = T.optimum(P, R, mu0, gamma, lam, method=method)
            assert pi_star[0].argmax() == action, (lam, method)
    # At the threshold both choices at s0 are equally good.
    always = {a: np.eye(2)[np.full(4, a)] for a in (0, 1)}
    j0 = T.j_lambda(P, R, mu0, gamma, always[0], threshold)
    j1 = T.j_lambda(P, R, mu0, gamma, always[1], threshold)
    assert j0 == pytest.approx(j1, abs=1e-12)


def test_risk_chain_registered_env():
    env = gym.make(T.RISK_CHAIN_ID, gamma=0.99)
    assert env.unwrapped.gamma == 0.99
    assert env.observation_space == gym.spaces.Discrete(4)
    assert env.action_space == gym.spaces.Discrete(2)
    state, _ = env.reset(seed=0)
    assert state == 0
    state, reward, terminated, _, _ = env.step(1)
    assert (state, reward, terminated) == (3, 0.0, False)
    state, reward, _, _, _ = env.step(0)
    assert (state, reward) == (0, -1.0)
    env.close()


# --------------------------------------------------------------------------- the env


def test_env_truncates_geometrically_and_never_terminates():
    P, R, mu0 = T.random_mdp(3, 2, rng=15)
    env = T.TabularMDPEnv(P, R, mu0, 0.8)
    env.reset(seed=0)
    lengths, steps = [], 0
    while len(lengths) < 4000:
        state, _, terminated, truncated, _ = env.step(env.action_space.sample())
        assert not terminated and env.observation_space.contains(state)
        steps += 1
        if truncated:
            lengths.append(steps)
            steps = 0
            env.reset()
    assert np.mean(lengths) == pytest.approx(1 / (1 - 0.8), rel=0.05)


def test_env_truncation_returns_true_next_state_and_reset_restarts():
    # One deterministic cycle 0 -> 1 -> 2 -> 0, starting at 0.
    P = np.zeros((3, 1, 3))
    P[0, 0, 1] = P[1, 0, 2] = P[2, 0, 0] = 1.0
    env = T.TabularMDPEnv(P, np.zeros((3, 1)), [1.0, 0.0, 0.0], 0.5)
    env.reset(seed=1)
    expected = 1
    for _ in range(200):
        state, _, _, truncated, _ = env.step(0)
        assert state == expected
        expected = (expected + 1) % 3
        if truncated:
            state, _ = env.reset()
            assert state == 0
            expected = 1


def test_env_seeding_and_hard_limit():
    P, R, mu0 = T.random_mdp(4, 2, rng=16)

    def rollout(seed):
        env = T.TabularMDPEnv(P, R, mu0, 0.99, max_episode_steps=7)
        out = [env.reset(seed=seed)[0]]
        for t in range(7):
            state, reward, _, truncated, _ = env.step(t % 2)
            out += [state, reward, truncated]
        return out

    assert rollout(3) == rollout(3)
    assert rollout(3)[-1] is True  # truncated at step 7 at the latest
    env_fn = T.make_env_fn(P, R, mu0, 0.99, max_episode_steps=7)
    env = pickle.loads(pickle.dumps(env_fn))()
    assert isinstance(env, T.TabularMDPEnv) and env.max_episode_steps == 7


# --------------------------------------------------------------------------- bad input


def _mdp():
    return T.random_mdp(3, 2, rng=17)


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda P, R, m: T.validate_mdp(P * 1.1, R, m, 0.9), "summing to 1"),
        (lambda P, R, m: T.validate_mdp(P[:, :, :2], R, m, 0.9), r"shape \(S, A, S\)"),
        (lambda P, R, m: T.validate_mdp(-P, R, m, 0.9), "non-negative"),
        (lambda P, R, m: T.validate_mdp(P, R.T, m, 0.9), r"R must have shape"),
        (lambda P, R, m: T.validate_mdp(P, R * np.nan, m, 0.9), "finite"),
        (lambda P, R, m: T.validate_mdp(P, R, m[:2], 0.9), "mu0 must have shape"),
        (lambda P, R, m: T.validate_mdp(P, R, m * 2, 0.9), "mu0 must sum to 1"),
        (lambda P, R, m: T.validate_mdp(P, R, m, 1.0), "gamma"),
        (lambda P, R, m: T.validate_mdp(P, R, m, 0.0), "gamma"),
        (lambda P, R, m: T.validate_mdp(P, R, m, "x"), "gamma"),
        (lambda P, R, m: T.occupancy(P, m, 0.9, np.ones((3, 2))), "pi"),
        (lambda P, R, m: T.occupancy(P, m, 0.9, np.ones((2, 2)) / 2), "pi must have shape"),
        (lambda P, R, m: T.j_lambda(P, R, m, 0.9, np.ones((3, 2)) / 2, -1.0), "lam"),
        (lambda P, R, m: T.augmented_q(P, R, m, 0.9, np.ones((3, 2)) / 2, -1.0, 0.0), "lam"),
        (lambda P, R, m: T.optimum(P, R, m, 0.9, 1.0, method="bogus"), "method"),
        (lambda P, R, m: T.optimum(P, R, m, 0.9, 1.0, method="ygrid", grid=1), "grid"),
        (lambda P, R, m: T.exact_tops(P, R, m, 0.9, 1.0, step=0.0), "step"),
        (lambda P, R, m: T.exact_tops(P, R, m, 0.9, 1.0, iterations=-1), "iterations"),
        (lambda P, R, m: T.exact_tops(P, R, m, 0.9, 1.0, logits0=np.zeros(3)), "logits0"),
        (lambda P, R, m: T.random_mdp(3, 2, reward="cauchy"), "reward"),
        (lambda P, R, m: T.random_mdp(0, 2), "n_states"),
        (lambda P, R, m: T.risk_chain(1.5), "gamma"),
        (lambda P, R, m: T.TabularMDPEnv(P, R, m, 0.9, max_episode_steps=0), "max_episode_steps"),
        (lambda P, R, m: T.make_env_fn(P, R, m, 1.0), "gamma"),
    ],
)
def test_bad_input_raises(call, message):
    with pytest.raises(ValueError, match=message):
        call(*_mdp())


def test_env_rejects_bad_actions_and_early_steps():
    env = T.TabularMDPEnv(*_mdp(), 0.9)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(2)


def test_augmented_optimum_dominates_and_fenchel_identity_holds():
    tabular = T
    P, R, mu0 = tabular.random_mdp(5, 3, rng=123)
    gamma, lam = 0.9, 1.5
    j_star, pi_star = tabular.optimum(P, R, mu0, gamma, lam)
    y_star = tabular.reward_moments(P, R, mu0, gamma, pi_star)[0]
    # Eq. 8 at y = E[R] equals J_lambda, and pi* maximises the augmented MDP at y*
    assert tabular.j_y(P, R, mu0, gamma, pi_star, lam, y_star) == pytest.approx(j_star, abs=1e-10)
    best, _ = tabular.augmented_optimum(P, R, mu0, gamma, lam, y_star)
    assert best == pytest.approx(j_star, abs=1e-8)
    rng = np.random.default_rng(0)
    for _ in range(20):
        pi = rng.dirichlet(np.ones(3), size=5)
        y = rng.uniform(0, 1)
        assert tabular.j_y(P, R, mu0, gamma, pi, lam, y) <= tabular.augmented_optimum(P, R, mu0, gamma, lam, y)[0] + 1e-10


# --------------------------------------------------------------------------- episodes and frontier


def test_episode_return_moments_match_simulated_restarting_episodes():
    P, R, mu0 = T.random_mdp(4, 2, rng=7, reward="normal")
    gamma = 0.8
    pi = np.random.default_rng(0).dirichlet(np.ones(2), size=4)
    env = T.TabularMDPEnv(P, R, mu0, gamma)
    rng = np.random.default_rng(1)
    returns = []
    for ep in range(20000):
        s, _ = env.reset(seed=ep)
        total, done = 0.0, False
        while not done:
            s, r, term, trunc, _ = env.step(int(rng.choice(2, p=pi[s])))
            total += r
            done = term or trunc
        returns.append(total)
    returns = np.array(returns)
    mean, var = T.episode_return_moments(P, R, mu0, gamma, pi)
    assert returns.mean() == pytest.approx(mean, abs=4 * returns.std() / np.sqrt(len(returns)))
    assert returns.var() == pytest.approx(var, rel=0.05)
    # the mean is E[G]; the variance is not Var(G)
    g_mean, g_var = T.return_moments(P, R, mu0, gamma, pi)
    assert mean == pytest.approx(g_mean, abs=1e-12) and abs(var - g_var) > 0.1 * g_var


def test_exact_frontier_follows_the_risk_chain_switch():
    P, R, mu0 = T.risk_chain(0.9)
    points = T.exact_frontier(P, R, mu0, 0.9, [0.0, 2.0, 2.2, 5.0])
    actions = [int(p["pi"][0].argmax()) for p in points]
    assert actions == [0, 0, 1, 1]  # the switch is at (1 + gamma) / gamma = 2.11
    assert points[0]["mean"] == pytest.approx(0.0, abs=1e-12)
    assert points[-1]["mean"] == pytest.approx(-0.9 / 1.9, abs=1e-12)
    assert points[-1]["var"] < points[0]["var"]
    for p in points:
        assert p["j"] == pytest.approx(p["mean"] - p["lam"] * p["var"], abs=1e-12)
        m, v = T.episode_return_moments(P, R, mu0, 0.9, p["pi"])
        assert (p["return_mean"], p["return_std"]) == pytest.approx((m, np.sqrt(v)), abs=1e-12)


# --------------------------------------------------------------------------- exact global TOPS


def _family_gaps(instances: range, lam: float = 3.0):
    plain, glob = [], []
    for i in instances:
        P, R, mu0 = T.random_mdp(6, 3, rng=i, reward="normal")
        j_star, _ = T.optimum(P, R, mu0, 0.9, lam)
        plain.append(T.normalized_gap(P, R, mu0, 0.9, lam, T.exact_tops(P, R, mu0, 0.9, lam)["pi"], J_star=j_star))
        glob.append(T.normalized_gap(P, R, mu0, 0.9, lam, T.exact_global_tops(P, R, mu0, 0.9, lam)["pi"],
                                     J_star=j_star))
    return np.array(plain), np.array(glob)


def test_exact_global_tops_reaches_the_optimum_where_exact_tops_stalls():
    plain, glob = _family_gaps(range(40))
    assert (plain > 0.01).sum() >= 8  # the family does trap the plain iteration
    assert glob.max() <= 0.01, (np.flatnonzero(glob > 0.01), glob.max())


@pytest.mark.slow
def test_exact_global_tops_on_the_whole_normal_family():
    plain, glob = _family_gaps(range(200))
    assert (plain > 0.01).sum() >= 30 and glob.max() <= 0.01


def test_exact_global_tops_counts_its_policy_steps_and_keeps_its_candidates():
    P, R, mu0 = T.risk_chain(0.9)
    out = T.exact_global_tops(P, R, mu0, 0.9, 5.0, 200, grid=5, frozen_iterations=10)
    assert out["cost"] == 5 * 10 + 200
    np.testing.assert_allclose(out["grid_y"], np.linspace(-1, 1, 5))
    assert out["j"][0] == pytest.approx(out["grid_j"].max())  # the best candidate starts the iteration
    assert out["pi"][0].argmax() == 1  # the sure loss, optimal for lam > 2.11


@pytest.mark.parametrize("kw, match", [({"grid": 0}, "grid"), ({"frozen_iterations": 1.5}, "frozen_iterations"),
                                       ({"step": -1.0}, "step"), ({"iterations": -1}, "iterations")])
def test_exact_global_tops_refuses_bad_settings(kw, match):
    P, R, mu0 = T.risk_chain(0.9)
    with pytest.raises(ValueError, match=match):
        T.exact_global_tops(P, R, mu0, 0.9, 1.0, **kw)


# --------------------------------------------------------------------------- exact MVPI


@pytest.mark.parametrize("lam", [0.0, 1.0, 3.0])
def test_exact_mvpi_climbs_to_a_stationary_point(lam):
    for instance in range(10):
        P, R, mu0 = T.random_mdp(6, 3, rng=instance)
        out = T.exact_mvpi(P, R, mu0, GAMMA, lam)
        assert out["converged"]
        assert np.all(np.diff(out["j"]) >= -1e-12)  # J(pi_{k+1}) >= J^{y_k}(pi_{k+1}) >= J(pi_k) (Eq. 8)
        pi, y = out["pi"], out["y"][-1]
        assert y == pytest.approx(T.reward_moments(P, R, mu0, GAMMA, pi)[0], abs=1e-12)  # Eq. 10, exact
        assert out["j"][-1] == pytest.approx(T.j_lambda(P, R, mu0, GAMMA, pi, lam), abs=1e-12)
        # the fixed point is optimal for the augmented MDP of its own y: no policy step improves J^y
        best, _ = T.augmented_optimum(P, R, mu0, GAMMA, lam, y)
        assert T.j_y(P, R, mu0, GAMMA, pi, lam, y) == pytest.approx(best, abs=1e-10)


def test_exact_mvpi_at_lam_0_is_policy_iteration():
    # at lam = 0 the augmented reward is r whatever y is: the first exact solve is the optimum
    for instance in range(10):
        P, R, mu0 = T.random_mdp(6, 3, rng=instance)
        out = T.exact_mvpi(P, R, mu0, GAMMA, 0.0)
        assert len(out["j"]) == 2 and out["j"][-1] == pytest.approx(T.optimum(P, R, mu0, GAMMA, 0.0)[0], abs=1e-12)


@pytest.mark.parametrize("lam, best", [(0.0, 0), (1.0, 0), (2.0, 0), (2.2, 1), (5.0, 1)])
def test_exact_mvpi_finds_the_risk_chain_optimum(lam, best):
    # a1 (the sure loss) is optimal iff lam > (1 + gamma) / gamma = 2.11 (tabular.risk_chain)
    P, R, mu0 = T.risk_chain(GAMMA)
    out = T.exact_mvpi(P, R, mu0, GAMMA, lam)
    assert out["pi"][0].argmax() == best
    assert out["j"][-1] == pytest.approx(T.optimum(P, R, mu0, GAMMA, lam)[0], abs=1e-12)


def test_exact_mvpi_can_stop_at_a_local_optimum_and_starts_where_told():
    # instance 32 at lam = 3: the iteration from the uniform policy ends at gap 0.1; started at
    # the optimum it stays there (the optimum is a fixed point, Eq. 8)
    P, R, mu0 = T.random_mdp(6, 3, rng=32)
    j_star, pi_star = T.optimum(P, R, mu0, GAMMA, 3.0)
    out = T.exact_mvpi(P, R, mu0, GAMMA, 3.0)
    assert T.normalized_gap(P, R, mu0, GAMMA, 3.0, out["pi"], J_star=j_star) > 0.05
    again = T.exact_mvpi(P, R, mu0, GAMMA, 3.0, pi0=pi_star)
    assert again["converged"] and len(again["j"]) == 1 and again["j"][0] == pytest.approx(j_star, abs=1e-12)


@pytest.mark.parametrize("kw, match", [({"max_rounds": 0}, "max_rounds"), ({"pi0": np.ones((6, 3))}, "pi"),
                                       ({"pi0": np.ones((2, 3)) / 3}, "pi must have shape")])
def test_exact_mvpi_refuses_bad_settings(kw, match):
    P, R, mu0 = T.random_mdp(6, 3, rng=0)
    with pytest.raises(ValueError, match=match):
        T.exact_mvpi(P, R, mu0, GAMMA, 1.0, **kw)


def test_exact_mvpi_stops_after_max_rounds():
    P, R, mu0 = T.random_mdp(6, 3, rng=32)
    out = T.exact_mvpi(P, R, mu0, GAMMA, 3.0, max_rounds=1)
    assert not out["converged"] and len(out["j"]) == 2
