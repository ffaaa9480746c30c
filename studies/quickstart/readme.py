"""What the README's quickstart runs, read from the README itself: its ``tops train`` commands
and the tabular part of its Python snippet, and the generated blocks that report their results."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

from studies.tools import generated

README = Path(__file__).resolve().parents[2] / "README.md"
TABULAR_START = "P, R, mu0 = tabular.random_mdp("  # the snippet's tabular part starts at this line
COMMAND = "python -m studies.quickstart.report results/quickstart --write"


def _fences(text: str) -> list[str]:
    return re.findall(r"```[a-z]*\n(.*?)```", text, flags=re.S)


def train_commands(text: str) -> list[list[str]]:
    """The quickstart's ``tops train`` commands as argument lists (without ``tops``)."""
    quick = text[text.index("## Quickstart"):]
    block = next(b for b in _fences(quick) if b.lstrip().startswith("tops train"))
    return [shlex.split(line)[1:] for line in block.splitlines() if line.startswith("tops train")]


def tabular_snippet(text: str) -> str:
    """The Python snippet's imports and its tabular part (from ``TABULAR_START`` on), as code."""
    code = next(b for b in _fences(text) if "import tops" in b and TABULAR_START in b)
    imports = [line for line in code.splitlines() if line.startswith(("import ", "from "))]
    return "\n".join(imports) + "\n" + code[code.index(TABULAR_START):]


def marks(name: str) -> tuple[str, str]:
    """The markers of the README's generated block ``name`` (``studies.tools.generated``)."""
    return generated.markers(name, COMMAND)
