"""What made a run, as its config.json records it: the package's commit, the versions of the
software that shape its numbers, and the run's fingerprint."""

from __future__ import annotations

import hashlib
import json
import subprocess
from pathlib import Path
from typing import Any


def fingerprint(algo: str, env: str, seed: int, steps: int, settings: dict, run_args: dict) -> str:
    """A short hash of everything that shapes a run: two runs share it only if they are the same.
    config.json keeps it, and so does every checkpoint, final.json and model.pt the run writes,
    so a file of another run is recognised before it is trusted."""
    blob = json.dumps([algo, env, seed, steps, settings, run_args], sort_keys=True, default=repr)
    return hashlib.sha256(blob.encode()).hexdigest()[:10]


def env_name(env: Any) -> str:
    """The env as a fingerprint names it: its id, or an env-building callable's qualified name
    (its repr holds a memory address, which no two processes share)."""
    if isinstance(env, str):
        return env
    return f"<callable {getattr(env, '__module__', '?')}.{getattr(env, '__qualname__', type(env).__qualname__)}>"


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
