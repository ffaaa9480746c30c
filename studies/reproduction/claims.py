"""Per-task rankings behind the verdicts on the paper's Section 5 claims, from the tables that
`tops plot` writes (final_table.csv, learning_table.csv) in a report directory
(``studies.reproduction.rankings``).

    python -m studies.reproduction.claims docs/studies/reproduction > docs/studies/reproduction/claims.md
"""

from __future__ import annotations

import sys

from studies.reproduction.rankings import rankings_report

if __name__ == "__main__":
    print(rankings_report(sys.argv[1]))
