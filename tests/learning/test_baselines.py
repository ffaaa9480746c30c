"""Baselines: every registered algorithm, exact checks of MVPI, VARAC and MVP, step counting."""

import gymnasium as gym
import numpy as np
import pytest
import torch

import tops
from tops import tabular
from tops.algorithms import REGISTRY
from tops.algorithms.mvp import MVP

from tests.helpers import count_env

GAMMA = 0.9
P, R, MU0 = tabular.random_mdp(4, 3, rng=11)
# whole episodes of 40 steps, no random restarts: an episode's discounted return is G (to 0.9^40)
EPISODIC = tabular.make_env_fn(P, R, MU0, GAMMA, max_episode_steps=40, restart=False)


class StepCounter(gym.Wrapper):
    steps = 0

    def step(self, action):
        StepCounter.steps += 1
        return self.env.step(action)


def counted(factory):
    return lambda: StepCounter(factory())


@pytest.mark.parametrize("algo", list(REGISTRY))
def test_every_algorithm_trains_on_discrete_and_mujoco_and_reloads(tmp_path, algo):
    for env, kw in ((EPISODIC, dict(gamma=GAMMA)), ("InvertedPendulum-v5", {})):
        agent = tops.make(algo, env, n_envs=2, n_steps=100, **kw).learn(300)
        assert agent.num_timesteps == 400
        again = tops.load(agent.save(tmp_path / f"{algo}.pt"), env=env)
        obs = np.arange(4) if env is EPISODIC else np.random.default_rng(0).normal(size=(6, 4)).astype(np.float32)
        np.testing.assert_array_equal(agent.act(obs, deterministic=True), again.act(obs, deterministic=True))


@pytest.mark.parametrize("algo", list(REGISTRY))
def test_step_counter_equals_environment_steps(algo):
    StepCounter.steps = 0
    agent = tops.make(algo, counted(EPISODIC), gamma=GAMMA, n_envs=3, n_steps=50, mvpi_inner_iters=5) \
        if algo.startswith("mvpi") else tops.make(algo, counted(EPISODIC), gamma=GAMMA, n_envs=3, n_steps=50)
    agent.learn(600)
    assert agent.num_timesteps == StepCounter.steps == 600


def test_mvpi_inner_loop_maximises_the_augmented_objective_for_fixed_y():
    P6, R6, mu6 = tabular.random_mdp(6, 3, rng=5)
    env = tabular.make_env_fn(P6, R6, mu6, GAMMA)
    lam = 1.0
    uniform = np.full((6, 3), 1 / 3)
    gaps = {}
    for region in (1e6, None):  # given room, the rounds on one batch solve the augmented MDP of its y
        extra = {} if region is None else {"mvpi_max_kl": region}
        agent = tops.make("mvpi-npg", env, gamma=GAMMA, lam=lam, n_envs=8, n_steps=512,
                          critic_minibatch=512, mvpi_inner_iters=30, **extra)
        batch = agent.sampler.collect(agent.policy, 512, agent.gen)
        stats = agent.algorithm.update(batch)
        y = agent.algorithm.y
        assert y == pytest.approx(float(batch.rewards.double().mean()))
        best, _ = tabular.augmented_optimum(P6, R6, mu6, GAMMA, lam, y)
        start = tabular.j_y(P6, R6, mu6, GAMMA, uniform, lam, y)
        pi = agent.action_probabilities(np.arange(6))
        gaps[region] = (best - tabular.j_y(P6, R6, mu6, GAMMA, pi, lam, y)) / (best - start)
    assert gaps[1e6] <= 0.05, gaps
    # the default region (mvpi_max_kl = 0.3 from the uniform sampling policy): a partial solve
    assert stats.inner_iterations > 1 and stats.kl_to_sampling <= 0.3 + 1e-6, stats
    assert 0.05 < gaps[None] < 0.9, gaps


def _fit_critic_only(agent, batches=25):
    for _ in range(batches):  # critic only: the policy stays uniform
        b = agent.sampler.collect(agent.policy, 256, agent.gen)
        agent.critic.update(b, b.rewards, agent.policy, agent.gen)


def test_varac_return_form_critics_match_the_exact_mean_and_variance_of_the_return():
    # Var[G | s, a] by the variance Bellman equation from the first critic's TD errors; seeds 0-5
    # end within 0.3-1.8% of the exact mean and 2.2-6.3% of the exact variance here
    agent = tops.make("varac-npg", EPISODIC, gamma=GAMMA, n_envs=8, n_steps=256, critic_epochs=5,
                      varac_critics="return", critic_lr=3e-4)
    _fit_critic_only(agent, batches=50)
    q1, m = tabular.second_moment_q(P, R, GAMMA, np.full((4, 3), 1 / 3))
    obs = np.eye(4, dtype=np.float32).repeat(3, 0)
    q_hat, s_hat = agent.critic.q_var(obs, np.tile(np.arange(3), 4))
    assert np.abs(q_hat.reshape(4, 3) - q1).max() / np.abs(q1).max() <= 0.05
    assert np.abs(s_hat.reshape(4, 3) - (m - q1**2)).max() / np.abs(m - q1**2).max() <= 0.1


