"""Final evaluation (20 episodes, eval seed 12345) of tops-ppo and tops-npg on InvertedPendulum-v5
(lam 1, action noise 0.1), seeds 0-2, 60k steps each, under whatever tops is on PYTHONPATH: run it
at two commits (a git worktree each) to compare learning side by side. Prints one JSON line per run.

    PYTHONPATH=/path/to/worktree/src python scripts/inverted_pendulum_before_after.py LABEL
"""

import json
import sys

import tops
from tops.threads import one_thread

one_thread()
label = sys.argv[1]
for algo in ("tops-ppo", "tops-npg"):
    for seed in range(3):
        a = tops.make(algo, "InvertedPendulum-v5", lam=1.0, action_noise=0.1, seed=seed)
        a.learn(60_000)
        m = a.evaluate(20, seed=12345)
        print(json.dumps({"code": label, "algo": algo, "seed": seed, "return_mean": m["return_mean"], "j": m["j_lambda_sigma"]}), flush=True)
