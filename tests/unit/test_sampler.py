"""The sampler: Gymnasium 1.x autoreset, truncation vs termination, segments, noise, normalisation."""

import numpy as np
import pytest
import torch

import tops
from tops.sampling.batch import Batch
from tops.models.critics import QCritic, VCritic
from tops.config import Config

from tests.helpers import count_env


def collect(agent, n_steps):
    return agent.sampler.collect(agent.policy, n_steps, agent.gen)


def raw_t(agent, x):
    """Undo nothing: these tests switch normalisation off, so obs are the raw counters."""
    return x[:, 0].numpy()


def test_terminations_and_truncations_are_marked_and_successors_are_final_obs():
    # terminates at t=5; a TimeLimit of 3 truncates first -> every episode is truncated at t=3
    agent = tops.make("tops-npg", count_env(terminate_at=5, max_steps=3), normalize_obs=False, n_envs=2, n_steps=9)
    b = collect(agent, 9)
    t, t_next = raw_t(agent, b.obs), raw_t(agent, b.next_obs)
    # every stored transition is a real one: t -> t + 1 with reward t + 1, never a reset step
    np.testing.assert_array_equal(t_next, t + 1)
    np.testing.assert_array_equal(b.rewards.numpy(), t + 1)
    assert b.terminated.sum() == 0  # truncation is not termination
    np.testing.assert_array_equal(b.ends.numpy(), (t_next == 3).astype(np.float32))

    agent = tops.make("tops-npg", count_env(terminate_at=2, max_steps=10), normalize_obs=False, n_envs=2, n_steps=6)
    b = collect(agent, 6)
    t, t_next = raw_t(agent, b.obs), raw_t(agent, b.next_obs)
    np.testing.assert_array_equal(t_next, t + 1)
    np.testing.assert_array_equal(b.terminated.numpy(), (t_next == 2).astype(np.float32))
    np.testing.assert_array_equal(b.ends.numpy(), b.terminated.numpy())
    # after an episode ends the env restarts: the next transition starts at t = 0
    seq = t.reshape(6, 2)[:, 0]
    np.testing.assert_array_equal(seq, [0, 1, 0, 1, 0, 1])


def _td_fixed_point(terminated: float, gamma=0.9, hold="minibatch"):
    cfg = Config(gamma=gamma, critic_lr=0.02, critic_epochs=1000, critic_minibatch=8, td_target="expected", td_hold=hold)
    agent = tops.make("tops-npg", count_env(reward=1.0), normalize_obs=False, gamma=gamma)
    obs = torch.zeros(8, 1)
    # both actions observed, so the bootstrap E_pi Q(s', .) is pinned down too
    b = Batch(obs=obs, actions=torch.arange(8) % 2, rewards=torch.ones(8), next_obs=obs,
              terminated=torch.full((8,), terminated), ends=torch.ones(8), n_envs=1)
    critic = QCritic(1, agent.act_spec, dict(kind="overparam", width=64, hidden=(64,), radius=None, output_gain=1.0),
                     cfg, torch.Generator().manual_seed(0))
    critic.update(b, b.rewards, agent.policy, agent.gen)
    return float(critic.q(obs[:1].numpy(), np.zeros(1, np.int64))[0])


@pytest.mark.parametrize("hold", ["minibatch", "epoch"])  # one minibatch an epoch: the target moves every step
def test_q_critic_bootstraps_through_truncation_not_termination(hold):
    # s -> s with reward 1: normalised Q = (1-g) r + g Q -> 1 when bootstrapped; 1-g = 0.1 when terminal
    assert _td_fixed_point(terminated=0.0, hold=hold) == pytest.approx(1.0, abs=0.05)
    assert _td_fixed_point(terminated=1.0, hold=hold) == pytest.approx(0.1, abs=0.01)



