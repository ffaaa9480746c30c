"""What the Q~ critic's advantage knows about the actions, under each TD target, on one policy.

    python -m studies.critics.signal_probe --env Hopper-v5 --steps 100000 --seeds 2 3 --out results/reproduction/probe
    python -m studies.critics.signal_probe --table results/critic-probe-hold

(``--table DIR``: the committed summaries under DIR as one Markdown table, nothing trained.)

The probe is ``studies.critics.probe`` (its docstring says what it measures); this runs it
per seed and prints the summaries.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from studies.critics.probe import probe


def table(out: Path) -> str:
    """Per shadow and seed: the median correlations with the GAE advantage and the TD residual over
    the batches, the spread of its action differences and their correlation with the rollouts'."""
    import json

    lines = ["| shadow Q~ | seed | corr. with GAE advantage | corr. with V~'s TD residual | spread of its action "
             "differences (rollouts': spread, reliability) | corr. with the rollouts' |", "|---|---|---|---|---|---|"]
    for f in sorted(out.glob("*/summary.json")):
        s = json.loads(f.read_text())
        med, truth = s["median"], s["ground_truth"]
        for name in dict.fromkeys(k.rsplit(":", 1)[0] for k in med):
            lines.append(f"| {name} | {s['seed']} | {med[name + ':corr']:.3f} | {med[name + ':corr_td']:.3f} | "
                         f"{truth[name + ':spread']:.3f} ({truth['truth_spread']:.3f}, {truth['truth_reliability']:.2f}) "
                         f"| {truth[name + ':truth_corr']:.2f} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--env", default="Hopper-v5")
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--seeds", type=int, nargs="+", default=[2, 3])
    ap.add_argument("--targets", nargs="+", default=["expected", "lambda"], help="the shadow critics' td_target")
    ap.add_argument("--states", type=int, default=64)
    ap.add_argument("--rollouts", type=int, default=16)
    ap.add_argument("--horizon", type=int, default=300)
    ap.add_argument("--out", type=Path, default=Path("results/reproduction/probe"))
    ap.add_argument("--table", type=Path, help="print the summaries under this directory as a table, train nothing")
    a = ap.parse_args()
    if a.table is not None:
        print(table(a.table))
        return
    for seed in a.seeds:
        summary = probe(a.env, seed, a.steps, a.targets, a.states, a.rollouts, a.horizon, a.out)
        print(f"{a.env}, seed {seed}: median over batches " + ", ".join(f"{k} {v:.3f}" for k, v in summary["median"].items()))
        for span, med in summary["median_by_steps"].items():
            print(f"  steps {span:>14}: " + ", ".join(f"{k} {v:.3f}" for k, v in med.items()))
        print("  ground truth at the end: " + ", ".join(f"{k} {v:.3f}" for k, v in summary["ground_truth"].items()))


if __name__ == "__main__":
    main()
