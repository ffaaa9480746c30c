"""Generated blocks of a page: the text between two HTML comments that name the command which
writes it, so that a reader of the page (and of its Markdown source) knows where each number came
from and a re-run replaces the block alone."""

from __future__ import annotations

from pathlib import Path

from tops.persist import atomic_write


def markers(name: str, command: str) -> tuple[str, str]:
    """The begin and end comments of block ``name``, written by ``command``."""
    return f"<!-- begin {name}: {command} -->", f"<!-- end {name}: {command} -->"


def block(text: str, marks: tuple[str, str]) -> str:
    """The block between ``marks`` in ``text``, without the markers and their newlines."""
    begin, end = marks
    if begin not in text or end not in text or text.index(end) < text.index(begin):
        raise ValueError(f"no generated block between {begin} and {end}")
    return text[text.index(begin) + len(begin):text.index(end)].strip("\n")


def replace(text: str, marks: tuple[str, str], body: str) -> str:
    """``text`` with the block between ``marks`` replaced by ``body``."""
    block(text, marks)  # both markers are there, in order
    start, stop = text.index(marks[0]) + len(marks[0]), text.index(marks[1])
    return text[:start] + "\n" + body + "\n" + text[stop:]


def write(path: Path, marks: tuple[str, str], body: str) -> None:
    """Replace the block between ``marks`` in the file ``path`` (atomically); a page without the
    block is refused, naming it."""
    try:
        new = replace(path.read_text(), marks, body)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
    atomic_write(path, new)


__all__ = ["block", "markers", "replace", "write"]