def test_gae_restarts_at_cuts_and_bootstraps_only_through_truncation():
    cfg = Config(gamma=0.5, gae_lambda=1.0, critic_lr=1e-3)
    agent = tops.make("tops-npg", count_env(reward=1.0), normalize_obs=False, critic="v")
    critic = VCritic(1, agent.act_spec, dict(kind="overparam", width=8, hidden=(8,), radius=None, output_gain=1.0),
                     cfg, torch.Generator().manual_seed(0))
    with torch.no_grad():
        critic.net.theta.zero_()  # V == 0 everywhere: the advantage is the (1-g)-scaled return
    obs = torch.zeros(4, 1)
    b = Batch(obs=obs, actions=torch.zeros(4, dtype=torch.long), rewards=torch.ones(4), next_obs=obs,
              terminated=torch.tensor([0.0, 1.0, 0.0, 0.0]), ends=torch.tensor([0.0, 1.0, 0.0, 1.0]), n_envs=1)
    adv = critic.gae(b, b.rewards)
    # episode 1: steps 0,1 (terminated); episode 2: steps 2,3 (cut). (1-g) = 0.5 per reward.
    np.testing.assert_allclose(adv, [0.5 + 0.5 * 0.5, 0.5, 0.5 + 0.5 * 0.5, 0.5], atol=1e-6)


def test_segment_length_cuts_streams_and_restarts():
    agent = tops.make("tops-npg", count_env(), normalize_obs=False, n_envs=2, n_steps=8, segment_length=3)
    b = collect(agent, 8)
    t = raw_t(agent, b.obs).reshape(8, 2)
    np.testing.assert_array_equal(t[:, 0], [0, 1, 2, 0, 1, 2, 0, 1])
    ends = b.ends.numpy().reshape(8, 2)[:, 0]
    np.testing.assert_array_equal(ends, [0, 0, 1, 0, 0, 1, 0, 0])
    assert b.terminated.sum() == 0
    # the successor of a cut transition is the true next state, not the restart
    np.testing.assert_array_equal(raw_t(agent, b.next_obs).reshape(8, 2)[:, 0], [1, 2, 3, 1, 2, 3, 1, 2])


def test_geometric_cuts_have_the_given_mean_length_and_keep_true_successors():
    agent = tops.make("tops-npg", count_env(), normalize_obs=False, n_envs=4, n_steps=3000, segment_length=5,
                      segment_cut="geometric")
    b = collect(agent, 3000)
    t, t_next = raw_t(agent, b.obs), raw_t(agent, b.next_obs)
    np.testing.assert_array_equal(t_next, t + 1)  # a cut bootstraps from the true next state
    lengths = t_next[b.ends.numpy() == 1]  # a segment's length is the counter where it is cut
    assert lengths.mean() == pytest.approx(5.0, rel=0.06)
    assert lengths.min() == 1 and lengths.max() > 15  # geometric, not fixed
    # the counter restarts after every cut
    starts = b.starts.numpy().reshape(3000, 4)
    np.testing.assert_array_equal(t.reshape(3000, 4)[1:][starts[1:]], 0)


def test_geometric_cuts_sample_the_discounted_occupancy_of_their_rate():
    """With restarts at rate 1/L, transitions are draws from sigma_pi of discount 1 - 1/L (paper §2);
    fixed cuts after L steps draw uniformly from the first L steps instead."""
    from tops import tabular as T

    # a chain walked to the right, so how far a segment gets shows in the state frequencies
    P = np.zeros((5, 2, 5))
    for k in range(5):
        P[k, 0, min(k + 1, 4)] = 0.8
        P[k, 0, k] += 0.2
        P[k, 1, min(k + 1, 4)] = 1.0
    R, mu0 = np.zeros((5, 2)), np.eye(5)[0]
    env = T.make_env_fn(P, R, mu0, 0.99, restart=False, max_episode_steps=10**9)  # never ends by itself
    L = 4
    freq = {}
    for cut in ("geometric", "fixed"):
        agent = tops.make("tops-npg", env, gamma=0.99, n_envs=8, n_steps=6000, segment_length=L, segment_cut=cut)
        pi = agent.action_probabilities(np.arange(5))
        b = collect(agent, 6000)
        freq[cut] = np.bincount(b.obs.argmax(1).numpy(), minlength=5) / len(b.obs)
    sigma = T.occupancy(P, mu0, 1 - 1 / L, pi).sum(1)
    np.testing.assert_allclose(freq["geometric"], sigma, atol=0.01)
    # uniform over the first L steps: (1/L) sum_t mu0 P_pi^t
    p_pi = np.einsum("sa,sat->st", pi, P)
    uniform = np.mean([mu0 @ np.linalg.matrix_power(p_pi, k) for k in range(L)], axis=0)
    np.testing.assert_allclose(freq["fixed"], uniform, atol=0.01)
    assert np.abs(sigma - uniform).max() > 0.03  # the two cuts do sample different distributions


