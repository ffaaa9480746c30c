"""The public API: make / learn / act / action_probabilities / evaluate / save / load, refusals."""

import gymnasium as gym
import numpy as np
import pytest
import torch

import tops
from tops import tabular

from tests.helpers import count_env

P, R, MU0 = tabular.random_mdp(4, 3, rng=7)
MDP = tabular.make_env_fn(P, R, MU0, 0.9)
SMALL = dict(n_envs=2, n_steps=32)


def test_registry_lists_tops_and_references():
    assert {"tops-npg", "tops-ppo", "npg", "ppo"} <= set(tops.ALGORITHMS)


@pytest.mark.parametrize("algo", list(tops.ALGORITHMS))
@pytest.mark.parametrize("env", [MDP, count_env(continuous=True, max_steps=10)], ids=["discrete", "box"])
def test_every_algorithm_is_composed_of_the_declared_interfaces(algo, env):
    from tops.algorithms.protocols import Actor, Critic, Policy

    agent = tops.make(algo, env, gamma=0.9, **SMALL)
    assert isinstance(agent.policy, Policy) and isinstance(agent.actor, Actor)
    assert isinstance(agent.critic, Critic) if algo != "mvp" else agent.critic is None


@pytest.mark.parametrize("algo", ["tops-npg", "tops-ppo"])
@pytest.mark.parametrize("critic", ["q", "v"])
def test_discrete_round_trip_gives_identical_actions(tmp_path, algo, critic):
    agent = tops.make(algo, MDP, gamma=0.9, critic=critic, **SMALL).learn(128)
    path = agent.save(tmp_path / "m.pt")
    again = tops.load(path, env=MDP)
    s = np.arange(4)
    np.testing.assert_array_equal(agent.action_probabilities(s), again.action_probabilities(s))
    np.testing.assert_array_equal(agent.act(s, deterministic=True), again.act(s, deterministic=True))
    assert again.num_timesteps == agent.num_timesteps == 128
    again.learn(64)  # a loaded agent keeps training
    assert again.num_timesteps == 192


@pytest.mark.parametrize("algo", ["tops-npg", "tops-ppo"])
@pytest.mark.parametrize("critic", ["q", "v"])
def test_box_round_trip_gives_identical_actions(tmp_path, algo, critic):
    env = count_env(continuous=True, max_steps=10)
    agent = tops.make(algo, env, critic=critic, n_steps=64, net="mlp").learn(128)
    again = tops.load(agent.save(tmp_path / "m.pt"), env=env)
    obs = np.random.default_rng(0).normal(size=(5, 1)).astype(np.float32)
    np.testing.assert_array_equal(agent.act(obs, deterministic=True), again.act(obs, deterministic=True))
    assert agent.act(obs[0]).shape == (1,)  # a single observation gives a single action
    # the policy's input: the observations normalised with the agent's statistics, a single one as a batch of one
    x = agent.policy_input(obs)
    np.testing.assert_allclose(x.numpy(), agent.normalizer(obs), rtol=0, atol=0)
    assert agent.policy_input(obs[0]).shape == (1, 1)
    with torch.no_grad():
        np.testing.assert_array_equal(agent.policy.mode(x).numpy().clip(-1, 1),
                                      agent.act(obs, deterministic=True).reshape(5, -1).clip(-1, 1))
    with pytest.raises(ValueError, match="finite"):
        agent.policy_input(np.full((2, 1), np.nan, np.float32))


def test_saved_env_id_rebuilds_without_env(tmp_path):
    agent = tops.make("tops-npg", "CartPole-v1", n_envs=1, n_steps=64).learn(64)
    again = tops.load(agent.save(tmp_path / "m.pt"))
    m = again.evaluate(episodes=2)
    assert m["episodes"] == 2


