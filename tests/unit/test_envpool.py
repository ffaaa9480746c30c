"""The envpool backend: SAME_STEP transitions, the same task distribution, clear errors."""

import numpy as np
import pytest

import tops

pytest.importorskip("envpool")


def test_envpool_transitions_are_real_and_successors_are_final_obs():
    agent = tops.make("tops-npg", "CartPole-v1", env_backend="envpool", normalize_obs=False, n_envs=4, seed=0)
    b = agent.sampler.collect(agent.policy, 300, agent.gen)
    # envpool's own autoreset would insert reward-0 reset steps; the backend never does
    np.testing.assert_array_equal(b.rewards.numpy(), 1.0)
    term = b.terminated.numpy().astype(bool)
    assert term.sum() >= 10
    final = b.next_obs.numpy()[term]
    # the stored successor of a termination is the state that failed, not the next start
    assert (np.abs(final[:, 0]) > 2.4).mean() + (np.abs(final[:, 2]) > 0.2095).mean() >= 1.0
    nxt = b.obs.numpy().reshape(300, 4, -1)[1:][term.reshape(300, 4)[:-1]]
    assert np.abs(nxt).max() <= 0.05  # ... and the next transition starts a fresh episode
    assert b.starts.numpy().reshape(300, 4)[1:][term.reshape(300, 4)[:-1]].all()


@pytest.mark.parametrize("env", ["CartPole-v1", "Hopper-v5"])
def test_envpool_task_matches_gymnasium_in_distribution(env):
    """An untrained policy (same weights) scores alike on both backends: within 4 standard errors."""
    out = {}
    for backend in ("gymnasium", "envpool"):
        agent = tops.make("tops-ppo", env, env_backend=backend, seed=0)
        out[backend] = agent.evaluate(200, seed=0)
    for metric, spread in (("return_mean", "return_std"), ("episode_length", None)):
        g, e = out["gymnasium"][metric], out["envpool"][metric]
        if spread is None:
            assert abs(g - e) <= 0.1 * g, (metric, g, e)
        else:
            se = np.hypot(out["gymnasium"][spread], out["envpool"][spread]) / np.sqrt(200)
            assert abs(g - e) <= 4 * se, (metric, g, e, se)


def test_envpool_trains_saves_and_reloads_with_action_noise(tmp_path):
    agent = tops.make("tops-ppo", "InvertedPendulum-v5", env_backend="envpool", action_noise=0.1,
                      n_steps=256, seed=1)
    agent.learn(512)
    agent.save(tmp_path / "m.pt")
    again = tops.load(tmp_path / "m.pt")
    assert again.cfg.env_backend == "envpool"
    m = again.evaluate(4)
    assert m["episodes"] == 4 and m["episode_length"] >= 1


def test_envpool_refuses_what_it_cannot_run():
    with pytest.raises(ValueError, match="task id"):
        tops.make("tops-ppo", lambda: None, env_backend="envpool")
    with pytest.raises(ValueError, match="envpool has no task 'NoSuchEnv-v0'"):
        tops.make("tops-ppo", "NoSuchEnv-v0", env_backend="envpool")
    with pytest.raises(ValueError, match="env_backend must be one of"):
        tops.make("tops-ppo", "CartPole-v1", env_backend="jax")


def test_tops_train_on_envpool(tmp_path):
    from typer.testing import CliRunner

    from tops.cli import app
    from tops.runs.train import load_run

    res = CliRunner().invoke(app, [
        "train", "--algo", "tops-npg", "--env", "CartPole-v1", "--steps", "2048", "--eval-interval", "2048",
        "--eval-episodes", "2", "--final-eval-episodes", "2", "--set", "env_backend=envpool", "--quiet",
        "--out", str(tmp_path / "run"),
    ])
    assert res.exit_code == 0, res.output
    assert load_run(tmp_path / "run").cfg.env_backend == "envpool"


def test_envpool_seeds_in_lockstep_are_each_seed_alone():
    # envpool pools cannot share buffers: the lockstep loop steps them one after the other
    import torch

    from tops.runs import lockstep

    kw = dict(env_backend="envpool", n_envs=2, n_steps=64)
    solo = []
    for s in (0, 1):
        a = tops.make("tops-ppo", "CartPole-v1", seed=s, **kw)
        a.learn(256)
        solo.append((a, a.evaluate(4, seed=9)))
    group = [tops.make("tops-ppo", "CartPole-v1", seed=s, **kw) for s in (0, 1)]
    lockstep.learn(group, 256)
    for (a, m), b, n in zip(solo, group, lockstep.evaluate(group, 4, seeds=[9, 9])):
        assert m == n
        for k, v in a.policy.state_dict().items():
            assert torch.equal(v, b.policy.state_dict()[k])
