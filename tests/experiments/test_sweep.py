"""Sweeps (local and Ray backends), fault isolation, re-runs, figures and tables."""

import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from tops.sweeps.spec import SweepSpec, expand, run_count
from tops.sweeps.execute import run_sweep

SPEC = {
    "name": "tiny",
    "algos": ["tops-npg", "tops-ppo"],
    "envs": ["tops/RiskChain-v0", "CartPole-v1"],
    "seeds": 2,
    "steps": 4096,
    "eval_interval": 2048,
    "eval_episodes": 3,
    "final_eval_episodes": 4,
    "settings": {"lam": 1.0, "n_envs": 4, "n_steps": 256},
    "env_settings": {"tops/RiskChain-v0": {"gamma": 0.9}},
}


def layout(d: Path):
    return sorted(str(p.relative_to(d)) for p in d.rglob("*") if p.is_file() and "checkpoints" not in p.parts)


def test_local_sweep_runs_skips_finished_and_plots(tmp_path):
    out = tmp_path / "local"
    results = run_sweep(SPEC, out, workers=2, report=lambda s: None)
    assert len(results) == 8 and all(r["status"] == "done" for r in results)
    assert run_sweep(SPEC, out, workers=2, report=lambda s: None) == []  # nothing repeated
    from tops.analysis.plot import final_table, plot_sweep

    png = plot_sweep(out, "return_mean")
    assert png.stat().st_size > 20_000
    md, csv_path = final_table(out)
    text = md.read_text()
    assert "tops-npg" in text and "CartPole-v1" in text and "[" in text
    assert len(csv_path.read_text().splitlines()) == 1 + 4  # header + 2 envs x 2 algos
    with pytest.raises(ValueError, match="unknown metric 'retrun'.*return_mean"):
        plot_sweep(out, "retrun")


def test_ray_sweep_gives_the_same_layout(tmp_path):
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:  # the full 2 algos x 2 envs x 2 seeds sweep, on a local Ray instance and on processes
        results = run_sweep(SPEC, tmp_path / "ray", backend="ray", report=lambda s: None)
    finally:
        ray.shutdown()
    run_sweep(SPEC, tmp_path / "local", workers=2, report=lambda s: None)
    assert len(results) == 8 and all(r["status"] == "done" for r in results)
    from tops.analysis.plot import final_table, plot_sweep

    for d in (tmp_path / "ray", tmp_path / "local"):
        plot_sweep(d)
        final_table(d)
    assert layout(tmp_path / "ray") == layout(tmp_path / "local")
    assert "return_mean.png" in layout(tmp_path / "ray")


def test_a_failing_run_is_recorded_and_does_not_stop_the_sweep(tmp_path):
    # an env whose reward turns NaN for one contender's runs fails at run time
    import gymnasium as gym

    if "tests/NanReward-v0" not in gym.registry:
        gym.register("tests/NanReward-v0", entry_point="tests.helpers:NanRewardEnv")
    spec = dict(SPEC, envs=["tests/NanReward-v0"], seeds=1, env_settings={},
                algo_settings={"tops-ppo": {"env_kwargs": {"nan_at": 5}}})
    results = run_sweep(spec, tmp_path, workers=1, report=lambda s: None)
    status = {r["name"].split("__")[0]: r["status"] for r in results}
    assert status == {"tops-npg": "done", "tops-ppo": "failed"}
    err = next((tmp_path / "runs").glob("tops-ppo*/error.txt")).read_text()
    assert "Traceback" in err and "non-finite reward nan" in err


def test_an_env_keyword_the_env_refuses_fails_the_sweep_before_any_run(tmp_path):
    spec = dict(SPEC, envs=["tops/RiskChain-v0"], seeds=1, algo_settings={"tops-ppo": {"env_kwargs": {"no_such": 1}}})
    with pytest.raises(ValueError, match="tops-ppo on tops/RiskChain-v0: .*takes no keyword 'no_such'.*nothing of "
                                         "the sweep has run"):
        run_sweep(spec, tmp_path, workers=1, report=lambda s: None)
    assert not (tmp_path / "runs").exists()


def test_a_setting_out_of_range_is_refused_before_any_run_trains(tmp_path):
    spec = dict(SPEC, envs=["tops/RiskChain-v0"], seeds=1, algo_settings={"tops-ppo": {"n_steps": -5}})
    with pytest.raises(ValueError, match="tops-ppo on tops/RiskChain-v0.*n_steps must be a positive integer"):
        run_sweep(spec, tmp_path, workers=1, report=lambda s: None)
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").iterdir())


def test_killed_sweep_reruns_without_repeating_finished_runs(tmp_path):
    cfg = tmp_path / "s.yaml"
    cfg.write_text(yaml.safe_dump(dict(SPEC, envs=["tops/RiskChain-v0"], steps=8192)))
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "tops.cli", "sweep", str(cfg), "--out", str(out), "--workers", "1"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and not list(out.glob("runs/*/model.pt")):
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    finished = {p.parent.name: p.stat().st_mtime_ns for p in out.glob("runs/*/model.pt")}
    assert 1 <= len(finished) < 4
    res = subprocess.run(cmd, capture_output=True, text=True, check=True)
    assert f"{len(finished)} already done" in res.stdout
    for name, mtime in finished.items():
        assert (out / "runs" / name / "model.pt").stat().st_mtime_ns == mtime  # not re-run
    assert len(list(out.glob("runs/*/model.pt"))) == 4


