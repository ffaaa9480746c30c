"""Curves of plain run directories: read, thresholds, the reach table and the figure."""

from __future__ import annotations

import numpy as np
import pytest

from tops.analysis.curves import curve, figure, first_step_at, reach_table
from tops.runs.rundir import Row, write_rows


def _run(path, returns):
    path.mkdir(parents=True)
    rows = [Row(10 * i, "periodic", {"return_mean": r, "j_lambda_sigma": r / 1000}) for i, r in enumerate(returns)]
    write_rows(path, rows + [Row(10 * len(returns), "final", {"return_mean": -1.0, "j_lambda_sigma": 0.0})])
    return path


def test_first_step_and_the_reach_table_read_the_periodic_rows(tmp_path):
    a = _run(tmp_path / "a", [0, 500, 1000, 700, 1000])
    b = _run(tmp_path / "b", [0, 1000, 1000, 1000, 990])
    c = _run(tmp_path / "c", [0, 10, 20, 30, 40])
    steps, values = curve(a, "return_mean")
    np.testing.assert_array_equal(steps, [0, 10, 20, 30, 40])  # the final row is not a point of the curve
    assert first_step_at(steps, values, 1000) == 20 and first_step_at(steps, values, 2000) is None
    table = reach_table({"x": [a, b], "y": [c]}, target=1000).splitlines()
    assert table[2] == "| x | 20, 10 | 700, 990 |"
    assert table[3] == "| y | never | - |"


def test_the_figure_has_a_panel_per_metric_and_a_line_per_group(tmp_path):
    groups = {"x": [_run(tmp_path / "a", [0, 1, 2]), _run(tmp_path / "b", [0, 2, 4])], "y": [_run(tmp_path / "c", [1, 1, 1])]}
    fig = figure(groups, [("return_mean", "return"), ("j_lambda_sigma", "J")], "t", tmp_path / "f.png")
    assert (tmp_path / "f.png").stat().st_size > 0 and len(fig.axes) == 2
    assert [t.get_text() for t in fig.axes[0].get_legend().get_texts()] == ["x", "y"]
    np.testing.assert_allclose(fig.axes[0].lines[0].get_ydata(), [0, 1.5, 3])  # the mean over x's seeds
    with pytest.raises(ValueError, match="at least one run directory"):
        figure({"x": []}, [("return_mean", "r")], "t", tmp_path / "g.png")