def test_same_seed_same_results_and_other_seed_differs():
    def run(seed):
        a = tops.make("tops-npg", MDP, gamma=0.9, seed=seed, **SMALL).learn(192)
        return a.action_probabilities(np.arange(4)), a.evaluate(episodes=5)

    p1, m1 = run(3)
    p2, m2 = run(3)
    p3, _ = run(4)
    np.testing.assert_array_equal(p1, p2)
    assert m1 == m2
    assert not np.array_equal(p1, p3)


def test_learn_continues_and_counts_steps():
    agent = tops.make("tops-ppo", MDP, gamma=0.9, **SMALL)
    agent.learn(64)
    agent.learn(64)
    assert agent.num_timesteps == 128 and agent.iterations == 2
    agent.learn(1)  # rounded up to a whole batch
    assert agent.num_timesteps == 192


def test_evaluate_returns_every_metric():
    m = tops.make("tops-npg", count_env(terminate_at=3, max_steps=5)).evaluate(episodes=4)
    from tops.objective import METRIC_NAMES

    assert set(METRIC_NAMES) <= set(m)
    assert m["failure_rate"] == 1.0 and m["episode_length"] == 3.0 and m["return_mean"] == 6.0


def test_action_probabilities_shape_and_start_uniform():
    agent = tops.make("tops-npg", MDP, gamma=0.9)
    p = agent.action_probabilities(np.arange(4))
    assert p.shape == (4, 3)
    np.testing.assert_allclose(p, 1 / 3)  # symmetric initialisation: f == 0
    with pytest.raises(ValueError, match="Discrete"):
        tops.make("tops-npg", count_env(continuous=True)).action_probabilities(np.zeros((1, 1)))


def test_lam_zero_references_fix_lambda():
    assert tops.make("npg", MDP, gamma=0.9).cfg.lam == 0.0
    with pytest.raises(ValueError, match="fixes lam"):
        tops.make("ppo", MDP, gamma=0.9, lam=1.0)


# --- refused inputs ---------------------------------------------------------------------

class DictObsEnv(gym.Env):
    observation_space = gym.spaces.Dict({"a": gym.spaces.Discrete(2)})
    action_space = gym.spaces.Discrete(2)


class MultiDiscreteActEnv(gym.Env):
    observation_space = gym.spaces.Box(-1, 1, (2,))
    action_space = gym.spaces.MultiDiscrete([2, 2])


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(algo="tops-sac"), "unknown algorithm 'tops-sac'.*registered"),
        (dict(env="CartPol-v1"), "unknown env id.*CartPole-v1"),
        (dict(env=42), "Gymnasium id"),
        (dict(env=lambda: 5), "not a gymnasium.Env"),
        (dict(env=DictObsEnv), "unsupported observation space Dict.*Box or Discrete"),
        (dict(env=MultiDiscreteActEnv), "unsupported action space MultiDiscrete"),
        (dict(lam=-1.0), "lam must be a finite number >= 0"),
        (dict(lam=float("nan")), "lam must be"),
        (dict(gamma=1.0), "gamma must be in the open interval"),
        (dict(seed=-3), "seed must be"),
        (dict(widht=128), "unknown setting 'widht'.*did you mean width"),
        (dict(critic="td"), "critic must be one of q, v"),
        (dict(net="cnn"), "net must be one of overparam, mlp"),
        (dict(n_envs=0), "n_envs must be a positive integer"),
        (dict(critic_lr=-1.0), "critic_lr must be a positive"),
        (dict(action_noise=0.1), "action_noise applies to Box action spaces only"),
        (dict(ppo_loss="regression", env=count_env(continuous=True)), "regression.*Discrete"),
        (dict(width=15), "width must be even"),
        (dict(segment_length=0), "segment_length must be a positive integer"),
    ],
)
def test_refused_inputs(kwargs, match):
    algo = kwargs.pop("algo", "tops-ppo")
    env = kwargs.pop("env", MDP)
    with pytest.raises(ValueError, match=match):
        tops.make(algo, env, **kwargs)