def test_missing_runs_are_refused_where_a_default_changed_since_the_finished_ones(tmp_path):
    spec = dict(SPEC, algos=["tops-ppo"], envs=["tops/RiskChain-v0"], steps=1024, eval_interval=1024)
    run_sweep(spec, tmp_path, report=lambda s: None)
    first, second = sorted((tmp_path / "runs").iterdir())
    meta = json.loads((first / "config.json").read_text())
    meta["config"]["ppo_beta"] = 0.5  # as if trained when the default was 0.5
    meta["software"]["numpy"] = "0.0.1"  # ... under another numpy
    (first / "config.json").write_text(json.dumps(meta))
    shutil.rmtree(second)  # the other seed is missing
    with pytest.raises(ValueError, match=r"tops-ppo on tops/RiskChain-v0: ppo_beta was 0.5 \(commit .*\), now 0.2"):
        run_sweep(spec, tmp_path, report=lambda s: None)
    assert not (second / "final.json").exists()  # refused before training anything
    said = []
    results = run_sweep(spec, tmp_path, report=said.append, allow_drift=True)
    assert [r["status"] for r in results] == ["done"]
    assert any("warning" in s and "ppo_beta was 0.5" in s for s in said)
    assert any(s.startswith("note:") and "numpy 0.0.1 there" in s for s in said)
    run_sweep(spec, tmp_path, report=lambda s: None)  # nothing missing: nothing to mix, no refusal


def test_a_changed_default_of_a_setting_that_did_not_apply_is_no_drift(tmp_path):
    # Eq. 12's regression (PPO on Discrete actions) reads no target_kl: a full config.json of before
    # the record (every field, read or not) with another target_kl blocks nothing
    from tops.sweeps.execute import drifted_defaults

    spec = dict(SPEC, algos=["tops-ppo"], envs=["tops/RiskChain-v0"], steps=1024, eval_interval=1024)
    run_sweep(spec, tmp_path, report=lambda s: None)
    for run in (tmp_path / "runs").iterdir():
        meta = json.loads((run / "config.json").read_text())
        meta["config"]["target_kl"] = 0.5
        (run / "config.json").write_text(json.dumps(meta))
    assert drifted_defaults(expand(spec), tmp_path) == []


@pytest.mark.parametrize(
    "patch, match",
    [({"algoz": []}, "unknown sweep key"), ({"algos": ["tops-sac"]}, "unknown algorithm 'tops-sac'"),
     ({"envs": ["CartPol-v1"]}, "CartPole-v1"), ({"grid": {"critc_lr": [1e-3]}}, "did you mean critic_lr")],
)
def test_bad_sweeps_are_refused(patch, match):
    with pytest.raises(ValueError, match=match):
        expand(dict(SPEC, **patch))


def test_grid_expands_every_combination():
    runs = expand(dict(SPEC, grid={"critic_lr": [1e-3, 1e-4], "npg_step": [1.0, 5.0]}, algos=["tops-npg"]))
    assert len(runs) == 2 * 4 * 2  # envs x grid points x seeds
    assert len({r.name for r in runs}) == len(runs)
    assert json.dumps([r.grid_point for r in runs])


def test_select_picks_the_best_grid_point_and_reruns_it_on_fresh_seeds(tmp_path):
    from tops.sweeps.selection import select_best, selected_spec

    spec = dict(SPEC, algos=["tops-npg"], envs=["tops/RiskChain-v0"], grid={"npg_step": [0.01, 5.0]})
    run_sweep(spec, tmp_path, workers=2, report=lambda s: None)
    sel = select_best(tmp_path, "return_mean")
    # a tiny step barely moves the uniform policy off the risky action: the large one wins
    assert sel["tops-npg"]["tops/RiskChain-v0"]["settings"] == {"npg_step": 5.0}
    assert json.loads((tmp_path / "selection.json").read_text())["metric"] == "return_mean"
    follow = selected_spec(spec, sel, seeds=2)
    runs = expand(follow)
    assert [r.seed for r in runs] == [2, 3] and all(r.settings["npg_step"] == 5.0 for r in runs)
    with pytest.raises(ValueError, match="unknown metric"):
        select_best(tmp_path, "score")


def test_select_window_scores_a_run_by_the_mean_of_its_last_evaluations(tmp_path):
    from tops.runs.rundir import read_rows, write_rows
    from tops.sweeps.selection import select_best

    spec = dict(SPEC, algos=["tops-npg"], envs=["tops/RiskChain-v0"], seeds=1, steps=512, eval_interval=128,
                grid={"npg_step": [0.01, 5.0]})
    run_sweep(spec, tmp_path, report=lambda s: None)
    # 0.01 ends highest (2.0 against 1.5) after a poor stretch; 5.0 stays high throughout
    curves = {0.01: [0.0, 0.0, 2.0], 5.0: [1.5, 1.5, 1.5]}
    for r in expand(spec):
        rows = read_rows(tmp_path / "runs" / r.name)
        for row, v in zip(rows[-3:], curves[r.grid_point["npg_step"]]):
            row.eval["return_mean"] = v
        write_rows(tmp_path / "runs" / r.name, rows)
    pick = lambda **kw: select_best(tmp_path, "return_mean", **kw)["tops-npg"]["tops/RiskChain-v0"]
    assert pick()["settings"] == {"npg_step": 0.01} and pick()["score"] == 2.0
    # a run evaluates at 0 and at its last step (1024), periodically and finally: three rows, two steps
    rows = read_rows(tmp_path / "runs" / expand(spec)[0].name)
    assert [(r.step, r.kind) for r in rows] == [(0, "periodic"), (1024, "periodic"), (1024, "final")]
    # its last three rows count the policy at 1024 twice: 0.01 scores (0 + 0 + 2) / 3
    assert pick(window=3, window_rule="rows")["settings"] == {"npg_step": 5.0}
    assert pick(window=3, window_rule="rows")["score"] == pytest.approx(1.5)
    assert pick(minimize=True, window=3, window_rule="rows")["score"] == pytest.approx(2.0 / 3)
    # its last three steps are two, the final evaluation standing in for the periodic one: (0 + 2) / 2
    assert pick(window=3)["settings"] == {"npg_step": 5.0} and pick(window=3)["score"] == pytest.approx(1.5)
    assert pick(minimize=True, window=3)["score"] == pytest.approx(1.0)
    with pytest.raises(ValueError, match="window must be an integer >= 1"):
        select_best(tmp_path, "return_mean", window=0)
    with pytest.raises(ValueError, match="select.window must be an integer >= 1"):
        expand(dict(spec, select={"metric": "return_mean", "window": 0}))


