"""The conditioned-agent study's analysis: scores read from run directories, the criterion, the
arms' verdicts and the monotone check, on small cases whose answers are known."""

import math
from pathlib import Path

import numpy as np
import pytest

from studies.conditioned import analysis as A
from studies.conditioned import report
from tops.runs.train import train


def _s(arm, lam, gap, seed=0, var=0.0, family="tabular", actor="npg", instance=0):
    return A.Score(family, actor, arm, instance, seed, lam, gap, gap + 0.01, var)


def test_the_criterion_needs_the_median_within_005_at_every_lam():
    rows = [_s("conditioned", lam, 0.01 * (seed + 1), seed) for lam in A.LAMS for seed in range(3)]
    c = A.criterion(rows, "tabular", "npg")
    assert c["met"] and c["runs"] == 3 and c["share_all"] == 1.0
    assert c["medians"][1.0] == pytest.approx(0.02) and c["stochastic"][1.0] == pytest.approx(0.03)
    rows = [r if r.lam != 10.0 or r.seed == 0 else _s("conditioned", 10.0, 0.2, r.seed) for r in rows]
    c = A.criterion(rows, "tabular", "npg")
    assert not c["met"] and c["share_all"] == pytest.approx(1 / 3)


def test_an_arm_is_read_per_lam_with_holm_and_smaller_gaps_are_better():
    rng = np.random.default_rng(0)
    rows = []
    for seed in range(8):
        for lam in A.LAMS:
            far = 0.3 if lam == 10.0 else 0.0  # the conditioned agent far off at lam = 10 only
            rows.append(_s("conditioned", lam, far + 0.01 * rng.random(), seed))
            near = 0.2 if lam == 0.0 else 0.0  # the arm far off at lam = 0 only
            rows.append(_s("single-200k", lam, near + 0.01 * rng.random(), seed))
    comps = A.comparisons(rows, "tabular", "npg", "single-200k")
    got = {c.lam: c.verdict for c in comps}
    assert got[10.0] == "contradicted" and got[0.0] == "supported" and got[1.0] == "not detected"
    assert all(c.p_holm >= c.welch.p for c in comps)
    assert A.arm_verdict(list(got.values())) == "mixed"
    assert A.arm_verdict(["supported", "not detected"]) == "supported"
    assert A.arm_verdict(["not detected"] * 5) == "not detected"
    assert A.arm_verdict(["contradicted", "not detected"]) == "contradicted"
    assert A.comparisons(rows, "tabular", "ppo", "single-200k") == []  # no runs: nothing to compare


def test_a_rise_of_the_mean_actions_variance_with_lam_is_listed():
    best = A.optimum_variance("tabular", 0, [0.0, 1.0, 10.0])
    assert best[0.0] >= best[1.0] >= best[10.0]  # the exact optimum never takes more risk at a larger lam
    rows = [_s("conditioned", 0.0, 0.0, var=0.05), _s("conditioned", 1.0, 0.0, var=0.04),
            _s("conditioned", 10.0, 0.0, var=0.06)]
    (rise,) = A.rises(rows)
    assert (rise["from"], rise["to"], rise["var_to"]) == (1.0, 10.0, 0.06)
    steady = [_s("conditioned", lam, 0.0, var=v) for lam, v in ((0.0, 0.05), (1.0, 0.04), (10.0, 0.04))]
    assert A.rises(steady) == []
    assert "never rose" in report.rises_table(steady)


def test_scores_read_conditioned_and_per_lam_runs_exactly(tmp_path):
    kw = dict(gamma=0.9, n_steps=32, eval_interval=512, eval_episodes=2, final_eval_episodes=2, progress=False,
              env_kwargs={"instance": 1})
    train("tops-npg", "tops/RandomMDP-v0", 512, tmp_path / "tabular-conditioned", lam_range=(0.0, 10.0), **kw)
    train("tops-npg", "tops/RandomMDP-v0", 512, tmp_path / "tabular-single-80k", lam=3.0, **kw)
    rows = A.scores(tmp_path)
    cond = [r for r in rows if r.arm == "conditioned"]
    assert sorted(r.lam for r in cond) == [0.0, 0.1, 0.3, 1.0, 3.0, 10.0]
    (single,) = [r for r in rows if r.arm == "single-80k"]
    assert (single.lam, single.instance, single.actor) == (3.0, 1, "npg")
    for r in rows:
        assert 0.0 <= r.gap_mean <= 1.5 and math.isfinite(r.gap_stochastic) and r.var_mean >= 0.0
    assert A.cells(rows) == [("tabular", "npg")]
    page = report.page(rows)
    assert "| six random MDPs | tops-npg | 1 |" in page and "## A monotone frontier" in page


