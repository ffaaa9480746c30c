"""The matched-critic study's analysis on data built to give a known answer."""

import statistics

import numpy as np
import pytest

from studies.matched_critic import analysis as A
from studies.matched_critic import plan, report


def test_every_arm_has_one_label_and_the_paper_scale_arms_keep_theirs():
    labels = [A.label(a, c, f) for a in A.ALGOS for c in A.CRITICS for f in A.FAMILIES]
    assert len(set(labels)) == 18
    assert A.label("mvpi", "v", "npg") == "mvpi-npg" and A.label("varac", "q", "ppo") == "varac-ppo"
    assert A.label("tops", "q", "npg") == "tops-npg-q" and A.label("varac", "v", "npg") == "varac-npg-v"
    assert all(A.arm_of(lab) is not None and A.label(*A.arm_of(lab)) == lab for lab in labels)
    assert A.arm_of("npg") is None and A.arm_of("mvp") is None
    with pytest.raises(ValueError, match="no arm"):
        A.label("mvp", "q", "npg")


def test_the_new_arms_are_the_sweeps_and_the_plan_prices_each():
    import yaml

    spec = yaml.safe_load(open("studies/matched_critic/sweep.yaml"))
    new = {A.label(a, c, f) for a in A.ALGOS for c in A.CRITICS for f in A.FAMILIES} - {
        f"{x}-{f}" for x in ("mvpi", "varac") for f in A.FAMILIES} - {f"tops-{f}-{c}" for f in A.FAMILIES for c in "qv"}
    assert set(spec["algos"]) == new == set(plan.PROXIES)
    for lab, v in spec["variants"].items():
        algo, critic, _ = A.arm_of(lab)
        assert v["algo"].startswith(algo) and v["settings"]["critic"] == critic[0]
        assert v["settings"].get("td_hold", "minibatch" if critic == "q" else None) == (
            {"q": "minibatch", "q-epoch": "epoch"}.get(critic))


@pytest.mark.parametrize("cells, verdict", [
    (["supported"] * 3 + ["not detected"], "supported"),
    (["supported"] * 2 + ["not detected"] * 2, "partly supported"),
    (["contradicted"] * 3 + ["not detected"], "contradicted"),
    (["contradicted"] + ["not detected"] * 3, "partly contradicted"),
    (["contradicted"] * 2 + ["not detected"] * 2, "partly contradicted"),
    (["contradicted"] * 3 + ["supported"], "mixed"),
    (["not detected"] * 4, "not detected"),
])
def test_a_questions_verdict_names_what_its_cells_say(cells, verdict):
    assert A.roll_up(cells) == verdict


def test_a_cell_is_supported_only_when_all_its_comparisons_are():
    assert A.cell_verdict(["supported", "supported"]) == "supported"
    assert A.cell_verdict(["supported", "not detected"]) == "not detected"
    assert A.cell_verdict(["supported", "contradicted"]) == "contradicted"


def _values(shift, measures=("early_return", "final_return", "curve_area", "j_lambda"), sd=1.0):
    """Ten seeds of every arm on every task: one draw of N(10, sd) noise per task, family and
    measure, shared by every arm, plus ``shift(arm, task, family)``: arms of equal shift are
    equal (a difference of exactly 0 is never significant), others differ by the shift alone."""
    out = {}
    for i, task in enumerate(A.TASKS):
        for j, f in enumerate(A.FAMILIES):
            noise = {m: np.random.default_rng([i, j, k]).normal(10.0, sd, 10) for k, m in enumerate(measures)}
            for a in A.ALGOS:
                for c in A.CRITICS:
                    out[(task, A.label(a, c, f))] = {m: list(noise[m] + shift(a, c, task, f)) for m in measures}
    return out


def _q(name):
    return next(q for q in A.questions() if q.name == name)


def test_tops_far_ahead_under_one_critic_is_supported_there_only():
    values = _values(lambda a, c, t, f: 8.0 if (a == "tops" and c == "v") else 0.0)
    (early, final) = A.answer(_q("a-v"), values, resamples=999)
    assert early.verdict == final.verdict == "supported" and early.perm_verdict == "supported"
    assert all(r.verdict == "supported" for r in final.rows) and len(final.rows) == 8
    assert A.answer(_q("a-q"), values, resamples=999)[1].verdict == "not detected"


def test_varac_below_mvpi_in_one_cell_reads_partly_contradicted():
    bad = ("Hopper-v5", "ppo")
    values = _values(lambda a, c, t, f: -8.0 if (a == "varac" and c == "q-epoch" and (t, f) == bad) else 0.0)
    (ans,) = A.answer(_q("c-q-epoch"), values, resamples=999)
    assert ans.cells[("Hopper-v5", "PPO")] == "contradicted"
    assert ans.verdict == "partly contradicted"


