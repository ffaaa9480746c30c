"""Several seeds in one loop are the same runs as each seed alone, bit for bit: weights, optimiser
state, statistics, batches and evaluations, for every algorithm and both action kinds."""

from __future__ import annotations

import numpy as np
import pytest
import torch

import tops
from tops.runs import lockstep
from tops.algorithms import REGISTRY
from tops.models.fast import stacked_function
from tops.models.nets import MLP, TwoLayerReLU
from tops.seeding import stream_seed

DISCRETE = ("tops/RiskChain-v0", dict(gamma=0.9, n_envs=2, n_steps=64))
BOX = ("Pendulum-v1", dict(n_envs=1, n_steps=128))
BOX_ALGOS = ("tops-npg", "tops-ppo", "mvpi-npg", "mvpi-ppo", "varac-ppo", "ppo")


def _state(agent) -> dict:
    out = {f"policy.{k}": v for k, v in agent.policy.state_dict().items()}
    if agent.critic is not None:
        out |= {f"critic.{k}": v for k, v in agent.critic.state_dict().items()}
    return out


def _assert_same(solo, group_member) -> None:
    a, b = _state(solo), _state(group_member)
    assert a.keys() == b.keys()
    for k in a:
        assert torch.equal(a[k], b[k]), k
    assert solo.last_stats == group_member.last_stats
    assert solo.num_timesteps == group_member.num_timesteps
    assert np.array_equal(solo.normalizer.mean, group_member.normalizer.mean)
    assert torch.equal(solo.gen.get_state(), group_member.gen.get_state())


def _compare(algo: str, env: str, settings: dict, seeds=(0, 1, 2), iterations: int = 3, episodes: int = 5):
    steps = iterations * settings["n_steps"] * settings["n_envs"]
    solo = []
    for s in seeds:
        a = tops.make(algo, env, seed=s, **settings)
        a.learn(steps)
        solo.append((a, a.evaluate(episodes, seed=100 + s), a.evaluate(episodes)))
    group = [tops.make(algo, env, seed=s, **settings) for s in seeds]
    lockstep.learn(group, steps)
    first = lockstep.evaluate(group, episodes, seeds=[100 + s for s in seeds])
    second = lockstep.evaluate(group, episodes)
    for (a, m1, m2), b, n1, n2 in zip(solo, group, first, second):
        _assert_same(a, b)
        assert (m1, m2) == (n1, n2)
    return solo, group


@pytest.mark.parametrize("algo", sorted(REGISTRY))
def test_every_algorithm_in_lockstep_is_each_seed_alone_on_a_discrete_task(algo):
    env, settings = DISCRETE
    _compare(algo, env, settings)


@pytest.mark.parametrize("algo", BOX_ALGOS)
def test_box_actions_in_lockstep_are_each_seed_alone(algo):
    env, settings = BOX
    _compare(algo, env, settings, seeds=(3, 0), iterations=2)


def test_segment_cuts_and_the_v_critic_in_lockstep_are_each_seed_alone():
    settings = dict(DISCRETE[1], segment_length=5, segment_cut="geometric", critic="v")
    _compare("tops-ppo", DISCRETE[0], settings, seeds=(0, 5, 9, 2))
    _compare("tops-npg", "CartPole-v1", dict(n_envs=3, n_steps=32, segment_length=20), seeds=(1, 4))


def test_one_seed_in_lockstep_is_the_agent_alone_and_learn_continues_it():
    env, settings = DISCRETE
    a, b = tops.make("tops-npg", env, seed=4, **settings), tops.make("tops-npg", env, seed=4, **settings)
    a.learn(256)
    lockstep.learn([b], 128)
    b.learn(128)  # a lockstep agent is an ordinary agent afterwards
    _assert_same(a, b)


