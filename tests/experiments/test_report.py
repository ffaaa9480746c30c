"""Study reports: figures over several sweeps, learning tables and rliable aggregates, on
synthetic runs whose right answers are known."""

import json
from pathlib import Path

import numpy as np
import pytest

from tests.helpers import fake_run


def fake_sweep(d: Path, finals: dict, steps=(0, 100, 200, 300)) -> Path:
    """A sweep of ``{(label, env): [final return per seed]}``; each run's return grows linearly
    from 0 at step 0 to its final value, with return variance 1 + its label's index."""
    runs = []
    for i, ((label, env), values) in enumerate(sorted(finals.items())):
        for s, final in enumerate(values):
            name = f"{label}__{env}__s{s}"
            runs.append({"name": name, "algo": label, "label": label, "env": env, "grid_point": {},
                         "steps": steps[-1]})
            evaluations = []
            for kind, step in [*(("periodic", t) for t in steps), ("final", steps[-1])]:
                ret = final * step / steps[-1]
                evaluations.append((step, kind, {"return_mean": ret, "j_lambda_sigma": ret, "return_var": 1.0 + i,
                                                 "cvar_10": ret, "failure_rate": 0.5}))
            fake_run(d / "runs" / name, evaluations, steps[-1])
    (d / "sweep.json").write_text(json.dumps({"spec": {}, "runs": runs}))
    return d


ENVS = ("A-v0", "B-v0")


