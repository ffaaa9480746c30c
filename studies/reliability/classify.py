"""How a probe case ended, from what its command did: the classes of the hostile reports."""

from __future__ import annotations

from dataclasses import dataclass, field

CLASSES = ("ok", "silently wrong", "data loss", "memory exhaustion", "hang", "writes outside its directory",
           "traceback", "unclear message")


@dataclass
class Outcome:
    """What a command did: its exit status (None: it ran past its time limit), its output, the
    files it wrote outside the directory it was given, and the case's own check (None: no check)."""

    rc: int | None
    output: str
    escaped: list[str] = field(default_factory=list)
    check: bool | None = None
    check_class: str = "silently wrong"


def error_line(output: str) -> str:
    """The command's last ``error:`` line, or its last line."""
    lines = [ln for ln in output.splitlines() if ln.strip()]
    errors = [ln for ln in lines if ln.startswith("error:") or "Error:" in ln]
    return (errors or lines or [""])[-1].strip()


def classify(outcome: Outcome, expect_rc: int, words: tuple[str, ...]) -> str:
    """The class of one case: a hang, memory exhaustion, a write outside its directory, a
    traceback, a failed check of its own (silently wrong or data loss), an exit other than
    expected or a message without the expected words (unclear), else ok."""
    if outcome.rc is None:
        return "hang"
    if "MemoryError" in outcome.output or outcome.rc in (-9, 137):
        return "memory exhaustion"
    if outcome.escaped:
        return "writes outside its directory"
    if "Traceback (most recent call last)" in outcome.output:
        return "traceback"
    if outcome.check is False:
        return outcome.check_class
    if (outcome.rc == 0) != (expect_rc == 0) or (expect_rc and outcome.rc != expect_rc):
        return "unclear message" if outcome.rc else "silently wrong"
    line = error_line(outcome.output) if expect_rc else outcome.output
    return "ok" if all(w in line for w in words) else "unclear message"
