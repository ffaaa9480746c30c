"""lam as an input (tops.conditioning): the encoding, the draws, y per lam, and the agent's API."""

import numpy as np
import pytest
import torch

import tops
from tops.conditioning import LamCondition, group_estimates, parse_range
from tops.objective import augmented_reward
from tops.sampling.batch import Batch


def test_the_position_encoding_runs_from_minus_one_to_one_on_the_log_scale():
    c = LamCondition(0.0, 10.0)
    assert c.encode([0.0, 10.0]).ravel().tolist() == [-1.0, 1.0]
    middle = np.expm1(0.5 * np.log1p(10.0))  # half way along log(1 + lam)
    assert abs(float(c.encode(middle)[0])) < 1e-6
    lin = LamCondition(0.0, 10.0, encoding="linear")
    assert abs(float(lin.encode(5.0)[0])) < 1e-6
    grid = np.linspace(0, 10, 50)
    assert np.all(np.diff(c.encode(grid).ravel()) > 0)


def test_hat_features_blend_the_two_nearest_knots():
    c = LamCondition(0.0, 10.0, encoding="linear", features=5)  # knots at 0, 2.5, 5, 7.5, 10
    f = c.encode(np.array([0.0, 2.5, 3.0, 10.0]))
    assert f.shape == (4, 5)
    np.testing.assert_allclose(f.sum(1), 1.0, atol=1e-6)
    np.testing.assert_allclose(f[0], [1, 0, 0, 0, 0])
    np.testing.assert_allclose(f[1], [0, 1, 0, 0, 0])
    np.testing.assert_allclose(f[2], [0, 0.8, 0.2, 0, 0], atol=1e-6)
    np.testing.assert_allclose(f[3], [0, 0, 0, 0, 1])


def test_draws_are_stratified_over_the_encoded_range_and_reproducible():
    c = LamCondition(0.0, 10.0, groups=4)
    lam = c.draw(np.random.default_rng(0), 8)
    assert lam.shape == (8,)
    np.testing.assert_array_equal(lam[:4], lam[4:])  # env i holds group i % 4
    u = (np.log1p(lam[:4]) / np.log1p(10.0))
    assert sorted(np.floor(u * 4).astype(int).tolist()) == [0, 1, 2, 3]  # one draw in each quarter
    np.testing.assert_array_equal(lam, c.draw(np.random.default_rng(0), 8))
    many = np.concatenate([c.draw(np.random.default_rng(s), 8) for s in range(200)])
    assert many.min() >= 0.0 and many.max() <= 10.0
    assert len(np.unique(c.draw(np.random.default_rng(1), 3))) == 3  # fewer envs than groups: one each


@pytest.mark.parametrize("bad", ["10:0", "a:b", "3", (1.0,), (-1.0, 2.0), (0.0, float("nan")), (2.0, 2.0), "0:inf"])
def test_a_bad_range_is_refused_saying_what_is_accepted(bad):
    with pytest.raises(ValueError, match="lam_range"):
        parse_range(bad)


def test_a_lam_outside_the_range_is_refused_naming_it():
    c = LamCondition(0.5, 3.0)
    assert c.check(1) == 1.0
    with pytest.raises(ValueError, match=r"outside the range .*\[0.5, 3\]"):
        c.check(10.0)
    assert c.frontier_lams() == [0.5, 1.0, 3.0]
    assert LamCondition(0.0, 10.0).frontier_lams() == [0.0, 0.1, 0.3, 1.0, 3.0, 10.0]


def test_y_is_eq_10_per_lam_and_the_augmented_reward_eq_9_per_transition():
    rewards = np.array([1.0, 3.0, 0.0, 2.0, 5.0, 7.0])
    lam = np.array([0.5, 0.5, 2.0, 2.0, 0.5, 2.0])
    y = group_estimates(lam, lambda mask: rewards[mask].mean())
    np.testing.assert_allclose(y, [3.0, 3.0, 3.0, 3.0, 3.0, 3.0])  # (1 + 3 + 5) / 3 and (0 + 2 + 7) / 3
    r = torch.tensor(rewards)
    got = augmented_reward(r, torch.tensor(y), torch.tensor(lam)).numpy()
    want = [augmented_reward(float(ri), 3.0, float(li)) for ri, li in zip(rewards, lam)]
    np.testing.assert_allclose(got, want)
    with pytest.raises(ValueError, match="lam must be >= 0"):
        augmented_reward(r, torch.tensor(y), torch.tensor(-lam))


