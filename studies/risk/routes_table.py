"""What each tabular run of a lam sweep learned, in words, beside the exact optimum of each
objective (``studies.risk.routes``).

    python -m studies.risk.routes_table results/risk/tabular > docs/studies/risk/tabular/routes.md
"""

from __future__ import annotations

import sys

from studies.risk.routes import routes_report

if __name__ == "__main__":
    print(routes_report(sys.argv[1]))
