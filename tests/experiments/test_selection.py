"""Selection tables and the two-rule sensitivity report (``tops.sweeps.selection``)."""

import json

import pytest

from tests.helpers import fake_run, sweep_entry, write_sweep
from tops.sweeps.selection import (grid_edges, rule_agreement, scale_factors, selection_table, tied_best,
                                        window_rule_agreement)
from tops.sweeps.selection import best_points

ENVS = ["Hopper-v5", "Walker2d-v5"]


def _write_sweep(root, scores):
    """A sweep of finished runs by hand: ``{(label, env, npg_max_kl): ((return, j) per seed)}``."""
    runs = []
    for (label, env, kl), per_seed in scores.items():
        for seed, (ret, j) in enumerate(per_seed):
            name = f"{label}__{env}__kl{kl}__s{seed}"
            # the last two evaluations count (window 2): an earlier, better one must not
            fake_run(root / "runs" / name, [(0, "periodic", {"return_mean": 1e6, "j_lambda_sigma": 1e6}),
                                            (100, "periodic", {"return_mean": ret, "j_lambda_sigma": j}),
                                            (200, "final", {"return_mean": ret, "j_lambda_sigma": j})], 200,
                     algo="npg" if label == "npg" else "tops-npg")
            runs.append(sweep_entry(name, label, env, seed, 200, grid_point={"npg_max_kl": kl}))
    return write_sweep(root, runs, {"envs": ENVS})


def _grid_sweep(root):
    """Two contenders, two grid points each, two seeds; on Walker2d-v5 tops-npg's point 0.1 has
    the higher return and 0.01 the higher j_lambda_sigma (the rules disagree there only)."""
    scores = {  # (label, env, npg_max_kl) -> (return, j) per seed
        ("tops-npg", "Hopper-v5", 0.1): ((10, 1.0), (12, 1.2)),
        ("tops-npg", "Hopper-v5", 0.01): ((5, 0.5), (6, 0.6)),
        ("tops-npg", "Walker2d-v5", 0.1): ((50, 0.1), (60, 0.2)),
        ("tops-npg", "Walker2d-v5", 0.01): ((40, 0.9), (30, 0.8)),
        ("npg", "Hopper-v5", 0.1): ((1, 0.1), (1, 0.1)),
        ("npg", "Hopper-v5", 0.01): ((2, 0.2), (2, 0.2)),
    }
    return _write_sweep(root, scores)


def test_the_rules_are_compared_cell_by_cell(tmp_path):
    d = _grid_sweep(tmp_path)
    table, differ, cells = rule_agreement(d, "j_lambda_sigma", "return_mean", window=2)
    assert (differ, cells) == (1, 3)  # npg has no Walker2d-v5 runs: no cell
    rows = table.splitlines()[2:]
    assert "| tops-npg | Walker2d-v5 | npg_max_kl=0.01 | npg_max_kl=0.1 | **no** |" in rows
    assert "| tops-npg | Hopper-v5 | npg_max_kl=0.1 | npg_max_kl=0.1 | yes |" in rows
    assert "| npg | Hopper-v5 | npg_max_kl=0.01 | npg_max_kl=0.01 | yes |" in rows
    # a score is the mean over seeds of each run's last `window` evaluations: the early 1e6 is out at 2
    best = best_points(d, "j_lambda_sigma", window=2)["tops-npg"]["Hopper-v5"]
    assert best["score"] == pytest.approx(1.1) and best["seeds"] == 2
    assert best_points(d, "j_lambda_sigma", window=3)["tops-npg"]["Hopper-v5"]["score"] > 1e5
    assert not (d / "selection.json").exists()  # computing a selection writes nothing


def test_selection_table_lists_every_contender_and_task(tmp_path):
    sel = best_points(_grid_sweep(tmp_path), "j_lambda_sigma", window=2)
    md = selection_table(sel, ENVS).splitlines()
    assert md[0] == "| contender | Hopper-v5 | Walker2d-v5 |"
    assert "| tops-npg | npg_max_kl=0.1 | npg_max_kl=0.01 |" in md
    assert "| npg | npg_max_kl=0.01 | - |" in md


