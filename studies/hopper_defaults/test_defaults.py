"""The Hopper defaults check: its table from runs.jsonl, and one run of a contender."""

from __future__ import annotations

import json

import pytest

from studies.hopper_defaults import defaults as H


def test_the_table_has_each_seed_and_the_mean_and_median_of_complete_rows(tmp_path):
    log = tmp_path / "runs.jsonl"
    lines = [{"contender": H.SB3, "seed": s, "steps": 100, "return_mean": v} for s, v in enumerate([10, 40, 20])]
    lines += [{"contender": "net=mlp", "seed": 0, "steps": 100, "return_mean": 7.4},
              {"contender": "net=mlp", "seed": 1, "steps": 999, "return_mean": 1e6}]  # another budget: left out
    log.write_text("\n".join(map(json.dumps, lines)) + "\n")
    rows = H.table(log, seeds=3, steps=100).splitlines()
    assert rows[0] == "| contender | seed 0 | 1 | 2 | mean | median |"
    assert rows[2] == "| SB3 PPO, its defaults | 10 | 40 | 20 | 23 | 20 |"
    assert rows[3] == "| defaults with `net=\"mlp\"` | 7 | | | | |"
    assert len(rows) == 4  # contenders without runs are left out


def test_a_contender_runs_and_is_scored_on_the_fixed_evaluation_seeds():
    r = H.run_contender(("target_kl=None", 0, 2048))
    assert set(r) == {"contender", "seed", "steps", "return_mean", "seconds"} and r["return_mean"] > 0
    with pytest.raises(ValueError, match="unknown contender 'sb3'"):
        H.run_contender(("sb3", 0, 2048))
