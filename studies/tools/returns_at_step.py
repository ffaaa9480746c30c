"""Each seed's periodic evaluation (return, j_lambda_sigma) at one step, for the SB3 variants and
tops-ppo-v on Hopper-v5 (docs/guide/integrations.md; ``tops.analysis.paired.at_step``):

    python -m studies.tools.returns_at_step 81920
"""

from __future__ import annotations

import sys

from tops.analysis.paired import at_step

CONTENDERS = [("SB3 PPO + wrapper", "results/sb3-tops/sb3", "sb3-ppo-tops"),
              ("... without the gradient clip", "results/sb3-tops/sb3-noclip", "sb3-ppo-tops-mgn1e+06"),
              ("... with value_scale 0.01", "results/sb3-tops/sb3-vs", "sb3-ppo-tops-vs0.01"),
              ("tops-ppo-v", "results/sb3-tops/tops", "tops-ppo-v")]


def main() -> None:
    step = int(sys.argv[1])
    print(f"| at step {step} | return (seeds 2, 3, 4) | j_lambda_sigma (seeds 2, 3, 4) |\n|---|---|---|")
    for name, sweep, label in CONTENDERS:
        v = at_step(sweep, label, "Hopper-v5", step)
        returns = ", ".join(f"{m['return_mean']:.0f}" for m in v.values())
        js = ", ".join(f"{m['j_lambda_sigma']:.3f}" for m in v.values())
        print(f"| {name} | {returns} | {js} |")


if __name__ == "__main__":
    main()
