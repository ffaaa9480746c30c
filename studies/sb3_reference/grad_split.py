"""Exploratory (docs/guide/integrations.md).

    python -m studies.sb3_reference.grad_split Hopper-v5 0 20480 2 > results/sb3-tops/grad-split-lam0.txt
    python -m studies.sb3_reference.grad_split Hopper-v5 1 20480 2 > results/sb3-tops/grad-split-lam1.txt

How SB3 PPO's one clipped gradient splits between its policy and value losses, with and without
the TOPS wrapper (``studies.sb3_reference.reference.gradient_split``): after each rollout, the
norms of the policy-loss and 0.5 x value-loss gradients on one minibatch, before SB3's clip of
their sum to max_grad_norm. Arguments: ENV LAM STEPS SEED.
"""

import sys

from studies.sb3_reference.reference import gradient_split, split_lines

env_id, lam, steps, seed = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
rows, clip = gradient_split(env_id, lam, steps, seed)
print("\n".join(split_lines(env_id, lam, rows, clip)))
