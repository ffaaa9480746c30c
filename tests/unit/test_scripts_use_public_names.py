"""The studies' code (their analyses, reports and scripts) and the benchmarks call the package's
public, tested names and each other's, never a private one (a leading underscore), so what a page
shows is what the tests check."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[2]
OURS = ("tops", "studies")  # the package and the studies' shared modules
SCRIPTS = sorted([*(p for p in (ROOT / "studies").rglob("*.py") if not p.name.startswith("test_")),
                  *(ROOT / "benchmarks").glob("*.py")])


def private_uses(source: str) -> list[str]:
    """The private names of ``tops`` or ``studies`` a module's source imports or reads off an imported tops module."""
    tree = ast.parse(source)
    modules, found = set(), []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] in OURS:
            for alias in node.names:
                if alias.name.startswith("_"):
                    found.append(f"{node.module}.{alias.name}")
                modules.add(alias.asname or alias.name)
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] in OURS:
                    modules.add(alias.asname or alias.name.split(".")[0])
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__")
                and isinstance(node.value, ast.Name) and node.value.id in modules):
            found.append(f"{node.value.id}.{node.attr}")
    return found


def test_the_check_finds_private_names():
    assert private_uses("from tops.analysis.stats import _bca, welch") == ["tops.analysis.stats._bca"]
    assert private_uses("from studies.paper_scale.claims import _label") == ["studies.paper_scale.claims._label"]
    assert private_uses("from tops.analysis import stats\nstats._bca(1)") == ["stats._bca"]
    assert private_uses("import tops.seeding as s\ns._x") == ["s._x"]
    assert private_uses("import numpy as np\nnp._NoValue\nfrom tops import cli\ncli.main()") == []


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: str(p.relative_to(ROOT)))
def test_a_script_uses_only_public_names_of_the_package(script):
    assert private_uses(script.read_text()) == []
