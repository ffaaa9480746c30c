"""Settings for every test: one torch thread (the suite runs in parallel workers), headless MuJoCo.

Shared test envs live in ``tests/helpers.py`` (``from tests.helpers import count_env``): the tests
are a package, so pytest puts the repository root on the import path."""

import os

import torch

torch.set_num_threads(1)
os.environ.setdefault("MUJOCO_GL", "egl")