def test_scale_factors_name_each_chosen_values_place_on_its_scale_grid(tmp_path):
    d = _grid_sweep(tmp_path)
    spec = json.loads((d / "sweep.json").read_text())
    spec["spec"]["scale_grid"] = {"npg": {"npg_max_kl": [1.0, 0.1]}}  # unsorted on purpose: factors sort too
    (d / "sweep.json").write_text(json.dumps(spec))
    sel = best_points(d, "j_lambda_sigma", window=2)
    factors = scale_factors(d, sel)
    assert factors == {("tops-npg", "Hopper-v5"): {"npg_max_kl": 1.0}, ("tops-npg", "Walker2d-v5"): {"npg_max_kl": 0.1},
                       ("npg", "Hopper-v5"): {"npg_max_kl": 0.1}}
    md = selection_table(sel, ENVS, factors, ["Hopper", "Walker2d"]).splitlines()
    assert md[0] == "| contender | Hopper | Walker2d |"
    assert "| tops-npg | npg_max_kl=0.1 (x1) | npg_max_kl=0.01 (x0.1) |" in md
    # an axis whose values do not match its factors one to one names no factor
    spec["spec"]["scale_grid"] = {"npg": {"npg_max_kl": [0.3, 1.0, 3.0]}}
    (d / "sweep.json").write_text(json.dumps(spec))
    assert scale_factors(d, sel) == {}


def test_ties_list_the_cells_where_several_points_share_the_best_score_and_which_was_chosen(tmp_path):
    # on Hopper-v5 three points of tops-npg reach 1.0 on both seeds; 3e-05 sorts after 0.0003 and
    # 0.003 as JSON text, so it is not the one chosen, though the smallest number
    d = _write_sweep(tmp_path, {
        ("tops-npg", "Hopper-v5", 3e-05): ((9, 1.0), (9, 1.0)),
        ("tops-npg", "Hopper-v5", 0.003): ((9, 1.0), (9, 1.0)),
        ("tops-npg", "Hopper-v5", 0.0003): ((9, 1.0), (9, 1.0)),
        ("tops-npg", "Hopper-v5", 0.1): ((9, 1.0), (9, 0.9)),  # 0.95 on average: not tied
        ("tops-npg", "Walker2d-v5", 0.1): ((9, 0.5), (9, 0.5)),
        ("tops-npg", "Walker2d-v5", 0.01): ((9, 0.4), (9, 0.6)),  # the same mean, 0.5: tied too
        ("npg", "Hopper-v5", 0.1): ((1, 0.1), (1, 0.3)),
        ("npg", "Hopper-v5", 0.01): ((2, 0.2), (2, 0.1)),
    })
    table, tied, cells = tied_best(d, "j_lambda_sigma", window=2)
    assert (tied, cells) == (2, 3)
    rows = table.splitlines()[2:]
    assert rows == ["| tops-npg | Hopper-v5 | 1 | 3 | 4 | **npg_max_kl=0.0003**; npg_max_kl=0.003; npg_max_kl=3e-05 |",
                    "| tops-npg | Walker2d-v5 | 0.5 | 2 | 2 | **npg_max_kl=0.01**; npg_max_kl=0.1 |"]
    assert best_points(d, "j_lambda_sigma", window=2)["tops-npg"]["Hopper-v5"]["settings"] == {"npg_max_kl": 0.0003}
    # at window 3 the early 1e6 counts for every run alike: the means still tie where they did
    assert tied_best(d, "j_lambda_sigma", window=3)[1] == 2


