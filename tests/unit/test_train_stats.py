"""Typed training statistics: flattened in field order with what does not apply left out, the
leading columns derived from the types, and every statistic an algorithm logs declared by one."""

from __future__ import annotations

import dataclasses
import math

import pytest

import tops
from tops import train_stats as S


def test_a_nested_actor_update_is_flattened_in_place_and_none_is_left_out():
    actor = S.ActorStats(kl=0.01, entropy=1.2, step_fraction=0.5)
    stats = S.MVPIStats(y=0.3, critic_loss=2.0, actor=actor, inner_iterations=4, last_gain=0.1, kl_to_sampling=0.02)
    assert list(stats.as_dict().items()) == [("y", 0.3), ("critic_loss", 2.0), ("kl", 0.01), ("entropy", 1.2),
                                            ("step_fraction", 0.5), ("inner_iterations", 4), ("last_gain", 0.1),
                                            ("kl_to_sampling", 0.02)]
    assert S.EpisodicStats(y=1.0).as_dict() == {"y": 1.0, "batch_episodes": 0.0}
    assert S.ActorStats(entropy=0.7).as_dict() == {"entropy": 0.7}
    assert math.isnan(S.MVPIStats(y=0.0, critic_loss=0.0).as_dict()["last_gain"])  # NaN is a value, not None


def test_the_leading_columns_are_the_fields_marked_leading_in_declaration_order():
    assert S.TRAIN_FIELDS == ("y", "critic_loss", "kl", "entropy", "episode_return_mean", "episodes")
    assert S._leading_fields(S.EpisodeStats, S.UpdateStats) == ("episode_return_mean", "episodes", "y")


def _declared() -> set[str]:
    names = set()
    for cls in vars(S).values():
        if isinstance(cls, type) and dataclasses.is_dataclass(cls):
            names |= {f.name for f in dataclasses.fields(cls)
                      if not (isinstance(f.type, str) and "Stats" in f.type)}  # nested stats flatten away
    return names


@pytest.mark.parametrize("algo,env", [("tops-npg", "CartPole-v1"), ("tops-ppo", "Pendulum-v1"),
                                      ("mvpi-npg", "CartPole-v1"), ("varac-ppo", "Pendulum-v1"),
                                      ("mvp", "CartPole-v1"), ("tops-global-npg", "tops/RiskChain-v0"),
                                      ("npg", "Pendulum-v1"), ("ppo", "CartPole-v1")])
def test_every_statistic_an_algorithm_logs_is_a_declared_field(algo, env):
    agent = tops.make(algo, env, n_envs=2, n_steps=64, **({"global_candidate_batches": 1, "global_grid": 2}
                                                          if "global" in algo else {}))
    agent.learn(512)
    logged = set(agent.last_stats)
    assert {"y"} <= logged and logged <= _declared(), logged - _declared()
