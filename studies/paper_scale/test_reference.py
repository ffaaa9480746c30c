"""Outside reference figures (``studies.paper_scale.reference``)."""

import json
from pathlib import Path

import pytest

from studies.paper_scale.reference import REQUIRED, read_reference, reference_table

COMMITTED = Path(__file__).parents[2] / "results/reference/cleanrl-ppo-continuous.json"


def test_the_committed_cleanrl_reference_reads_and_tabulates():
    ref = read_reference(COMMITTED)
    assert ref["steps"] == 1_000_000 and set(ref["returns"]) >= {"Hopper-v4", "Walker2d-v4", "InvertedPendulum-v4"}
    md = reference_table(ref, {"Hopper-v5": "Hopper-v4", "Swimmer-v5": "Swimmer-v4"}).splitlines()
    h = ref["returns"]["Hopper-v4"]
    assert md[2] == f"| Hopper-v5 | Hopper-v4 | {h[0]:.1f} ± {h[1]:.1f} |"
    assert md[3] == "| Swimmer-v5 | Swimmer-v4 | - |"  # not in the reference
    assert ref["commit"][:10] in md[-1] and "no action noise" in md[-1]


def test_our_columns_stand_beside_the_reference_as_mean_and_std_over_seeds():
    ref = read_reference(COMMITTED)
    ours = {"ppo (final return)": {"Hopper-v5": [1000.0, 2000.0, 3000.0]}, "tops-ppo-q": {"Hopper-v5": [5.0]}}
    md = reference_table(ref, {"Hopper-v5": "Hopper-v4", "Swimmer-v5": "Swimmer-v4"}, ours).splitlines()
    assert md[0].endswith("| ppo (final return) | tops-ppo-q |") and md[1] == "|---|---|---|---|---|"
    assert md[2].endswith("| 2000.0 ± 1000.0 (3 seeds) | 5.0 ± 0.0 (1 seed) |")  # sample std, ddof 1
    assert md[3] == "| Swimmer-v5 | Swimmer-v4 | - | - | - |"


def test_a_bad_reference_file_is_refused_by_what_is_wrong(tmp_path):
    good = json.loads(COMMITTED.read_text())
    path = tmp_path / "r.json"
    path.write_text(json.dumps({k: v for k, v in good.items() if k != "commit"}))
    with pytest.raises(ValueError, match="lacks commit"):
        read_reference(path)
    path.write_text(json.dumps({**good, "returns": {"Hopper-v4": [1.0]}}))
    with pytest.raises(ValueError, match=r"returns\['Hopper-v4'\] must be \[mean, std\]"):
        read_reference(path)
    path.write_text("{not json")
    with pytest.raises(ValueError, match="not a readable reference file"):
        read_reference(path)
    assert "returns" in REQUIRED