def test_the_stacked_forward_pass_computes_each_network_as_alone():
    gen = torch.Generator().manual_seed(0)
    for make in (lambda: MLP(5, 3, generator=gen), lambda: TwoLayerReLU(5, 2, width=32, generator=gen)):
        nets = [make() for _ in range(4)]
        x = torch.randn(4, 7, 5, generator=gen).numpy()
        together = stacked_function(nets)(x)
        for k, net in enumerate(nets):
            np.testing.assert_array_equal(together[k], stacked_function([net])(x[k : k + 1])[0])
            np.testing.assert_allclose(together[k], net(torch.from_numpy(x[k])).detach().numpy(), rtol=1e-5, atol=1e-6)


def test_lockstep_refuses_runs_that_are_not_seeds_of_one_configuration():
    env, settings = DISCRETE
    a = tops.make("tops-ppo", env, seed=0, **settings)
    with pytest.raises(ValueError, match="differ only in their seed.*critic_lr"):
        lockstep.learn([a, tops.make("tops-ppo", env, seed=1, critic_lr=0.0123, **settings)], 128)
    with pytest.raises(ValueError, match="distinct seeds"):
        lockstep.learn([a, tops.make("tops-ppo", env, seed=0, **settings)], 128)
    b = tops.make("tops-ppo", env, seed=1, **settings)
    b.learn(128)
    with pytest.raises(ValueError, match="same step: seed 1 is at step 128"):
        lockstep.learn([a, b], 128)
    with pytest.raises(ValueError, match="one eval seed per agent"):
        lockstep.evaluate([a], 2, seeds=[1, 2])
    with pytest.raises(ValueError, match="at least one agent"):
        lockstep.learn([], 128)


def test_a_bad_reward_names_the_run_whose_env_returned_it():
    import gymnasium as gym

    from tests.helpers import CountEnv

    class Poisoned(gym.Wrapper):
        """NaN rewards from step 40 on in the training env of seed 1."""

        def reset(self, **kw):
            self.poisoned, self.t = kw.get("seed") == stream_seed(1, "train-envs"), 0
            return self.env.reset(**kw)

        def step(self, action):
            o, r, te, tr, i = self.env.step(action)
            self.t += 1
            return o, float("nan") if self.poisoned and self.t >= 40 else r, te, tr, i

    env = lambda: Poisoned(gym.wrappers.TimeLimit(CountEnv(), 50))  # noqa: E731
    group = [tops.make("tops-ppo", env, seed=s, n_envs=1, n_steps=64) for s in (0, 1)]
    with pytest.raises(lockstep.LockstepError, match="seed 1") as info:
        lockstep.learn(group, 64)
    assert info.value.index == 1
    assert "env 0 of the run of seed 1 returned a non-finite reward nan at environment step 40" in str(info.value.__cause__)
    alone = tops.make("tops-ppo", env, seed=1, n_envs=1, n_steps=64)
    with pytest.raises(ValueError, match="^env 0 returned a non-finite reward nan at environment step 40"):
        alone.learn(64)


@pytest.mark.parametrize("env,settings", [BOX, DISCRETE], ids=["box", "discrete"])
def test_seeds_whose_kl_stop_ends_their_epochs_at_different_times_are_each_seed_alone(env, settings):
    # a tight target_kl stops each seed's surrogate epochs at its own minibatch: the stack drops it
    solo, group = _compare("tops-ppo", env, dict(settings, target_kl=0.002, critic="v", ppo_loss="clip"), seeds=(0, 1, 2, 3))
    assert any(a.last_stats["kl_stop"] == 1.0 for a, _, _ in solo)  # the stop did happen


def test_a_callback_sees_every_run_after_every_iteration_and_can_stop_them_all():
    env, settings = DISCRETE
    group = [tops.make("tops-npg", env, seed=s, **settings) for s in (0, 1)]
    seen = []

    def callback(agent):
        seen.append((agent.cfg.seed, agent.num_timesteps))
        return agent.iterations < 2

    lockstep.learn(group, 10 * settings["n_steps"] * settings["n_envs"], callback=callback)
    batch = settings["n_steps"] * settings["n_envs"]
    assert seen == [(0, batch), (1, batch), (0, 2 * batch), (1, 2 * batch)]
    assert [a.num_timesteps for a in group] == [2 * batch, 2 * batch]
