"""The risk tasks: registration on ``import tops``, both env checkers, the maze's exact optima and
the noisy regions' rewards."""

from __future__ import annotations

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import tops
from tops import tabular as T
from tops.tasks import GUARDED_MAZE_ID, NOISY_CHEETAH_ID, NOISY_PENDULUM_ID, TASKS
from tops.tasks import maze as M

MUJOCO_IDS = (NOISY_PENDULUM_ID, NOISY_CHEETAH_ID)


def test_import_tops_registers_every_task_for_plain_gymnasium_code():
    code = (
        "import gymnasium as gym, tops\n"
        f"ids = {sorted(TASKS)!r}\n"
        "assert all(i in gym.registry for i in ids), [i for i in ids if i not in gym.registry]\n"
        "gym.make('tops/RiskChain-v0').reset(seed=0)\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
    # "module:id" makes Gymnasium import tops itself
    code = "import gymnasium as gym\ngym.make('tops:tops/GuardedMaze-v0').reset(seed=0)\n"
    subprocess.run([sys.executable, "-c", code], check=True)


@pytest.mark.parametrize("env_id", sorted(TASKS))
def test_every_task_passes_gymnasium_and_sb3_env_checkers(env_id):
    from gymnasium.utils.env_checker import check_env

    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    if env_id in MUJOCO_IDS:
        pytest.importorskip("mujoco")
    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)
    sb3_checker.check_env(env.unwrapped, warn=True)
    env.close()


def test_tasks_train_through_the_ordinary_api():
    agent = tops.make("tops-npg", GUARDED_MAZE_ID, gamma=0.95, n_envs=2, n_steps=64)
    agent.learn(128)
    assert agent.num_timesteps == 128


# --------------------------------------------------------------------------- guarded maze


SHORT, LONG, STAY = M.SHORT_ROUTE, M.LONG_ROUTE, M.STAY
_route_policy = M.route_policy


def test_maze_routes_and_their_exact_moments():
    P, R, mu0 = M.guarded_maze()
    short, long_ = _route_policy(SHORT), _route_policy(LONG)
    assert M.route(short) == "short" and M.route(long_) == "long"
    stay = _route_policy(STAY)
    assert M.route(stay) == "none"
    m_s, v_s = T.reward_moments(P, R, mu0, 0.95, short)
    m_l, v_l = T.reward_moments(P, R, mu0, 0.95, long_)
    assert T.reward_moments(P, R, mu0, 0.95, stay) == (0.0, 0.0)
    # the long path only delays the goal: its occupancy there is gamma^10 (arrival at step 10)
    assert m_l == pytest.approx(0.95**9, abs=1e-12) and v_l == pytest.approx(m_l * (1 - m_l), abs=1e-12)
    assert m_s > m_l and v_s > 4 * v_l  # the short path: more reward, far more variance
    # the switch points of the docstring
    assert (m_s - m_l) / (v_s - v_l) == pytest.approx(0.114, abs=5e-4)
    assert m_l / v_l == pytest.approx(2.70, abs=5e-3)


@pytest.mark.parametrize("lam, expected", [(0.0, "short"), (0.1, "short"), (0.3, "long"), (1.0, "long"),
                                           (2.5, "long"), (3.0, "none"), (10.0, "none")])
def test_maze_exact_optimum_per_lambda(lam, expected):
    P, R, mu0 = M.guarded_maze()
    j_star, pi = T.optimum(P, R, mu0, 0.95, lam)
    assert M.route(pi) == expected
    for other in (SHORT, LONG, STAY):  # no route beats the optimum
        assert T.j_lambda(P, R, mu0, 0.95, _route_policy(other), lam) <= j_star + 1e-12


def test_maze_env_catches_at_the_zone_with_the_given_probability():
    env = M.guarded_maze_env(gamma=0.999)
    zone, caught = M.cell_index("Z"), env.observation_space.n - 1
    hits = 0
    for seed in range(2000):
        env.reset(seed=seed)
        for _ in range(2):
            env.step(1)
        s, r, *_ = env.step(1)  # the third step right enters Z
        assert s in (zone, caught) and r == 0.0
        if s == caught:
            hits += 1
            s, r, *_ = env.step(0)
            assert (s, r) == (zone, -20.0)
    assert hits / 2000 == pytest.approx(0.05, abs=0.015)


def test_maze_refuses_bad_parameters():
    with pytest.raises(ValueError, match="catch_prob"):
        M.guarded_maze(catch_prob=1.5)
    with pytest.raises(ValueError, match="penalty"):
        M.guarded_maze(penalty=float("nan"))
    with pytest.raises(ValueError, match="gamma"):
        M.guarded_maze_env(gamma=1.0)


# --------------------------------------------------------------------------- noisy regions


