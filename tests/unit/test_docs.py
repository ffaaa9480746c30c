"""The documentation holds together: the reference pages are what the docstrings say, every
setting has a docstring, and no relative link of a Markdown page points at a missing file."""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _generator():
    spec = importlib.util.spec_from_file_location("generate_reference", ROOT / "docs" / "reference" / "generate.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_reference_pages_are_what_the_code_says():
    gen = _generator()
    for name, make in gen.PAGES.items():
        assert (ROOT / "docs" / "reference" / name).read_text() == make(), (
            f"docs/reference/{name} is stale: run python docs/reference/generate.py")


def test_every_setting_and_public_name_has_a_docstring():
    from tops.config import Config

    gen = _generator()
    docs = gen.field_docs(Config)
    assert "(no docstring)" not in gen.settings_page()
    missing = [line for line in gen.api_page().splitlines() if "(no docstring)" in line]
    assert missing == [], f"public names without a docstring: {missing[:10]}"
    assert docs["lam"].startswith("Risk aversion lambda")

    class Two:
        a: int = 1
        """the a"""
        b: int = 2

    assert gen.field_docs(Two) == {"a": "the a"}


def test_the_reference_lists_modules_moved_out_of_the_package_nowhere():
    names = [m.__name__ for m in _generator().public_modules()]
    assert "tops.runs.rundir" in names and "tops.sweeps.execute" in names
    assert not any(n.startswith("tops.experiments") for n in names)


def _broken_links(page: Path) -> list[str]:
    broken = []
    for m in re.finditer(r"\]\(([^)\s#]+)(#[^)\s]*)?\)", page.read_text()):
        target = m.group(1)
        if re.match(r"^[a-z]+:", target):
            continue
        if not (page.parent / target).exists():
            broken.append(target)
    return broken


def test_no_relative_link_of_a_page_points_at_a_missing_file(tmp_path):
    (tmp_path / "a.md").write_text("[ok](b.md) [web](https://x.org) [bad](c/d.md#x)")
    (tmp_path / "b.md").write_text("")
    assert _broken_links(tmp_path / "a.md") == ["c/d.md"]
    tracked = subprocess.run(["git", "ls-files", "*.md"], cwd=ROOT, capture_output=True, text=True).stdout.split()
    pages = [ROOT / p for p in tracked if not p.startswith("results/") and (ROOT / p).exists()]
    assert pages, "no Markdown pages found"
    broken = {os.path.relpath(p, ROOT): b for p in pages if (b := _broken_links(p))}
    assert broken == {}


def tree_paths(text: str) -> list[str]:
    """The paths a page's first code block draws as an indented tree (folders end in ``/``)."""
    block = text.split("```")[1]
    paths, stack = [], []
    for line in block.splitlines():
        m = re.match(r"^( *)(\S+)", line)
        if not m or not m.group(2).endswith(("/", ".py", ".sh")):
            continue
        indent, name = len(m.group(1)), m.group(2)
        while stack and stack[-1][0] >= indent:
            stack.pop()
        paths.append("".join(s[1] for s in stack) + name)
        if name.endswith("/"):
            stack.append((indent, name))
    return paths


def test_the_architecture_page_draws_the_tree_as_it_is():
    assert tree_paths("```\na/\n  b.py  x\n  c/\n    d.py y\ne.sh\n```") == ["a/", "a/b.py", "a/c/", "a/c/d.py", "e.sh"]
    drawn = tree_paths((ROOT / "docs/design/architecture.md").read_text())
    assert [p for p in drawn if not (ROOT / p).exists()] == []
    modules = [str(p.relative_to(ROOT)) for p in sorted((ROOT / "src/tops").rglob("*.py"))
               if p.name != "__init__.py" or p.parent.name == "tops"]
    folders = [f"{p.relative_to(ROOT)}/" for p in sorted((ROOT / "studies").iterdir())
               if p.is_dir() and (p / "__init__.py").exists()]
    assert [m for m in modules + folders if m not in drawn] == []
