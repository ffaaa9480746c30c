"""A write that fails (a full disk) ends in one line naming the file, and leaves every file it
would have replaced as it was, with no temp file behind."""

from __future__ import annotations

import errno

import pytest
import torch
from typer.testing import CliRunner

from tests.experiments.test_faults import assert_one_error_line
from tops.cli import app
from tops.persist import atomic_write


def _train(out):
    return CliRunner().invoke(app, ["train", "--algo", "tops-npg", "--env", "CartPole-v1", "--steps", "1024",
                                    "--eval-interval", "256", "--eval-episodes", "2", "--final-eval-episodes", "2",
                                    "--set", "n_envs=2", "--set", "n_steps=64", "--out", str(out), "--quiet"])


def _fail_on_call(monkeypatch, n: int, error: BaseException):
    real, calls = torch.save, [0]

    def save(obj, f, *a, **kw):
        calls[0] += 1
        if calls[0] == n:
            raise error
        return real(obj, f, *a, **kw)

    monkeypatch.setattr(torch, "save", save)


@pytest.mark.parametrize("error, words", [
    (RuntimeError("[enforce fail at inline_container.cc:672] . PytorchStreamWriter failed writing file data/3: "
                  "file write failed"), ["the write failed (PytorchStreamWriter failed writing file", "is the disk full?"]),
    (OSError(errno.ENOSPC, "No space left on device"), ["No space left on device"]),
])
def test_a_checkpoint_that_cannot_be_written_is_one_line_and_loses_nothing(tmp_path, monkeypatch, error, words):
    run = tmp_path / "run"
    _fail_on_call(monkeypatch, 3, error)  # the third checkpoint
    res = _train(run)
    assert_one_error_line(res, "cannot write", "ckpt-", *words)
    ckpts = sorted((run / "checkpoints").iterdir())
    assert len(ckpts) == 2 and not list(run.rglob("*.tmp"))
    monkeypatch.undo()
    res = CliRunner().invoke(app, ["train", "--resume", str(run), "--quiet"])  # once there is room again
    assert res.exit_code == 0, res.output


def test_a_text_file_that_cannot_be_written_leaves_the_old_one(tmp_path, monkeypatch):
    path = tmp_path / "f.json"
    atomic_write(path, "old")

    def full(f):
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(OSError, match="cannot write .*f.json: No space left on device"):
        atomic_write(path, full)
    assert path.read_text() == "old" and not list(tmp_path.glob("*.tmp"))
