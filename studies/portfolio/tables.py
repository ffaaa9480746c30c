"""The portfolio tasks' parameters and exact optima as Markdown tables (docs/studies/portfolio/tasks.md),
or, with ``--gaps``, the study's normalised gaps per method and ``lam`` from the table ``tops
frontier`` wrote (docs/studies/portfolio/gaps.md); ``studies.portfolio.report``.

    python -m studies.portfolio.tables > docs/studies/portfolio/tasks.md
    python -m studies.portfolio.tables --gaps docs/studies/portfolio/frontier.csv > docs/studies/portfolio/gaps.md
"""

from __future__ import annotations

import sys

from studies.portfolio.report import gaps_page, tasks_page

if __name__ == "__main__":
    print(gaps_page(sys.argv[2]) if sys.argv[1:2] == ["--gaps"] else tasks_page())
