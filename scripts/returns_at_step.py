"""Each seed's periodic evaluation (return, j_lambda_sigma) at one step, for the SB3 variants and
tops-ppo-v on Hopper-v5 (docs/integrations.md):

    python scripts/returns_at_step.py 81920
"""
import csv
import glob
import sys

CONTENDERS = [("SB3 PPO + wrapper", "results/sb3-tops/sb3/runs/*Hopper*/evaluations.csv"),
              ("... without the gradient clip", "results/sb3-tops/sb3-noclip/runs/*Hopper*/evaluations.csv"),
              ("... with value_scale 0.01", "results/sb3-tops/sb3-vs/runs/*Hopper*/evaluations.csv"),
              ("tops-ppo-v", "results/sb3-tops/tops/runs/*Hopper*/evaluations.csv")]


def at(pattern: str, step: int) -> dict:
    out = {}
    for f in sorted(glob.glob(pattern)):
        rows = [r for r in csv.DictReader(open(f)) if r["kind"] == "periodic" and int(r["step"]) == step]
        if rows:
            out[f.split("__")[2]] = (float(rows[0]["eval/return_mean"]), float(rows[0]["eval/j_lambda_sigma"]))
    return out


def main() -> None:
    step = int(sys.argv[1])
    print(f"| at step {step} | return (seeds 2, 3, 4) | j_lambda_sigma (seeds 2, 3, 4) |\n|---|---|---|")
    for name, pattern in CONTENDERS:
        v = at(pattern, step)
        print(f"| {name} | {', '.join(f'{a:.0f}' for a, _ in v.values())} | "
              f"{', '.join(f'{j:.3f}' for _, j in v.values())} |")


if __name__ == "__main__":
    main()
