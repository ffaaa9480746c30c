"""The tuning grid's choices as a Markdown table: contender x task -> the selected value and its
factor of the released value (a sweep with a three-point ``scale_grid``).

    python scripts/reproduction_selection.py results/reproduction > docs/reproduction/selection.md
"""
import json, sys
from pathlib import Path
d = Path(sys.argv[1])
sel = json.loads((d / "selection.json").read_text())
spec = json.loads((d / "sweep.json").read_text())["spec"]
envs = spec["envs"]
seeds = spec.get("seeds", 1)
print(f"Selected by the mean final {sel['metric']} over {seeds if isinstance(seeds, int) else len(seeds)} tuning seeds; "
      "cell: the chosen value (its factor of the released value).\n")
print("| contender | " + " | ".join(e.replace("-v5", "") for e in envs) + " |")
print("|---|" + "---|" * len(envs))
runs = json.loads((d / "sweep.json").read_text())["runs"]
for label, by_env in sel["selection"].items():
    cells = []
    for e in envs:
        c = by_env.get(e)
        if c is None:
            cells.append("-"); continue
        (k, v), = c["settings"].items()
        pts = sorted({r["grid_point"][k] for r in runs if r["label"] == label and r["env"] == e})
        factor = [0.3, 1, 3][pts.index(v)] if len(pts) == 3 else "?"
        cells.append(f"{k}={v:g} (x{factor})")
    print(f"| {label} | " + " | ".join(cells) + " |")