def test_grid_edges_flag_choices_at_either_end_of_an_axis_of_three_or_more_values(tmp_path):
    d = _write_sweep(tmp_path, {
        ("tops-npg", "Hopper-v5", 0.1): ((9, 0.2), (9, 0.2)),
        ("tops-npg", "Hopper-v5", 0.01): ((9, 0.9), (9, 0.9)),  # inside: not an edge
        ("tops-npg", "Hopper-v5", 0.001): ((9, 0.1), (9, 0.1)),
        ("tops-npg", "Walker2d-v5", 0.1): ((9, 0.1), (9, 0.1)),
        ("tops-npg", "Walker2d-v5", 0.01): ((9, 0.2), (9, 0.2)),
        ("tops-npg", "Walker2d-v5", 0.001): ((9, 0.5), (9, 0.5)),  # the lowest value: an edge
        ("npg", "Hopper-v5", 0.1): ((1, 0.3), (1, 0.3)),  # two values only: no inside, not counted
        ("npg", "Hopper-v5", 0.01): ((2, 0.2), (2, 0.1)),
    })
    sel = best_points(d, "j_lambda_sigma", window=2)
    table, edge, cells, chance = grid_edges(d, sel)
    assert (edge, cells) == (1, 2) and chance == pytest.approx(2 * 2 / 3)  # two of three values are ends
    assert table.splitlines()[2:] == ["| tops-npg | Walker2d-v5 | npg_max_kl=0.001 | npg_max_kl=0.001 (lowest of 3) |"]
    sel["tops-npg"]["Hopper-v5"]["settings"] = {"npg_max_kl": 0.1}  # the highest end counts too
    table, edge, _, _ = grid_edges(d, sel)
    assert edge == 2 and "npg_max_kl=0.1 (highest of 3)" in table


def test_the_two_readings_of_the_window_are_compared_cell_by_cell_with_both_scores(tmp_path):
    """A final evaluation at the step of the last periodic one: by steps a run's last three
    evaluations are 100, 200 and the final one; by rows 200, the periodic 300 and the final one."""
    curves = {  # (label, npg_max_kl) -> j at 100, 200, 300 (periodic), 300 (final), both seeds alike
        ("tops-npg", 0.1): (1.0, 0.5, 0.0, 0.5),  # 2/3 by steps, 1/3 by rows
        ("tops-npg", 0.01): (0.0, 0.5, 1.0, 0.5),  # 1/3 by steps, 2/3 by rows
        ("npg", 0.1): (0.3, 0.3, 0.3, 0.3),
        ("npg", 0.01): (0.2, 0.2, 0.2, 0.2),
    }
    runs = []
    for (label, kl), j in curves.items():
        for seed in (0, 1):
            name = f"{label}__Hopper-v5__kl{kl}__s{seed}"
            rows = [(step, kind, {"j_lambda_sigma": v, "return_mean": v}) for (step, kind), v
                    in zip([(100, "periodic"), (200, "periodic"), (300, "periodic"), (300, "final")], j)]
            fake_run(tmp_path / "runs" / name, rows, 300, algo="npg" if label == "npg" else "tops-npg")
            runs.append(sweep_entry(name, label, "Hopper-v5", seed, 300, grid_point={"npg_max_kl": kl}))
    d = write_sweep(tmp_path, runs, {"envs": ["Hopper-v5"]})
    table, differ, cells, scores = window_rule_agreement(d, "j_lambda_sigma", 3)
    assert (differ, cells) == (1, 2)
    assert table.splitlines()[0] == "| contender | task | by steps | by rows | same |"
    assert "| tops-npg | Hopper-v5 | npg_max_kl=0.1 | npg_max_kl=0.01 | **no** |" in table.splitlines()
    assert "| npg | Hopper-v5 | npg_max_kl=0.1 | npg_max_kl=0.1 | yes |" in table.splitlines()
    assert scores.splitlines() == [
        "| contender | task | grid point | chosen by | j_lambda_sigma by steps | j_lambda_sigma by rows |",
        "|---|---|---|---|---|---|",
        "| tops-npg | Hopper-v5 | npg_max_kl=0.1 | steps | **0.6667** | 0.3333 |",
        "| tops-npg | Hopper-v5 | npg_max_kl=0.01 | rows | 0.3333 | **0.6667** |"]
    assert window_rule_agreement(d, "j_lambda_sigma", 3, ("rows", "steps"))[3].splitlines()[2] == \
        "| tops-npg | Hopper-v5 | npg_max_kl=0.01 | rows | **0.6667** | 0.3333 |"
    assert window_rule_agreement(d, "j_lambda_sigma", 1)[1] == 0  # one evaluation: both read the final one
    # the other tables read the window as they are told
    assert rule_agreement(d, "j_lambda_sigma", "return_mean", 3, "rows")[1] == 0
    assert tied_best(d, "j_lambda_sigma", 3, "rows")[1] == 0
    with pytest.raises(ValueError, match="window_rule must be one of 'steps', 'rows'"):
        window_rule_agreement(d, "j_lambda_sigma", 3, ("steps", "row"))
