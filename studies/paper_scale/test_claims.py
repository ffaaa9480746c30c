"""The pre-registered analysis of the paper-scale study (studies.paper_scale.claims): its measures
worked out by hand, and verdicts on data built to give a known answer."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

pytest.importorskip("scipy")

from tests.helpers import fake_run  # noqa: E402
from studies.paper_scale import claims  # noqa: E402
from tops.runs.rundir import Row  # noqa: E402

TASKS = ["Walker2d-v5", "Hopper-v5", "InvertedPendulum-v5"]
LABELS = ["tops-npg-q", "tops-npg-v", "mvpi-npg", "varac-npg", "mvp", "npg",
          "tops-ppo-q", "tops-ppo-v", "mvpi-ppo", "varac-ppo", "ppo"]


def _row(step, kind, ret, var, j=0.0):
    return Row(step, kind, {"return_mean": ret, "return_var": var, "j_lambda_sigma": j})


def test_the_measures_of_a_run_by_hand():
    rows = [_row(0, "periodic", 0.0, 1.0), _row(100, "periodic", 10.0, 1.0), _row(200, "periodic", 20.0, 4.0),
            _row(300, "final", 30.0, 9.0, j=0.7)]
    m = claims.measures(rows, 300)
    assert m["final_return"] == 30.0 and m["j_lambda"] == 0.7
    assert m["early_return"] == 5.0  # the evaluations at steps 0 and 100 (up to a third of 300)
    assert m["curve_area"] == 15.0
    assert m["learning_noise"] == pytest.approx(math.sqrt(15.0 / 1400.0))
    assert math.isnan(claims.measures([_row(0, "periodic", 0.0, 1.0), _row(300, "final", 0.0, 1.0)], 300)["learning_noise"])
    with pytest.raises(ValueError, match="complete run"):
        claims.measures(rows[:-1], 300)


def _values(effects: dict, n: int = 10, seed: int = 0) -> dict:
    """Every contender at 0 on every measure (unit noise), plus ``effects[(task, label)]`` added."""
    rng = np.random.default_rng(seed)
    return {(t, lab): {m: list(rng.standard_normal(n) + effects.get((t, lab), 0.0)) for m in claims.BETTER}
            for t in TASKS for lab in LABELS}


F = next(c for c in claims.CLAIMS if c.name == "f")


def test_a_claim_is_supported_by_a_majority_of_its_cells_and_undone_by_one_contradiction():
    npg_wins = {(t, "tops-npg-q"): 5.0 for t in TASKS}  # far ahead of npg on every task
    (v,) = claims.judge(F, _values(npg_wins), TASKS)
    assert [v.cells[(t, "NPG")] for t in TASKS] == ["supported"] * 3
    assert [v.cells[(t, "PPO")] for t in TASKS] == ["not detected"] * 3
    assert v.verdict == "not detected"  # 3 of 6 cells is no majority
    more = npg_wins | {("Hopper-v5", "tops-ppo-q"): 5.0}
    assert claims.judge(F, _values(more), TASKS)[0].verdict == "supported"
    against = more | {("Walker2d-v5", "ppo"): 5.0}  # ppo far ahead of TOPS on one task
    v = claims.judge(F, _values(against), TASKS)[0]
    assert v.cells[("Walker2d-v5", "PPO")] == "contradicted" and v.verdict == "not detected"
    assert all(r.p_adjusted >= r.comparison.p for r in v.rows)  # Holm never lowers a p-value
    losing = {(t, lab): 5.0 for t in TASKS for lab in ("npg", "ppo")}
    assert claims.judge(F, _values(losing), TASKS)[0].verdict == "contradicted"


def test_a_cell_needs_every_comparison_and_lower_is_better_for_the_noise():
    a = next(c for c in claims.CLAIMS if c.name == "a")
    # TOPS far ahead of MVPI and VARAC in final return, but level with MVP (NPG family)
    eff = {(t, "tops-npg-q"): 5.0 for t in TASKS} | {(t, "mvp"): 5.0 for t in TASKS} | \
          {(t, "tops-ppo-q"): 5.0 for t in TASKS}
    final = next(v for v in claims.judge(a, _values(eff), TASKS) if v.measure == "final_return")
    assert {k: c for k, c in final.cells.items() if k[1] == "NPG"} == {(t, "NPG"): "not detected" for t in TASKS}
    assert all(final.cells[(t, "PPO")] == "supported" for t in TASKS)  # no MVP in the PPO family
    assert final.verdict == "not detected" and len(final.rows) == 3 * (3 + 2)
    # learning noise: TOPS's far higher values are a loss
    noise = next(v for v in claims.judge(a, _values(eff), TASKS) if v.measure == "learning_noise")
    assert all(c in ("contradicted", "not detected") for c in noise.cells.values())
    assert noise.cells[("Hopper-v5", "PPO")] == "contradicted"


def test_a_large_margin_needs_the_effect_size_too():
    b = next(c for c in claims.CLAIMS if c.name == "b")
    eff = {(t, lab): 6.0 for t in TASKS for lab in ("tops-npg-q", "tops-ppo-q")}
    area = next(v for v in claims.judge(b, _values(eff), TASKS) if v.measure == "curve_area")
    assert area.verdict == "supported"
    strict = claims.Claim("b", b.text, b.pairs, ("curve_area",), large=50.0)
    assert claims.judge(strict, _values(eff), TASKS)[0].verdict == "not detected"


def test_mvp_is_judged_in_the_npg_family_only_and_the_released_critic_by_its_own_labels():
    d = next(c for c in claims.CLAIMS if c.name == "d")
    low = {(t, "mvp"): -5.0 for t in TASKS}
    (v,) = claims.judge(d, _values(low), TASKS)
    assert v.verdict == "supported" and set(v.cells) == {(t, "NPG") for t in TASKS} and len(v.rows) == 12
    e = next(c for c in claims.CLAIMS if c.name == "e")
    v_wins = {(t, lab): 5.0 for t in TASKS for lab in ("tops-npg-v", "tops-ppo-v")}
    assert [x.verdict for x in claims.judge(e, _values(v_wins), TASKS)] == ["supported", "supported"]
    # TOPS with the released critic in claim (f): its own labels are compared
    f_v = claims.judge(F, _values(v_wins), TASKS, critic="v")[0]
    assert f_v.verdict == "supported" and {r.a for r in f_v.rows} == {"tops-npg-v", "tops-ppo-v"}
    with pytest.raises(ValueError, match="needs complete runs of tops-npg-q and npg on Swimmer-v5"):
        claims.judge(F, _values({}), ["Swimmer-v5"])


def test_seed_values_reads_the_measures_of_every_complete_run(tmp_path):
    runs = []
    for seed, final in ((10, 30.0), (11, 50.0)):
        name = f"npg__Hopper-v5__s{seed}"
        fake_run(tmp_path / "runs" / name, [(0, "periodic", {"return_mean": 0.0, "return_var": 1.0}),
                                            (300, "final", {"return_mean": final, "return_var": 4.0})], 300, algo="npg")
        runs.append({"name": name, "algo": "npg", "label": "npg", "env": "Hopper-v5", "seed": seed, "steps": 300,
                     "grid_point": {}})
    fake_run(tmp_path / "runs" / "unfinished", [(0, "periodic", {"return_mean": 0.0})], 300, algo="npg", final=False)
    runs.append({"name": "unfinished", "algo": "npg", "label": "npg", "env": "Hopper-v5", "seed": 12, "steps": 300,
                 "grid_point": {}})
    (tmp_path / "sweep.json").write_text(json.dumps({"spec": {}, "runs": runs}))
    got = claims.seed_values(tmp_path)
    assert list(got) == [("Hopper-v5", "npg")]
    assert got[("Hopper-v5", "npg")]["final_return"] == [30.0, 50.0]  # the unfinished run does not count
    assert got[("Hopper-v5", "npg")]["curve_area"] == [15.0, 25.0]
    assert claims.incomplete_runs(tmp_path) == [("unfinished", "unfinished")]  # the verdicts wait for it


def test_side_by_side_names_the_cells_whose_verdict_changed():
    npg_wins = {(t, "tops-npg-q"): 5.0 for t in TASKS}
    before = claims.judge(F, _values(npg_wins), TASKS)
    after = claims.judge(F, _values(npg_wins | {("Hopper-v5", "tops-ppo-q"): 5.0}), TASKS)
    table = claims.side_by_side(after, before, ("1e6", "3e5")).splitlines()
    assert table[0] == "| claim | measure | 3e5 | 1e6 | cells that changed |"
    assert table[2] == "| (f) | j_lambda | not detected | supported | Hopper-v5 PPO: not detected -> supported |"
    assert claims.side_by_side(before, before).splitlines()[2].endswith("| none |")
    assert claims.side_by_side(before, []).splitlines()[2] == "| (f) | j_lambda | - | not detected | - |"


def _study(root):
    """A tiny study by hand: a tuning sweep (``tops-npg-q`` and ``npg``, two grid points, two seeds)
    whose two readings of the selection window choose apart for ``tops-npg-q`` (0.1 by its last
    three steps, 0.01 by its last three rows), and the final runs of both selections under
    ``selected/``, the sweep.json there listing those of steps, as ``tops sweep`` leaves them."""
    from dataclasses import asdict

    from tops.runs import sweepdir
    from tops.sweeps.spec import SweepSpec, expand
    from tops.sweeps.selection import best_points, selected_runs, selected_spec

    spec = SweepSpec.parse({
        "name": "tiny-study", "algos": ["tops-npg-q", "npg"],
        "variants": {"tops-npg-q": {"algo": "tops-npg", "settings": {"critic": "q"}}},
        "envs": ["tops/RiskChain-v0"], "seeds": 2, "steps": 400, "eval_interval": 100,
        "settings": {"lam": 1.0, "gamma": 0.9, "n_envs": 2, "n_steps": 50},
        "actor_grid": {"npg": {"npg_max_kl": [0.1, 0.01]}},
        "select": {"metric": "j_lambda_sigma", "window": 3, "window_rule": "steps", "seeds": 3, "steps": 400}})
    # j at 200, 300, the periodic 400 and the final 400: steps read (200, 300, final), rows (300, 400, final)
    curves = {("tops-npg-q", 0.1): (1.0, 0.5, 0.0, 0.5), ("tops-npg-q", 0.01): (0.0, 0.5, 1.0, 0.5),
              ("npg", 0.1): (0.1, 0.1, 0.1, 0.1), ("npg", 0.01): (0.2, 0.2, 0.2, 0.2)}
    grid = expand(spec)
    for r in grid:
        j = curves[(r.label, r.grid_point["npg_max_kl"])]
        fake_run(root / "runs" / r.name, [(200, "periodic", {"j_lambda_sigma": j[0]}),
                                          (300, "periodic", {"j_lambda_sigma": j[1]}),
                                          (400, "periodic", {"j_lambda_sigma": j[2]}),
                                          (400, "final", {"j_lambda_sigma": j[3]})], 400, algo=r.algo)
    sweepdir.write_sweep(root, {"spec": spec.to_dict(), "runs": [asdict(r) for r in grid]})
    finals = {rule: selected_runs(root, rule) for rule in ("steps", "rows")}
    returns = {"npg": 10.0, "steps": 1.0, "rows": 20.0}  # tops-npg-q far below npg by steps, far above by rows
    for rule, runs in finals.items():
        for r in runs:
            ret = returns[rule if r.label == "tops-npg-q" else "npg"] + 0.5 * r.seed
            fake_run(r.dir, [(0, "periodic", {"return_mean": 0.0, "return_var": 1.0}),
                             (400, "final", {"return_mean": ret, "return_var": 1.0, "j_lambda_sigma": ret})],
                     400, algo=r.algo)
    chosen = selected_spec(spec, best_points(root, "j_lambda_sigma", window=3, window_rule="steps"))
    sweepdir.write_sweep(root / "selected", {"spec": chosen.to_dict(), "runs": [
        {"name": r.name, "algo": r.algo, "label": r.label, "env": r.env, "seed": r.seed, "steps": r.steps,
         "grid_point": r.grid_point} for r in finals["steps"]]})
    return finals


def test_the_final_runs_of_the_selection_by_either_window_rule_are_judged_apart(tmp_path):
    finals = _study(tmp_path)
    task = "tops/RiskChain-v0"
    steps, rows = ({r.name for r in finals[rule] if r.label == "tops-npg-q"} for rule in ("steps", "rows"))
    assert len(steps) == len(rows) == 3 and not steps & rows  # tops-npg-q's final runs differ
    assert [r.name for r in finals["steps"] if r.label == "npg"] == [r.name for r in finals["rows"] if r.label == "npg"]
    assert [r.seed for r in finals["steps"] if r.label == "npg"] == [2, 3, 4]  # the seeds after the grid's
    # each rule's runs, which the selected sweep.json need not list (it lists those of steps)
    by = {rule: claims.seed_values(runs) for rule, runs in finals.items()}
    assert by["steps"][(task, "tops-npg-q")]["final_return"] == [2.0, 2.5, 3.0]
    assert by["rows"][(task, "tops-npg-q")]["final_return"] == [21.0, 21.5, 22.0]
    assert by["steps"][(task, "npg")] == by["rows"][(task, "npg")]
    assert claims.seed_values(tmp_path / "selected") == by["steps"]
    assert claims.incomplete_runs(finals["rows"]) == []
    # one claim, TOPS against the risk-neutral NPG on the final return: the two selections' verdicts
    claim = claims.Claim("t", "TOPS ahead of NPG", (("tops", "neutral"),), ("final_return",), families=("NPG",))
    verdict = {rule: claims.judge(claim, values, [task])[0] for rule, values in by.items()}
    assert (verdict["steps"].verdict, verdict["rows"].verdict) == ("contradicted", "supported")
    table = claims.side_by_side([verdict["rows"]], [verdict["steps"]], ("rows", "steps")).splitlines()
    assert table[2] == f"| (t) | final_return | contradicted | supported | {task} NPG: contradicted -> supported |"


def test_the_verdict_script_picks_each_rules_final_runs_and_waits_for_them(tmp_path):
    from studies.paper_scale import verdicts as script
    from tops.sweeps.selection import selected_runs

    finals = _study(tmp_path)
    chosen = tmp_path / "selected"
    assert script.runs_of([str(chosen)], None) == [str(chosen)]  # the listed runs, as before
    for rule in ("steps", "rows"):
        assert [r.name for r in script.runs_of([str(chosen)], rule)] == [r.name for r in finals[rule]]
    with pytest.raises(SystemExit, match="SWEEP_DIR/selected"):
        script.runs_of([str(tmp_path)], "steps")
    # a rule's final runs not yet trained: the verdicts wait for them
    for r in finals["rows"]:
        if r.label == "tops-npg-q":
            (r.dir / "final.json").unlink()
    missing = claims.incomplete_runs(script.runs_of([str(chosen)], "rows"))
    assert len(missing) == 3 and {why for _, why in missing} == {"unfinished"}
    assert claims.incomplete_runs(script.runs_of([str(chosen)], "steps")) == []
    # the selection waits for every grid run, and a sweep without a select block selects nothing
    (tmp_path / "runs" / sorted(p.name for p in (tmp_path / "runs").iterdir())[0] / "final.json").unlink()
    with pytest.raises(SystemExit, match="grid run.* not finished.*waits for every one"):
        script.runs_of([str(chosen)], "steps")
    with pytest.raises(ValueError, match="records no select block"):
        selected_runs(chosen)


@pytest.mark.parametrize("cells, reading", [
    (["contradicted"] * 3 + ["not detected"] * 3, "partly contradicted"),  # the paper-scale (c)'s cells
    (["contradicted"] * 4 + ["not detected"] * 2, "contradicted"),
    (["supported"] * 2 + ["not detected"] * 4, "partly supported"),
    (["supported", "contradicted"] + ["not detected"] * 4, "mixed"),
    (["not detected"] * 6, "not detected"),
])
def test_the_six_way_reading_names_what_the_three_way_roll_up_calls_not_detected(cells, reading):
    assert claims.reading(cells) == reading
    assert claims._roll_up(cells) == ("contradicted" if reading == "contradicted" else "not detected")