def _e(arm, lam, j, seed, var=1.0, actor="ppo"):
    return A.Evaluated(actor, arm, seed, lam, {"return_mean": 100 * j, "return_var": 1.0, "reward_mean_sigma": j,
                                               "reward_var_sigma": var, "j_lambda_sigma": j})


def test_pendulum_readings_larger_j_is_better_and_a_variance_rise_is_listed():
    rng = np.random.default_rng(1)
    rows = [_e("conditioned", lam, 1.0 + 0.01 * rng.random(), s) for lam in A.PENDULUM_LAMS for s in range(6)]
    rows += [_e("single-100k", lam, (0.5 if lam == 1.0 else 1.0) + 0.01 * rng.random(), s)
             for lam in A.PENDULUM_LAMS for s in range(6)]
    got = {c.lam: c.verdict for c in A.pendulum_comparisons(rows, "ppo", "single-100k", "j_lambda_sigma")}
    assert got[1.0] == "supported" and got[0.0] == "not detected"
    assert A.pendulum_rises(rows, "ppo") == []
    one_riskier = [_e("conditioned", 0.3, 1.0, 9, var=30.0)] + [  # one seed far riskier: within the noise
        r for r in rows if not (r.arm == "conditioned" and r.lam == 0.3 and r.seed == 0)]
    assert A.pendulum_rises(one_riskier, "ppo") == []
    rows = [_e("conditioned", 0.3, 1.0, r.seed, var=3.0 + 0.01 * r.seed) if r.arm == "conditioned" and r.lam == 0.3
            else r for r in rows]  # every seed riskier at 0.3 than at 0.1
    assert A.pendulum_rises(rows, "ppo") == [(0.1, 0.3)]
    assert "rises from 0.1 to 0.3" in report.pendulum_page(rows)


def test_pendulum_scores_read_each_lam_of_a_conditioned_run(tmp_path):
    kw = dict(gamma=0.99, n_envs=2, n_steps=64, eval_interval=256, eval_episodes=1, final_eval_episodes=2,
              progress=False)
    train("tops-ppo", "tops/NoisyInvertedPendulum-v0", 256, tmp_path / "pendulum-conditioned", lam_range=(0.0, 1.0), **kw)
    rows = A.pendulum_scores(tmp_path)
    assert [r.lam for r in rows] == [0.0, 0.1, 0.3, 1.0] and {r.arm for r in rows} == {"conditioned"}
    for r in rows:
        m = r.metrics
        assert m["j_lambda_sigma"] == pytest.approx(m["reward_mean_sigma"] - r.lam * m["reward_var_sigma"])


def test_the_variance_table_sets_each_arms_risk_beside_the_exact_optimums():
    rows = [_s(arm, lam, 0.0, var=v, family="portfolio", instance=None)
            for lam in A.LAMS for arm, v in (("conditioned", 0.003), ("single-200k", 0.001))]
    table = report.variance_table(rows)
    best = A.optimum_variance("portfolio", None, A.LAMS)
    assert best[0.0] > best[10.0] > 0
    assert f"| 10 | 0.003 |" in table and f" | {best[10.0]:.3g} |" in table
    curve = {0.0: 0.04, 1.0: 0.04, 2.0: 0.02, 4.0: 0.01}
    assert report.effective_lam(0.04, curve) == "<= 1" and report.effective_lam(0.015, curve) == "3"
    assert report.effective_lam(0.005, curve) == ">= 4" and report.effective_lam(float("nan"), curve) == ""


def test_the_study_page_holds_the_reports_block():
    from studies.tools import generated

    page = Path(__file__).resolve().parents[2] / "docs" / "studies" / "conditioned.md"
    assert "Monotone check" in generated.block(page.read_text(), report.MARKERS)


def test_the_summary_names_each_arm_and_the_rises():
    rows = [_s("conditioned", lam, 0.0, seed) for lam in A.LAMS for seed in range(2)]
    rows += [_s("single-80k", lam, 0.1, seed) for lam in A.LAMS for seed in range(2)]
    text = report.summary(rows, [])
    assert "| six random MDPs | tops-npg | single-80k | mean action's gap | 2, 2 |" in text and "0 rise(s)" in text
