"""Runs of one agent conditioned on lam: the CLI's train / evaluate / frontier, final.json's
frontier, lockstep and resume."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from tops.cli import app
from tops.runs import rundir
from tops.runs.train import train, train_seeds

runner = CliRunner()
TRAIN = ["train", "--algo", "tops-npg", "--env", "tops/RiskChain-v0", "--lam-range", "0:10", "--steps", "512",
         "--eval-interval", "256", "--eval-episodes", "4", "--final-eval-episodes", "6", "--quiet",
         "--set", "n_steps=32", "--set", "gamma=0.9"]


def test_train_evaluate_and_frontier_of_one_conditioned_run(tmp_path):
    run = tmp_path / "run"
    res = runner.invoke(app, [*TRAIN, "--out", str(run)])
    assert res.exit_code == 0, res.output
    assert "lam in [0, 10] (shown at 1)" in res.output and "frontier    J_lambda" in res.output
    cfg = rundir.read_config(run)["config"]
    assert cfg["lam_range"] == [0.0, 10.0] and cfg["lam"] == 1.0 and cfg["lam_groups"] == 8
    final = rundir.read_final(run)
    lams = [p["lam"] for p in final["frontier"]]
    assert lams == [0.0, 0.1, 0.3, 1.0, 3.0, 10.0]
    for p in final["frontier"]:  # a tabular task: the policy at each lam, and its evaluation there
        assert np.allclose(np.sum(p["policy"], 1), 1.0) and p["metrics"]["episodes"] == 6
        m = p["metrics"]
        assert m["j_lambda_sigma"] == pytest.approx(m["reward_mean_sigma"] - p["lam"] * m["reward_var_sigma"])

    res = runner.invoke(app, ["evaluate", str(run), "--episodes", "5", "--lam", "0,3,10", "--deterministic"])
    assert res.exit_code == 0, res.output
    header = next(line for line in res.output.splitlines() if line.strip().startswith("lam"))
    assert header.split()[1:] == ["0", "3", "10"]
    j = next(line for line in res.output.splitlines() if line.strip().startswith("j_lambda_sigma")).split()[1:]
    mean = next(line for line in res.output.splitlines() if line.strip().startswith("reward_mean_sigma")).split()[1:]
    assert float(j[0]) == pytest.approx(float(mean[0]), rel=1e-5)  # at lam = 0 J is the mean

    res = runner.invoke(app, ["frontier", str(run), "--out", str(tmp_path / "fig")])
    assert res.exit_code == 0, res.output
    table = (tmp_path / "fig" / "frontier.md").read_text()
    rows = [line for line in table.splitlines() if "one model, lam in [0, 10]" in line and "exact" in line]
    assert len(rows) == 6  # one point per lam of the run's frontier, each scored exactly
    assert "Exact optima of J_lambda on tops/RiskChain-v0" in table
    assert (tmp_path / "fig" / "frontier.png").stat().st_size > 0


@pytest.mark.parametrize("args, message", [
    (["--lam-range", "10:0"], "lam_range must have low < high"),
    (["--lam-range", "x"], "lam_range must be two numbers"),
    (["--lam-range", "0:10", "--set", "lam_range=[0,3]"], "repeats --lam-range"),
    (["--lam-range", "0:10", "--algo", "mvpi-npg"], "lam_range does not apply to mvpi-npg"),
    (["--lam-range", "0:10", "--lam", "11"], "must lie in its lam_range"),
])
def test_bad_conditioning_input_is_refused_with_a_message(tmp_path, args, message):
    base = [a for a in TRAIN if a not in ("--lam-range", "0:10")]
    res = runner.invoke(app, [*base, *args, "--out", str(tmp_path / "r")])
    assert res.exit_code != 0 and message in res.output, res.output
    assert not (tmp_path / "r" / "config.json").exists()


def test_evaluate_refuses_a_lam_the_run_cannot_answer(tmp_path):
    run = tmp_path / "run"
    assert runner.invoke(app, [*TRAIN, "--out", str(run)]).exit_code == 0
    res = runner.invoke(app, ["evaluate", str(run), "--lam", "0,20"])
    assert res.exit_code != 0 and "outside the range this agent was trained on [0, 10]" in res.output
    res = runner.invoke(app, ["evaluate", str(run), "--lam", "1,1"])
    assert res.exit_code != 0 and "--lam must list distinct numbers" in res.output
    plain = tmp_path / "plain"
    base = [a for a in TRAIN if a not in ("--lam-range", "0:10")]
    assert runner.invoke(app, [*base, "--lam", "2", "--out", str(plain)]).exit_code == 0
    res = runner.invoke(app, ["evaluate", str(plain), "--lam", "3"])
    assert res.exit_code != 0 and "trained for lam=2 alone" in res.output


SETTINGS = dict(lam_range=(0.0, 10.0), gamma=0.9, n_envs=4, n_steps=32, eval_interval=256, eval_episodes=4,
                final_eval_episodes=4, progress=False)


def test_conditioned_seeds_in_lockstep_write_what_each_writes_alone(tmp_path):
    train_seeds("tops-ppo", "tops/RiskChain-v0", 512, [0, 1], [tmp_path / "a0", tmp_path / "a1"], **SETTINGS)
    train("tops-ppo", "tops/RiskChain-v0", 512, tmp_path / "b1", seed=1, **SETTINGS)
    assert (tmp_path / "a1" / "evaluations.csv").read_text() == (tmp_path / "b1" / "evaluations.csv").read_text()
    fa, fb = (json.loads((tmp_path / d / "final.json").read_text()) for d in ("a1", "b1"))
    assert fa["frontier"] == fb["frontier"]


def test_a_killed_conditioned_run_resumes_to_the_files_of_an_uninterrupted_one(tmp_path, monkeypatch):
    from tops.runs import train as train_mod

    train("tops-npg", "tops/RiskChain-v0", 768, tmp_path / "whole", seed=2, **SETTINGS)
    calls = {"n": 0}
    real = train_mod.LiveRun.checkpoint

    def dies_after_two(self):
        real(self)
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt

    monkeypatch.setattr(train_mod.LiveRun, "checkpoint", dies_after_two)
    with pytest.raises(KeyboardInterrupt):
        train("tops-npg", "tops/RiskChain-v0", 768, tmp_path / "cut", seed=2, **SETTINGS)
    monkeypatch.setattr(train_mod.LiveRun, "checkpoint", real)
    train_mod.resume(tmp_path / "cut", progress=False)
    for name in ("evaluations.csv",):
        assert (tmp_path / "cut" / name).read_text() == (tmp_path / "whole" / name).read_text()
    assert rundir.read_final(tmp_path / "cut")["frontier"] == rundir.read_final(tmp_path / "whole")["frontier"]


def test_resume_refuses_another_range_and_accepts_the_runs_own(tmp_path):
    run = tmp_path / "run"
    assert runner.invoke(app, [*TRAIN, "--out", str(run)]).exit_code == 0
    res = runner.invoke(app, ["train", "--resume", str(run), "--lam-range", "0:3"])
    assert res.exit_code != 0 and "lam_range=[0.0, 3.0] (the run has [0.0, 10.0])" in res.output, res.output
    res = runner.invoke(app, ["train", "--resume", str(run), "--lam-range", "0:10", "--quiet"])
    assert res.exit_code == 0, res.output


def test_frontier_of_a_conditioned_run_draws_the_per_lam_runs_beside_it(tmp_path):
    from tops.analysis.frontier import beside
    from tops.sweeps.execute import run_sweep

    kw = dict(gamma=0.9, n_steps=16, eval_interval=256, eval_episodes=2, final_eval_episodes=2, progress=False)
    mdp0 = {"instance": 0}
    cond = tmp_path / "study" / "cond"
    train("tops-npg", "tops/RandomMDP-v0", 256, cond, lam_range=(0.0, 10.0), env_kwargs=mdp0, **kw)
    train("tops-npg", "tops/RandomMDP-v0", 256, tmp_path / "study" / "one-run", lam=3.0, env_kwargs=mdp0, **kw)
    train("tops-npg", "tops/RandomMDP-v0", 256, tmp_path / "study" / "other-mdp", lam=3.0,
          env_kwargs={"instance": 1}, **kw)
    train("tops-npg", "tops/RandomMDP-v0", 256, tmp_path / "study" / "cond-2", lam_range=(0.0, 3.0),
          env_kwargs=mdp0, **kw)  # another conditioned run: not a per-lam agent
    (tmp_path / "study" / "notes").mkdir()
    for budget in (256, 512):  # the same contender at two budgets, each a sweep over lam and two MDPs
        spec = {"name": f"b{budget}", "algos": ["tops-npg"], "envs": ["tops/RandomMDP-v0"], "seeds": 1,
                "steps": budget, "eval_interval": 256, "eval_episodes": 2, "final_eval_episodes": 2,
                "settings": {"gamma": 0.9, "n_steps": 16}, "grid": {"env_kwargs": [mdp0, {"instance": 2}], "lam": [0.0, 3.0]}}
        run_sweep(spec, tmp_path / "study" / f"single-{budget}", workers=1, report=lambda _: None)
    study = (tmp_path / "study").resolve()
    found = [study / n for n in ("one-run", "single-256", "single-512")]
    assert beside(cond) == found
    assert beside(study / "single-256") == []  # not conditioned: nothing to add
    assert beside(next((study / "single-256" / "runs").iterdir())) == []

    res = runner.invoke(app, ["frontier", str(cond), "--out", str(tmp_path / "fig")])
    assert res.exit_code == 0, res.output
    assert "with the per-lam runs beside it" in res.output and all(str(d) in res.output for d in found)
    table = (tmp_path / "fig" / "frontier.md").read_text()
    assert "instance=1" not in table and "instance=2" not in table  # only the conditioned run's MDP
    for label in ("[single-256]", "[single-512]"):  # two budgets stay two contenders
        assert len([line for line in table.splitlines() if label in line and line.endswith("| exact |")]) == 2
    one = next((study / "single-256" / "runs").iterdir())  # named, and inside a sweep found beside
    res = runner.invoke(app, ["frontier", str(cond), "--with", str(one), "--out", str(tmp_path / "twice")])
    assert res.exit_code == 2 and "reached twice" in res.output, res.output
    res = runner.invoke(app, ["frontier", str(cond), "--alone", "--out", str(tmp_path / "alone")])
    assert res.exit_code == 0 and "beside it" not in res.output
    assert "[single-256]" not in (tmp_path / "alone" / "frontier.md").read_text()


def test_every_lam_of_one_evaluation_meets_the_same_env_and_action_draws(tmp_path):
    run = tmp_path / "run"
    assert runner.invoke(app, [*TRAIN, "--out", str(run)]).exit_code == 0

    def columns(lams):
        res = runner.invoke(app, ["evaluate", str(run), "--episodes", "7", "--lam", lams])  # stochastic policy
        assert res.exit_code == 0, res.output
        rows = {line.split()[0]: line.split()[1:] for line in res.output.splitlines() if line.strip()}
        return dict(zip(rows["lam"], zip(*(rows[k] for k in ("return_mean", "reward_mean", "episode_length")))))

    together = columns("0,3,10")
    for lam in ("0", "3", "10"):  # each column is that lam alone
        assert columns(lam)[lam] == together[lam]
    from tops.runs.train import load_run

    agent = load_run(run)
    a, b = agent.evaluate_lams([3.0, 3.0], 7)
    assert a == b  # the same lam twice: the same draws, not the next ones
    assert load_run(run).evaluate_lams([3.0], 7) == [a]  # alone, from the same state
    assert agent.evaluate_lams([3.0], 7) != [a]  # a later call goes on from where the last one ended