def _scored_sweep(root, evaluations: dict) -> Path:
    """A sweep of finished runs by hand, one seed each: ``{npg_max_kl: [(step, kind, j)]}``."""
    from tests.helpers import fake_run, sweep_entry, write_sweep

    runs = []
    for kl, rows in evaluations.items():
        name = f"tops-npg__Hopper-v5__kl{kl}__s0"
        fake_run(root / "runs" / name, [(step, kind, {"j_lambda_sigma": j}) for step, kind, j in rows], rows[-1][0])
        runs.append(sweep_entry(name, "tops-npg", "Hopper-v5", 0, rows[-1][0], grid_point={"npg_max_kl": kl}))
    return write_sweep(root, runs)


def test_the_window_rule_steps_counts_each_evaluation_step_once_and_rows_counts_the_last_rows(tmp_path):
    from tops.sweeps.selection import point_scores

    tail = [(160_000, "periodic", 1.0), (180_000, "periodic", 2.0), (200_000, "periodic", 4.0)]
    d = _scored_sweep(tmp_path, {
        0.1: [(140_000, "periodic", 100.0), *tail, (200_000, "final", 8.0)],  # the study's protocol
        0.01: [*tail, (205_000, "final", 8.0)],  # a final evaluation at a step of its own
    })
    score = lambda rule, window=3: {json.loads(p)["npg_max_kl"]: v for (_, _, p), (v,) in
                                    point_scores(d, "j_lambda_sigma", window=window, window_rule=rule).items()}
    # steps: 1.6e5, 1.8e5 and the final one at 2e5 in place of the periodic one there
    assert score("steps")[0.1] == pytest.approx((1.0 + 2.0 + 8.0) / 3)
    # rows: 1.8e5, 2e5 and the final one at 2e5, the policy at 2e5 counted twice
    assert score("rows")[0.1] == pytest.approx((2.0 + 4.0 + 8.0) / 3)
    # a final evaluation at a step no periodic one shares: the last three steps are the last three rows
    assert score("steps")[0.01] == score("rows")[0.01] == pytest.approx((2.0 + 4.0 + 8.0) / 3)
    # a window wider than the run: every step (the final evaluation standing in at 2e5), every row
    assert score("steps", 10)[0.1] == pytest.approx((100.0 + 1.0 + 2.0 + 8.0) / 4)
    assert score("rows", 10)[0.1] == pytest.approx((100.0 + 1.0 + 2.0 + 4.0 + 8.0) / 5)
    assert score("steps", 10)[0.01] == score("rows", 10)[0.01] == pytest.approx(15.0 / 4)
    # at window 1 both read the final evaluation alone
    assert score("steps", 1) == score("rows", 1) == {0.1: 8.0, 0.01: 8.0}
    assert point_scores(d, "j_lambda_sigma", window=3) == point_scores(d, "j_lambda_sigma", window=3,
                                                                       window_rule="steps")  # the default


def test_a_window_rule_other_than_steps_or_rows_is_refused_by_name(tmp_path):
    from tops.sweeps.spec import Selection
    from tops.sweeps.selection import best_points, select_best

    d = _scored_sweep(tmp_path, {0.1: [(100, "periodic", 1.0), (200, "final", 2.0)]})
    for call in (lambda: select_best(d, "j_lambda_sigma", window=2, window_rule="row"),
                 lambda: best_points(d, "j_lambda_sigma", window_rule="last")):
        with pytest.raises(ValueError, match=r"window_rule must be one of 'steps', 'rows', got '(row|last)'"):
            call()
    assert not (d / "selection.json").exists()  # refused before anything is written
    spec = dict(SPEC, select={"metric": "j_lambda_sigma", "window": 3, "window_rule": "evaluations"})
    with pytest.raises(ValueError, match="select.window_rule must be one of 'steps', 'rows', got 'evaluations'"):
        SweepSpec.parse(spec)
    with pytest.raises(ValueError, match="select.window_rule must be one of"):
        Selection("j_lambda_sigma", window_rule=None)


