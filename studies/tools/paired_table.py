"""Final metrics of contenders from several sweep directories, on the seeds they share, task by task.

    python -m studies.tools.paired_table results/reproduction/selected:tops-npg-q \\
        results/reproduction/qlambda:tops-npg-qlambda results/reproduction/selected:tops-npg-v \\
        --metric return_mean --metric j_lambda_sigma

Each argument is ``SWEEP_DIR:LABEL``. For every task that all of them ran, the table gives each
contender's mean over the seeds that every contender finished (a seed-for-seed comparison), with
the per-seed values, from each run's ``final.json`` (``tops.analysis.paired``).
"""

from __future__ import annotations

import argparse

from tops.analysis.paired import paired_table, parse_contender


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("contenders", nargs="+", help="SWEEP_DIR:LABEL")
    ap.add_argument("--metric", action="append", default=None)
    a = ap.parse_args()
    try:
        print(paired_table([parse_contender(c) for c in a.contenders], a.metric or ["return_mean"]))
    except ValueError as exc:
        raise SystemExit(str(exc)) from None


if __name__ == "__main__":
    main()
