"""A sweep's progress read from its directory (``tops status``, ``tops.sweeps.progress``)."""

import json

from typer.testing import CliRunner

from tests.helpers import fake_run, sweep_entry, write_sweep
from tops.cli import app
from tops.runs import rundir
from tops.sweeps.progress import progress_report, sweep_progress


def _sweep(root, states, spec=None):
    """A sweep of 1000-step runs, one per ``(label, env, state)``: done, unfinished (evaluated to
    step 400), failed (error.txt) or new (no directory)."""
    runs = []
    for i, (label, env, state) in enumerate(states):
        name = f"{label}__{env}__s{i}"
        run = root / "runs" / name
        if state == "done":
            fake_run(run, [(0, "periodic", {}), (1000, "final", {})], 1000)
        elif state == "unfinished":
            fake_run(run, [(0, "periodic", {}), (200, "periodic", {}), (400, "periodic", {})], 1000, final=False)
        elif state == "failed":
            fake_run(run, [(0, "periodic", {})], 1000, final=False)
            rundir.write_error(run, "Traceback: boom")
        runs.append(sweep_entry(name, label, env, i, 1000, algo="tops-npg"))
    return write_sweep(root, runs, spec)


def test_each_cell_counts_its_runs_by_state_and_the_steps_they_evaluated(tmp_path):
    d = _sweep(tmp_path, [("a", "X-v0", "done"), ("a", "X-v0", "unfinished"), ("a", "Y-v0", "failed"),
                          ("b", "X-v0", "new"), ("a", "X-v0", "new")])
    cells = {(c.label, c.env): c for c in sweep_progress(d)}
    assert list(cells) == [("a", "X-v0"), ("a", "Y-v0"), ("b", "X-v0")]
    ax = cells[("a", "X-v0")]
    assert ax.counts == {"done": 1, "damaged": 0, "unfinished": 1, "failed": 0, "new": 1}
    assert (ax.steps_done, ax.steps) == (1000 + 400, 3000)  # the failed run is on Y-v0
    assert cells[("a", "Y-v0")].counts["failed"] == 1 and cells[("a", "Y-v0")].steps_done == 0
    report = progress_report(d)
    assert report.splitlines()[0] == f"grid ({d}): 5 runs: 1 done, 0 damaged, 1 unfinished, 1 failed, 2 new; 28.0% of the steps"
    assert "| a | X-v0 | 1 | 0 | 1 | 0 | 1 | 47% |" in report
    assert report.endswith("no selection yet")


SPEC = {"name": "t", "algos": ["a"], "envs": ["X-v0"], "select": {"metric": "j_lambda_sigma", "seeds": 2}}


def test_the_selected_sweep_is_reported_once_it_exists(tmp_path):
    d = _sweep(tmp_path, [("a", "X-v0", "done")], SPEC)
    (d / "selection.json").write_text(json.dumps({"metric": "j_lambda_sigma", "selection": {}}))
    assert progress_report(d).endswith("selection saved, its runs not started")
    _sweep(d / "selected", [("a", "X-v0", "unfinished"), ("a", "X-v0", "new")],
           {"name": "t-selected", "algos": ["a"], "envs": ["X-v0"]})
    tail = progress_report(d).split("\n\n")[-2:]
    assert tail[0].startswith(f"selected ({d / 'selected'}): 2 runs: 0 done, 0 damaged, 1 unfinished, 0 failed, "
                              f"1 new; 20.0%")
    assert "| a | X-v0 | 0 | 0 | 1 | 0 | 1 | 20% |" in tail[1]


def test_a_selected_stage_left_by_an_earlier_sweep_of_another_definition_is_not_shown_as_this_ones(tmp_path):
    d = _sweep(tmp_path, [("a", "X-v0", "done")], SPEC)
    _sweep(d / "selected", [("a", "X-v0", "done")], {"name": "t-selected", "algos": ["a"], "envs": ["X-v0"]})
    later = dict(SPEC, name="u", algos=["b"])  # another sweep, run later in the same directory
    write_sweep(d, [sweep_entry("b__X-v0__s0", "b", "X-v0", 0, 1000, algo="tops-ppo")], later)
    report = progress_report(d)
    assert "not this sweep's selected runs (it is the selection of another sweep definition" in report
    assert "1 done" not in report.split("\n\n")[-1]
    write_sweep(d, [sweep_entry("b__X-v0__s0", "b", "X-v0", 0, 1000)], dict(later, select=None))
    assert "this sweep has no select block" in progress_report(d)


def test_a_damaged_run_is_counted_as_damaged_not_done(tmp_path):
    d = _sweep(tmp_path, [("a", "X-v0", "done"), ("a", "X-v0", "done")])
    run = d / "runs" / "a__X-v0__s1"
    (run / "evaluations.csv").write_text((run / "evaluations.csv").read_text()[:-7])  # cut mid-row
    assert sweep_progress(d)[0].counts == {"done": 1, "damaged": 1, "unfinished": 0, "failed": 0, "new": 0}
    assert "1 done, 1 damaged" in progress_report(d)


def test_status_reads_only_and_a_directory_without_a_sweep_is_refused(tmp_path):
    d = _sweep(tmp_path / "s", [("a", "X-v0", "unfinished")])
    before = sorted(p.relative_to(d) for p in d.rglob("*"))
    result = CliRunner().invoke(app, ["status", str(d)])
    assert result.exit_code == 0 and "1 unfinished" in result.output
    assert sorted(p.relative_to(d) for p in d.rglob("*")) == before
    result = CliRunner().invoke(app, ["status", str(tmp_path)])
    assert result.exit_code == 2 and "no sweep.json" in result.output
