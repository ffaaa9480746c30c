"""What a finished sweep's runs cost, before and after packing seeds into processes: process hours
and seeds per hour on this machine's cores (``tops.sweeps.budget.study_cost``).

    python -m studies.tools.throughput --labels tops-npg-q --workers 2 \\
        results/reproduction/selected=1 results/reproduction-throughput=5

Each argument is a sweep directory and the seeds per process it ran with.
"""

from __future__ import annotations

import argparse

from tops.sweeps.budget import study_cost


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("sweeps", nargs="+", help="SWEEP_DIR=SEEDS_PER_PROCESS")
    p.add_argument("--labels", nargs="*", default=None, help="only these contenders")
    p.add_argument("--workers", type=int, default=2, help="cores the sweeps ran on")
    a = p.parse_args()
    print(f"| sweep | seeds per process | runs | processes | process hours | seeds per hour ({a.workers} workers) |")
    print("|---|---|---|---|---|---|")
    for arg in a.sweeps:
        path, _, k = arg.rpartition("=")
        c = study_cost(path, int(k), a.workers, a.labels)
        print(f"| {path} | {k} | {c['runs']} | {c['processes']} | {c['process_hours']:.2f} | {c['seeds_per_hour']:.1f} |")


if __name__ == "__main__":
    main()