def test_varac_reward_critics_are_the_values_of_r_and_r_squared():
    # Algorithm 4 as the TOPS paper writes it: critics of r and of r^2, both (1-gamma)-normalised;
    # seeds 0-3 end 2-5% from the exact values with either td_hold (the last batch's sampling noise)
    agent = tops.make("varac-npg", EPISODIC, gamma=GAMMA, n_envs=8, n_steps=256, critic_epochs=5)
    _fit_critic_only(agent)
    uniform = np.full((4, 3), 1 / 3)
    obs = np.eye(4, dtype=np.float32)
    for net, reward in ((agent.critic.first, R), (agent.critic.second, R**2)):
        exact = tabular.q_values(P, reward, GAMMA, uniform)
        assert np.abs(net.q_all(obs) - exact).max() / np.abs(exact).max() <= 0.075


def test_varac_reward_signal_is_the_advantage_of_the_augmented_reward():
    # r~ = (1 + 2 lam y) r - lam r^2 (Eq. 9): (1 + 2 lam y) Q - lam W is the critic of r~
    lam = 1.5
    agent = tops.make("varac-npg", EPISODIC, gamma=GAMMA, lam=lam, n_envs=8, n_steps=256, critic_epochs=5)
    _fit_critic_only(agent)
    b = agent.sampler.collect(agent.policy, 256, agent.gen)
    y = float(b.rewards.double().mean())
    uniform = np.full((4, 3), 1 / 3)
    q_aug = tabular.augmented_q(P, R, MU0, GAMMA, uniform, lam, y)
    exact = (q_aug - q_aug.mean(1, keepdims=True))[np.argmax(b.obs.numpy(), 1)]
    got = agent.critic.signal(b, y, lam, agent.policy, agent.gen).numpy()
    assert np.abs(got - exact).max() <= 0.05 * np.abs(q_aug).max()
    assert np.corrcoef(got.ravel(), exact.ravel())[0, 1] >= 0.9


@pytest.mark.parametrize("lam", [0.5, 2.0])
def test_mvp_y_update_is_the_closed_form(lam):
    # deterministic episodes of 3 steps with rewards 1, 2, 3: G = 1 + 2g + 3g^2
    agent = tops.make("mvp", count_env(terminate_at=3), gamma=GAMMA, lam=lam, n_envs=2, n_steps=6)
    agent.learn(12)
    g = 1 + 2 * GAMMA + 3 * GAMMA**2
    assert agent.algorithm.y == pytest.approx(g + 1 / (2 * lam))
    assert MVP.y_update(torch.tensor([1.0, 3.0]), lam) == pytest.approx(2.0 + 1 / (2 * lam))


def test_mvp_keeps_episodes_across_batches():
    # 3-step episodes, 2-step batches: every episode spans two batches and must still be used
    agent = tops.make("mvp", count_env(terminate_at=3), gamma=GAMMA, lam=1.0, n_envs=1, n_steps=2)
    seen = []
    agent.learn(12, callback=lambda a: seen.append(a.last_stats.get("episodes", 0.0)))
    assert sum(seen) == 4  # 12 steps = 4 whole episodes


@pytest.mark.parametrize("algo, kw", [("varac-npg", {"varac_critics": "return"}),
                                      ("varac-ppo", {"varac_critics": "return"}), ("mvp", {})])
def test_trajectory_methods_refuse_short_segments(algo, kw):
    with pytest.raises(ValueError, match="whole trajectories.*segment_length=10"):
        tops.make(algo, EPISODIC, gamma=GAMMA, segment_length=10, **kw)
    tops.make(algo, EPISODIC, gamma=GAMMA, segment_length=40, **kw)  # a whole episode is fine


def test_varac_as_algorithm_4_learns_from_segments():
    # critics of r and r^2 on transitions, y the batch mean: nothing needs a whole trajectory
    tops.make("varac-npg", EPISODIC, gamma=GAMMA, segment_length=10).learn(512)


@pytest.mark.parametrize(
    "algo, setting",
    [("mvp", {"critic": "v"}), ("mvp", {"npg_step": 1.0}), ("tops-npg", {"mvpi_tol": 0.1}),
     ("tops-npg", {"clip_range": 0.1}), ("tops-ppo", {"cg_iters": 5}), ("varac-npg", {"mvpi_inner": "fresh"}),
     ("mvpi-npg", {"varac_critics": "return"})],
)
def test_settings_that_do_not_apply_are_refused(algo, setting):
    with pytest.raises(ValueError, match="does not apply to"):
        tops.make(algo, EPISODIC, gamma=GAMMA, **setting)


