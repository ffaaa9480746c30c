"""The portfolio tasks' parameters and exact optima as Markdown tables (docs/studies/portfolio/tasks.md),
or, with ``--gaps``, the study's normalised gaps per method and ``lam`` from the table ``tops
frontier`` wrote (docs/studies/portfolio/gaps.md); ``studies.portfolio.report``.

    python -m studies.portfolio.tables > docs/studies/portfolio/tasks.md
    python -m studies.portfolio.tables --gaps docs/studies/portfolio/frontier.csv > docs/studies/portfolio/gaps.md
    python -m studies.portfolio.tables --gaps docs/studies/portfolio/rescored/frontier.csv --deterministic \
        > docs/studies/portfolio/rescored/gaps.md
    python -m studies.portfolio.tables --replication docs/studies/portfolio/frontier.csv \
        docs/studies/portfolio/rescored/frontier.csv > docs/studies/portfolio/rescored/replication.md
"""

from __future__ import annotations

import sys

from studies.portfolio.report import gaps_page, replication_page, tasks_page

if __name__ == "__main__":
    args = sys.argv[1:]
    if args[:1] == ["--gaps"]:
        print(gaps_page(args[1], ("gap", "gap_deterministic") if "--deterministic" in args else ("gap",)))
    elif args[:1] == ["--replication"]:
        print(replication_page(args[1], args[2]), end="")
    else:
        print(tasks_page())
