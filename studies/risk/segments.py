"""The segment study in one table: per task and contender, the final return and J_lambda, and how
far the training estimate of y strays from the per-step mean reward the evaluations measure
(``studies.risk.ybias``).

    python -m studies.risk.segments results/risk/segments > docs/studies/risk/segments/y_bias.md
"""

from __future__ import annotations

import sys

from studies.risk.ybias import y_bias_table

if __name__ == "__main__":
    print(y_bias_table(sys.argv[1]))