def test_geometric_cut_needs_a_segment_length():
    with pytest.raises(ValueError, match="segment_cut='geometric' needs segment_length"):
        tops.make("tops-npg", count_env(), segment_cut="geometric")


def test_action_noise_perturbs_env_actions_only():
    from tops.envs.factory import ActionNoise
    from tests.helpers import CountEnv

    env = ActionNoise(CountEnv(continuous=True), 0.1)
    env.reset(seed=0)
    a = np.zeros(1, np.float32)
    noisy = np.array([env.action(a) for _ in range(2000)])
    assert abs(noisy.std() - 0.1) < 0.01 and abs(noisy.mean()) < 0.01
    agent = tops.make("tops-ppo", count_env(continuous=True, max_steps=5), action_noise=0.1)
    b = collect(agent, 4)
    assert b.actions.shape == (4, 1)


def test_observation_normalisation_is_saved_and_frozen_in_evaluation(tmp_path):
    agent = tops.make("tops-npg", count_env(max_steps=20), n_envs=2, n_steps=50)
    collect(agent, 50)
    mean = agent.normalizer.mean.copy()
    assert mean[0] > 1.0  # counters up to 19 were seen
    agent.evaluate(episodes=3)
    np.testing.assert_array_equal(agent.normalizer.mean, mean)  # evaluation does not update
    agent.save(tmp_path / "m.pt")
    again = tops.load(tmp_path / "m.pt", env=count_env(max_steps=20))
    np.testing.assert_array_equal(again.normalizer.mean, mean)


def test_rewards_are_stored_raw():
    agent = tops.make("tops-npg", count_env(reward=123.5, max_steps=4), n_steps=4, n_envs=1)
    b = collect(agent, 4)
    assert torch.all(b.rewards == 123.5)


def test_non_finite_reward_names_the_step():
    agent = tops.make("tops-npg", count_env(reward=float("nan")), n_envs=1, n_steps=4)
    with pytest.raises(ValueError, match="non-finite reward.*step 1"):
        collect(agent, 4)


def test_training_episodes_are_tracked_across_batches():
    # reward t + 1 per step, truncation at 3: every episode returns 1 + 2 + 3 = 6
    agent = tops.make("tops-npg", count_env(max_steps=3), normalize_obs=False, n_envs=2, n_steps=4)
    collect(agent, 4)  # 2 episodes per env end at t = 3; one step of the next carries over
    first = agent.sampler.pop_finished()
    assert first == [(6.0, 3, False)] * 2
    collect(agent, 4)  # the carried-over episodes end at the 2nd step of this batch
    assert agent.sampler.pop_finished() == [(6.0, 3, False)] * 2
    agent.learn(8)
    assert agent.last_stats["episode_return_mean"] == 6.0 and agent.last_stats["episodes"] >= 2