def test_plot_draws_several_sweeps_by_group_and_writes_both_tables(tmp_path):
    from typer.testing import CliRunner

    from tops.cli import app

    study = fake_sweep(tmp_path / "study", {("good", e): [10.0, 12.0] for e in ENVS} | {("bad", e): [1.0, 3.0] for e in ENVS})
    ref = fake_sweep(tmp_path / "ref", {("ref", e): [5.0, 7.0] for e in ENVS})
    out = tmp_path / "report"
    res = CliRunner().invoke(app, ["plot", str(study), "--with", str(ref), "--group", "fam=good,ref",
                                   "--metric", "return_mean", "--metric", "return_var", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert (out / "fam_return_mean.png").stat().st_size > 10_000 and (out / "fam_return_var.png").exists()
    final = (out / "final_table.md").read_text()
    assert "| A-v0 | ref | 2 | 6 [" in final and "failure_rate" in final  # reference runs are in the table
    learning = (out / "learning_table.csv").read_text().splitlines()
    head = learning[0].split(",")
    good_a = dict(zip(head, next(r for r in learning if r.startswith("A-v0,good")).split(",")))
    # early third of 0..300 holds steps 0 and 100: mean of 0 and 11/3; late third: 200 and 300
    assert float(good_a["early_return"]) == pytest.approx((0 + 11 / 3) / 2)
    assert float(good_a["late_return"]) == pytest.approx((22 / 3 + 11) / 2)
    res = CliRunner().invoke(app, ["plot", str(study), "--group", "fam=good,nobody"])
    assert res.exit_code == 2 and "no runs of nobody" in res.output


def test_aggregates_of_a_dominant_contender(tmp_path):
    pytest.importorskip("rliable")
    from tops.analysis.aggregate import aggregate, normalised_scores

    d = fake_sweep(tmp_path, {("good", e): [10.0, 12.0, 11.0] for e in ENVS} | {("bad", e): [1.0, 3.0, 2.0] for e in ENVS})
    tasks, scores, notes = normalised_scores(d, "return_mean")
    assert tasks == list(ENVS) and not notes
    # 0 = the worst contender's mean (2), 1 = the best contender's mean (11)
    assert np.allclose(scores["good"][:, 0], (np.array([10.0, 12.0, 11.0]) - 2) / 9)
    assert np.allclose(scores["bad"][:, 1], (np.array([1.0, 3.0, 2.0]) - 2) / 9)
    from tops.cli_args import parse_pairs

    assert parse_pairs(["good/bad,bad"]) == [("good", "bad")]
    with pytest.raises(ValueError, match="--pair takes X,Y"):
        parse_pairs(["good"])
    md, png = aggregate(d, "return_mean", tmp_path, reps=200)
    text = md.read_text()
    assert "| good | 3 | 1.000 |" in text  # IQM of 10/11, 11/11, 12/11 is the middle one
    assert "| good | bad | 1.000 |" in text and "| bad | good | 0.000 |" in text
    assert png.stat().st_size > 10_000


def test_a_task_without_spread_between_contenders_is_left_out_of_the_aggregates(tmp_path):
    pytest.importorskip("rliable")
    from tops.analysis.aggregate import aggregate, normalised_scores

    # on B-v0 both contenders average 5: no scale to normalise by; A-v0 still ranks them
    d = fake_sweep(tmp_path / "two", {("good", "A-v0"): [10.0, 12.0], ("bad", "A-v0"): [1.0, 3.0],
                                      ("good", "B-v0"): [4.0, 6.0], ("bad", "B-v0"): [5.0, 5.0]})
    tasks, scores, notes = normalised_scores(d, "return_mean")
    assert tasks == ["A-v0"] and scores["good"].shape == (2, 1)
    assert notes == ["B-v0 left out: every contender's mean final return_mean is 5 (2 contenders), "
                     "so the task has no scale for the score"]
    one = fake_sweep(tmp_path / "one", {("good", e): [10.0, 12.0] for e in ENVS})  # a single contender
    assert normalised_scores(one, "return_mean")[:2] == ([], {})
    with pytest.raises(ValueError, match="no contender has finished runs on every task.*A-v0 left out.*1 contender\\)"):
        aggregate(one, "return_mean", tmp_path, reps=50)


def test_each_profile_legend_entry_has_its_contenders_colour(tmp_path):
    pytest.importorskip("rliable")
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.colors import to_rgba

    from tops.analysis.aggregate import profile_figure

    names = ["a", "b", "c"]
    tau = np.linspace(0, 1, 5)
    profiles = {n: np.linspace(1, 0, 5) * (i + 1) / 3 for i, n in enumerate(names)}
    cis = {n: (p - 0.05, p + 0.05) for n, p in profiles.items()}
    ax = profile_figure(profiles, cis, tau, names, "t").axes[0]
    legend = ax.get_legend()
    lines = {tuple(np.round(line.get_ydata(), 6)): to_rgba(line.get_color()) for line in ax.lines}
    for text, handle in zip(legend.get_texts(), legend.legend_handles):
        curve = tuple(np.round(profiles[text.get_text()], 6))
        assert to_rgba(handle.get_color()) == lines[curve], text.get_text()  # the entry's colour is its line's


def test_variance_curves_are_drawn_on_a_log_scale_and_captions_name_the_band(tmp_path, monkeypatch):
    import matplotlib.pyplot as plt

    from tops.analysis import plot as P

    d = fake_sweep(tmp_path, {("good", e): [10.0, 12.0] for e in ENVS})
    seen = {}
    real = plt.Figure.savefig

    def keep(fig, *a, **kw):
        seen["scale"] = fig.axes[0].get_yscale()
        seen["title"] = fig._suptitle.get_text()
        return real(fig, *a, **kw)

    monkeypatch.setattr(plt.Figure, "savefig", keep)
    P.plot_sweep(d, "return_var", tmp_path / "v.png")
    assert seen["scale"] == "symlog" and "standard error" in seen["title"]
    P.plot_sweep(d, "return_mean", tmp_path / "m.png")
    assert seen["scale"] == "linear"


def test_the_ci_band_is_the_student_t_interval_of_the_mean(tmp_path, monkeypatch):
    import matplotlib.pyplot as plt
    import scipy.stats

    from tops.analysis import plot as P

    ys = np.array([[1.0, 2.0], [3.0, 2.0], [8.0, 2.0]])  # 3 seeds, 2 points (the second without spread)
    mean, se, lo, hi = P.mean_se_ci(ys)
    want = scipy.stats.t.interval(0.95, 2, loc=4.0, scale=np.std([1.0, 3.0, 8.0], ddof=1) / np.sqrt(3))
    np.testing.assert_allclose([mean[0], lo[0], hi[0]], [4.0, *want])
    assert se[1] == 0 and lo[1] == hi[1] == 2.0
    one = P.mean_se_ci(ys[:1])
    assert np.isnan(one[2]).all() and (one[1] == 0).all()  # one seed: no interval to draw
    d = fake_sweep(tmp_path, {("good", e): [10.0, 12.0] for e in ENVS})
    seen = {}
    real = plt.Figure.savefig

    def keep(fig, *a, **kw):
        seen["title"], seen["lines"] = fig._suptitle.get_text(), len(fig.axes[0].lines)
        return real(fig, *a, **kw)

    monkeypatch.setattr(plt.Figure, "savefig", keep)
    P.plot_sweep(d, "return_mean", tmp_path / "plain.png")
    plain = seen["lines"]
    P.plot_sweep(d, "return_mean", tmp_path / "ci.png", ci=True)
    assert "95% t interval" in seen["title"] and seen["lines"] == 3 * plain  # each mean line gains two


def test_a_lam_sweep_is_drawn_in_the_order_of_its_values_with_distinct_colours_and_one_legend_outside(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tops.analysis import plot as P
    from tops.analysis.plot import distinct_colours
    from tops.sweeps.execute import run_sweep

    spec = {"algos": ["tops-npg"], "envs": ["tops/RiskChain-v0"], "seeds": 1, "steps": 256, "eval_interval": 128,
            "eval_episodes": 2, "final_eval_episodes": 2, "settings": {"gamma": 0.9, "n_envs": 2, "n_steps": 64},
            "grid": {"lam": [0.3, 3.0, 10.0, 1.0]}}
    run_sweep(spec, tmp_path, report=lambda s: None)
    saved = {}
    real = plt.Figure.savefig

    def keep(fig, *a, **kw):
        saved["fig"] = fig
        return real(fig, *a, **kw)

    plt.Figure.savefig = keep
    try:
        P.plot_sweep(tmp_path, "return_mean", tmp_path / "f.png")
    finally:
        plt.Figure.savefig = real
    fig = saved["fig"]
    (legend,) = fig.legends
    assert [t.get_text() for t in legend.get_texts()] == [f"tops-npg (lam={v}) (1 seeds)" for v in (0.3, 1.0, 3.0, 10.0)]
    assert fig.axes[0].get_legend() is None  # nothing over the data
    colours = [tuple(line.get_color()) for line in fig.axes[0].lines]
    assert len(set(colours)) == 4
    md, _ = P.final_table(tmp_path)
    rows = [line for line in md.read_text().splitlines() if "lam=" in line]
    assert [r.split("lam=")[1].split(")")[0] for r in rows] == ["0.3", "1.0", "3.0", "10.0"]
    assert len(set(distinct_colours(25))) == 25 and len(set(distinct_colours(15))) == 15