def test_a_recorded_select_block_names_its_window_rule_and_reads_back_as_it_meant(tmp_path):
    # a new sweep reads the window by steps; its record (sweep.json) names the rule wherever the
    # window is wider than one evaluation, so that no later default can change what it meant
    new = SweepSpec.parse(dict(SPEC, select={"metric": "j_lambda_sigma", "window": 3}))
    assert new.select.window_rule == "steps"
    assert new.to_dict()["select"] == {"metric": "j_lambda_sigma", "window": 3, "window_rule": "steps"}
    assert SweepSpec.parse(dict(SPEC, select={"metric": "j_lambda_sigma"})).to_dict()["select"] == {
        "metric": "j_lambda_sigma"}  # one evaluation: both rules read the final one alone
    old = SweepSpec.parse(dict(SPEC, select={"metric": "j_lambda_sigma", "window": 3, "window_rule": "rows"}))
    assert SweepSpec.parse(json.loads(json.dumps(old.to_dict()))).select == old.select
    # the paper-scale study's committed record names the rule its selection.json was made by (rows
    # until the final runs of the selection by steps are in), and reads back so
    from tops.sweeps.selection import best_points
    from tops.sweeps.spec import load_sweep

    study = Path(__file__).parents[2] / "results/paper-scale"
    recorded = SweepSpec.parse(json.loads((study / "sweep.json").read_text())["spec"]).select
    assert recorded.window == 3 and recorded.window_rule in ("rows", "steps")
    chosen = best_points(study, recorded.metric, window=recorded.window, window_rule=recorded.window_rule)
    assert chosen == json.loads((study / "selection.json").read_text())["selection"]
    # the preset, the plan's text, reads by steps, and is the recorded study but for that
    preset = load_sweep("paper-scale")
    assert preset.select.window_rule == "steps"
    assert preset.replace(select=recorded) == SweepSpec.parse(json.loads((study / "sweep.json").read_text())["spec"])


def test_the_paper_scale_selection_by_steps_has_thirty_final_runs_of_its_own_beside_the_330_of_rows():
    """What ``tops sweep paper-scale`` trains for the selection by steps, listed without training:
    the final runs of the selection by rows (the 330 committed first, all kept) but in three
    cells, whose 30 runs are new; the selected sweep.json lists one rule's runs or the other's."""
    from tops.sweeps.selection import best_points, selected_runs

    study = Path(__file__).parents[2] / "results/paper-scale"
    listed = [r["name"] for r in json.loads((study / "selected/sweep.json").read_text())["runs"]]
    rows, steps = selected_runs(study, "rows"), selected_runs(study, "steps")
    assert listed in ([r.name for r in rows], [r.name for r in steps])
    assert len(rows) == len(steps) == 330 and all(r.result().excluded is None for r in rows)
    new = [r for r in steps if r.name not in {r.name for r in rows}]
    assert len(new) == 30
    cells = {"mvpi-ppo": ("InvertedPendulum-v5", {"actor_lr": 3e-3, "critic_lr": 1e-4}),
             "npg": ("Walker2d-v5", {"critic_lr": 1e-2, "npg_max_kl": 1e-2}),
             "ppo": ("Walker2d-v5", {"actor_lr": 3e-4, "critic_lr": 1e-2})}
    assert sorted({(r.label, r.env) for r in new}) == sorted((label, env) for label, (env, _) in cells.items())
    assert sorted({r.seed for r in new}) == list(range(2, 12))
    chosen = best_points(study, "j_lambda_sigma", window=3, window_rule="steps")
    assert {label: chosen[label][env]["settings"] for label, (env, _) in cells.items()} == {
        label: point for label, (_, point) in cells.items()}


def test_presets_expand():
    from tops.sweeps.spec import load_sweep

    paper = expand(load_sweep("paper"))
    assert len(paper) == 11 * 6 * 10
    assert {r.steps for r in paper} == {1_000_000}
    assert len(expand(load_sweep("paper-small"))) == 9 * 2 * 2
    # Appendix C.2's grid: 4 x 3 points for the NPG family, 3 x 3 for PPO, MVP untuned
    scale = expand(load_sweep("paper-scale"))
    assert len(scale) == (5 * 12 + 5 * 9 + 1) * 3 * 2
    npg_points = {(r.grid_point["npg_max_kl"], r.grid_point["critic_lr"]) for r in scale if r.label == "mvpi-npg"}
    assert npg_points == {(a, c) for a in (0.1, 1e-2, 1e-3, 7e-4) for c in (1e-2, 1e-3, 7e-4)}
    assert {r.settings["actor_lr"] for r in scale if r.label == "varac-ppo"} == {3e-3, 3e-4, 3e-5}
    assert {r.settings["actor_lr"] for r in scale if r.label == "mvp"} == {7e-4}
    assert {r.seed for r in scale} == {0, 1} and {r.steps for r in scale} == {200_000}
    study = expand(load_sweep("reproduction"))
    assert len(study) == 11 * 6 * 3 * 2  # contenders x tasks x tuning points x seeds
    released = [r for r in study if r.label == "tops-npg-q" and r.env == "Hopper-v5" and r.grid_point["npg_max_kl"] == 0.01]
    assert len(released) == 2 and released[0].settings["critic"] == "q"  # the released value is a grid point
    assert len(expand(load_sweep("frontier-tabular"))) == 5 * 2 * 6 * 3  # contenders x tasks x lam x seeds
    assert len(expand(load_sweep("segments"))) == 7 * 2 * 3
    # the ablations' baseline row is the study's tops-ppo-q on Hopper at its selected step size
    ablations = expand(load_sweep("reproduction-ablations"))
    assert len(ablations) == 6 * 3
    tuned = [r for r in study if r.label == "tops-ppo-q" and r.env == "Hopper-v5" and r.grid_point["actor_lr"] == 2.5e-4]
    baseline = [r for r in ablations if r.label == "q"]
    assert tuned and baseline and all(r.settings == tuned[0].settings for r in baseline)
    # the lambda-return runs are the study's selected Q~ runs with only td_target changed
    from tops.sweeps.selection import selected_spec

    recorded = json.loads((Path(__file__).parents[2] / "results/reproduction/selection.json").read_text())["selection"]
    chosen = {(r.algo, r.env, r.seed): r.settings for r in expand(selected_spec(load_sweep("reproduction"), recorded))
              if r.label in ("tops-npg-q", "tops-ppo-q")}
    qlambda = expand(load_sweep("reproduction-qlambda"))
    assert len(qlambda) == 2 * 3 * 3
    for r in qlambda:
        study = chosen[(r.algo, r.env, r.seed)]
        assert "td_target" not in study and r.settings["td_target"] == "lambda"
        assert {k: v for k, v in r.settings.items() if k != "td_target"} == study
    with pytest.raises(ValueError, match="presets: frontier-cheetah, frontier-pendulum, frontier-tabular, global-pendulum, paper"):
        load_sweep("papr")


