"""The seed-for-seed table of contenders from several sweeps (``tops.analysis.paired``)."""

import pytest

from tests.helpers import fake_run, sweep_entry, write_sweep
from tops.analysis.paired import paired_table, parse_contender


def _sweep(root, label, finals: dict, unfinished=()):
    """A sweep directory of ``label``'s runs: ``finals`` maps ``(env, seed)`` to the final return."""
    runs = []
    for (env, seed), value in [*finals.items(), *((k, None) for k in unfinished)]:
        name = f"{label}__{env}__s{seed}"
        rows = [(0, "periodic", {"return_mean": 0.0})]
        if value is not None:
            rows.append((300, "final", {"return_mean": value, "j_lambda_sigma": value / 10}))
        fake_run(root / "runs" / name, rows, 300, algo="npg", final=value is not None)
        runs.append(sweep_entry(name, label, env, seed, 300, algo="npg"))
    return write_sweep(root, runs)


def test_the_table_compares_the_seeds_every_contender_finished(tmp_path):
    a = _sweep(tmp_path / "a", "mine", {("Hopper-v5", 2): 10.0, ("Hopper-v5", 3): 20.0, ("Hopper-v5", 4): 90.0,
                                         ("Walker2d-v5", 2): 5.0})
    b = _sweep(tmp_path / "b", "theirs", {("Hopper-v5", 2): 1.0, ("Hopper-v5", 3): 3.0}, unfinished=[("Hopper-v5", 4)])
    md = paired_table([(a, "mine"), (b, "theirs")], ["return_mean", "j_lambda_sigma"]).splitlines()
    assert md[0] == ("| task | seeds | mine: return_mean | theirs: return_mean | mine: j_lambda_sigma | "
                     "theirs: j_lambda_sigma |")
    # seed 4 is unfinished for one contender and Walker2d-v5 was run by one only: both left out
    assert md[2:] == ["| Hopper-v5 | 2, 3 | 15 (10, 20) | 2 (1, 3) | 1.5 (1, 2) | 0.2 (0.1, 0.3) |"]


def test_bad_contenders_are_refused(tmp_path):
    a = _sweep(tmp_path / "a", "mine", {("Hopper-v5", 2): 1.0})
    assert parse_contender(f"{a}:mine") == (a, "mine")
    for bad in ("mine", ":mine", f"{a}:"):
        with pytest.raises(ValueError, match="expected SWEEP_DIR:LABEL"):
            parse_contender(bad)
    with pytest.raises(ValueError, match="no complete run of 'other'"):
        paired_table([(a, "mine"), (a, "other")], ["return_mean"])
    with pytest.raises(ValueError, match="labels must differ"):
        paired_table([(a, "mine"), (a, "mine")], ["return_mean"])


def test_at_step_reads_each_seeds_periodic_evaluation_there(tmp_path):
    from tops.analysis.paired import at_step

    root = tmp_path / "s"
    runs = []
    for seed, (ret, done) in {3: (7.0, True), 1: (5.0, False), 2: (None, True)}.items():
        name = f"mine__Hopper-v5__s{seed}"
        rows = [(0, "periodic", {"return_mean": 0.0})]
        if ret is not None:  # seed 2 never reached step 100
            rows.append((100, "periodic", {"return_mean": ret, "j_lambda_sigma": ret / 10}))
        rows.append((200, "final", {"return_mean": 99.0}))
        fake_run(root / "runs" / name, rows, 200, algo="npg", final=done)
        runs.append(sweep_entry(name, "mine", "Hopper-v5", seed, 200, algo="npg"))
    runs.append(sweep_entry("mine__Walker2d-v5__s1", "mine", "Walker2d-v5", 1, 200, algo="npg"))  # listed, never started
    write_sweep(root, runs)
    got = at_step(root, "mine", "Hopper-v5", 100)
    assert list(got) == [1, 3]  # in seed order; an unfinished run's curve counts, a run without the step not
    assert got[1]["return_mean"] == 5.0 and got[3]["j_lambda_sigma"] == 0.7
    assert at_step(root, "mine", "Hopper-v5", 150) == {} and at_step(root, "mine", "Walker2d-v5", 100) == {}