def test_a_significant_margin_below_the_large_one_is_not_detected():
    # the same noise in both samples, shifted by 2.5 sd: significant at ten seeds, g between 1 and 3
    values = _values(lambda a, c, t, f: 2.5 if a == "tops" and c == "q" else 0.0)
    (area,) = A.answer(_q("b-q"), values, resamples=999)
    assert all(r.welch.p < 0.01 and 1.0 < r.welch.g < 3.0 for r in area.rows)
    assert area.verdict == "supported"  # g >= 0.8: large
    strict = A.Question("x", "x", _q("b-q").pairs, ("curve_area",), large=3.0)
    assert A.answer(strict, values, resamples=999)[0].verdict == "not detected"  # significant, not large


def test_the_critic_questions_compare_one_algorithm_across_critics():
    values = _values(lambda a, c, t, f: {"q": 0.0, "q-epoch": 6.0, "v": 6.0}[c] if a == "mvpi" else 0.0)
    hold_final, hold_j = A.answer(_q("hold-mvpi"), values, resamples=999)
    assert hold_final.verdict == hold_j.verdict == "supported"
    assert {(r.a, r.b) for r in hold_final.rows} == {("mvpi-npg-q-epoch", "mvpi-npg-q"), ("mvpi-ppo-q-epoch", "mvpi-ppo-q")}
    assert A.answer(_q("v-mvpi"), values, resamples=999)[0].verdict == "not detected"
    assert A.answer(_q("hold-tops"), values, resamples=999)[0].verdict == "not detected"


def _holds(shift):
    values = _values(shift)
    return [x for a in A.ALGOS for x in A.answer(_q(f"hold-{a}"), values, resamples=99)]


def test_the_default_hold_is_epoch_only_where_a_hold_gains_and_none_loses():
    assert A.hold_default(_holds(lambda a, c, t, f: 6.0 if (a, c) == ("mvpi", "q-epoch") else 0.0)) == "epoch"
    # one cell of one algorithm gaining is "partly supported": enough
    one = lambda a, c, t, f: 6.0 if (a, c, t, f) == ("tops", "q-epoch", "Hopper-v5", "ppo") else 0.0  # noqa: E731
    assert A.hold_default(_holds(one)) == "epoch"
    assert A.hold_default(_holds(lambda *_: 0.0)) == "minibatch"  # nothing detected: no reason to change
    # a gain for MVPI everywhere, a loss for VARAC in one cell: the default does not change
    mixed = lambda a, c, t, f: {("mvpi", "q-epoch"): 6.0}.get((a, c), 0.0) - (  # noqa: E731
        6.0 if (a, c, t, f) == ("varac", "q-epoch", "Walker2d-v5", "npg") else 0.0)
    assert A.hold_default(_holds(mixed)) == "minibatch"
    with pytest.raises(ValueError, match="hold-<algo>"):
        A.hold_default(A.answer(_q("a-q"), _values(lambda *_: 0.0), resamples=99))


def test_a_question_refuses_missing_arms_by_name():
    values = _values(lambda *_: 0.0)
    del values[("Hopper-v5", "varac-npg-v")]
    with pytest.raises(ValueError, match="varac-npg-v on Hopper-v5"):
        A.answer(_q("a-v"), values, resamples=99)


def test_the_pages_print_every_comparison_and_the_disagreements():
    values = _values(lambda a, c, t, f: 8.0 if a == "tops" else 0.0)
    answers = [x for q in A.questions()[:3] for x in A.answer(q, values, resamples=199)]
    text = report.page(answers, values)
    tops_ppo = statistics.median(values[("Hopper-v5", "tops-ppo-v")]["final_return"])
    mvpi_ppo = values[("Hopper-v5", "mvpi-ppo")]["final_return"]  # the paper-scale V~ MVPI
    assert (f"| Hopper-v5 | PPO | V~ (GAE) | {tops_ppo:.0f} (" in text and
            f") | {statistics.median(mvpi_ppo):.0f} ({statistics.fmean(mvpi_ppo):.0f}) | " in text)
    assert text.index("## The arms") < text.index("## Summary") and text.count("| task | actor | critic |") == 3
    assert text.count("| Walker2d-v5 | NPG | tops-npg-q | mvpi-npg-q |") == 3  # early, final, curve area
    assert "**supported**" in A.summary(answers) and "Power at ten seeds" in text


def test_power_grows_with_the_effect_and_falls_with_the_comparisons():
    table = A.power_table(10, effects=(1.0, 2.0)).splitlines()[2:]
    rows = [[float(x) for x in line.strip("|").split("|")[1:]] for line in table]
    assert len(rows) == 2 and all(r[0] < r[1] for r in rows) and rows[0][0] > rows[1][0]


def test_lock_lines_and_the_versions_note(tmp_path):
    lock = tmp_path / "lock.txt"
    lock.write_text("# header\nnumpy==0.0.1\nTyping_Extensions==1.0  # why\n")
    assert report.lock_lines(lock) == {"numpy": "0.0.1", "typing-extensions": "1.0"}
    assert report.versions_note(lock).startswith("NOT the lock file's") and "numpy" in report.versions_note(lock)