@pytest.mark.parametrize("preset", ["paper", "paper-small", "paper-scale", "reproduction", "frontier-tabular",
                                    "frontier-pendulum", "frontier-cheetah", "segments", "global-pendulum",
                                    "reproduction-ablations", "reproduction-qlambda", "reproduction-idp",
                                    "ppo-defaults"])
def test_a_parsed_sweep_gives_back_the_mapping_it_was_parsed_from(preset):
    from tops.sweeps.spec import SweepSpec, read_sweep_file

    raw = read_sweep_file(preset)
    assert json.dumps(SweepSpec.parse(raw).to_dict()) == json.dumps(raw)  # keys and their order: sweep.json


def test_sweep_from_flags(tmp_path):
    from typer.testing import CliRunner

    from tops.cli import app

    res = CliRunner().invoke(app, ["sweep", "--out", str(tmp_path), "--algo", "tops-npg", "--env", "tops/RiskChain-v0",
                                   "--steps", "2048", "--set", "gamma=0.9", "--set", "n_envs=2",
                                   "--grid", "npg_step=1.0,5.0"])
    assert res.exit_code == 0, res.output
    assert len(list(tmp_path.glob("runs/*/model.pt"))) == 2
    res = CliRunner().invoke(app, ["sweep", "--out", str(tmp_path)])
    assert res.exit_code == 2 and "--algo" in res.output


OLD_HEADER = ["step", "kind", "return_mean", "return_var", "return_std", "reward_mean", "reward_var", "j_lambda",
              "mean_variance", "sharpe", "cvar_10", "episode_length", "failure_rate", "episodes"]


def _old_sweep(d: Path) -> Path:
    """A sweep written before ``j_lambda`` was split in two: two seeds of one algorithm."""
    runs = [{"name": f"old_s{s}", "algo": "tops-npg", "env": "tops/RiskChain-v0", "grid_point": {}, "steps": 2048}
            for s in (0, 1)]
    (d / "sweep.json").write_text(json.dumps({"spec": {}, "runs": runs}))
    for s, r in enumerate(runs):
        run = d / "runs" / r["name"]
        run.mkdir(parents=True)
        lines = [",".join(OLD_HEADER)]
        for step, kind in ((0, "periodic"), (2048, "periodic"), (2048, "final")):
            lines.append(f"{step},{kind},{1 + s + step / 2048},0.5,0.7,0.1,0.2,0.3,0.4,1.0,0.9,10,0.0,3")
        (run / "evaluations.csv").write_text("\n".join(lines) + "\n")
        last = dict(zip(OLD_HEADER, lines[-1].split(",")))
        (run / "final.json").write_text(json.dumps({"steps": 2048, "seconds": 1.0, "metrics": last}))
        (run / "config.json").write_text(json.dumps({"steps": 2048, "eval_episodes": 3, "final_eval_episodes": 3,
                                                     "config": {"algo": "tops-npg"}}))
    return d


def test_plot_reads_old_runs_for_the_metrics_they_have(tmp_path):
    from tops.analysis.plot import final_table, plot_sweep

    d = _old_sweep(tmp_path)
    assert plot_sweep(d, "return_mean").stat().st_size > 10_000
    md, csv_path = final_table(d)
    text = md.read_text()
    # seeds' final return_mean: 2 and 3 -> mean 2.5; j_lambda_sigma is absent and named as left out
    assert "| 2.5 [" in text and "| j_lambda_sigma |" not in text
    assert "Left out, missing from runs written by an older tops: j_lambda_sigma" in text
    with pytest.raises(ValueError, match=r"old_s0 has no 'j_lambda_sigma' metric.*it has: return_mean"):
        plot_sweep(d, "j_lambda_sigma")


# --- labelled variants, scaled grids, the select block, committed results ----------------------
STUDY = {
    "name": "study",
    "algos": ["tops-npg", "tops-npg-v", "npg"],
    "variants": {"tops-npg-v": {"algo": "tops-npg", "settings": {"critic": "v"}}},
    "envs": ["CartPole-v1"],
    "seeds": 2,
    "steps": 1024,
    "eval_interval": 512,
    "eval_episodes": 2,
    "final_eval_episodes": 2,
    "settings": {"lam": 1.0, "n_envs": 2, "n_steps": 256},
    "actor_env_settings": {"npg": {"CartPole-v1": {"npg_step": 2.0}}},
    "scale_grid": {"npg": {"npg_step": [0.5, 1.0]}},
    "select": {"metric": "j_lambda_sigma", "seeds": 1, "steps": 512},
}


