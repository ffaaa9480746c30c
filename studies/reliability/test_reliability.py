"""The probe's classes and its page."""

import json

import pytest

from studies.reliability.classify import Outcome, classify
from studies.reliability.report import counts, page


@pytest.mark.parametrize("outcome, expect_rc, words, cls", [
    (Outcome(None, ""), 2, (), "hang"),
    (Outcome(1, "MemoryError"), 2, (), "memory exhaustion"),
    (Outcome(-9, ""), 2, (), "memory exhaustion"),
    (Outcome(2, "error: x", escaped=["../a.png"]), 2, ("x",), "writes outside its directory"),
    (Outcome(1, "Traceback (most recent call last):\n  ValueError: x"), 2, ("x",), "traceback"),
    (Outcome(0, "done", check=False), 0, (), "silently wrong"),
    (Outcome(2, "error: refused", check=False, check_class="data loss"), 2, ("refused",), "data loss"),
    (Outcome(0, "trained"), 2, ("refused",), "silently wrong"),  # accepted what it should refuse
    (Outcome(1, "error: refused"), 2, ("refused",), "unclear message"),  # another exit status
    (Outcome(2, "error: something else"), 2, ("refused",), "unclear message"),
    (Outcome(2, "note\nerror: refused, as it must be"), 2, ("refused",), "ok"),
    (Outcome(0, "trained", check=True), 0, (), "ok"),
])
def test_each_outcome_gets_its_class(outcome, expect_rc, words, cls):
    assert classify(outcome, expect_rc, words) == cls


def test_the_page_counts_every_class_and_lists_every_case(tmp_path):
    results = [{"case": "a", "probes": "hang", "class": "ok", "rc": 2, "seconds": 1.0, "message": "error: x | y"},
               {"case": "b", "probes": "traceback", "class": "traceback", "rc": 1, "seconds": 2.5, "message": "boom"}]
    (tmp_path / "probe.json").write_text(json.dumps({"date": "2026-12-25", "commit": "abc", "cpu_count": 2,
                                                     "load_average_1m": 3.0, "memory_cap_gib": 3, "time_limit_s": 120,
                                                     "results": results}))
    (tmp_path / "memory.json").write_text(json.dumps({"run x": 512.4}))
    text = page(tmp_path)
    assert counts(results)["ok"] == 1 and counts(results)["traceback"] == 1 and counts(results)["hang"] == 0
    assert "| ok | 1 |" in text and "| hang | 0 |" in text and "| traceback | 1 |" in text
    assert "| a | hang | ok | 1 | error: x \\| y |" in text and "| run x | 512 |" in text
    assert "Commit: abc" in text and "date and commit not recorded" in text
    (tmp_path / "memory.json").write_text(json.dumps({"date": "2026-12-26", "commit": "def", "cpu_count": 2,
                                                      "load_average_1m": 2.5, "runs": {"run y": 300.0}}))
    text = page(tmp_path)
    assert "on 2026-12-26, commit def, a 2-core CPU at load average 2.5:" in text and "| run y | 300 |" in text
