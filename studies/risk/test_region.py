"""The noisy-region table: a saved policy played on its own env, the region read from the env."""

from __future__ import annotations

import pytest

from studies.risk.region import play, region_table
from tops.sweeps.execute import run_sweep

ENV = "tops/NoisyInvertedPendulum-v0"


def _sweep(out, threshold):
    spec = {"algos": ["tops-npg"], "envs": [ENV], "seeds": 1, "steps": 256, "eval_interval": 256,
            "eval_episodes": 2, "final_eval_episodes": 2,
            "settings": {"lam": 0.5, "n_steps": 128, "env_kwargs": {"threshold": threshold, "bonus": 1.0, "noise_std": 0.0}}}
    run_sweep(spec, out, report=lambda _: None)
    return next((out / "runs").iterdir())


def test_a_region_everywhere_pays_its_bonus_on_every_step_but_the_fall(tmp_path):
    # threshold far left: every step is in the region but the one the pole falls on, which pays 0;
    # the others pay 1 + bonus 1, so the return is twice the steps in the region
    p = play(_sweep(tmp_path, -1e9), episodes=3)
    assert p.episodes == 3 and 0 < p.share < 1
    assert p.return_mean * p.episodes == pytest.approx(2 * p.share * p.steps)
    assert p.steps - round(p.share * p.steps) == 3  # one fall per episode (none reach the time limit)


def test_no_step_is_in_a_region_out_of_reach_and_the_table_counts_runs_without_weights(tmp_path):
    run = _sweep(tmp_path / "far", 1e9)
    assert play(run, episodes=2).share == 0.0
    table = region_table(tmp_path / "far", episodes=2)
    assert f"| {ENV} | tops-npg | 0.5 | 1 | 0.000 (min 0.000, max 0.000) |" in table
    assert "0 finished runs without saved weights left out" in table
    (run / "model.pt").unlink()
    assert "1 finished runs without saved weights left out" in region_table(tmp_path / "far", episodes=2)
    with pytest.raises(ValueError, match="kept no weights"):
        play(run, episodes=2)


def test_a_task_without_a_region_is_named(tmp_path):
    spec = {"algos": ["tops-npg"], "envs": ["InvertedPendulum-v5"], "seeds": 1, "steps": 128, "eval_interval": 128,
            "eval_episodes": 1, "final_eval_episodes": 1, "settings": {"n_steps": 128}}
    run_sweep(spec, tmp_path, report=lambda _: None)
    with pytest.raises(ValueError, match="not a noisy-region task"):
        play(next((tmp_path / "runs").iterdir()), episodes=1)
