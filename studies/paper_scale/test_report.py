"""The report script regenerates a committed page of the study from the committed runs: its body
(below the header of date, machine, commit and command) is the page in docs/."""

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
    out = subprocess.run(["bash", str(ROOT / "studies/paper_scale/report.sh"), str(tmp_path), "reference.md"],
                         cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    made = (tmp_path / "reference.md").read_text()
    assert made.startswith("# Paper-scale study: CleanRL's 1e6-step PPO returns beside ours")
    assert body(made) == body((ROOT / "docs/studies/paper-scale/reference.md").read_text())
    assert not (tmp_path / "verdicts.md").exists()  # only the page asked for
