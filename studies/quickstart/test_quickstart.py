"""The README's quickstart figures come from the committed results, by the study's own code, and
the commands they come from are the README's."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from studies.quickstart import readme, report, run
from studies.tools import generated
from tops.runs import rundir

RESULTS = Path(__file__).resolve().parents[2] / "results" / "quickstart"


def test_the_readme_blocks_are_rendered_from_the_committed_results():
    text = readme.README.read_text()
    assert report.render(RESULTS, text) == text, "run python -m studies.quickstart.report results/quickstart --write"


def test_the_committed_runs_ran_the_readme_commands():
    commands = readme.train_commands(readme.README.read_text())
    assert len(commands) == 2
    for args in commands:
        opt = {k: args[args.index(k) + 1] for k in ("--algo", "--env", "--lam", "--steps", "--out")}
        meta = rundir.read_config(RESULTS / Path(opt["--out"]).name)
        cfg = meta["config"]
        assert (cfg["algo"], meta["env"], cfg["lam"]) == (opt["--algo"], opt["--env"], float(opt["--lam"]))
        assert meta["steps"] == int(opt["--steps"])


def test_the_paragraph_reports_the_runs_numbers(tmp_path):
    shutil.copytree(RESULTS, tmp_path / "r")
    path = tmp_path / "r" / "portfolio-lam3" / "final.json"
    final = json.loads(path.read_text())
    lam0 = json.loads((tmp_path / "r" / "portfolio-lam0" / "final.json").read_text())["metrics"]
    final["metrics"]["reward_mean_sigma"] = lam0["reward_mean_sigma"] / 4
    final["metrics"]["reward_var_sigma"] = 0.00123
    path.write_text(json.dumps(final))
    block = report.quickstart_block(tmp_path / "r", readme.README.read_text()).replace("\n", " ")
    assert "gives up 75% of the mean" in block and "variance 0.0012 " in block
    assert f"mean {lam0['reward_mean_sigma']:.4f}" in block


def test_the_readme_has_both_blocks_of_the_quickstart_command():
    text = readme.README.read_text()
    for name in ("quickstart", "tabular"):
        assert readme.marks(name)[0] in text and generated.block(text, readme.marks(name))


def test_the_tabular_snippet_is_the_readme_code_from_its_mdp_on():
    code = readme.tabular_snippet(readme.README.read_text())
    assert code.splitlines()[:3] == ["import numpy as np", "import tops", "from tops import tabular"]
    assert readme.TABULAR_START in code and "InvertedPendulum" not in code
    compile(code, "README.md", "exec")


@pytest.mark.slow
def test_the_quickstart_runs_again_to_the_same_numbers(tmp_path):
    """The README's two runs, trained again from its commands: the same final evaluations."""
    run.run_commands(readme.README.read_text(), tmp_path)
    for name in ("portfolio-lam0", "portfolio-lam3"):
        assert rundir.read_final(tmp_path / name)["metrics"] == rundir.read_final(RESULTS / name)["metrics"]
