"""How often each final policy of a noisy-region frontier sweep is inside the noisy region.

    python -m studies.risk.region_share results/risk/cheetah [MORE_SWEEP_DIRS] [--episodes 10] > docs/studies/risk/cheetah/region.md

The table is ``studies.risk.region.region_table`` (it plays each complete run's ``model.pt``;
runs whose weights were not kept are left out and counted).
"""

from __future__ import annotations

import argparse

from studies.risk.region import region_table


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sweep_dirs", nargs="+", help="sweep directories (e.g. a sweep and a re-run that kept weights)")
    ap.add_argument("--episodes", type=int, default=10)
    args = ap.parse_args()
    print(region_table(args.sweep_dirs, args.episodes))


if __name__ == "__main__":
    main()