def test_batch_carries_each_transitions_clock_and_discounted_past_across_batches():
    # CountEnv pays t + 1 at step t and terminates after 3 steps; 2-step batches split episodes
    g = 0.5
    agent = tops.make("tops-npg", count_env(terminate_at=3), normalize_obs=False, n_envs=1, n_steps=2, gamma=g)
    clocks, pasts = [], []
    for _ in range(3):
        b = collect(agent, 2)
        clocks += b.clock.tolist()
        pasts += b.past_return.tolist()
    assert clocks == [0, 1, 2, 0, 1, 2]
    np.testing.assert_allclose(pasts, [0.0, 1.0, 1.0 + g * 2, 0.0, 1.0, 1.0 + g * 2])


@pytest.mark.parametrize("env_id", ["CartPole-v1", "Pendulum-v1", "Hopper-v5"])
def test_the_lean_env_steps_exactly_as_gymnasium_make_builds_it(env_id):
    # tops builds ids without gym.make's passive checker and order enforcing: pass-through wrappers
    import gymnasium as gym

    from tops.envs.factory import env_factory

    lean, full = env_factory(env_id, {})(), gym.make(env_id)
    assert "PassiveEnvChecker" not in str(lean) and "OrderEnforcing" not in str(lean)
    assert lean.spec.max_episode_steps == full.spec.max_episode_steps
    full.action_space.seed(0)
    actions = [full.action_space.sample() for _ in range(300)]
    for e in (lean, full):
        e.reset(seed=3)
    for a in actions:
        got, want = lean.step(a), full.step(a)
        assert np.array_equal(got[0], want[0]) and got[1:4] == want[1:4]
        if want[2] or want[3]:
            assert np.array_equal(lean.reset()[0], full.reset()[0])


def test_an_env_state_saved_with_gym_makes_pass_through_wrappers_restores_into_the_lean_env():
    # checkpoints written before tops dropped those wrappers resume exactly
    import gymnasium as gym

    from tops.envs.factory import env_factory
    from tops.envs.state import capture, restore

    old, lean = gym.make("Pendulum-v1"), env_factory("Pendulum-v1", {})()
    old.reset(seed=5)
    for _ in range(7):
        old.step(np.array([0.3], np.float32))
    state, missing = capture(old)
    assert not missing and {"OrderEnforcing", "PassiveEnvChecker"} <= {s["type"] for s in state}
    lean.reset(seed=0)
    restore(lean, state)
    a = np.array([-0.5], np.float32)
    got, want = lean.step(a), old.step(a)
    assert np.array_equal(got[0], want[0]) and got[1] == want[1]
    assert lean.get_wrapper_attr("_elapsed_steps") == old.get_wrapper_attr("_elapsed_steps") == 8
    with pytest.raises(ValueError, match="wrapper chain"):
        restore(env_factory("Pendulum-v1", {}, action_noise=0.1)(), state)


def test_the_running_statistics_are_the_exact_parallel_welford_merge_one_row_or_many():
    # the reference: Chan et al.'s merge of a batch's mean and variance, written out here
    from tops.sampling.normalize import welford

    def merge(mean, var, count, x):
        n = x.shape[-2]
        total = count + n
        b_mean = x.mean(-2)
        delta = b_mean - mean
        m2 = var * count + ((x - b_mean[:, None, :]) ** 2).mean(-2) * n + delta * delta * (count * n / total)
        return mean + delta * (n / total), m2 / total, total

    rng = np.random.default_rng(0)
    for rows in (1, 3):
        ours = ref = (rng.standard_normal((4, 5)), rng.random((4, 5)), np.full((4, 1), 1e-4))
        data = []
        for _ in range(400):
            x = rng.standard_normal((4, rows, 5)) * 10 + 3
            data.append(x)
            ours, ref = welford(*ours, x), merge(*ref, x)
        for a, b in zip(ours, ref):
            assert np.array_equal(a, b)  # bit for bit
        seen = np.concatenate(data, 1)  # and they are the statistics of everything seen
        assert np.allclose(ours[0], seen.mean(1), atol=1e-9) and np.allclose(ours[1], seen.var(1), rtol=1e-6)
