"""The study budget estimate: a finished run's cost per env step, priced over the env steps a
planned protocol implies (numbers worked out by hand)."""

from __future__ import annotations

import json

import pytest

from tops.sweeps import budget
from tops.runs.rundir import Row, write_rows, write_timing
from tops.sweeps.spec import expand


def _sweep(tmp_path, lengths_by_seed: dict, seconds_by_seed: dict):
    spec = {"algos": ["ppo"], "envs": ["CartPole-v1"], "seeds": len(lengths_by_seed), "steps": 200}
    runs = expand(spec)
    (tmp_path / "sweep.json").write_text(json.dumps({"spec": spec, "runs": [r.__dict__ for r in runs]}))
    for r in runs:
        d = tmp_path / "runs" / r.name
        d.mkdir(parents=True)
        lengths = lengths_by_seed[r.seed]
        rows = [Row(step, "periodic" if step < 200 else "final", {"episode_length": n, "episodes": 2.0 if step < 200 else 4.0})
                for step, n in lengths]
        write_rows(d, rows)
        write_timing(d, [(200, seconds_by_seed[r.seed], 1.0)])
    return runs


def test_a_run_is_priced_at_its_cost_per_env_step_over_the_planned_env_steps(tmp_path):
    # seed 0 evaluates at 0, 100 (2 episodes each) and 200 (4 episodes): lengths 10, 20, 50
    runs = _sweep(tmp_path, {0: [(0, 10.0), (100, 20.0), (200, 50.0)]}, {0: 84.0})
    cost = budget.run_cost(budget.sweepdir.sweep_runs(tmp_path)[0])
    assert cost.train_steps == 200 and cost.eval_env_steps == 2 * 10 + 2 * 20 + 4 * 50  # 260
    assert cost.seconds_per_env_step == pytest.approx(84.0 / 460)
    assert [cost.length_at(s) for s in (0, 99, 100, 150, 200, 10**6)] == [10, 10, 20, 20, 50, 50]
    # planned: 400 steps, 3 episodes every 100 (at 0, 100, 200, 300), 5 at the end
    plan = budget.Protocol(400, 100, 3, 5)
    assert plan.env_steps(cost) == 400 + 3 * (10 + 20 + 50 + 50) + 5 * 50  # 1040
    est = budget.estimate(tmp_path, plan)
    assert est == {("CartPole-v1", "ppo"): pytest.approx(84.0 / 460 * 1040)}
    assert budget.estimate(tmp_path, plan, speedup=2.0)[("CartPole-v1", "ppo")] == pytest.approx(84.0 / 460 * 520)
    assert budget.hours(est, 10, cores=2) == pytest.approx(10 * 84.0 / 460 * 1040 / 3600 / 2)
    assert budget.hours(est, {"ppo": 3}) == pytest.approx(3 * 84.0 / 460 * 1040 / 3600)
    assert runs[0].label == "ppo"


def test_the_estimate_is_the_median_over_a_pairs_runs(tmp_path):
    same = [(0, 10.0), (100, 10.0), (200, 10.0)]  # 200 + 80 eval steps
    _sweep(tmp_path, {0: same, 1: same, 2: same}, {0: 28.0, 1: 56.0, 2: 280.0})
    plan = budget.Protocol(200, 100, 2, 4)  # the same protocol: the median run's own seconds
    assert budget.estimate(tmp_path, plan)[("CartPole-v1", "ppo")] == pytest.approx(56.0)


def test_bad_plans_and_missing_runs_are_refused(tmp_path):
    _sweep(tmp_path, {0: [(0, 10.0), (200, 10.0)]}, {0: 10.0})
    for bad in (dict(steps=0), dict(eval_interval=-1), dict(eval_episodes=-1), dict(final_episodes=1.5)):
        with pytest.raises(ValueError, match=next(iter(bad))):
            budget.Protocol(**{**dict(steps=10, eval_interval=5, eval_episodes=1, final_episodes=1), **bad})
    plan = budget.Protocol(10, 5, 1, 1)
    with pytest.raises(ValueError, match="speedup"):
        budget.estimate(tmp_path, plan, speedup=0.0)
    with pytest.raises(ValueError, match="no finished runs to price npg on CartPole-v1"):
        budget.estimate(tmp_path, plan, labels=["ppo", "npg"], envs=["CartPole-v1"])
    for d in (tmp_path / "runs").iterdir():
        (d / "timing.csv").unlink()
    with pytest.raises(ValueError, match="not a finished run"):
        budget.estimate(tmp_path, plan)
