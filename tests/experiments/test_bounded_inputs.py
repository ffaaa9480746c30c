"""Bounded work from small input: sizes, depths and shared references are checked before they are
allocated or walked, each refused in one line that states the limit."""

from __future__ import annotations

import pytest
import torch
from typer.testing import CliRunner

import tops
from tests.experiments.test_faults import assert_one_error_line
from tops.cli import app
from tops.cli_args import MAX_LOCKSTEP_SEEDS, parse_seeds
from tops.persist import MAX_MODEL_DEPTH, read_model


def _cli(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


@pytest.mark.parametrize("args, words", [
    (["train", "--seeds", "0-100000000"], ["more than 256 seeds", "tops sweep"]),
    (["train", "--seeds", "0-200,300-400"], ["more than 256 seeds"]),
    (["sweep", "--algo", "tops-npg", "--env", "CartPole-v1", "--seeds", "1000000000"],
     ["expands to 1000000000 runs", "--max-runs"]),
    (["verify", "--instances", "100000000"], ["runs, more than 100,000", "--instances"]),
    (["verify", "--instances", "0"], ["instances must be a positive integer"]),
    (["train", "--set", "net=mlp", "--set", "hidden=[65536,65536]"], ["4,294,967,296 weights between two layers"]),
    (["train", "--set", "hidden=64"], ["hidden must be a list of layer widths such as [64, 64]"]),
    (["train", "--set", "hidden=[64,0]"], ["hidden must be a non-empty tuple of integers in [1, 65536]"]),
    (["train", "--set", "hidden=" + "[" * 20000 + "]" * 20000], ["nests deeper than JSON can be read"]),
])
def test_oversized_input_is_refused_before_it_is_allocated(tmp_path, args, words):
    assert_one_error_line(_cli(*args, "--out", tmp_path / "out") if args[0] != "verify" else
                          _cli(*args, "--plot", tmp_path / "v.png"), *words)
    assert not (tmp_path / "out").exists()


def test_the_largest_seed_range_one_process_takes_is_accepted():
    assert parse_seeds(f"0-{MAX_LOCKSTEP_SEEDS - 1}") == list(range(MAX_LOCKSTEP_SEEDS))
    with pytest.raises(ValueError, match="distinct seeds"):
        parse_seeds("5-3")  # an empty range names no seed


@pytest.mark.parametrize("depth, words", [(5000, "nests deeper than 50 levels at line 2"), (60, "nests deeper")])
def test_a_deeply_nested_sweep_file_is_one_line(tmp_path, depth, words):
    f = tmp_path / "deep.yaml"
    f.write_text("name: x\nalgos: " + "[" * depth + "]" * depth + "\n")
    assert_one_error_line(_cli("sweep", f, "--out", tmp_path / "sw"), words)


def test_a_sweep_file_of_ordinary_depth_still_reads(tmp_path):
    f = tmp_path / "ok.yaml"
    f.write_text("name: x\nalgos: [tops-npg]\nenvs: [CartPole-v1]\nsteps: 256\nseeds: 1\n"
                 "settings: {env_kwargs: {max_episode_steps: 50}}\ngrid: {lam: [0.0, 1.0]}\n")
    from tops.sweeps.spec import expand, load_sweep

    assert len(expand(load_sweep(f))) == 2


@pytest.fixture(scope="module")
def base_payload(tmp_path_factory):
    path = tmp_path_factory.mktemp("m") / "base.pt"
    tops.make("tops-ppo", "CartPole-v1", n_envs=2, n_steps=64).save(path)
    return read_model(path)


def _crafted(tmp_path, payload, extra):
    import sys

    path, limit = tmp_path / "model.pt", sys.getrecursionlimit()
    sys.setrecursionlimit(100_000)  # as a crafter would, to write what pickle nests this deep
    try:
        torch.save({**payload, "extra": extra}, path)  # its hash no longer matters: the walk stops first
    finally:
        sys.setrecursionlimit(limit)
    return path


def test_a_small_model_file_of_shared_references_is_refused_not_walked_for_ever(tmp_path, base_payload):
    x = [1.0] * 10
    for _ in range(8):  # 1e8 values reached through 80 KB of shared references
        x = [x] * 10
    path = _crafted(tmp_path, base_payload, {"x": x})
    assert path.stat().st_size < 200_000
    with pytest.raises(ValueError, match="reach more than 2,000,000 values \\(shared references\\?\\)"):
        tops.load(path)


def test_a_deeply_nested_model_file_is_refused_by_load_and_named_by_the_cli(tmp_path, base_payload):
    d = 1.0
    for _ in range(20_000):
        d = [d]
    path = _crafted(tmp_path, base_payload, {"x": d})
    with pytest.raises(ValueError, match=f"nest deeper than {MAX_MODEL_DEPTH} levels"):
        tops.load(path)
    run = tmp_path / "run"
    run.mkdir()
    path.rename(run / "model.pt")
    res = _cli("train", "--resume", run)  # no config.json: named as such, before the model is read
    assert res.exit_code != 0 and "Traceback" not in res.output


def test_a_model_of_ordinary_nesting_still_loads(tmp_path, base_payload):
    path = tmp_path / "m.pt"
    tops.make("tops-npg", "CartPole-v1", n_envs=2, n_steps=64).save(path, extra={"rows": [{"a": [[1.0]]}]})
    assert tops.load(path).cfg.algo == "tops-npg"



def _wide(obs_dim, n_actions=2):
    """An env whose observation (or action set) makes a network's first layer too big to allocate."""
    import functools

    import gymnasium as gym
    import numpy as np

    class Env(gym.Env):
        observation_space = gym.spaces.Box(-1.0, 1.0, (obs_dim,), np.float32)
        action_space = gym.spaces.Discrete(n_actions)

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            return np.zeros(obs_dim, np.float32), {}

        def step(self, action):
            return np.zeros(obs_dim, np.float32), 0.0, False, False, {}

    return functools.partial(Env)


@pytest.mark.parametrize("obs_dim, n_actions, settings", [
    (60_000, 2, {"net": "mlp", "hidden": (1024, 64)}), (60_000, 2, {"width": 1024}),  # the observation
    (4, 60_000, {"net": "mlp", "hidden": (1024, 64)})])  # the one-hot actions of a Discrete policy's input
def test_a_first_layer_too_big_for_the_task_is_refused_before_it_is_allocated(obs_dim, n_actions, settings):
    with pytest.raises(ValueError, match=f"first layer would hold {obs_dim + n_actions:,} x 1,024 ") as err:
        tops.make("tops-npg", _wide(obs_dim, n_actions), n_envs=1, n_steps=8, **settings)
    assert "smaller observation encoding or a narrower" in str(err.value)
    tops.make("tops-npg", _wide(600), n_envs=1, n_steps=8, net="mlp", hidden=(1024, 64))  # a large layer that fits
