"""Hand-computed checks of the mean-volatility objective and the evaluation metrics."""

import math

import numpy as np
import pytest
import torch

from tops.objective import (
    METRIC_NAMES,
    augmented_reward,
    cvar,
    episode_metrics,
    estimate_y,
    j_lambda,
)


def test_estimate_y_is_batch_mean():
    assert estimate_y([1.0, 2.0, 6.0]) == 3.0
    assert estimate_y(np.array([[1.0, 3.0], [5.0, 7.0]])) == 4.0
    assert estimate_y(torch.tensor([0.5, 1.5])) == 1.0


def test_augmented_reward_hand_value():
    # 2 - 0.25 * 4 + 2 * 0.25 * 2 * 0.5 = 2 - 1 + 0.5
    assert augmented_reward(2.0, 0.5, 0.25) == pytest.approx(1.5)
    r = np.array([0.0, 1.0, -2.0])
    # lam = 1, y = 1: r - r^2 + 2 r = [0, 1 - 1 + 2, -2 - 4 - 4]
    np.testing.assert_allclose(augmented_reward(r, 1.0, 1.0), [0.0, 2.0, -10.0])
    assert np.array_equal(augmented_reward(r, 3.0, 0.0), r)


def test_augmented_reward_on_torch_keeps_graph():
    r = torch.tensor([2.0, -1.0], requires_grad=True)
    out = augmented_reward(r, torch.tensor(0.5), 0.25)
    assert torch.allclose(out, torch.tensor([1.5, -1.5]))
    out.sum().backward()
    # d/dr (r - lam r^2 + 2 lam r y) = 1 - 2 lam r + 2 lam y
    assert torch.allclose(r.grad, torch.tensor([0.25, 1.75]))


def test_j_lambda_hand_value():
    # mean 2, population variance 2/3
    assert j_lambda([1.0, 2.0, 3.0], 0.5) == pytest.approx(2.0 - 0.5 * 2.0 / 3.0)
    assert j_lambda([4.0, 4.0], 10.0) == 4.0


def test_fenchel_form_is_maximised_at_the_mean():
    # Eq. 8: max_y mean(r - lam r^2 + 2 lam r y) - lam y^2 is attained at y = mean(r)
    # and equals mean(r) - lam Var(r).
    r = np.array([1.0, 2.0, 3.0, 6.0])
    lam = 0.7
    ys = np.linspace(-5.0, 10.0, 15001)
    values = np.array([np.mean(augmented_reward(r, y, lam)) - lam * y**2 for y in ys])
    assert ys[np.argmax(values)] == pytest.approx(3.0, abs=1e-3)
    assert values.max() == pytest.approx(j_lambda(r, lam), abs=1e-9)
    at_mean = np.mean(augmented_reward(r, r.mean(), lam)) - lam * r.mean() ** 2
    assert at_mean == pytest.approx(j_lambda(r, lam), abs=1e-12)
    assert np.all(values <= j_lambda(r, lam) + 1e-12)


def test_cvar_lower_tail():
    returns = [5.0, 1.0, 4.0, 2.0, 3.0, 9.0, 8.0, 7.0, 6.0, 10.0]
    assert cvar(returns, 0.1) == 1.0  # worst ceil(1.0) = 1
    assert cvar(returns, 0.2) == 1.5  # worst 2: (1 + 2) / 2
    assert cvar(returns, 0.25) == 2.0  # worst ceil(2.5) = 3: (1 + 2 + 3) / 3
    assert cvar(returns, 1.0) == 5.5
    assert cvar([7.0], 0.1) == 7.0


def test_cvar_does_not_round_up_float_noise():
    # 0.1 * 30 is 3.0000000000000004 in floats; the tail is still 3 returns.
    returns = np.arange(30.0)
    assert cvar(returns, 0.1) == 1.0  # (0 + 1 + 2) / 3