def test_every_algorithm_has_a_docstring_with_its_objective():
    for spec in REGISTRY.values():
        assert spec.cls.__doc__ and ("Var(G)" in spec.cls.__doc__ or "J_lambda" in spec.cls.__doc__)
        assert spec.paper and spec.summary


def _improves(algo, lam, instance):
    P6, R6, mu6 = tabular.random_mdp(6, 3, rng=instance)
    env = tabular.make_env_fn(P6, R6, mu6, GAMMA, max_episode_steps=50, restart=False)
    kw = {"varac_critics": "return"} if algo.startswith("varac") else {}
    agent = tops.make(algo, env, gamma=GAMMA, lam=lam, seed=instance, **kw).learn(100_000)
    def objective(pi):
        eg, vg = tabular.return_moments(P6, R6, mu6, GAMMA, pi)
        return eg - lam * vg
    return objective(agent.action_probabilities(np.arange(6))) > objective(np.full((6, 3), 1 / 3))


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["varac-npg", "varac-ppo", "mvp"])
@pytest.mark.parametrize("lam", [0.0, 1.0])
def test_return_mean_variance_methods_improve_their_objective(algo, lam):
    wins = [_improves(algo, lam, 4000 + i) for i in range(10)]
    assert np.mean(wins) >= 0.9, wins


@pytest.mark.slow
@pytest.mark.parametrize("lam", [0.0, 1.0])
def test_mvpi_npg_reaches_global_optimum_on_random_mdps(lam):
    from tops.verify import optimality as verify

    gaps = np.array([verify.run_instance("mvpi-npg", lam, 5000 + i, seed=i).final_gap for i in range(10)])
    assert np.mean(gaps <= 0.05) >= 0.9, gaps


@pytest.mark.parametrize("algo", ["mvpi-npg", "mvpi-ppo"])
def test_mvpi_inner_loop_stays_in_the_trust_region_of_the_sampling_policy(algo):
    # Box actions: every inner round on the batch is anchored to the policy that collected it.
    # PPO's first round usually ends at its region's edge (its target_kl stop, measured from the
    # sampling policy), so it is given a wider one to take several rounds.
    wider = {} if algo == "mvpi-npg" else {"target_kl": 0.2}
    agent = tops.make(algo, "InvertedPendulum-v5", lam=1.0, critic="q", n_steps=1024, seed=0, **wider)
    limit = agent.cfg.npg_max_kl if algo == "mvpi-npg" else 1.5 * agent.cfg.target_kl
    kls, rounds = [], []

    def record(a):
        kls.append(a.last_stats["kl_to_sampling"])
        rounds.append(a.last_stats["inner_iterations"])

    agent.learn(8 * 1024, callback=record)
    # the first round is TOPS's own step and is kept; every later round ends inside the region
    assert max(k for k, r in zip(kls, rounds) if r > 1) <= limit * (1 + 1e-6), (kls, rounds)
    assert max(rounds) > 1, rounds  # the loop did take several rounds on one batch


@pytest.mark.parametrize("algo", ["mvpi-npg", "mvpi-ppo"])
@pytest.mark.parametrize("max_kl", [None, 0.05])
def test_mvpi_inner_loop_on_discrete_actions_stays_in_its_trust_region(algo, max_kl):
    # the energy policies need no ratios, but their rounds beyond the first are held near the
    # sampling policy all the same (without it MVPI stalled on random MDPs: docs/guide/algorithms.md)
    from tops.config import MVPI_DISCRETE_MAX_KL
    from tops.tabular.mdps import make_env_fn, random_mdp

    extra = {} if max_kl is None else {"mvpi_max_kl": max_kl}
    agent = tops.make(algo, make_env_fn(*random_mdp(6, 3, rng=2, reward="normal"), 0.9), lam=1.0, gamma=0.9,
                      seed=0, n_envs=4, n_steps=128, **extra)
    limit = MVPI_DISCRETE_MAX_KL if max_kl is None else max_kl
    assert agent.cfg.mvpi_max_kl == limit
    stats = []
    agent.learn(6 * 512, callback=lambda a: stats.append(dict(a.last_stats)))
    several = [s["kl_to_sampling"] for s in stats if s["inner_iterations"] > 1]
    assert several and max(several) <= limit * (1 + 1e-6), stats
    if max_kl is None:
        assert max(s["inner_iterations"] for s in stats) > 2  # the loop did go on inside the region