def test_the_reused_paper_scale_arms_are_configured_today_as_they_ran():
    # the study reuses 8 arms x 2 tasks x 10 seeds of the paper-scale study only while no setting
    # that applies to them would be configured otherwise by today's code
    n, drift = plan.reused_drift("results/paper-scale")
    assert n == 160 and drift == []


def test_the_compute_estimate_prices_both_phases_from_committed_runs():
    rows = plan.compute("results/paper-scale")
    assert [(phase, n) for phase, n, _ in rows] == [("tuning", 420), ("final", 200)]
    assert all(h > 0 for _, _, h in rows)


def test_the_hold_grid_pairs_each_tops_point_with_its_held_twin(monkeypatch):
    from studies.matched_critic import hold_grid

    point = '{"actor_lr": 0.003, "critic_lr": 0.01}'
    scores = {
        "ps": {("tops-ppo-q", "Hopper-v5", point): [100.0, 200.0], ("mvpi-ppo", "Hopper-v5", point): [1.0, 1.0],
               ("tops-ppo-q", "Hopper-v5", '{"actor_lr": 0.0003}'): [5.0, 5.0]},
        "mc": {("tops-ppo-q-epoch", "Hopper-v5", point): [1000.0, 1200.0]},
    }
    monkeypatch.setattr(hold_grid, "point_scores", lambda d, metric, window, window_rule: scores[d])
    assert hold_grid.grid("ps", "mc", "return_mean", 1) == {("ppo", "Hopper-v5", point): (150.0, 1100.0)}
    text = hold_grid.table("ps", "mc")
    assert "| PPO | Hopper-v5 | actor_lr=0.003, critic_lr=0.01 | 150 / 1100 |" in text
    assert "ahead on the final return at 1 of 1 grid points; at critic_lr 0.01: 1 of 1." in text


def test_the_sentences_name_each_critics_verdicts_and_effects(tmp_path):
    # TOPS far ahead with V~ only; MVPI gains from the held target; nothing else differs
    def shift(a, c, t, f):
        return (8.0 if (a, c) == ("tops", "v") else 0.0) + (6.0 if (a, c) in (("mvpi", "q-epoch"), ("mvpi", "v")) else 0.0)

    values = _values(shift)
    answers = [x for q in A.questions() for x in A.answer(q, values, resamples=99)]
    text = report.sentences(answers, "verdicts.md").splitlines()
    q, held, v, across = text[:4]
    assert q.startswith("- With `Q~` re-evaluated per minibatch") and "VARAC **not detected** on the final return (g +0.0" in q
    assert "**contradicted** on the final return" in held  # MVPI ahead of TOPS with the held Q~
    assert "**supported** on the final return" in v and "(b) by a large margin **supported**" in v
    assert "per-minibatch one **not detected** for TOPS (g +0.0), **supported** for MVPI" in across
    assert "`V~` over the held `Q~` **supported** for TOPS" in across and "[every comparison](verdicts.md)" in text[-1]
    assert across.endswith('default `td_hold` is `"epoch"` (the study page\'s rule).')  # MVPI gains, none loses
    for page in report.PAGES:
        (tmp_path / page).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / page).write_text(f"before\n{report.MARKS[0]}\nSTALE\n{report.MARKS[1]}\nafter\n")
    report.write_pages(answers, tmp_path)
    readme, study = (tmp_path / "README.md").read_text(), (tmp_path / "docs/studies/paper-scale.md").read_text()
    assert "(docs/studies/matched-critic/verdicts.md))" in readme and "(matched-critic/verdicts.md))" in study
    assert "STALE" not in readme and readme.startswith("before\n") and readme.endswith("after\n")
    (tmp_path / "README.md").write_text("no block")
    with pytest.raises(ValueError, match="README.md: no generated block"):
        report.write_pages(answers, tmp_path)


def test_the_pages_sentences_are_the_committed_runs_once_all_are_in():
    from pathlib import Path

    from studies.paper_scale import claims
    from studies.tools import generated

    root = Path(__file__).resolve().parents[2]
    runs = A.arm_runs(root / "results/paper-scale", root / "results/matched-critic")
    missing = claims.incomplete_runs(runs)
    if missing:
        pytest.skip(f"the study's final runs are not all in ({len(missing)} missing): no verdict to check yet")
    answers = A.answers(runs, resamples=99)  # the sentences read Welch's verdicts and g, not the bootstrap
    for page in report.PAGES:
        assert generated.block((root / page).read_text(), report.MARKS) == report.page_block(answers, page), (
            f"{page}: run {report.COMMAND}")
    from tops.config import Config

    assert Config().td_hold == A.hold_default(answers), "the default td_hold is the study page's rule's"
