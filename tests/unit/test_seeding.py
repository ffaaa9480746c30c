"""Where a run's random streams start (tops.seeding): independent across seeds and streams, the
old offsets kept exactly, and the setting recorded so that old runs count as made otherwise."""

from __future__ import annotations

import json

import numpy as np
import pytest

import tops
from tops.config import MAX_ENVS, Config
from tops.seeding import STREAMS, stream_seed


def test_the_offset_scheme_is_the_earlier_releases_arithmetic():
    s = 7
    earlier = [k for k in STREAMS if k != "lam-draws"]  # conditioned runs came after the scheme was replaced
    assert [stream_seed(s, k, "offset") for k in earlier] == [7, 7, 7, 10_007, 10_007, 8]
    assert stream_seed(s, "train-envs", "offset", 3) == 3007
    assert stream_seed(s, "eval-envs", "offset", 20) == 10_027
    assert stream_seed(s, "eval-rounds", "offset", 2) == 10_007 + 2 * 7919


def test_independent_streams_of_neighbouring_seeds_are_far_apart():
    # every stream a vector of up to MAX_ENVS envs could start: seeds 0-199, indices 0-99
    starts = np.array(sorted(stream_seed(s, k, index=i) for s in range(200) for k in STREAMS for i in range(100)),
                      dtype=np.uint64)
    assert len(starts) == 200 * len(STREAMS) * 100
    assert int(np.diff(starts).min()) > MAX_ENVS  # no two vectors of envs share an env's seed
    assert int(starts.max()) < 2**63  # within torch's and NumPy's seed range
    # the offsets it replaces overlapped at once: seed 1's evaluation envs were seed 0's, shifted by one
    assert stream_seed(1, "eval-rounds", "offset") - stream_seed(0, "eval-rounds", "offset") == 1


def test_neighbouring_seeds_evaluate_on_other_initial_states_only_under_independent_seeding():
    def first_states(seed, seeding):
        agent = tops.make("ppo", "Pendulum-v1", seed=seed, seeding=seeding)
        _, _, start = agent.eval_setup(10, None, None)
        return agent._eval_envs.reset(start)

    old = [first_states(s, "offset") for s in (3, 4)]
    np.testing.assert_array_equal(old[0][1:], old[1][:-1])  # the overlap the new scheme removes
    new = [first_states(s, "independent") for s in (3, 4)]
    rows = np.concatenate(new)
    assert len(np.unique(rows, axis=0)) == len(rows)


def test_the_scheme_decides_the_weights_and_a_run_is_reproducible_under_each():
    def weights(seeding):
        agent = tops.make("tops-ppo", "Pendulum-v1", seed=5, seeding=seeding, n_steps=64)
        return np.concatenate([p.detach().numpy().ravel() for p in agent.policy.parameters()])

    np.testing.assert_array_equal(weights("independent"), weights("independent"))
    np.testing.assert_array_equal(weights("offset"), weights("offset"))
    assert not np.array_equal(weights("independent"), weights("offset"))


def test_bad_seeding_names_what_is_accepted():
    with pytest.raises(ValueError, match="seeding.*independent.*offset"):
        tops.make("ppo", "Pendulum-v1", seeding="shifted")
    with pytest.raises(ValueError, match="unknown random stream 'env'"):
        stream_seed(0, "env")
    with pytest.raises(ValueError, match="non-negative integer"):
        stream_seed(0, "eval-envs", index=-1)


def test_a_config_saved_before_the_setting_existed_loads_with_the_offsets_it_ran_with():
    saved = Config().to_dict()
    assert saved["seeding"] == "independent"
    del saved["seeding"]
    assert Config.from_dict(json.loads(json.dumps(saved))).seeding == "offset"
    assert Config.from_dict({**saved, "seeding": "independent"}).seeding == "independent"