def test_mvpi_fresh_mode_on_discrete_actions_sets_a_new_y_once_the_policy_has_moved():
    from tops.tabular.mdps import make_env_fn, random_mdp

    agent = tops.make("mvpi-npg", make_env_fn(*random_mdp(6, 3, rng=2, reward="normal"), 0.9), lam=1.0, gamma=0.9,
                      seed=0, n_envs=4, n_steps=64, mvpi_inner="fresh", mvpi_max_kl=0.05)
    seen = []
    agent.learn(40 * 256, callback=lambda a: seen.append((a.algorithm.y, a.last_stats["kl_since_y"],
                                                         a.last_stats["inner_rounds_left"])))
    for (y, moved, left), (y_next, _, _) in zip(seen, seen[1:]):
        if moved > 0.05 or left == 0:
            assert left == 0  # the period ends: the next batch sets a new y
        else:
            assert y_next == y  # inside the region and rounds left: y is held
    assert any(m > 0.05 for _, m, left in seen if left < 9)  # the region, not the cap, ended some periods


def test_mvpi_fresh_mode_holds_y_for_inner_iters_batches():
    agent = tops.make("mvpi-ppo", "InvertedPendulum-v5", critic="v", mvpi_inner_iters=3, n_steps=256, seed=0)
    assert agent.cfg.mvpi_inner == "fresh"
    ys = []
    agent.learn(7 * 256, callback=lambda a: ys.append(a.algorithm.y))
    assert ys[0] == ys[1] == ys[2] != ys[3] == ys[4] == ys[5] != ys[6]


@pytest.mark.parametrize("settings, match", [
    ({"critic": "v", "mvpi_inner": "batch"}, "critic='q'"),
    ({"critic": "v", "mvpi_tol": 1e-3}, "mvpi_tol applies to mvpi_inner='batch'"),
    ({"critic": "q", "target_kl": None}, "set target_kl"),
])
def test_mvpi_refuses_inner_loops_it_cannot_make_correct(settings, match):
    with pytest.raises(ValueError, match=match):
        tops.make("mvpi-ppo", "InvertedPendulum-v5", **settings)


# Sampled MVPI against the exact MVPI iteration (tabular.exact_mvpi: exact y, exact solve of the
# augmented MDP, from the uniform policy). random_mdp(6, 3, rng=2, reward="normal") at lam = 1 is
# where unbounded inner rounds stalled: the policy turned deterministic in 3 batches, on the
# values of actions the batch barely held, before y had settled, and stayed at gap 0.1665 for
# 200k steps while the exact iteration reaches 0 (docs/guide/algorithms.md, MVPI). In a trust region
# around the sampling policy it reaches 0 by 12k steps.
def test_mvpi_does_not_stall_where_the_exact_mvpi_iteration_reaches_the_optimum():
    from tops.verify import optimality as verify

    res = verify.run_instance("mvpi-npg", 1.0, 2, steps=12_288, reward="normal")
    assert res.exact_mvpi_gap < 1e-9 and res.final_gap <= 0.05, res.gaps


# The exact iteration settles in 2-5 rounds on these instances, so a sampled MVPI whose inner loops
# do their job is near its end after a few batches (instance 32 at lam = 3: the exact iteration
# stops at a local optimum, gap 0.10). Measured gaps minus the exact iteration's (2026-12-18):
# 0.020, 0.023, 0.019, 0.0.
@pytest.mark.slow  # about 80 s on one core: beyond the default suite's budget
@pytest.mark.parametrize("algo, lam, instance, steps, reward", [
    ("mvpi-npg", 0.0, 91, 8192, "uniform"), ("mvpi-ppo", 1.0, 91, 8192, "uniform"),
    ("mvpi-npg", 3.0, 32, 8192, "uniform"), ("mvpi-ppo", 1.0, 2, 12_288, "normal"),
])
def test_mvpi_follows_the_exact_mvpi_iteration(algo, lam, instance, steps, reward):
    from tops.verify import optimality as verify

    res = verify.run_instance(algo, lam, instance, steps=steps, reward=reward)
    assert res.final_gap - res.exact_mvpi_gap <= 0.05, (res.final_gap, res.exact_mvpi_gap)


# The study of docs/guide/algorithms.md (results/verify-mvpi): 10 N(0, 1)-reward MDPs per lam and algorithm,
# 50k steps, seed 0; about 40 minutes on 2 cores.
@pytest.mark.slow
@pytest.mark.parametrize("algo", ["mvpi-npg", "mvpi-ppo"])
@pytest.mark.parametrize("lam", [0.0, 1.0, 3.0])
def test_mvpi_follows_the_exact_mvpi_iteration_on_many_instances(algo, lam):
    from tops.verify import optimality as verify

    results = [verify.run_instance(algo, lam, i, steps=50_000, reward="normal") for i in range(10)]
    diffs = np.array([r.final_gap - r.exact_mvpi_gap for r in results])
    assert np.mean(diffs <= 0.05) >= 0.9, diffs
