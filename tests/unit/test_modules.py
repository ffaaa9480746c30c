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


ROOT = PACKAGE.parents[1]
MAX_LINES = 600


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports_of(name: str, source: str, is_package: bool, known: set[str]) -> list[tuple[str, str | None]]:
    """Every import of a ``tops`` module in ``source`` (function-local ones too), resolved: the
    imported module (a submodule where the name is one, else the module named) and the name."""
    package = name.split(".") if is_package else name.split(".")[:-1]
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom):
            module = (".".join(package[: len(package) - node.level + 1] + ([node.module] if node.module else []))
                      if node.level else node.module or "")
            if module.split(".")[0] == "tops":
                found += [(f"{module}.{a.name}" if f"{module}.{a.name}" in known else module, a.name) for a in node.names]
        elif isinstance(node, ast.Import):
            found += [(a.name, None) for a in node.names if a.name.split(".")[0] == "tops"]
    return found


def import_graph() -> dict[str, set[str]]:
    paths = {_module_name(p): p for p in PACKAGE.rglob("*.py")}
    known = set(paths)
    return {m: {t for t, _ in imports_of(m, p.read_text(), p.name == "__init__.py", known) if t in known and t != m}
            for m, p in paths.items()}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, found, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_the_module_graph_of_the_imports_has_no_cycle():
    assert cycles(import_graph()) == []


def test_the_cycle_check_finds_a_cycle_through_a_function_local_import():
    known = {"tops.a", "tops.b", "tops.c"}
    graph = {"tops.a": {t for t, _ in imports_of("tops.a", "from . import b", False, known)},
             "tops.b": {t for t, _ in imports_of("tops.b", "def f():\n    from .c import x", False, known)},
             "tops.c": {t for t, _ in imports_of("tops.c", "import tops.a", False, known)}}
    assert cycles(graph) == [["tops.a", "tops.b", "tops.c"]]
    assert cycles({"tops.a": {"tops.b"}, "tops.b": set()}) == []


def test_no_private_name_is_imported_across_modules():
    known = {_module_name(p) for p in PACKAGE.rglob("*.py")}
    bad = [f"{_module_name(p)} imports {target}.{name}" for p in sorted(PACKAGE.rglob("*.py"))
           for target, name in imports_of(_module_name(p), p.read_text(), p.name == "__init__.py", known)
           if name and name.startswith("_") and not name.startswith("__")]
    assert bad == []
    assert imports_of("tops.x.y", "from ..z import _hidden", False, {"tops.z"}) == [("tops.z", "_hidden")]


def test_no_source_file_of_the_package_or_the_studies_is_over_600_lines():
    files = [*PACKAGE.rglob("*.py"), *(ROOT / "studies").rglob("*.py")]
    assert len(files) > 50
    long = {str(p.relative_to(ROOT)): n for p in files if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert long == {}
