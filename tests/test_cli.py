"""The command line."""

import csv
import json

from typer.testing import CliRunner

from tops.cli import app

runner = CliRunner()


def test_help_lists_commands():
    out = runner.invoke(app, ["--help"]).output
    for cmd in ("train", "evaluate", "verify", "algorithms"):
        assert cmd in out


def test_train_writes_a_run_directory_and_evaluate_rebuilds_it(tmp_path):
    run = tmp_path / "run"
    res = runner.invoke(app, ["train", "--algo", "tops-npg", "--env", "tops/RiskChain-v0", "--lam", "1",
                              "--steps", "4096", "--seed", "0", "--out", str(run), "--eval-interval", "2048",
                              "--eval-episodes", "3", "--final-eval-episodes", "5", "--set", "gamma=0.9",
                              "--quiet"])
    assert res.exit_code == 0, res.output
    meta = json.loads((run / "config.json").read_text())
    assert meta["config"]["algo"] == "tops-npg" and meta["config"]["gamma"] == 0.9
    assert meta["command"][0] == "tops" and meta["tops_version"]
    rows = list(csv.DictReader(open(run / "evaluations.csv")))
    assert [int(r["step"]) for r in rows] == [0, 2048, 4096, 4096]
    assert [r["kind"] for r in rows][-1] == "final"
    assert (run / "model.pt").exists()
    res = runner.invoke(app, ["evaluate", str(run), "--episodes", "4"])
    assert res.exit_code == 0, res.output
    assert "return_mean" in res.output and "failure_rate" in res.output


def test_train_refuses_bad_input_with_a_message(tmp_path):
    res = runner.invoke(app, ["train", "--algo", "nope", "--env", "CartPole-v1", "--out", str(tmp_path / "r")])
    assert res.exit_code == 2
    assert "unknown algorithm" in res.output
    res = runner.invoke(app, ["train", "--env", "CartPole-v1", "--set", "widht=3", "--out", str(tmp_path / "r")])
    assert res.exit_code == 2 and "did you mean width" in res.output


def test_verify_prints_both_gaps_and_plots(tmp_path):
    png = tmp_path / "v.png"
    res = runner.invoke(app, ["verify", "--instances", "1", "--lam", "1", "--algo", "tops-npg", "--steps", "4096",
                              "--workers", "1", "--plot", str(png)])
    assert res.exit_code == 0, res.output
    assert "exact iteration" in res.output and "exact misses" in res.output
    assert png.stat().st_size > 10_000
