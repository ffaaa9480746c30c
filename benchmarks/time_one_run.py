"""Seconds of one run of the reproduction study's final stage (tops-npg with the Q~ critic on
HalfCheetah-v5, seed 2, the selected settings, evaluation every 1e4 steps on 10 episodes, 100 at
the end), to tell a change of the code from a change of the machine: run it from a worktree of
each commit, side by side, and compare with the study's committed ``timing`` of that run.

    PYTHONPATH=WORKTREE/src python benchmarks/time_one_run.py 100000

It uses only ``train``, whose import path it finds on old and new layouts.
"""

import sys
import tempfile
import time

from tops.threads import one_thread

one_thread()
try:
    from tops.runs.train import train
except ImportError:
    try:  # the layout of 2026-12-15 to 2026-12-24
        from tops.experiments.run import train
    except ImportError:  # the layout before 2026-12-15
        from tops.run import train

steps = int(sys.argv[1]) if len(sys.argv) > 1 else 300_000
with tempfile.TemporaryDirectory() as d:
    t = time.perf_counter()
    train("tops-npg", "HalfCheetah-v5", steps, d + "/r", lam=1.0, seed=2, eval_interval=10_000, eval_episodes=10,
          final_eval_episodes=100, checkpoint_every=5, progress=False, gamma=0.99, action_noise=0.1, critic="q",
          npg_max_kl=0.03, critic_lr=0.0005)
    print("seconds", time.perf_counter() - t)