class _Recorder:
    """A critic that keeps what the algorithm fit it to and signals zero."""

    def update(self, batch, rewards, policy, generator):
        self.rewards = rewards.clone()
        return 0.0

    def signal(self, batch, y, lam, policy, generator):
        return torch.zeros(len(batch))


@pytest.mark.parametrize("y_estimate", ["batch", "discounted"])
def test_a_tops_update_fits_each_transition_to_its_own_lam_and_group_y(monkeypatch, y_estimate):
    from tops.objective import estimate_y_discounted

    agent = tops.make("tops-npg", "tops/RiskChain-v0", lam_range=(0, 10), n_envs=2, n_steps=3, gamma=0.9,
                      y_estimate=y_estimate)
    batch = agent.sampler.collect(agent.policy, 3, agent.gen)
    assert batch.lam is not None and len(np.unique(batch.lam.numpy())) == 2
    x = batch.obs.numpy()
    np.testing.assert_allclose(x[:, -1], agent.condition.encode(batch.lam.numpy())[:, 0], atol=1e-6)
    np.testing.assert_allclose(batch.next_obs.numpy()[:, -1], x[:, -1])  # s' keeps the transition's lam
    algo = agent.algorithm
    algo.critic = _Recorder()
    monkeypatch.setattr(algo.actor, "update", lambda *a, **k: __import__("tops.train_stats", fromlist=["x"]).ActorStats())
    algo.update(batch)
    r, lam = batch.rewards.numpy().astype(float), batch.lam.numpy()
    want = np.empty_like(r)
    for value in np.unique(lam):
        m = lam == value
        if y_estimate == "batch":
            y = r[m].mean()  # Eq. 10 on the transitions of this lam
        else:
            y = estimate_y_discounted(r[m], batch.clock.numpy()[m], batch.terminated.numpy()[m], 0.9)
        want[m] = r[m] - value * r[m] ** 2 + 2 * value * r[m] * y  # Eq. 9
    np.testing.assert_allclose(algo.critic.rewards.numpy(), want, rtol=1e-5, atol=1e-6)


def test_settings_that_do_not_fit_a_lam_range_are_refused():
    with pytest.raises(ValueError, match=r"lam=20 .* must lie in its lam_range \[0, 10\]"):
        tops.make("tops-npg", "tops/RiskChain-v0", lam=20.0, lam_range=(0, 10))
    with pytest.raises(ValueError, match="lam_groups=9 needs at least as many envs"):
        tops.make("tops-npg", "tops/RiskChain-v0", lam_range=(0, 10), n_envs=8, lam_groups=9)
    with pytest.raises(ValueError, match="eval_lam does not apply"):
        tops.make("tops-npg", "tops/RiskChain-v0", lam_range=(0, 10), eval_lam=2.0)
    for algo in ("npg", "mvpi-npg", "varac-ppo", "mvp", "tops-global-npg"):
        with pytest.raises(ValueError, match="lam_range does not apply"):
            tops.make(algo, "tops/RiskChain-v0", lam_range=(0, 10))
    with pytest.raises(ValueError, match="lam_range"):
        tops.make("tops-ppo", "tops/RiskChain-v0", lam_range="10:1")


def test_the_default_lam_of_a_range_is_one_or_the_end_nearer_to_it():
    assert tops.make("tops-npg", "tops/RiskChain-v0", lam_range=(0, 10)).cfg.lam == 1.0
    assert tops.make("tops-npg", "tops/RiskChain-v0", lam_range=(2, 10)).cfg.lam == 2.0
    assert tops.make("tops-npg", "tops/RiskChain-v0", lam_range=(0, 0.5)).cfg.lam == 0.5


def test_a_record_keeps_the_conditioning_settings_only_when_they_applied():
    cond = tops.make("tops-npg", "tops/RiskChain-v0", lam_range=(0, 10), n_envs=4)
    rec = cond.spec.record(cond.cfg, True)
    assert rec["lam_range"] == [0.0, 10.0] and rec["lam_groups"] == 4 and rec["lam_features"] == 1
    plain = tops.make("tops-npg", "tops/RiskChain-v0")
    assert not {"lam_groups", "lam_features", "lam_encoding"} & set(plain.spec.record(plain.cfg, True))


