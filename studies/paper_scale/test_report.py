"""The report script regenerates a page of the study: its header (date, machine, commit and
command), and a table whose reference columns (from the committed reference file, not from runs
that a running study may be adding) are the committed page's."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def body(text: str) -> str:
    """A page below its header: everything after the indented command line."""
    lines = text.splitlines()
    command = next(i for i, line in enumerate(lines) if line.startswith("    "))
    return "\n".join(lines[command + 1:]).strip()


def test_body_drops_the_header():
    assert body("# T\n\nDate: x. Command:\n\n    cmd --a\n\n| a |\n") == "| a |"


@pytest.mark.skipif(shutil.which("git") is None or not (ROOT / ".git").exists(), reason="needs the git checkout")
def test_the_report_script_regenerates_the_reference_page(tmp_path):
    # the tops columns change as the study's runs come in; the task and reference columns do not
    out = subprocess.run(["bash", str(ROOT / "studies/paper_scale/report.sh"), str(tmp_path), "reference.md"],
                         cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    made = (tmp_path / "reference.md").read_text()
    assert made.startswith("# Paper-scale study: CleanRL's 1e6-step PPO returns beside ours")
    ref_columns = lambda text: [row.split(" | ")[:3] for row in body(text).splitlines() if row.startswith("| ")]  # noqa: E731
    committed = ref_columns((ROOT / "docs/studies/paper-scale/reference.md").read_text())
    assert len(committed) >= 4 and ref_columns(made) == committed
    assert not (tmp_path / "verdicts.md").exists()  # only the page asked for
