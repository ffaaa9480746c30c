import os
import sys

import torch

torch.set_num_threads(1)
os.environ.setdefault("MUJOCO_GL", "egl")
sys.path.insert(0, os.path.dirname(__file__))
