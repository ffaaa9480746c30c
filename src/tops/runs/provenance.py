"""What made a run, as its config.json records it: the package's commit and the versions of the
software that shape its numbers."""

from __future__ import annotations

import subprocess
from pathlib import Path


def git_commit() -> str | None:
    """The commit of the checkout this package runs from, or None outside a git checkout."""
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent, capture_output=True, text=True, timeout=5
        )
        return out.stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None


SOFTWARE = ("torch", "numpy", "gymnasium", "mujoco", "envpool")


def software() -> dict[str, str]:
    """Python, the machine and the installed versions of the packages that shape a run's numbers.

    A seed reproduces a run exactly on the same machine and software; another MuJoCo or torch
    release, or another CPU, can change floating-point results and so the trajectory."""
    import platform
    from importlib.metadata import PackageNotFoundError, version

    found = {"python": platform.python_version(), "machine": f"{platform.system()} {platform.machine()}"}
    for name in SOFTWARE:
        try:
            found[name] = version(name)
        except PackageNotFoundError:
            pass
    return found
