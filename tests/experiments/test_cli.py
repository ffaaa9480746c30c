"""The command line."""

import csv
import json
import platform

import pytest
import torch
from typer.testing import CliRunner

from tops.cli import app
from tops.runs import checkpoints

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
    assert meta["software"]["torch"] == torch.__version__ and meta["software"]["python"] == platform.python_version()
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
    assert "exact TOPS iteration" in res.output and "exact MVPI iteration" in res.output
    assert "exact misses" in res.output and "<=mvpi+tol" in res.output
    assert png.stat().st_size > 10_000


def test_verify_keeps_each_result_and_a_rerun_reads_them(tmp_path):
    args = ["verify", "--instances", "2", "--lam", "1", "--algo", "tops-npg", "--steps", "2048", "--workers", "1",
            "--plot", str(tmp_path / "v.png"), "--out", str(tmp_path / "res")]
    first = runner.invoke(app, args)
    assert first.exit_code == 0, first.output
    files = sorted((tmp_path / "res").glob("*.json"))
    assert len(files) == 2
    files[0].write_text("{damaged")  # a damaged result is run again, the other is read
    stamp = files[1].stat().st_mtime_ns
    second = runner.invoke(app, args)
    assert second.exit_code == 0, second.output
    assert files[1].stat().st_mtime_ns == stamp and files[0].read_text().startswith('{"algo"')
    gaps = lambda out: sorted(line.split("gap ")[1] for line in out.splitlines() if "mdp=" in line)  # noqa: E731
    assert gaps(first.output) == gaps(second.output)  # the same runs, seeded alike
    third = runner.invoke(app, args + ["--set", "npg_step=1.0", "--instances", "1"])
    assert third.exit_code == 0, third.output
    assert len(list((tmp_path / "res").glob("*npg_step1.0*.json"))) == 1  # other settings, other files


def test_verify_seeds_in_lockstep_give_the_results_of_each_seed_alone(tmp_path):
    base = ["verify", "--instances", "1", "--lam", "1", "--algo", "tops-ppo", "--steps", "2048", "--seeds", "3",
            "--workers", "1"]
    alone = runner.invoke(app, base + ["--plot", str(tmp_path / "a.png"), "--out", str(tmp_path / "alone")])
    packed = runner.invoke(app, base + ["--seeds-per-process", "2", "--plot", str(tmp_path / "b.png"),
                                        "--out", str(tmp_path / "packed")])
    assert alone.exit_code == 0 and packed.exit_code == 0, alone.output + packed.output
    files = sorted(p.name for p in (tmp_path / "alone").glob("*.json"))
    assert len(files) == 3 and files == sorted(p.name for p in (tmp_path / "packed").glob("*.json"))
    gaps = [json.loads((tmp_path / "alone" / f).read_text())["gaps"] for f in files]
    assert len({tuple(g) for g in gaps}) == 3  # three seeds, three different runs
    for f, g in zip(files, gaps):
        assert json.loads((tmp_path / "packed" / f).read_text())["gaps"] == g  # seeds 0-1 together, 2 alone
    bad = runner.invoke(app, base + ["--seeds-per-process", "0", "--plot", str(tmp_path / "c.png")])
    assert bad.exit_code == 2 and "seeds_per_process must be a positive integer" in bad.output


def _train_cmd(run, steps=40960):
    import sys

    return [sys.executable, "-m", "tops.cli", "train", "--algo", "tops-npg", "--env", "tops/RiskChain-v0",
            "--steps", str(steps), "--out", str(run), "--eval-interval", "2048", "--eval-episodes", "3",
            "--final-eval-episodes", "5", "--set", "gamma=0.9", "--quiet"]


def _rows(run):
    return list(csv.DictReader(open(run / "evaluations.csv")))


def test_sigkill_then_resume_loses_and_duplicates_no_rows(tmp_path):
    import signal
    import subprocess
    import time

    run = tmp_path / "run"
    proc = subprocess.Popen(_train_cmd(run))
    deadline = time.time() + 120
    while time.time() < deadline and len(list((run / "checkpoints").glob("*.pt")) if (run / "checkpoints").exists() else []) < 2:
        time.sleep(0.05)
    while time.time() < deadline and (not (run / "evaluations.csv").exists() or len(_rows(run)) < 4):
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not (run / "model.pt").exists()
    killed_at = max(int(r["step"]) for r in _rows(run))
    res = runner.invoke(app, ["train", "--resume", str(run), "--quiet"])
    assert res.exit_code == 0, res.output
    rows = _rows(run)
    steps = [int(r["step"]) for r in rows if r["kind"] == "periodic"]
    assert steps == list(range(0, 40960 + 1, 2048))  # complete and unique
    assert [r["kind"] for r in rows].count("final") == 1
    assert killed_at < 40960
    # the resumed run is the run an uninterrupted one is: every row and the final record alike
    fresh = tmp_path / "fresh"
    subprocess.run(_train_cmd(fresh), check=True)
    assert (run / "evaluations.csv").read_text() == (fresh / "evaluations.csv").read_text()
    assert (run / "final.json").read_text() == (fresh / "final.json").read_text()
    assert (run / "model.pt").exists()


