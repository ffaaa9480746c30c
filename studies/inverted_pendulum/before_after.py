"""Final evaluation (20 episodes, eval seed 12345) of tops-ppo and tops-npg on InvertedPendulum-v5
(lam 1, action noise 0.1), seeds 0-2, 60k steps each, under whatever tops is on PYTHONPATH: run it
at two commits (a git worktree each) to compare learning side by side. Prints one JSON line per run.

    PYTHONPATH=/path/to/worktree/src python -m studies.inverted_pendulum.before_after LABEL [--lockstep]

With ``--lockstep`` the three seeds of each algorithm train and evaluate together in one loop
(``tops.runs.lockstep``): each line must then equal the line of that seed trained alone.
"""

import json
import sys

import tops
from tops.threads import one_thread

one_thread()
label, together = sys.argv[1], "--lockstep" in sys.argv[2:]
SEEDS, STEPS, EPISODES, EVAL_SEED = (0, 1, 2), 60_000, 20, 12345
for algo in ("tops-ppo", "tops-npg"):
    agents = [tops.make(algo, "InvertedPendulum-v5", lam=1.0, action_noise=0.1, seed=s) for s in SEEDS]
    if together:
        from tops.runs import lockstep

        lockstep.learn(agents, STEPS)
        metrics = lockstep.evaluate(agents, EPISODES, seeds=[EVAL_SEED] * len(agents))
    else:
        metrics = []
        for a in agents:
            a.learn(STEPS)
            metrics.append(a.evaluate(EPISODES, seed=EVAL_SEED))
    for s, m in zip(SEEDS, metrics):
        print(json.dumps({"code": label, "algo": algo, "seed": s, "return_mean": m["return_mean"],
                          "j": m["j_lambda_sigma"]}), flush=True)
