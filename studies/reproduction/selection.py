"""The tuning grid's choices as a Markdown table: contender x task -> the selected value and its
factor of the released value (a sweep with a three-point ``scale_grid``; ``tops.sweeps.selection``).

    python -m studies.reproduction.selection results/reproduction > docs/studies/reproduction/selection.md
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from tops.sweeps.selection import scale_factors, selection_table


def main() -> None:
    d = Path(sys.argv[1])
    sel = json.loads((d / "selection.json").read_text())
    spec = json.loads((d / "sweep.json").read_text())["spec"]
    seeds = spec.get("seeds", 1)
    print(f"Selected by the mean final {sel['metric']} over {seeds if isinstance(seeds, int) else len(seeds)} tuning "
          "seeds; cell: the chosen value (its factor of the released value).\n")
    envs = spec["envs"]
    print(selection_table(sel["selection"], envs, scale_factors(d, sel["selection"]),
                          [e.replace("-v5", "") for e in envs]))


if __name__ == "__main__":
    main()