def _noise(env_id: str, x: float, vx: float, n: int, seed: int = 0) -> tuple[np.ndarray, list[bool]]:
    """Reward minus the v5 task's own reward over ``n`` one-step trials from a set state."""
    pytest.importorskip("mujoco")
    env = gym.make(env_id).unwrapped
    env.reset(seed=seed)
    extra, inside = [], []
    for _ in range(n):
        qpos, qvel = env.init_qpos.copy(), env.init_qvel.copy()
        qpos[0], qvel[0] = x, vx
        env.set_state(qpos, qvel)
        _, r, term, _, info = env.step(np.zeros(env.action_space.shape, np.float32))
        base = info["reward_survive"] if "reward_survive" in info else info["reward_forward"] + info["reward_ctrl"]
        extra.append(r - base)
        inside.append(info["in_region"])
    env.close()
    return np.array(extra), inside


@pytest.mark.parametrize("env_id, bonus, std, inside, outside", [
    (NOISY_PENDULUM_ID, 1.0, 2.0, (0.5, 0.0), (-0.5, 0.0)),
    (NOISY_CHEETAH_ID, 0.0, 4.0, (0.0, 3.0), (0.0, 0.0)),
])
def test_noisy_region_adds_bonus_and_noise_inside_only(env_id, bonus, std, inside, outside):
    extra, flags = _noise(env_id, *inside, n=1500)
    assert all(flags)
    assert extra.mean() == pytest.approx(bonus, abs=4 * std / np.sqrt(1500))
    assert extra.std() == pytest.approx(std, rel=0.08)
    extra, flags = _noise(env_id, *outside, n=50)
    assert not any(flags) and np.all(extra == 0.0)


def test_noisy_region_is_reproducible_by_seed():
    a, _ = _noise(NOISY_PENDULUM_ID, 0.5, 0.0, n=20, seed=3)
    b, _ = _noise(NOISY_PENDULUM_ID, 0.5, 0.0, n=20, seed=3)
    c, _ = _noise(NOISY_PENDULUM_ID, 0.5, 0.0, n=20, seed=4)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


@pytest.mark.parametrize("kw, match", [({"noise_std": -1.0}, "noise_std"), ({"bonus": "x"}, "bonus"),
                                       ({"threshold": float("inf")}, "threshold")])
def test_noisy_region_refuses_bad_parameters(kw, match):
    pytest.importorskip("mujoco")
    with pytest.raises(ValueError, match=match):
        gym.make(NOISY_PENDULUM_ID, **kw)


# --------------------------------------------------------------------------- noisy gain


def test_noisy_gain_pays_the_moments_its_optima_are_derived_from():
    from tops.tasks.noisy_gain import NoisyGainEnv

    env, c = NoisyGainEnv(horizon=4000), 0.4
    env.reset(seed=0)
    r = np.array([env.step(np.array([c], np.float32))[1] for _ in range(4000)])
    assert r.mean() == pytest.approx(c, abs=0.03) and (r**2).mean() == pytest.approx(2 * c * c, abs=0.03)
    assert env.step(np.array([5.0], np.float32))[3]  # truncated at the horizon, never terminated
    with pytest.raises(ValueError, match="horizon must be a positive integer"):
        NoisyGainEnv(horizon=0)


@pytest.mark.parametrize("lam, gamma", [(2.0, 0.9), (0.7, 0.99), (0.3, 0.9)])
def test_noisy_gain_optima_maximise_both_objectives_over_deterministic_actions(lam, gamma):
    from tops.tasks.noisy_gain import HORIZON, optima

    c = np.linspace(-1, 1, 200_001)
    s1, s2 = sum(gamma**t for t in range(HORIZON)), sum(gamma ** (2 * t) for t in range(HORIZON))
    step, ret = c - lam * c**2, s1 * c - lam * s2 * c**2  # a deterministic c has Var(r) = c^2
    o = optima(lam, gamma)
    assert o["step_action"] == pytest.approx(c[step.argmax()], abs=1e-4) and o["step_value"] == pytest.approx(step.max())
    assert o["return_action"] == pytest.approx(c[ret.argmax()], abs=1e-4) and o["return_value"] == pytest.approx(ret.max())


def test_noisy_gain_objectives_of_a_deterministic_policy_are_its_closed_form():
    from tops.tasks.noisy_gain import HORIZON, objectives

    class Fixed:
        def act(self, obs):
            return np.full((len(obs), 1), 0.3)

    s1, s2 = sum(0.9**t for t in range(HORIZON)), sum(0.81**t for t in range(HORIZON))
    j, r = objectives(Fixed(), 2.0, 0.9, draws=10)
    assert j == pytest.approx(0.3 - 2 * 0.09) and r == pytest.approx(s1 * 0.3 - 2 * s2 * 0.09)