def test_variants_scale_grids_and_risk_neutral_scoring_expand_as_documented():
    runs = expand(STUDY)
    assert len(runs) == 3 * 2 * 2  # contenders x factors x seeds
    by_label = {}
    for r in runs:
        by_label.setdefault(r.label, []).append(r)
    assert set(by_label) == {"tops-npg", "tops-npg-v", "npg"}
    assert {r.algo for r in by_label["tops-npg-v"]} == {"tops-npg"}
    assert all(r.settings["critic"] == "v" for r in by_label["tops-npg-v"])
    assert all("critic" not in r.settings for r in by_label["tops-npg"])
    # factor 1 is the given per-task value; every contender gets the same points
    assert {r.grid_point["npg_step"] for r in runs} == {1.0, 2.0}
    # the risk-neutral algorithm trains at lam = 0 and is scored at the sweep's lam
    assert all(r.settings["eval_lam"] == 1.0 and "lam" not in r.settings for r in by_label["npg"])
    assert len({r.name for r in runs}) == len(runs) and all(r.label in r.name for r in runs)


def test_an_actor_grid_is_an_axis_of_its_family_only_and_counts_its_runs():
    spec = {"name": "g", "algos": ["tops-npg", "tops-ppo", "mvp"], "envs": ["tops/RiskChain-v0"], "seeds": [0, 1],
            "steps": 1000, "grid": {"lam": [1.0]},
            "actor_grid": {"npg": {"npg_max_kl": [0.1, 1e-2, 1e-3], "critic_lr": [1e-2, 1e-3]},
                           "ppo": {"actor_lr": [3e-3, 3e-4]}}}
    runs = expand(spec)
    by_algo = {}
    for r in runs:
        by_algo.setdefault(r.algo, []).append(r)
    assert len(by_algo["tops-npg"]) == 3 * 2 * 2 and len(by_algo["tops-ppo"]) == 2 * 2 and len(by_algo["mvp"]) == 2
    assert {(r.grid_point["npg_max_kl"], r.grid_point["critic_lr"]) for r in by_algo["tops-npg"]} == {
        (a, c) for a in (0.1, 1e-2, 1e-3) for c in (1e-2, 1e-3)}
    assert all(r.settings["npg_max_kl"] == r.grid_point["npg_max_kl"] for r in by_algo["tops-npg"])
    assert {r.settings["actor_lr"] for r in by_algo["tops-ppo"]} == {3e-3, 3e-4}
    assert all("actor_lr" not in r.grid_point and "npg_max_kl" not in r.grid_point for r in by_algo["mvp"])
    assert run_count(SweepSpec.parse(spec)) >= len(runs)  # the bound the sweep is checked against
    with pytest.raises(ValueError, match="give each setting one axis"):
        expand({**spec, "grid": {"critic_lr": [1e-3]}})
    with pytest.raises(ValueError, match="keyed by actor family"):
        expand({**spec, "actor_grid": {"sac": {"actor_lr": [1e-3]}}})
    with pytest.raises(ValueError, match="non-empty list of values"):
        expand({**spec, "actor_grid": {"ppo": {"actor_lr": []}}})
    with pytest.raises(ValueError, match="actor_lr"):  # not a setting of the family's algorithms is refused too
        expand({**spec, "actor_grid": {"npg": {"actr_lr": [1e-3]}}})


def test_a_lam_axis_does_not_multiply_a_risk_neutral_contenders_runs():
    spec = {"name": "f", "algos": ["tops-npg", "ppo"], "envs": ["tops/RiskChain-v0"], "seeds": [0, 1], "steps": 1000,
            "grid": {"lam": [0.0, 1.0, 3.0], "critic_lr": [1e-3, 1e-2]}}
    runs = expand(spec)
    ppo = [r for r in runs if r.algo == "ppo"]
    assert len(runs) - len(ppo) == 3 * 2 * 2  # the risk-averse contender: every lam, every other axis, seeds
    assert len(ppo) == 2 * 2 and all("lam" not in r.grid_point and "lam" not in r.settings for r in ppo)
    assert {r.grid_point["critic_lr"] for r in ppo} == {1e-3, 1e-2}  # the other axes still multiply


@pytest.mark.parametrize("patch, match", [
    ({"variants": {"tops-npg-v": {"algo": "tops-sac"}}}, "unknown algorithm 'tops-sac'"),
    ({"variants": {"tops-npg-v": {"algo": "tops-npg", "critic": "v"}}}, r"\{algo: <registered algorithm>"),
    ({"scale_grid": {"sac": {"npg_step": [1.0]}}}, "keyed by actor family"),
    ({"scale_grid": {"npg": {"npg_step": [0.0]}}}, "positive factors"),
    ({"scale_grid": {"npg": {"critic_lr": [1.0]}}}, "set critic_lr in settings"),
    ({"select": {"seeds": 2}}, "select must be a mapping with 'metric'"),
    ({"select": {"metric": "return_mean", "seeds": 0}}, "select.seeds must be an integer >= 1"),
])
def test_bad_study_blocks_are_refused(patch, match):
    with pytest.raises(ValueError, match=match):
        expand({**STUDY, **patch})


