"""The known-answer table's row merge: a refit of some modes replaces their rows, keeps the others
and orders rows by the modes' definitions."""

from studies.critics import known_answers as K
from tops.verify.critics import MODES


def test_merge_replaces_the_refit_modes_rows_and_keeps_the_rest_in_mode_order():
    first, second, third = list(MODES)[:3]
    old = [{"mode": second, "mdp": "0", "v": "old"}, {"mode": first, "mdp": "0", "v": "old"},
           {"mode": "a mode no longer defined", "mdp": "0", "v": "old"}, {"mode": second, "mdp": "1", "v": "old"}]
    new = [{"mode": third, "mdp": 0, "v": "new"}, {"mode": first, "mdp": 0, "v": "new"}]
    got = K.merge(old, new)
    assert [(r["mode"], r["v"]) for r in got] == [(first, "new"), (second, "old"), (second, "old"), (third, "new")]
    assert [r["mdp"] for r in got if r["mode"] == second] == ["0", "1"]