def test_refused_learn_and_load_inputs(tmp_path):
    agent = tops.make("tops-npg", MDP, gamma=0.9)
    with pytest.raises(ValueError, match="total_steps"):
        agent.learn(-5)
    with pytest.raises(ValueError, match="episodes must be a positive integer"):
        agent.evaluate(episodes=0)
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a model")
    with pytest.raises(ValueError, match="cannot read tops model"):
        tops.load(bad)
    torch.save({"format": "other"}, tmp_path / "other.pt")
    with pytest.raises(ValueError, match="not a tops model"):
        tops.load(tmp_path / "other.pt")
    agent.save(tmp_path / "m.pt")
    with pytest.raises(RuntimeError, match="pass env="):
        tops.load(tmp_path / "m.pt").learn(10)


def test_format_1_models_load_without_optimiser_state_and_unknown_versions_are_refused(tmp_path):
    agent = tops.make("tops-ppo", "Pendulum-v1", n_steps=64, seed=0).learn(64)
    path = agent.save(tmp_path / "m.pt")
    payload = torch.load(path, weights_only=True)
    payload["format_version"] = 1  # what the previous release wrote: torch.optim states
    del payload["sha256"]  # nor did it write a content hash
    payload["state"]["optimizers"] = {"actor": {"state": {}, "param_groups": []}}
    torch.save(payload, tmp_path / "old.pt")
    with pytest.warns(UserWarning, match="format 1"):
        old = tops.load(tmp_path / "old.pt")
    obs = np.zeros((3, 3), np.float32)
    np.testing.assert_array_equal(old.act(obs, deterministic=True), agent.act(obs, deterministic=True))
    assert old.actor.opt.t == 0 and agent.actor.opt.t > 0
    payload["format_version"] = 99
    torch.save(payload, tmp_path / "new.pt")
    with pytest.raises(ValueError, match="format version 99; this tops reads versions 1, 2"):
        tops.load(tmp_path / "new.pt")


@pytest.mark.parametrize("algo, kw, refused", [
    ("varac-npg", {"varac_critics": "return"}, True),  # its second critic meant E[G^2 | s, a] then
    ("varac-npg", {}, False), ("tops-ppo", {}, False)])
def test_format_3_models_load_except_varac_return_forms(tmp_path, algo, kw, refused):
    agent = tops.make(algo, "Pendulum-v1", n_steps=64, seed=0, **kw).learn(64)
    payload = torch.load(agent.save(tmp_path / "m.pt"), weights_only=True)
    payload["format_version"] = 3
    del payload["sha256"]
    torch.save(payload, tmp_path / "v3.pt")
    if refused:
        with pytest.raises(ValueError, match="VARAC return-form model of format 3.*E\\[G\\^2"):
            tops.load(tmp_path / "v3.pt")
    else:
        obs = np.zeros((3, 3), np.float32)
        np.testing.assert_array_equal(tops.load(tmp_path / "v3.pt").act(obs, deterministic=True),
                                      agent.act(obs, deterministic=True))


def test_act_with_a_generator_of_its_own_leaves_the_evaluation_stream_alone():
    a, b, c = (tops.make("tops-npg", "tops/Portfolio-v0", seed=3, n_envs=2, n_steps=32) for _ in range(3))
    obs = np.zeros((5, 1), np.float32)
    g1, g2 = torch.Generator().manual_seed(7), torch.Generator().manual_seed(7)
    np.testing.assert_array_equal(a.act(obs, generator=g1), c.act(obs, generator=g2))  # drawn from it
    c.act(obs)  # from c's own evaluation stream, which moves on
    ea, eb, ec = (x.evaluate(episodes=2) for x in (a, b, c))
    assert ea == eb  # a's stream is where b's, never used, is
    assert ea["return_mean"] != ec["return_mean"]  # and where the stream is shows in an evaluation
