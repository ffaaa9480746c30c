"""The protocol-cost table of docs/studies/performance.md, from bench result files and their manifest."""

import json

import pytest
from typer.testing import CliRunner

from tops.cli import app
from tops.bench.table import protocol_costs, protocol_table


def _result(path, env, sps, rss=None):
    path.write_text(json.dumps({"env": env, "median_sps": sps,
                                "peak_rss_mb": rss or {k: 100.0 + i for i, k in enumerate(sps)}}))


def _manifest(tmp_path, files, goal=None):
    m = tmp_path / "manifest.json"
    m.write_text(json.dumps({"files": files, **({"goal": goal} if goal else {})}))
    return m


def test_cells_are_env_rate_over_contender_rate_and_later_files_replace_earlier(tmp_path):
    _result(tmp_path / "a.json", "Hopper-v5", {"env-random": 2000.0, "protocol-tops-ppo-v": 1000.0,
                                               "protocol-tops-ppo-v-k10": 1600.0, "tops-ppo": 900.0})
    _result(tmp_path / "b.json", "Hopper-v5", {"env-random": 2500.0, "protocol-tops-ppo-v-k10": 2500.0,
                                               "protocol-varac-ppo-k10": 1250.0})
    m = _manifest(tmp_path, [{"file": "a.json", "commit": "aaa", "date": "d1"},
                             {"file": "b.json", "commit": "bbb", "date": "d2"}])
    cells = {(c.variant, c.seeds): c for c in protocol_costs(m)}
    assert set(cells) == {("tops-ppo-v", 1), ("tops-ppo-v", 10), ("varac-ppo", 10)}  # tops-ppo: not a protocol run
    assert cells["tops-ppo-v", 1].cost == pytest.approx(2.0) and cells["tops-ppo-v", 1].commit == "aaa"
    assert cells["tops-ppo-v", 10].cost == pytest.approx(1.0) and cells["tops-ppo-v", 10].commit == "bbb"
    assert cells["varac-ppo", 10].cost == pytest.approx(2.0)
    table = protocol_table(m).splitlines()
    assert table[0].startswith("| task | variant | 1 seed per process | 10 seeds in lockstep | at most 1.25x")
    rows = {r.split(" | ")[1]: r for r in table[2:]}
    assert rows["tops-ppo-v"] == "| Hopper-v5 | tops-ppo-v | 2.00x | 1.00x | yes | 101 | aaa / bbb |"
    assert rows["varac-ppo"] == "| Hopper-v5 | varac-ppo | not measured | 2.00x | no | 102 | - / bbb |"
    assert list(rows) == ["tops-ppo-v", "varac-ppo"]  # PROTOCOL's order


def test_bad_manifests_and_results_are_refused_with_what_was_wrong(tmp_path):
    with pytest.raises(ValueError, match="no bench manifest"):
        protocol_costs(tmp_path / "missing.json")
    (tmp_path / "bad.json").write_text("{\"files\": [{\"file\": \"x.json\"}]}")
    with pytest.raises(ValueError, match="not a bench manifest"):
        protocol_costs(tmp_path / "bad.json")
    m = _manifest(tmp_path, [{"file": "gone.json", "commit": "c", "date": "d"}])
    with pytest.raises(ValueError, match="not a readable tops bench result"):
        protocol_costs(m)
    _result(tmp_path / "noenv.json", "Hopper-v5", {"protocol-tops-ppo-v": 10.0})
    m = _manifest(tmp_path, [{"file": "noenv.json", "commit": "c", "date": "d"}])
    with pytest.raises(ValueError, match="no env-random rate"):
        protocol_costs(m)


def test_cli_prints_the_table_without_measuring(tmp_path):
    _result(tmp_path / "a.json", "Walker2d-v5", {"env-random": 3000.0, "protocol-mvpi-npg-k10": 2500.0})
    m = _manifest(tmp_path, [{"file": "a.json", "commit": "abc", "date": "d"}], goal=1.1)
    res = CliRunner().invoke(app, ["bench", "--table", str(m)])
    assert res.exit_code == 0, res.output
    assert "| Walker2d-v5 | mvpi-npg | not measured | 1.20x | no |" in res.output and "at most 1.1x" in res.output
    res = CliRunner().invoke(app, ["bench", "--table", str(tmp_path / "nope.json")])
    assert res.exit_code != 0 and "no bench manifest" in res.output
