"""The scripts that make docs/ pages and the benchmarks are thin: they call the package's public,
tested names, never a private one (a leading underscore), so what a page shows is what the tests
check."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[2]
SCRIPTS = sorted([*(ROOT / "scripts").glob("*.py"), *(ROOT / "benchmarks").glob("*.py")])


def private_uses(source: str) -> list[str]:
    """The private names of ``tops`` a module's source imports or reads off an imported tops module."""
    tree = ast.parse(source)
    modules, found = set(), []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == "tops":
            for alias in node.names:
                if alias.name.startswith("_"):
                    found.append(f"{node.module}.{alias.name}")
                modules.add(alias.asname or alias.name)
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "tops":
                    modules.add(alias.asname or alias.name.split(".")[0])
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__")
                and isinstance(node.value, ast.Name) and node.value.id in modules):
            found.append(f"{node.value.id}.{node.attr}")
    return found


def test_the_check_finds_private_names():
    assert private_uses("from tops.experiments.claims import _label, judge") == ["tops.experiments.claims._label"]
    assert private_uses("from tops.experiments import stats\nstats._bca(1)") == ["stats._bca"]
    assert private_uses("import tops.seeding as s\ns._x") == ["s._x"]
    assert private_uses("import numpy as np\nnp._NoValue\nfrom tops import cli\ncli.main()") == []


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_a_script_uses_only_public_names_of_the_package(script):
    assert private_uses(script.read_text()) == []
