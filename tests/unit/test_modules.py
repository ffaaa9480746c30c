"""Source-level checks of the package's modules."""

import ast
from pathlib import Path

import tops

PACKAGE = Path(tops.__file__).parent


def _redefinitions(tree: ast.Module) -> list[tuple[str, int, int]]:
    seen: dict[str, int] = {}
    found = []
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            if node.name in seen:
                found.append((node.name, seen[node.name], node.lineno))
            seen[node.name] = node.lineno
    return found


def test_no_module_defines_a_top_level_name_twice():
    # a second definition silently replaces the first for every caller (a bench helper once
    # shadowed another of the same name and broke the contention measurement)
    bad = {str(p.relative_to(PACKAGE)): r for p in sorted(PACKAGE.rglob("*.py"))
           if (r := _redefinitions(ast.parse(p.read_text())))}
    assert not bad, f"functions or classes defined twice (name, first line, second line): {bad}"


def test_the_check_sees_a_redefinition():
    tree = ast.parse("def f():\n    pass\n\nclass C:\n    pass\n\ndef f():\n    pass\n")
    assert _redefinitions(tree) == [("f", 1, 7)]
