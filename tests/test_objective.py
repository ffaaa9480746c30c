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
    m = episode_metrics([[1.0, 2.0], [3.0]], [True, False], lam=0.5)
    assert set(m) == set(METRIC_NAMES) and tuple(m) == METRIC_NAMES
    expected = {
        "return_mean": 3.0,  # returns [3, 3]
        "return_var": 0.0,
        "return_std": 0.0,
        "reward_mean": 2.0,  # pooled [1, 2, 3]
        "reward_var": 2.0 / 3.0,
        "j_lambda": 2.0 - 0.5 * 2.0 / 3.0,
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
    m = episode_metrics(rewards, np.array([False, False, True]), lam=1.0)
    # returns [2, 4, -1]: mean 5/3, var ((1/3)^2 + (7/3)^2 + (8/3)^2) / 3 = 38/9
    # pooled [1, 1, 0, 2, 2, -1]: mean 5/6, E[r^2] 11/6, var 11/6 - 25/36 = 41/36
    expected = {
        "return_mean": 5.0 / 3.0,
        "return_var": 38.0 / 9.0,
        "return_std": math.sqrt(38.0) / 3.0,
        "reward_mean": 5.0 / 6.0,
        "reward_var": 41.0 / 36.0,
        "j_lambda": 5.0 / 6.0 - 41.0 / 36.0,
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
    m = episode_metrics([[0.1, 0.2], [0.3]], [False, False], lam=1.0)
    assert m["sharpe"] == 0.0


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
        (lambda: episode_metrics([], [], 1.0), "empty"),
        (lambda: episode_metrics([[1.0]], [True, False], 1.0), "one flag per episode"),
        (lambda: episode_metrics([[[1.0]]], [True], 1.0), "1-D"),
        (lambda: episode_metrics([[]], [True], 1.0), "no steps"),
        (lambda: episode_metrics([[1.0]], ["yes"], 1.0), "booleans"),
        (lambda: episode_metrics([[1.0]], [2], 1.0), "booleans"),
        (lambda: episode_metrics([[1.0]], [True], -2.0), "lam"),
    ],
)
def test_bad_input_raises(call, message):
    with pytest.raises(ValueError, match=message):
        call()