def test_episode_metrics_equal_returns():
    m = episode_metrics([[1.0, 2.0], [3.0]], [True, False], lam=0.5, gamma=0.5)
    assert set(m) == set(METRIC_NAMES) and tuple(m) == METRIC_NAMES
    # sigma, gamma = 0.5: the terminated episode puts 0.5 on 1, 0.25 on 2, 0.25 (absorbed) on 0;
    # the truncated one-step episode puts 1 on 3. Mixed half and half:
    # mean 0.25 + 0.25 + 1.5 = 2, E[R^2] = 0.25 + 0.5 + 4.5 = 5.25, var 1.25
    expected = {
        "return_mean": 3.0,  # returns [3, 3]
        "return_var": 0.0,
        "return_std": 0.0,
        "reward_mean": 2.0,  # pooled [1, 2, 3]
        "reward_var": 2.0 / 3.0,
        "j_lambda_pooled": 2.0 - 0.5 * 2.0 / 3.0,
        "reward_mean_sigma": 2.0,
        "reward_var_sigma": 1.25,
        "j_lambda_sigma": 2.0 - 0.5 * 1.25,
        "mean_variance": 3.0,
        "sharpe": 0.0,  # zero spread
        "cvar_10": 3.0,
        "episode_length": 1.5,
        "failure_rate": 0.5,
        "episodes": 2.0,
    }
    for key, value in expected.items():
        assert m[key] == pytest.approx(value, abs=1e-12), key


def test_episode_metrics_hand_computation():
    rewards = [np.array([1.0, 1.0]), np.array([0.0, 2.0, 2.0]), np.array([-1.0])]
    m = episode_metrics(rewards, np.array([False, False, True]), lam=1.0, gamma=0.5)
    # returns [2, 4, -1]: mean 5/3, var ((1/3)^2 + (7/3)^2 + (8/3)^2) / 3 = 38/9
    # pooled [1, 1, 0, 2, 2, -1]: mean 5/6, E[r^2] 11/6, var 11/6 - 25/36 = 41/36
    # sigma, gamma = 0.5, each episode 1/3 of the mass:
    #   [1, 1] truncated: all its mass on 1
    #   [0, 2, 2] truncated: weights 0.5, 0.25, 0.125 renormalised to 4/7, 2/7, 1/7
    #   [-1] terminated: 0.5 on -1, 0.5 absorbed on 0
    # mean (1 + 3/7 * 2 - 0.5) / 3 = 19/42; E[R^2] = (1 + 3/7 * 4 + 0.5) / 3 = 15/14
    # var 15/14 - (19/42)^2 = 1529/1764
    expected = {
        "return_mean": 5.0 / 3.0,
        "return_var": 38.0 / 9.0,
        "return_std": math.sqrt(38.0) / 3.0,
        "reward_mean": 5.0 / 6.0,
        "reward_var": 41.0 / 36.0,
        "j_lambda_pooled": 5.0 / 6.0 - 41.0 / 36.0,
        "reward_mean_sigma": 19.0 / 42.0,
        "reward_var_sigma": 1529.0 / 1764.0,
        "j_lambda_sigma": 19.0 / 42.0 - 1529.0 / 1764.0,
        "mean_variance": 5.0 / 3.0 - 38.0 / 9.0,
        "sharpe": 5.0 / math.sqrt(38.0),
        "cvar_10": -1.0,
        "episode_length": 2.0,
        "failure_rate": 1.0 / 3.0,
        "episodes": 3.0,
    }
    for key, value in expected.items():
        assert m[key] == pytest.approx(value, abs=1e-12), key
    assert all(isinstance(v, float) for v in m.values())


def test_episode_metrics_sharpe_ignores_rounding_spread():
    m = episode_metrics([[0.1, 0.2], [0.3]], [False, False], lam=1.0, gamma=0.9)
    assert m["sharpe"] == 0.0


def test_sigma_terminated_episode_adds_the_absorbing_mass():
    # gamma = 0.5, [1, 1] terminated: weights 0.5, 0.25 on reward 1 and gamma^2 = 0.25 on 0
    m = episode_metrics([[1.0, 1.0]], [True], lam=1.0, gamma=0.5)
    assert m["reward_mean_sigma"] == pytest.approx(0.75, abs=1e-12)
    assert m["reward_var_sigma"] == pytest.approx(0.75 - 0.75**2, abs=1e-12)  # 0.1875
    assert m["j_lambda_sigma"] == pytest.approx(0.75 - 0.1875, abs=1e-12)
    assert m["j_lambda_pooled"] == 1.0  # the pooled steps never see the absorbing state


def test_sigma_truncated_episode_is_renormalised():
    # the same [1, 1] cut by the time limit: its tail is taken to look like its steps
    m = episode_metrics([[1.0, 1.0]], [False], lam=1.0, gamma=0.5)
    assert m["reward_mean_sigma"] == pytest.approx(1.0, abs=1e-12)
    assert m["reward_var_sigma"] == pytest.approx(0.0, abs=1e-12)