def test_act_reads_the_encoded_lam_and_an_agent_of_one_lam_refuses_another():
    agent = tops.make("tops-npg", "tops/RiskChain-v0", lam_range=(0, 10))
    states = np.arange(4)
    with torch.no_grad():
        x = torch.cat([torch.eye(4), torch.full((4, 1), float(agent.condition.encode(3.0)[0]))], 1)
        want = agent.policy.probs(x).numpy()
    np.testing.assert_allclose(agent.action_probabilities(states, lam=3.0), want, rtol=1e-6)
    assert agent.policy_input(states, lam=3.0).shape == (4, 5)
    with pytest.raises(ValueError, match="outside the range"):
        agent.act(0, lam=11.0)
    one = tops.make("tops-npg", "tops/RiskChain-v0", lam=2.0)
    one.act(0, lam=2.0)  # its own lam is fine
    with pytest.raises(ValueError, match=r"trained for lam=2 alone .* lam_range"):
        one.act(0, lam=3.0)
    with pytest.raises(ValueError, match="trained for lam=2 alone"):
        one.evaluate(2, lam=1.0)


def test_evaluate_at_a_lam_acts_and_scores_there():
    agent = tops.make("tops-npg", "tops/RiskChain-v0", lam_range=(0, 10))
    at3 = agent.evaluate(6, deterministic=True, seed=1, lam=3.0)
    assert at3["j_lambda_sigma"] == pytest.approx(at3["reward_mean_sigma"] - 3.0 * at3["reward_var_sigma"])
    assert agent.evaluate(6, deterministic=True, seed=1, lam=3.0) == at3  # the same episodes at one seed
    at0 = agent.evaluate(6, deterministic=True, seed=1, lam=0.0)
    assert at0["j_lambda_sigma"] == at0["reward_mean_sigma"]


def test_save_and_load_keep_the_range_and_the_answers_at_every_lam(tmp_path):
    agent = tops.make("tops-ppo", "tops/RiskChain-v0", lam_range=(0.5, 5), lam_features=3, n_envs=4, n_steps=16)
    agent.learn(128)
    path = agent.save(tmp_path / "m.pt")
    back = tops.load(path)
    assert back.condition == agent.condition
    for lam in (0.5, 1.0, 5.0):
        np.testing.assert_array_equal(back.action_probabilities(np.arange(4), lam=lam),
                                      agent.action_probabilities(np.arange(4), lam=lam))


def test_training_continued_from_a_saved_state_draws_the_lams_it_would_have_drawn(tmp_path):
    kw = dict(lam_range=(0, 10), n_envs=4, n_steps=16, seed=3)
    whole = tops.make("tops-npg", "tops/RiskChain-v0", **kw).learn(64 * 4)
    half = tops.make("tops-npg", "tops/RiskChain-v0", **kw).learn(64 * 2)
    path = half.save(tmp_path / "half.pt")
    rest = tops.load(path).learn(64 * 2)
    for lam in (0.0, 1.0, 10.0):
        np.testing.assert_array_equal(rest.action_probabilities(np.arange(4), lam=lam),
                                      whole.action_probabilities(np.arange(4), lam=lam))


def test_lockstep_evaluation_at_a_lam_is_each_agents_own():
    from tops.runs import lockstep

    make = lambda s: tops.make("tops-npg", "tops/RiskChain-v0", lam_range=(0, 10), seed=s)  # noqa: E731
    together = lockstep.evaluate([make(0), make(1)], 4, seeds=[5, 6], lam=3.0)
    alone = [make(s).evaluate(4, seed=seed, lam=3.0) for s, seed in ((0, 5), (1, 6))]
    assert together == alone
    assert together[0]["j_lambda_sigma"] == pytest.approx(together[0]["reward_mean_sigma"]
                                                          - 3.0 * together[0]["reward_var_sigma"])


def test_a_gaussian_policys_log_std_reads_lam_and_survives_save_and_load(tmp_path):
    agent = tops.make("tops-npg", "tops/Portfolio-v0", gamma=0.9, lam_range=(0, 10), n_envs=4, n_steps=64,
                      log_std_init=-0.5)
    assert tuple(agent.policy.log_std.shape) == (2, 4)  # its value, and its slope along the encoded lam
    np.testing.assert_allclose(agent.policy.log_std.detach().numpy(), [[-0.5] * 4, [0.0] * 4])
    agent.learn(4 * 64 * 3)
    x0, x10 = (agent.policy_input(np.zeros(1, np.float32), lam=lam) for lam in (0.0, 10.0))
    assert not torch.equal(agent.policy.log_std_at(x0), agent.policy.log_std_at(x10))  # each lam its own noise
    back = tops.load(agent.save(tmp_path / "m.pt"))
    for lam in (0.0, 3.0, 10.0):
        np.testing.assert_array_equal(back.act(np.zeros(1, np.float32), deterministic=True, lam=lam),
                                      agent.act(np.zeros(1, np.float32), deterministic=True, lam=lam))
    plain = tops.make("tops-npg", "tops/Portfolio-v0", gamma=0.9)
    assert tuple(plain.policy.log_std.shape) == (4,)
