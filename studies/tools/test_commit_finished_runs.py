"""The committer of finished runs commits each finished run's small result files, and only them:
no checkpoint, no unfinished run, nothing else that is staged."""

from __future__ import annotations

import shutil
import subprocess
import time
from pathlib import Path

import pytest

SCRIPT = Path(__file__).with_name("commit_finished_runs.sh")


def _git(repo: Path, *args: str) -> str:
    return subprocess.run(["git", *args], cwd=repo, capture_output=True, text=True, check=True).stdout


@pytest.mark.skipif(shutil.which("git") is None, reason="needs git")
def test_a_finished_run_is_committed_alone_and_an_unfinished_one_waits(tmp_path):
    repo = tmp_path / "repo"
    repo.mkdir()
    _git(repo, "init", "-q")
    _git(repo, "config", "user.email", "t@example.org")
    _git(repo, "config", "user.name", "t")
    (repo / "README.md").write_text("x")
    _git(repo, "add", "README.md")
    _git(repo, "commit", "-q", "-m", "start")
    done, running = repo / "study/runs/a", repo / "study/runs/b"
    for d in (done, running):
        (d / "checkpoints").mkdir(parents=True)
        (d / "config.json").write_text("{}")
        (d / "evaluations.csv").write_text("step\n")
        (d / "checkpoints/ckpt-1.pt").write_text("weights")
    (done / "final.json").write_text("{}")
    (done / "timing.csv").write_text("step,seconds\n")
    (repo / "study/sweep.json").write_text("{}")
    (repo / "other.txt").write_text("staged by someone else")
    _git(repo, "add", "other.txt")
    proc = subprocess.Popen(["bash", str(SCRIPT), "study", "1"], cwd=repo, stdout=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and "results:" not in _git(repo, "log", "-1", "--format=%s"):
            time.sleep(0.2)
    finally:
        proc.terminate()
        proc.wait(10)
    assert _git(repo, "log", "-1", "--format=%s").strip() == "results: 1 finished run(s) of study"
    committed = set(_git(repo, "show", "--name-only", "--format=", "HEAD").split())
    assert committed == {"study/runs/a/config.json", "study/runs/a/evaluations.csv", "study/runs/a/final.json",
                         "study/runs/a/timing.csv", "study/sweep.json"}
    assert "other.txt" in _git(repo, "diff", "--cached", "--name-only")  # left staged, not committed
