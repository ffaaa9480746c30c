"""The SB3 reference runs: evaluated through tops' loop on a tops run's evaluation envs, written
as a sweep directory tops reads, and refused where they would mix evaluations."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from tops.runs import sweepdir  # noqa: E402
from studies.sb3_reference.reference import evaluate_model, reference_runs  # noqa: E402


class Still:
    """An SB3-like model that always pushes with force 0."""

    def __init__(self, env_id):
        env = gym.make(env_id)
        self.observation_space, self.action_space = env.observation_space, env.action_space
        env.close()

    def predict(self, obs, deterministic=False):
        return np.zeros((len(obs), *self.action_space.shape), dtype=np.float32), None


def test_an_sb3_model_is_scored_on_the_episodes_a_plain_loop_plays_from_the_same_seeds():
    env_id, seed = "InvertedPendulum-v5", 12345
    m = evaluate_model(Still(env_id), env_id, 0.0, 3, seed, lam=0.0, gamma=0.99)
    returns = []
    for i in range(3):  # env i of the evaluation starts from seed + i, as tops' vector envs do
        env = gym.make(env_id)
        env.reset(seed=seed + i)
        total, done = 0.0, False
        while not done:
            _, r, term, trunc, _ = env.step(np.zeros(1, dtype=np.float32))
            total, done = total + r, term or trunc
        returns.append(total)
        env.close()
    assert m["episodes"] == 3 and m["return_mean"] == pytest.approx(np.mean(returns))


def test_reference_runs_write_a_sweep_that_tops_reads_and_skip_what_is_finished(tmp_path):
    said = []
    kw = dict(eval_interval=1024, eval_episodes=2, final_episodes=2, workers=1, report=said.append)
    reference_runs(tmp_path, ["Pendulum-v1"], [0], 2048, **kw)
    (run,) = sweepdir.sweep_runs(tmp_path)
    res = run.result()
    assert res.excluded is None and [r.kind for r in res.rows] == ["periodic", "periodic", "final"]
    assert run.label == "sb3-ppo" and json.loads((run.dir / "config.json").read_text())["seeding"] == "independent"
    reference_runs(tmp_path, ["Pendulum-v1"], [0], 2048, **kw)
    assert said[-1] == "1 runs: 1 already done, 0 to run"


def test_runs_evaluated_under_other_seeding_and_value_scale_without_tops_are_refused(tmp_path):
    (tmp_path / "runs").mkdir()
    (tmp_path / "sweep.json").write_text(json.dumps({"spec": {"name": "sb3-ppo"}, "runs": []}))  # made before
    with pytest.raises(ValueError, match="evaluated under seeding='offset'"):
        reference_runs(tmp_path, ["Pendulum-v1"], [0], 2048, report=lambda s: None)
    with pytest.raises(ValueError, match="value_scale.*tops=True"):
        reference_runs(tmp_path / "b", ["Pendulum-v1"], [0], 2048, value_scale=0.01, report=lambda s: None)


@pytest.mark.parametrize("lam", [0.0, 1.0])
def test_the_gradient_split_measures_two_gradients_and_their_sum(lam):
    from studies.sb3_reference.reference import gradient_split, split_lines

    rows, clip = gradient_split("Pendulum-v1", lam, 2048, 0)
    assert [r[0] for r in rows] == [2048] and clip == 0.5
    for _, p, v, joint, _ in rows:
        assert 0 < joint <= p + v + 1e-6 and joint >= abs(p - v) - 1e-6  # the triangle inequality
    line = split_lines("Pendulum-v1", lam, [(10, 0.2, 3.0, 2.0, 1.0)], clip)[0]
    assert "clip_factor=0.25 policy_grad_after_clip=0.05" in line


def test_the_sb3_reference_script_writes_a_sweep_that_tops_reads(tmp_path):
    """studies/sb3_reference/run.py (the SB3 runs beside tops' in docs/) with the TOPS wrapper: a sweep
    directory whose runs tops reads, evaluated on raw rewards through tops' own evaluation loop; a
    re-run skips them. (Without --tops the same code runs without the wrapper.)"""
    import json
    import subprocess
    import sys
    from pathlib import Path

    from tops.runs.sweepdir import sweep_runs

    root = Path(__file__).resolve().parents[2]
    cmd = [sys.executable, "-m", "studies.sb3_reference.run", "--out", str(tmp_path), "--envs", "Pendulum-v1", "--seeds", "0",
           "--steps", "2048", "--eval-interval", "1024", "--eval-episodes", "2", "--final-episodes", "3",
           "--workers", "1", "--tops", "--lam", "1.0"]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=root)
    assert out.returncode == 0, out.stderr[-3000:]
    (run,) = sweep_runs(tmp_path)
    assert run.label == "sb3-ppo-tops"
    res = run.result()
    assert res.excluded is None
    m = res.final.eval
    assert m["episodes"] == 3 and m["episode_length"] == 200  # Pendulum's time limit, whole episodes
    assert -16.3 * 200 <= m["return_mean"] <= 0.0  # raw rewards (r~ at lam = 1 would fall far below)
    assert json.loads((tmp_path / "runs" / run.name / "config.json").read_text())["tops"] is True
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=root)
    assert again.returncode == 0 and "1 already done, 0 to run" in again.stdout
