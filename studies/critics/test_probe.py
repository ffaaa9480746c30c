"""The critic-signal probe: its correlation, its rollouts' common random numbers, its summaries,
and one small probe end to end."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from studies.critics import probe as P


def test_corr_is_pearsons_and_nan_for_a_constant():
    x = np.array([1.0, 2.0, 4.0, 3.0])
    assert P.corr(x, 2 * x + 1) == pytest.approx(1.0)
    assert P.corr(x, -x) == pytest.approx(-1.0)
    assert P.corr(x, np.array([0.5, 0.1, 0.9, 0.3])) == pytest.approx(np.corrcoef(x, [0.5, 0.1, 0.9, 0.3])[0, 1])
    assert math.isnan(P.corr(x, np.ones(4)))


def test_summarise_takes_medians_over_all_batches_and_each_quarter():
    rows = [{"step": s, "c": float(s)} for s in (100, 200, 300, 400, 500, 600, 700, 800)]
    out = P.summarise(rows, 800)
    assert out["median"]["c"] == 450.0
    assert out["median_by_steps"] == {"0-200": {"c": 150.0}, "200-400": {"c": 350.0},
                                      "400-600": {"c": 550.0}, "600-800": {"c": 750.0}}


def test_a_small_probe_writes_its_rows_and_a_truth_whose_rollouts_share_their_randomness(tmp_path):
    s = P.probe("InvertedPendulum-v5", 0, 2048, ["expected"], states=3, rollouts=2, horizon=5, out=tmp_path)
    d = tmp_path / "InvertedPendulum-v5-s0"
    summary = json.loads((d / "summary.json").read_text())
    assert summary == json.loads(json.dumps(s)) and summary["steps"] == 2048
    header = (d / "probe.csv").read_text().splitlines()[0]
    assert header == "step,expected:corr,expected:corr_td"
    assert set(summary["ground_truth"]) == {"truth_reliability", "truth_spread", "expected:truth_corr",
                                            "expected:truth_sign", "expected:spread"}
    # common random numbers: a branch's value depends on its first action and its seed alone
    agent, _, _ = P.train("InvertedPendulum-v5", 0, 2048, [])
    from tops.envs.factory import env_factory

    env = env_factory("InvertedPendulum-v5", {}, agent.cfg.action_noise)()
    env.reset(seed=1)
    state = (env.unwrapped.data.qpos.copy(), env.unwrapped.data.qvel.copy())
    a = np.array([0.3], dtype=np.float32)
    v1, v2 = (P.rollout_value(agent, env, state, a, 7, 20) for _ in range(2))
    assert v1 == v2 and v1 != P.rollout_value(agent, env, state, -a, 7, 20)
    env.close()
    agent.close()


def test_a_shadow_names_its_target_hold_and_step_size():
    assert P.shadow_settings("expected") == {"td_target": "expected"}
    assert P.shadow_settings("expected@epoch:0.01") == {"td_target": "expected", "td_hold": "epoch", "critic_lr": 0.01}
    assert P.shadow_settings("lambda:1e-3") == {"td_target": "lambda", "critic_lr": 1e-3}
    with pytest.raises(ValueError, match="must be a number"):
        P.shadow_settings("expected:fast")
    with pytest.raises(ValueError, match="td_hold must be one of"):
        P.train("InvertedPendulum-v5", 0, 0, ["expected@forever"])
