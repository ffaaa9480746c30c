"""The sampled global-TOPS study in one table, from the results `tops verify --out DIR` keeps
(``studies.exact_mdps.global_report``).

    python -m studies.exact_mdps.verify_report results/global-verify/runs [--plot docs/studies/global-tops-sampled.png]

``--plot`` draws, for the runs at default settings, the gap against environment steps on the
instances where the exact TOPS iteration stalls.
"""

from __future__ import annotations

import argparse

from studies.exact_mdps.global_report import plot, read_groups, report_table

if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out_dir", help="the directory `tops verify --out` wrote")
    ap.add_argument("--plot", help="write the figure of the stalling instances here")
    a = ap.parse_args()
    groups = read_groups(a.out_dir)
    if a.plot:
        plot(groups, a.plot)
    print(report_table(groups))
