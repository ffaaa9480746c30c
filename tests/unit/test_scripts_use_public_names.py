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


def imported_names(source: str) -> list[tuple[str, str | None]]:
    """Every ``(module, name)`` a module's source imports from ``tops`` or ``studies``, function-local
    imports included (``name`` None for ``import module``), except the fallbacks for older layouts
    that an ``except ImportError`` handler holds."""
    tree = ast.parse(source)
    fallback = {id(n) for h in ast.walk(tree) if isinstance(h, ast.ExceptHandler)
                and isinstance(h.type, ast.Name) and h.type.id in ("ImportError", "ModuleNotFoundError")
                for stmt in h.body for n in ast.walk(stmt)}
    found = []
    for node in ast.walk(tree):
        if id(node) in fallback:
            continue
        if isinstance(node, ast.ImportFrom) and not node.level and (node.module or "").split(".")[0] in OURS:
            found += [(node.module, a.name) for a in node.names]
        elif isinstance(node, ast.Import):
            found += [(a.name, None) for a in node.names if a.name.split(".")[0] in OURS]
    return found


def unresolved(source: str) -> list[str]:
    """The imports of ``tops`` and ``studies`` in ``source`` that name no module or no name of one."""
    import importlib

    bad = []
    for module, name in imported_names(source):
        try:
            mod = importlib.import_module(module)
        except ImportError as exc:
            bad.append(f"{module}: {exc}")
            continue
        if name is not None and not hasattr(mod, name):
            try:
                importlib.import_module(f"{module}.{name}")
            except ImportError:
                bad.append(f"{module}.{name}")
    return bad


def test_the_import_check_finds_a_moved_module_and_a_missing_name():
    assert unresolved("def main():\n    from tops.experiments.sweep import run_sweep") == [
        "tops.experiments.sweep: No module named 'tops.experiments'"]
    assert unresolved("from tops.runs.rundir import no_such_name, read_rows") == ["tops.runs.rundir.no_such_name"]
    assert unresolved("from tops.runs import rundir\nimport studies.paper_scale.claims") == []
    assert unresolved("try:\n    from tops.runs.train import train\nexcept ImportError:\n    from tops.run import train") == []


@pytest.mark.parametrize("script", [*SCRIPTS, *sorted((ROOT / "studies").rglob("test_*.py"))],
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_every_import_of_a_study_or_benchmark_resolves(script):
    assert unresolved(script.read_text()) == []
