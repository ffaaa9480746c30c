"""CleanRL's published 1e6-step PPO returns (``results/reference/cleanrl-ppo-continuous.json``) as
the outside reference beside the paper-scale study's final returns, mean ± standard deviation over
each contender's seeds (``studies.paper_scale.reference``, ``studies.paper_scale.claims``):

    python -m studies.paper_scale.reference_table results/paper-scale/selected [--contenders ppo tops-ppo-q tops-ppo-v]

A reference, not a contender: CleanRL's figures are training-episode returns on the v4 tasks
without action noise; the study's are 100-episode final evaluations on v5 with action noise 0.1.
"""

from __future__ import annotations

import argparse

from studies.paper_scale import claims, reference

TASKS = {"Walker2d-v5": "Walker2d-v4", "Hopper-v5": "Hopper-v4", "InvertedPendulum-v5": "InvertedPendulum-v4"}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("sweeps", nargs="+", help="the final runs' sweep directories")
    p.add_argument("--reference", default="results/reference/cleanrl-ppo-continuous.json")
    p.add_argument("--contenders", nargs="+", default=["ppo", "tops-ppo-q", "tops-ppo-v"])
    a = p.parse_args()
    values = claims.seed_values(a.sweeps)
    ours = {f"{label} (final return)": {task: values.get((task, label), {}).get("final_return", []) for task in TASKS}
            for label in a.contenders}
    print(reference.reference_table(reference.read_reference(a.reference), TASKS, ours))


if __name__ == "__main__":
    main()
