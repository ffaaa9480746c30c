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


def _lambda_reference(rewards, boot, terminated, ends, gamma, lam):
    """The forward view: G_t = (1 - lam) sum_k lam^(k-1) G_t^(k) + the tail's weight on the longest
    n-step return, each n-step return ending at a cut, a termination or the batch's end."""
    n, e = rewards.shape
    out = np.zeros((n, e))
    for env in range(e):
        for t in range(n):
            steps = []  # the n-step returns G_t^(1), G_t^(2), ... within the segment
            acc, disc = 0.0, 1.0
            for k in range(t, n):
                acc += disc * (1 - gamma) * rewards[k, env]
                disc *= gamma
                last = bool(terminated[k, env]) or bool(ends[k, env]) or k == n - 1
                steps.append(acc + (0.0 if terminated[k, env] else disc * boot[k, env]))
                if last:
                    break
            w = [(1 - lam) * lam**i for i in range(len(steps) - 1)] + [lam ** (len(steps) - 1)]
            out[t, env] = float(np.dot(w, steps))
    return out


@pytest.mark.parametrize("lam", [0.0, 0.5, 0.95, 1.0])
def test_lambda_returns_match_the_forward_view(lam):
    from tops.sampling.batch import Batch

    n, e, rng = 12, 2, np.random.default_rng(3)
    rewards, boot = rng.standard_normal((n, e)), rng.standard_normal((n, e))
    terminated = np.zeros((n, e)); terminated[4, 0] = terminated[9, 1] = 1
    ends = terminated.copy(); ends[7, 0] = 1  # a cut (truncation or segment boundary) in env 0
    flat = lambda x: torch.from_numpy(x.reshape(-1).astype(np.float32))  # noqa: E731
    batch = Batch(obs=torch.zeros(n * e, 3), actions=torch.zeros(n * e, 1), rewards=flat(rewards),
                  next_obs=torch.zeros(n * e, 3), terminated=flat(terminated), ends=flat(ends), n_envs=e)
    critic = QCritic(3, SpaceSpec("box", 1, (1,), low=(-1.0,), high=(1.0,)), NET,
                     Config(critic_lr=1e-3, td_target="lambda", gae_lambda=lam), torch.Generator().manual_seed(0))
    got = critic.lambda_returns(batch, rewards.reshape(-1), boot.reshape(-1)).reshape(n, e)
    np.testing.assert_allclose(got, _lambda_reference(rewards, boot, terminated, ends, 0.99, lam), rtol=1e-10, atol=1e-12)
    if lam == 0.0:  # the one-step target of Eq. 13
        one_step = 0.01 * rewards + 0.99 * (1 - terminated) * boot
        np.testing.assert_allclose(got, one_step, atol=1e-12)


def test_lambda_target_is_refused_where_the_data_are_not_on_policy():
    with pytest.raises(ValueError, match="td_target='lambda' follows the batch's own actions"):
        tops.make("mvpi-npg", "InvertedPendulum-v5", critic="q", td_target="lambda")
    with pytest.raises(ValueError, match="td_target='lambda' applies to varac_critics='reward'"):
        tops.make("varac-npg", "InvertedPendulum-v5", varac_critics="return", td_target="lambda")
    agent = tops.make("mvpi-npg", "InvertedPendulum-v5", critic="q", td_target="lambda", mvpi_inner="fresh", n_steps=64)
    agent.learn(128)  # the on-policy form runs
    assert np.isfinite(agent.last_stats["critic_loss"])


def test_varac_with_v_critics_follows_the_gae_advantage_of_the_augmented_reward():
    # GAE is linear in the reward and the value, so VARAC's (1 + 2 lam y) A_r - lam A_r2 from its two
    # V critics is the GAE advantage of r~ under V~ = (1 + 2 lam y) V_r - lam V_r2, both before the fits
    from tops.models.critics import VCritic, _backward

    lam = 0.7
    agent = tops.make("varac-ppo", "Pendulum-v1", lam=lam, critic="v", n_steps=256, seed=1)
    critic = agent.critic
    assert isinstance(critic.first, VCritic) and isinstance(critic.second, VCritic)
    agent.learn(256)  # weights away from their start
    batch = agent.sampler.collect(agent.policy, 256, agent.gen)
    y = agent.algorithm.estimate_y(batch)
    obs, nxt = batch.obs.numpy(), batch.next_obs.numpy()

    def combined(o):
        return (1 + 2 * lam * y) * critic.first.v(o) - lam * critic.second.v(o)

    g, gl = agent.cfg.gamma, agent.cfg.gae_lambda
    r_aug = augmented_reward(batch.rewards.numpy().astype(np.float64), y, lam)
    delta = (1 - g) * r_aug + g * (1 - batch.terminated.numpy()) * combined(nxt) - combined(obs)
    expected = _backward(delta, g * gl * (1 - batch.ends.numpy()), batch.n_steps, batch.n_envs)
    critic.update(batch, batch.rewards, agent.policy, agent.gen)
    signal = critic.signal(batch, y, lam, agent.policy, agent.gen).numpy()
    np.testing.assert_allclose(signal, expected, rtol=1e-4, atol=1e-6)


def test_varac_takes_q_critics_by_default_and_its_return_form_refuses_v():
    from tops.models.critics import QCritic

    agent = tops.make("varac-ppo", "Pendulum-v1", n_steps=64)
    assert agent.cfg.critic == "q" and isinstance(agent.critic.first, QCritic)  # Algorithm 4, Box actions too
    with pytest.raises(ValueError, match="varac_critics='return' .* needs Q critics"):
        tops.make("varac-npg", "Pendulum-v1", varac_critics="return", critic="v")