def test_select_block_reruns_each_contender_on_fresh_seeds_and_a_committed_result_is_skipped(tmp_path):
    from typer.testing import CliRunner

    from tops.cli import app
    from tops.analysis.plot import final_table

    cfg = tmp_path / "study.yaml"
    cfg.write_text(yaml.safe_dump(STUDY))
    out = tmp_path / "sw"
    res = CliRunner().invoke(app, ["sweep", str(cfg), "--out", str(out), "--workers", "2"])
    assert res.exit_code == 0, res.output
    selection = json.loads((out / "selection.json").read_text())["selection"]
    assert set(selection) == {"tops-npg", "tops-npg-v", "npg"}  # the variant is selected on its own
    final = json.loads((out / "selected" / "sweep.json").read_text())["runs"]
    assert sorted(r["label"] for r in final) == ["npg", "tops-npg", "tops-npg-v"]
    assert {r["seed"] for r in final} == {2} and {r["steps"] for r in final} == {512}
    for r in final:
        assert r["settings"]["npg_step"] == selection[r["label"]]["CartPole-v1"]["settings"]["npg_step"]
    # keep only what a study commits (config.json, evaluations.csv, final.json): nothing reruns
    for run in (out / "selected" / "runs").iterdir():
        (run / "model.pt").unlink()
        for f in (run / "checkpoints").iterdir():
            f.unlink()
        assert json.loads((run / "final.json").read_text())["kind"] == "final"
    again = run_sweep(json.loads((out / "selected" / "sweep.json").read_text())["spec"], out / "selected",
                      report=lambda s: None)
    assert again == []
    md, _ = final_table(out / "selected")
    assert all(f"| CartPole-v1 | {label} | 1 |" in md.read_text() for label in ("npg", "tops-npg", "tops-npg-v"))