def test_damaged_checkpoint_is_named_and_the_previous_one_used(tmp_path, capsys):
    from tops.runs import train as R

    run = tmp_path / "run"
    R.train("tops-npg", "tops/RiskChain-v0", 8192, run, gamma=0.9, eval_interval=2048, eval_episodes=2,
            final_eval_episodes=0, progress=False)
    (run / "model.pt").unlink()
    files = checkpoints.checkpoint_files(run)
    assert len(files) == 2
    files[-1].write_bytes(files[-1].read_bytes()[:100])  # truncated
    payload, used = checkpoints.latest_checkpoint(run)
    assert used == files[0]
    assert files[-1].name in capsys.readouterr().err
    files[0].write_bytes(b"garbage")
    import pytest

    with pytest.raises(ValueError, match="no readable checkpoint.*ckpt-"):
        checkpoints.latest_checkpoint(run)


def test_pickle_carrying_file_is_refused(tmp_path):
    import pickle

    import pytest

    import tops

    class Evil:
        def __reduce__(self):
            return (print, ("this ran",))

    bad = tmp_path / "evil.pt"
    bad.write_bytes(pickle.dumps({"format": "tops-agent", "x": Evil()}))
    with pytest.raises(ValueError, match="cannot read tops model"):
        tops.load(bad)


def test_tensorboard_events_are_written(tmp_path):
    import pytest

    pytest.importorskip("tensorboard")
    from tops.runs import train as R

    run = tmp_path / "run"
    R.train("tops-npg", "tops/RiskChain-v0", 4096, run, gamma=0.9, eval_interval=2048, eval_episodes=2,
            final_eval_episodes=0, tensorboard=True, progress=False)
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(run / "tensorboard"))
    acc.Reload()
    steps = [e.step for e in acc.Scalars("eval/return_mean")]
    assert steps == [0, 2048, 4096]


def test_bench_prints_medians_and_ratios():
    res = runner.invoke(app, ["bench", "--env", "CartPole-v1", "--steps", "512", "--rounds", "1",
                              "--contender", "env-random", "--contender", "env-tops", "--contender", "tops-npg"])
    assert res.exit_code == 0, res.output
    assert "x env" in res.output and "peak RSS" in res.output and "env-tops" in res.output
    res = runner.invoke(app, ["bench", "--contender", "sb4"])
    assert res.exit_code == 2 and "unknown contender" in res.output
    res = runner.invoke(app, ["bench", "--n-envs", "0"])
    assert res.exit_code == 2 and "n_envs must be a positive integer" in res.output


def test_bench_protocol_run_counts_training_and_evaluation_steps(monkeypatch):
    import tops.bench.measure as bench
    from tops.tabular import make_env_fn, random_mdp

    monkeypatch.setattr(bench, "PROTOCOL_STEPS", 2048)
    monkeypatch.setattr(bench, "PROTOCOL_EVAL", dict(eval_interval=1024, eval_episodes=3, final_eval_episodes=5))
    env = make_env_fn(*random_mdp(4, 2, rng=0), 0.9, restart=False, max_episode_steps=10)  # 10-step episodes
    steps, seconds = bench._protocol("tops-ppo-q", env, 0)
    # 2048 training steps; evaluations at 0 and 1024 (3 episodes each), the final one at 2048 (5)
    assert steps == 2048 + 10 * (3 + 3 + 5) and seconds > 0
    assert {f"protocol-{v}" for v in bench.PROTOCOL} <= set(bench.CONTENDERS)


def test_bench_vector_settings_and_envpool_contenders(tmp_path):
    pytest.importorskip("envpool")
    out = tmp_path / "bench.json"
    res = runner.invoke(app, ["bench", "--env", "CartPole-v1", "--steps", "1024", "--rounds", "1", "--n-envs", "4",
                              "--contender", "envpool-random", "--contender", "tops-ppo-envpool",
                              "--contender", "sweep-1w", "--out", str(out)])
    assert res.exit_code == 0, res.output
    data = json.loads(out.read_text())
    assert data["n_envs"] == 4 and set(data["median_sps"]) == {"envpool-random", "tops-ppo-envpool", "sweep-1w"}
    assert all(v > 0 for v in data["median_sps"].values())
    res = runner.invoke(app, ["bench", "--env", "tops/RiskChain-v0", "--steps", "256", "--rounds", "1",
                              "--contender", "envpool-random"])
    assert res.exit_code == 0 and "skipping the envpool contenders" in res.output


def _periodic_steps(run):
    return [int(r["step"]) for r in _rows(run) if r["kind"] == "periodic"]


