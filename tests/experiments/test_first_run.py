"""What a user sees of a run: the summary ``tops train`` prints at the end, a progress total that
is the step count the run really reaches, and ``tops plot`` of a run directory."""

from __future__ import annotations

import json
import sys

import pytest
from typer.testing import CliRunner

from tops.analysis.summary import run_summary, seeds_summary
from tops.cli import app
from tops.runs.train import budget_end

runner = CliRunner()
TINY = ["--env", "tops/RiskChain-v0", "--lam", "1", "--steps", "300", "--eval-interval", "200",
        "--eval-episodes", "2", "--final-eval-episodes", "3", "--set", "gamma=0.9", "--set", "n_envs=2",
        "--set", "n_steps=64", "--quiet"]


def test_a_budget_ends_at_the_first_whole_batch_at_or_past_it():
    assert [budget_end(s, 128) for s in (1, 127, 128, 129, 300, 384)] == [128, 128, 128, 256, 384, 384]


def test_train_prints_a_summary_of_the_final_evaluation_and_plot_draws_the_run(tmp_path):
    run = tmp_path / "run"
    res = runner.invoke(app, ["train", "--algo", "tops-npg", *TINY, "--out", str(run)])
    assert res.exit_code == 0, res.output
    final = json.loads((run / "final.json").read_text())
    assert final["steps"] == budget_end(300, 2 * 64) == 384  # what the progress bar counts to
    m = final["metrics"]
    assert f"run directory: {run}" in res.output
    assert "tops-npg on tops/RiskChain-v0, seed 0, lam 1: 384 steps" in res.output
    assert f"return      {m['return_mean']:.4g} +- {m['return_std']:.3g}" in res.output
    assert f"J_lambda    {m['j_lambda_sigma']:.4g} = mean - 1 x variance" in res.output
    drawn = runner.invoke(app, ["plot", str(run), "--out", str(tmp_path / "fig")])
    assert drawn.exit_code == 0, drawn.output
    assert (tmp_path / "fig" / "return_mean.png").stat().st_size > 0
    table = (tmp_path / "fig" / "final_table.md").read_text()
    assert "tops-npg" in table and "tops/RiskChain-v0" in table


def test_several_seeds_print_a_line_each_and_their_median(tmp_path):
    res = runner.invoke(app, ["train", "--algo", "tops-ppo", *TINY, "--seeds", "0-1", "--out", str(tmp_path / "s")])
    assert res.exit_code == 0, res.output
    dirs = [tmp_path / "s" / f"seed-{s}" for s in (0, 1)]
    assert seeds_summary(dirs) in res.output
    returns = [json.loads((d / "final.json").read_text())["metrics"]["return_mean"] for d in dirs]
    assert f"{'median':>6} {sum(returns) / 2:>10.4g}" in res.output


def test_a_summary_and_a_plot_refuse_what_is_not_a_finished_run(tmp_path):
    with pytest.raises(ValueError, match="not a finished run"):
        run_summary(tmp_path)
    res = runner.invoke(app, ["plot", str(tmp_path)])
    assert res.exit_code != 0 and "neither a sweep directory" in res.output


def test_predict_is_act_with_sb3s_signature():
    import numpy as np

    import tops

    agent = tops.make("tops-ppo", "Pendulum-v1", n_envs=1, n_steps=64)
    obs = np.zeros((3, 3), np.float32)
    actions, state = agent.predict(obs, deterministic=True)
    assert state is None and actions.shape == (3, 1)
    np.testing.assert_array_equal(actions, agent.act(obs, deterministic=True))
    single, _ = agent.predict(obs[0], episode_start=np.array([True]), deterministic=True)
    assert single.shape == (1,)
    with pytest.raises(ValueError, match="not recurrent"):
        agent.predict(obs, state=(np.zeros(1),))


def test_the_help_shows_whole_option_names_defaults_and_every_preset():
    from tops.cli import preset_names

    train = runner.invoke(app, ["train", "--help"], terminal_width=80).output
    assert "--final-eval-episodes <int>" in train  # not cut short at 80 columns
    assert "tops[tensorboard]" in train  # brackets are text, not markup
    assert "[default: 1; npg and ppo fix 0]" in " ".join(train.split())
    sweep = " ".join(runner.invoke(app, ["sweep", "--help"], terminal_width=200).output.split())
    names = preset_names()
    assert len(names) >= 10 and all(n in sweep for n in names)
    assert "--no-ci" in runner.invoke(app, ["plot", "--help"]).output
    assert "--no-step-std" in runner.invoke(app, ["frontier", "--help"]).output


def test_plot_needs_scipy_only_for_the_t_interval(tmp_path, monkeypatch):
    from tops.analysis.plot import plot_sweep

    run, other = tmp_path / "run", tmp_path / "other"
    assert runner.invoke(app, ["train", "--algo", "tops-npg", *TINY, "--out", str(run)]).exit_code == 0
    assert runner.invoke(app, ["train", "--algo", "tops-npg", *TINY, "--seed", "1", "--out", str(other)]).exit_code == 0
    monkeypatch.setitem(sys.modules, "scipy", None)  # as on a base install, without the report extra
    monkeypatch.setitem(sys.modules, "scipy.stats", None)
    assert plot_sweep(run, out=tmp_path / "a.png").stat().st_size > 0
    with pytest.raises(ImportError, match=r"tops\[report\]"):
        plot_sweep([run, other], out=tmp_path / "b.png", ci=True)  # two seeds: an interval to draw


def test_learn_shows_a_progress_bar_to_the_whole_batch_where_it_ends(capsys):
    import tops

    agent = tops.make("tops-npg", "tops/RiskChain-v0", gamma=0.9, n_envs=2, n_steps=64)
    agent.learn(300, progress_bar=True)
    err = capsys.readouterr().err
    assert agent.num_timesteps == 384 and "384/384" in err
    agent.learn(128)
    assert "step" not in capsys.readouterr().err  # no bar unless asked


def test_plot_keeps_runs_at_two_lams_apart_and_seeds_of_one_together(tmp_path):
    from tops.analysis.plot import groups

    dirs = []
    for lam, seed in (("0", 0), ("3", 0), ("3", 1)):
        d = tmp_path / f"lam{lam}-s{seed}"
        args = ["train", "--algo", "tops-ppo", *TINY, "--seed", str(seed), "--out", str(d)]
        args[args.index("--lam") + 1] = lam
        assert runner.invoke(app, args).exit_code == 0
        dirs.append(d)
    found = {label: len(runs) for (_, label), runs in groups(dirs).items()}
    assert found == {"tops-ppo (lam=0.0)": 1, "tops-ppo (lam=3.0)": 2}
    res = runner.invoke(app, ["plot", str(dirs[0]), "--with", str(dirs[1]), "--with", str(dirs[2]), "--out", str(tmp_path / "f")])
    assert res.exit_code == 0, res.output