def test_the_selection_waits_while_another_process_still_trains_part_of_the_grid(tmp_path):
    from typer.testing import CliRunner

    from tests.helpers import held_by_another_process
    from tops.cli import app

    cfg = tmp_path / "study.yaml"
    cfg.write_text(yaml.safe_dump(STUDY))
    out = tmp_path / "sw"
    held = expand(STUDY)[0].name
    with held_by_another_process(out / "runs" / held):
        res = CliRunner().invoke(app, ["sweep", str(cfg), "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "selection waits" in res.output and held in res.output
    assert not (out / "selection.json").exists() and not (out / "selected").exists()
    res = CliRunner().invoke(app, ["sweep", str(cfg), "--out", str(out)])  # the held run now trains
    assert res.exit_code == 0, res.output
    assert (out / "selection.json").exists() and (out / "selected" / "sweep.json").exists()


def test_eval_lam_scores_a_risk_neutral_run_on_the_risk_averse_objective():
    import tops

    plain = tops.make("npg", "tops/RiskChain-v0", seed=0, gamma=0.9, n_envs=2, n_steps=64)
    scored = tops.make("npg", "tops/RiskChain-v0", seed=0, gamma=0.9, n_envs=2, n_steps=64, eval_lam=2.0)
    a, b = plain.evaluate(20, seed=5), scored.evaluate(20, seed=5)
    assert scored.cfg.lam == 0.0 and a["return_mean"] == b["return_mean"]  # same episodes
    assert a["j_lambda_sigma"] == pytest.approx(a["reward_mean_sigma"])
    assert b["j_lambda_sigma"] == pytest.approx(b["reward_mean_sigma"] - 2.0 * b["reward_var_sigma"])
    assert b["reward_var_sigma"] > 0 and b["mean_variance"] == pytest.approx(b["return_mean"] - 2.0 * b["return_var"])


def test_a_run_from_before_a_setting_with_a_behaviour_change_counts_as_drifted(tmp_path):
    # mvpi_max_kl came with MVPI's trust region on Discrete actions: a finished mvpi run whose
    # config.json predates the setting behaved as PREDATED says (no region), not as today's 0.3
    from tops.sweeps.execute import drifted_defaults

    spec = dict(SPEC, algos=["mvpi-npg", "tops-npg"], envs=["tops/RiskChain-v0"], seeds=1, steps=512,
                eval_interval=512)
    run_sweep(spec, tmp_path, report=lambda s: None)
    runs = expand(spec)
    assert drifted_defaults(runs, tmp_path) == []
    for run in (tmp_path / "runs").iterdir():
        meta = json.loads((run / "config.json").read_text())
        meta["config"].pop("mvpi_max_kl", None)  # as written before the setting existed (tops-npg never records it)
        (run / "config.json").write_text(json.dumps(meta))
    drift = drifted_defaults(runs, tmp_path)
    assert len(drift) == 1 and drift[0].startswith("mvpi-npg on tops/RiskChain-v0: mvpi_max_kl was None"), drift


def test_an_unfinished_run_made_under_other_defaults_blocks_new_runs_beside_it(tmp_path):
    # killed before it finished, it resumes with its config.json: new runs would not match it
    spec = dict(SPEC, algos=["tops-npg"], envs=["tops/RiskChain-v0"], seeds=2, steps=512, eval_interval=512)
    run_sweep(spec, tmp_path, report=lambda s: None)
    first, second = (tmp_path / "runs" / r.name for r in expand(spec))
    meta = json.loads((first / "config.json").read_text())
    del meta["config"]["seeding"]
    shutil.rmtree(first)
    first.mkdir()
    (first / "config.json").write_text(json.dumps(meta))  # started at the old offsets, no checkpoint
    shutil.rmtree(second)
    with pytest.raises(ValueError, match=r"(?s)started runs .* the 1 runs to train afresh.*seeding was 'offset'"):
        run_sweep(spec, tmp_path, report=lambda s: None)
    assert not second.exists()
    shutil.rmtree(first)  # both new: nothing to mix
    assert [r["status"] for r in run_sweep(spec, tmp_path, report=lambda s: None)] == ["done", "done"]


def test_a_run_from_before_independent_seeding_counts_as_drifted_and_blocks_the_missing_runs(tmp_path):
    # its streams started at the old offsets: the runs still missing would be seeded otherwise
    from tops.sweeps.execute import drifted_defaults

    spec = dict(SPEC, algos=["tops-npg"], envs=["tops/RiskChain-v0"], seeds=2, steps=512, eval_interval=512)
    run_sweep(spec, tmp_path, report=lambda s: None)
    runs = expand(spec)
    first = tmp_path / "runs" / runs[0].name
    meta = json.loads((first / "config.json").read_text())
    del meta["config"]["seeding"]
    (first / "config.json").write_text(json.dumps(meta))
    shutil.rmtree(tmp_path / "runs" / runs[1].name)  # the second seed is still to run
    assert drifted_defaults(runs, tmp_path) == [
        f"tops-npg on tops/RiskChain-v0: seeding was 'offset' (commit {str(meta.get('git_commit'))[:7]}), "
        f"now 'independent'"]
    with pytest.raises(ValueError, match="seeding was 'offset'"):
        run_sweep(spec, tmp_path, report=lambda s: None)


def test_study_cost_counts_a_lockstep_process_once_at_its_longest_run(tmp_path):
    from tops.runs.rundir import write_timing
    from tops.sweeps.budget import study_cost

    spec = {"algos": ["ppo", "npg"], "envs": ["CartPole-v1"], "seeds": 4, "steps": 1000}
    runs = expand(spec)
    (tmp_path / "sweep.json").write_text(json.dumps({"spec": spec, "runs": [r.__dict__ for r in runs]}))
    secs = {("ppo", 0): 100.0, ("ppo", 1): 110.0, ("ppo", 2): 90.0, ("ppo", 3): 95.0,
            ("npg", 0): 50.0, ("npg", 1): 60.0, ("npg", 2): 40.0, ("npg", 3): 70.0}
    for r in runs:
        (tmp_path / "runs" / r.name).mkdir(parents=True)
        write_timing(tmp_path / "runs" / r.name, [(1000, secs[(r.algo, r.seed)], 10.0)])
    alone = study_cost(tmp_path, 1, workers=2)
    assert alone["processes"] == 8 and alone["process_hours"] == pytest.approx(615 / 3600)
    assert alone["seeds_per_hour"] == pytest.approx(2 * 8 / (615 / 3600))
    packed = study_cost(tmp_path, 2)  # ppo seeds 0-1, 2-3 and npg 0-1, 2-3: 110 + 95 + 60 + 70
    assert packed["processes"] == 4 and packed["process_hours"] == pytest.approx(335 / 3600)
    assert study_cost(tmp_path, 4, labels=["npg"])["process_hours"] == pytest.approx(70 / 3600)
    with pytest.raises(ValueError, match=r"no runs of \['npg,ppo'\]: its contenders are \['npg', 'ppo'\]"):
        study_cost(tmp_path, 1, labels=["npg,ppo"])
    with pytest.raises(ValueError, match=r"no runs of \['sac'\]"):
        study_cost(tmp_path, 1, labels=["npg", "sac"])
    with pytest.raises(ValueError, match="no runs to cost"):
        study_cost(tmp_path, 1, labels=[])
    (tmp_path / "runs" / runs[0].name / "timing.csv").unlink()
    with pytest.raises(ValueError, match=f"not finished.*{runs[0].name}"):
        study_cost(tmp_path, 1)


def test_no_run_starts_once_the_time_to_start_runs_is_over_and_the_rest_waits(tmp_path, monkeypatch):
    import tops.sweeps.execute as S

    spec = dict(SPEC, algos=["tops-npg"], envs=["tops/RiskChain-v0"], seeds=3, steps=512, eval_interval=512)
    clock = iter([0.0, 0.0])  # the deadline is set, the first run may start; then the time is over
    monkeypatch.setattr(S.time, "monotonic", lambda: next(clock, 1e9))
    said = []
    results = run_sweep(spec, tmp_path, report=said.append, start_within=60)
    monkeypatch.undo()
    assert [r["status"] for r in results] == ["done"]
    assert "2 run(s) not started: the time to start runs (start_within) is over" in said[-1]
    again = run_sweep(spec, tmp_path, report=lambda s: None, start_within=3600)
    assert [r["status"] for r in again] == ["done", "done"]


def test_the_selection_waits_for_runs_not_started_in_time(tmp_path):
    from typer.testing import CliRunner

    from tops.cli import app

    args = ["sweep", "--algo", "tops-npg", "--env", "tops/RiskChain-v0", "--seeds", "1", "--steps", "256",
            "--grid", "npg_max_kl=0.01,0.02", "--select", "return_mean", "--final-seeds", "1", "--out", str(tmp_path)]
    res = CliRunner().invoke(app, args + ["--start-within", "0.000001s"])
    assert res.exit_code == 0, res.output
    assert "2 run(s) not started" in res.output and "the selection waits" in res.output
    assert not (tmp_path / "selection.json").exists() and not (tmp_path / "selected").exists()
    res = CliRunner().invoke(app, args + ["--start-within", "1h"])
    assert res.exit_code == 0 and (tmp_path / "selection.json").exists() and (tmp_path / "selected").exists()


@pytest.mark.parametrize("kw, message", [
    ({"start_within": 0}, "start_within must be a positive number of seconds"),
    ({"start_within": 5, "backend": "ray"}, "applies to the local backend"),
])
def test_bad_start_within_is_refused(tmp_path, kw, message):
    with pytest.raises(ValueError, match=message):
        run_sweep(dict(SPEC, envs=["tops/RiskChain-v0"]), tmp_path, report=lambda s: None, **kw)