def test_sigma_discounts_later_steps():
    # gamma = 0.5, [4, 0] truncated: weights 0.5, 0.25 -> 2/3 on 4, 1/3 on 0 (pooled: 1/2 each)
    m = episode_metrics([[4.0, 0.0]], [False], lam=0.0, gamma=0.5)
    assert m["reward_mean_sigma"] == pytest.approx(8.0 / 3.0, abs=1e-12)
    assert m["reward_var_sigma"] == pytest.approx(16.0 * 2.0 / 3.0 - 64.0 / 9.0, abs=1e-12)  # 32/9
    assert m["j_lambda_sigma"] == pytest.approx(8.0 / 3.0, abs=1e-12)  # lam = 0
    assert m["reward_mean"] == 2.0
    # gamma -> 0: sigma tends to the start distribution, so only first steps count: rewards 3 and 1
    m = episode_metrics([[3.0, 5.0], [1.0]], [False, True], lam=1.0, gamma=1e-12)
    assert m["reward_mean_sigma"] == pytest.approx(2.0, abs=1e-9)
    assert m["reward_var_sigma"] == pytest.approx(1.0, abs=1e-9)


def test_sigma_ranks_inverted_pendulum_episodes_by_survival():
    # every living step pays 1, a fall terminates. Terminated after L steps, the absorbed mass is
    # p = gamma^L: sigma mean 1 - p, var p (1 - p), J at lam = 1: (1 - p)^2, rising with L.
    gamma = 0.9
    values = []
    for length in (5, 10, 50):
        m = episode_metrics([np.ones(length)], [True], lam=1.0, gamma=gamma)
        p = gamma**length
        assert m["j_lambda_pooled"] == 1.0  # the same for every policy
        assert m["reward_mean_sigma"] == pytest.approx(1 - p, abs=1e-12)
        assert m["j_lambda_sigma"] == pytest.approx((1 - p) ** 2, abs=1e-12)
        values.append(m["j_lambda_sigma"])
    assert values[0] < values[1] < values[2]
    survived = episode_metrics([np.ones(1000)], [False], lam=1.0, gamma=gamma)
    assert survived["j_lambda_sigma"] == pytest.approx(1.0, abs=1e-12) and survived["j_lambda_pooled"] == 1.0
    # a set of episodes: the mixture of the falls at 5 and 10 (half each)
    both = episode_metrics([np.ones(5), np.ones(10)], [True, True], lam=1.0, gamma=gamma)
    mean = 1 - (gamma**5 + gamma**10) / 2
    assert both["reward_mean_sigma"] == pytest.approx(mean, abs=1e-12)
    assert both["reward_var_sigma"] == pytest.approx(mean * (1 - mean), abs=1e-12)  # a 0/1 reward


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: estimate_y([]), "empty"),
        (lambda: estimate_y([1.0, float("nan")]), "NaN"),
        (lambda: estimate_y(["a"]), "numeric"),
        (lambda: j_lambda([1.0, 2.0], -1.0), "lam"),
        (lambda: j_lambda([], 1.0), "empty"),
        (lambda: augmented_reward(1.0, 0.0, -0.1), "lam"),
        (lambda: augmented_reward(1.0, 0.0, "x"), "lam"),
        (lambda: cvar([1.0, 2.0], 0.0), "alpha"),
        (lambda: cvar([1.0, 2.0], 1.5), "alpha"),
        (lambda: cvar([], 0.1), "empty"),
        (lambda: episode_metrics([], [], 1.0, 0.9), "empty"),
        (lambda: episode_metrics([[1.0]], [True, False], 1.0, 0.9), "one flag per episode"),
        (lambda: episode_metrics([[[1.0]]], [True], 1.0, 0.9), "1-D"),
        (lambda: episode_metrics([[]], [True], 1.0, 0.9), "no steps"),
        (lambda: episode_metrics([[1.0]], ["yes"], 1.0, 0.9), "booleans"),
        (lambda: episode_metrics([[1.0]], [2], 1.0, 0.9), "booleans"),
        (lambda: episode_metrics([[1.0]], [True], -2.0, 0.9), "lam"),
        (lambda: episode_metrics([[1.0]], [True], 1.0, 1.0), r"gamma must be in the open interval \(0, 1\)"),
        (lambda: episode_metrics([[1.0]], [True], 1.0, -0.1), "gamma"),
        (lambda: episode_metrics([[1.0]], [True], 1.0, "x"), "gamma"),
    ],
)
def test_bad_input_raises(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_discounted_y_is_E_sigma_R_under_the_absorbing_view():
    from tops.objective import estimate_y_discounted

    # one episode paying 1 for 3 steps, then terminating, gamma = 0.5:
    # E_sigma[R] = (1 - g)(1 + g + g^2) = 0.875 (the absorbing state pays 0 afterwards)
    assert estimate_y_discounted([1, 1, 1], [0, 1, 2], [0, 0, 1], 0.5) == pytest.approx(0.875)
    # the same episode cut by a time limit instead: every observed step pays 1, so E = 1
    assert estimate_y_discounted([1, 1, 1], [0, 1, 2], [0, 0, 0], 0.5) == pytest.approx(1.0)
    # two such terminated episodes in one batch: the same ratio
    assert estimate_y_discounted([1] * 6, [0, 1, 2] * 2, [0, 0, 1] * 2, 0.5) == pytest.approx(0.875)
    with pytest.raises(ValueError, match="one entry per transition"):
        estimate_y_discounted([1, 1], [0], [0, 0], 0.5)


def test_discounted_y_matches_the_evaluation_metric_on_the_same_episodes():
    # the training-side estimate and j_lambda_sigma's mean use one convention
    from tops.objective import estimate_y_discounted

    rng = np.random.default_rng(0)
    eps = [rng.normal(size=n) for n in (40, 200, 1000)]
    term = [True, True, False]
    g = 0.9
    m = episode_metrics(eps, term, 1.0, g)
    y = estimate_y_discounted(np.concatenate(eps), np.concatenate([np.arange(len(e)) for e in eps]),
                              np.concatenate([np.eye(len(e))[-1] * t for e, t in zip(eps, term)]), g)
    assert y == pytest.approx(m["reward_mean_sigma"], rel=1e-6)


def test_y_estimate_discounted_reaches_the_algorithm():
    import tops

    from tests.helpers import count_env

    # reward 1 per step, termination after 3 steps, gamma 0.5: y = 0.875 (living-step mean: 1)
    agent = tops.make("tops-npg", count_env(terminate_at=3, reward=1.0), gamma=0.5, n_envs=1, n_steps=6,
                      y_estimate="discounted")
    agent.learn(6)
    assert agent.algorithm.y == pytest.approx(0.875)
    agent = tops.make("tops-npg", count_env(terminate_at=3, reward=1.0), gamma=0.5, n_envs=1, n_steps=6)
    agent.learn(6)
    assert agent.algorithm.y == pytest.approx(1.0)
    with pytest.raises(ValueError, match="does not apply to npg"):
        tops.make("npg", count_env(terminate_at=3), y_estimate="discounted")


@pytest.mark.parametrize("check", ["objective", "exact", "config"])
@pytest.mark.parametrize("gamma", [0.0, 1.0, -0.1, float("nan")])
def test_every_validator_of_gamma_accepts_the_same_open_interval(check, gamma):
    # one interval, one message, wherever a discount factor is given
    import tops
    from tops import tabular
    from tops.objective import check_gamma

    P, R, mu0 = tabular.random_mdp(3, 2, rng=0)
    call = {"objective": lambda: check_gamma(gamma),
            "exact": lambda: tabular.occupancy(P, mu0, gamma, np.full((3, 2), 0.5)),
            "config": lambda: tops.make("tops-npg", "CartPole-v1", gamma=gamma)}[check]
    # (Config refuses a NaN as not a finite number first, as it does for every float setting)
    interval = r"gamma must be in the open interval \(0, 1\)"
    with pytest.raises(ValueError, match=interval if gamma == gamma or check != "config" else "gamma must be a finite"):
        call()
    assert check_gamma(0.5) == 0.5


def test_lambda_has_units_of_one_over_reward_as_the_choosing_guide_says():
    # docs/guide/choosing.md: rewards times c make the same policy optimal at lam / c, since
    # J_lam(cR) = c (E[R] - lam c Var(R)) = c J_{lam c}(R)
    import numpy as np

    from tops.objective import j_lambda

    r = np.random.default_rng(0).normal(0.3, 2.0, 1000)
    for c, lam in ((10.0, 0.5), (0.01, 3.0)):
        assert j_lambda(c * r, lam / c) == pytest.approx(c * j_lambda(r, lam))
        assert j_lambda(c * r, lam) != pytest.approx(c * j_lambda(r, lam))
