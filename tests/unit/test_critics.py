"""The critics: what a Box action looks like to Q~, and that Q~ stays on the scale of r~."""

import numpy as np
import pytest
import torch

import tops
from tops.config import Config
from tops.models.critics import QCritic
from tops.objective import augmented_reward
from tops.envs.spaces import SpaceSpec

NET = dict(kind="overparam", width=64, hidden=(16,), radius=None, output_gain=1.0)


def test_q_critic_sees_the_executed_action_mapped_into_the_box():
    spec = SpaceSpec("box", 2, (2,), low=(-3.0, 0.0), high=(3.0, 1.0))
    critic = QCritic(4, spec, NET, Config(critic_lr=1e-3), torch.Generator().manual_seed(0))
    with torch.no_grad():
        critic.net.theta.add_(torch.randn(critic.net.theta.shape, generator=torch.Generator().manual_seed(1)))
    raw = np.array([[10.0, -5.0], [-7.0, 0.5], [1.5, 2.0]], np.float32)
    executed = np.clip(raw, [-3.0, 0.0], [3.0, 1.0])
    np.testing.assert_allclose(critic.encode_actions(raw), [[1.0, -1.0], [-1.0, 0.0], [0.5, 1.0]], atol=1e-6)
    obs = np.random.default_rng(0).standard_normal((3, 4)).astype(np.float32)
    # a raw Gaussian draw beyond the bounds is worth what the env executes: the action at the bound
    np.testing.assert_allclose(critic.q(obs, raw), critic.q(obs, executed), atol=1e-6)


def test_q_critic_stays_within_the_range_of_the_augmented_reward_on_a_box_task():
    # InvertedPendulum pays 1 per living step, so r~ = 2y - ... = r - lam r^2 + 2 lam r y lies in
    # a known range; a (1-gamma)-normalised Q~ (absorbing 0 after termination) can never leave
    # [min(r~, 0), max(r~, 0)]. A wide initial policy draws most raw actions outside the box.
    agent = tops.make("mvpi-npg", "InvertedPendulum-v5", lam=1.0, critic="q", log_std_init=1.5, n_steps=1024, seed=0)
    lows, highs = [], []
    for _ in range(12):
        agent.learn(1024)
        batch = agent.sampler.collect(agent.policy, 256, agent.gen)
        r_aug = augmented_reward(batch.rewards.numpy(), agent.algorithm.y, 1.0)
        q = agent.critic.q(batch.obs.numpy(), batch.actions.numpy())
        lows.append(q.min() - min(r_aug.min(), 0.0))
        highs.append(q.max() - max(r_aug.max(), 0.0))
    span = 2.0  # r~ = 2y with y = 1 here; TD's transients stay well inside half of it
    assert max(highs) <= 0.5 * span and min(lows) >= -0.5 * span, (lows, highs)


def test_projection_binds_and_holds_when_the_radius_is_small():
    # at the defaults (radius 100, ||theta_init|| ~ 16 at m = 256) the ball never binds; at 0.05
    # every step of the actor and the critic must end on or inside it
    from tops.models.nets import TwoLayerReLU

    agent = tops.make("tops-ppo", "InvertedPendulum-v5", radius=0.05, n_steps=512, seed=0).learn(2048)
    nets = [m for m in [*agent.policy.modules(), *agent.critic.modules()] if isinstance(m, TwoLayerReLU)]
    assert len(nets) == 2
    for net in nets:
        assert net.distance_from_init() == pytest.approx(0.05, rel=1e-3)