def test_evaluations_fall_at_the_first_batch_boundary_after_each_multiple(tmp_path):
    from tops.runs import train as R

    run = tmp_path / "run"
    # batches of 300 steps (1 env x 300), eval_interval 1000, 3000 steps. Boundaries: 300, 600, ...
    #   1000 -> first boundary at or after it: ceil(1000 / 300) = 4 batches = 1200
    #   2000 -> ceil(2000 / 300) = 7 batches = 2100
    #   3000 -> 10 batches = 3000 (a multiple of 300 itself, and the end of training)
    R.train("tops-npg", "tops/RiskChain-v0", 3000, run, gamma=0.9, n_envs=1, n_steps=300, eval_interval=1000,
            eval_episodes=1, final_eval_episodes=0, progress=False)
    assert _periodic_steps(run) == [0, 1200, 2100, 3000]
    # a run killed after its evaluation at 2100 resumes onto the same steps, with no row twice
    (run / "model.pt").unlink()
    checkpoints.checkpoint_files(run)[-1].unlink()  # ckpt at 3000; the one at 2100 is left
    R.resume(run, progress=False)
    assert _periodic_steps(run) == [0, 1200, 2100, 3000]


def test_a_batch_that_crosses_several_multiples_is_evaluated_once(tmp_path):
    from tops.runs import train as R

    run = tmp_path / "run"
    # batches of 300, eval_interval 100, 700 steps: the first batch passes 100, 200 and 300 and
    # is evaluated once at 300; 400..600 -> 600; then 700 (end of training) -> 900, once
    R.train("tops-npg", "tops/RiskChain-v0", 700, run, gamma=0.9, n_envs=1, n_steps=300, eval_interval=100,
            eval_episodes=1, final_eval_episodes=0, progress=False)
    assert _periodic_steps(run) == [0, 300, 600, 900]


def test_contention_workers_train_side_by_side_on_one_thread():
    from tops.bench.measure import CONTENTION_STEPS, _side_by_side

    out = _side_by_side(2, limited=True)
    assert len(out) == 2
    for r in out:
        assert r["threads"] == 1  # torch's thread count inside learn, under tops' limits
        assert r["sps"] == pytest.approx(CONTENTION_STEPS / r["seconds"])


@pytest.mark.slow
def test_bench_contention_runs_alone_and_reports_the_ratio(tmp_path):
    out = tmp_path / "bench.json"
    res = runner.invoke(app, ["bench", "--contender", "contention", "--rounds", "1", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "3 tops-ppo processes on" in res.output and "of the rate alone" in res.output
    raw = json.loads(out.read_text())["raw"]["contention"][0]
    assert raw["processes"] == 3 and raw["steps"] == 8192
    assert raw["threads"] == [1]  # every worker, alone and side by side, trained on one thread
    assert raw["ratio"] == pytest.approx(raw["sps"] / raw["alone_sps"])
    assert 0 < raw["ratio"] <= 1.5  # side by side is not faster than alone (slack for noise)
    assert 0 < raw["share"] <= 1.5


def test_bench_side_by_side_contender_sums_both_processes(tmp_path):
    out = tmp_path / "x2.json"
    res = runner.invoke(app, ["bench", "--env", "CartPole-v1", "--steps", "2048", "--rounds", "1",
                              "--contender", "env-random", "--contender", "env-random-x2", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "env-random-x2: 2 processes side by side give" in res.output
    raw = json.loads(out.read_text())["raw"]["env-random-x2"][0]
    assert raw["steps"] == 2 * 2048 and raw["sps"] == pytest.approx(raw["steps"] / raw["seconds"])
    res = runner.invoke(app, ["bench", "--contender", "contention-x2"])
    assert res.exit_code == 2 and "unknown contender" in res.output


@pytest.mark.parametrize("algo, lam, name", [("npg", None, "npg_CartPole-v1_lam0_s0_"),
                                             ("tops-npg", None, "tops-npg_CartPole-v1_lam1_s0_"),
                                             ("tops-npg", "3", "tops-npg_CartPole-v1_lam3_s0_")])
def test_a_default_run_directory_is_named_after_the_runs_own_lam(tmp_path, monkeypatch, algo, lam, name):
    # npg fixes lam = 0: its directory says so, not the default 1 of the risk-averse algorithms
    monkeypatch.chdir(tmp_path)
    args = ["train", "--algo", algo, "--env", "CartPole-v1", "--steps", "64", "--eval-interval", "64",
            "--eval-episodes", "1", "--final-eval-episodes", "1", "--set", "n_steps=32", "--quiet"]
    res = runner.invoke(app, args + (["--lam", lam] if lam else []))
    assert res.exit_code == 0, res.output
    (made,) = (tmp_path / "runs").iterdir()
    assert made.name.startswith(name)
    assert json.loads((made / "config.json").read_text())["config"]["lam"] == float(lam or (0 if algo == "npg" else 1))


def test_a_lam_for_an_algorithm_that_fixes_it_is_refused_before_anything_is_made(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = runner.invoke(app, ["train", "--algo", "ppo", "--env", "CartPole-v1", "--lam", "2", "--quiet"])
    assert res.exit_code != 0 and "fixes lam=0.0" in res.output
    assert not (tmp_path / "runs").exists()
