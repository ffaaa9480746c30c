"""The README's quickstart figures, rendered from the committed results of
``studies.quickstart.run``: the two portfolio runs' final evaluations and the tabular snippet's
seconds and gap. With ``--write`` the README's generated blocks are replaced in place.

    python -m studies.quickstart.report results/quickstart --write
"""

from __future__ import annotations

import argparse
import json
import textwrap
from pathlib import Path

from studies.quickstart.readme import README, marks, train_commands
from studies.tools import generated
from tops.persist import atomic_write
from tops.runs import rundir


def _machine(m: dict) -> str:
    busy = m["load_average_1m"] > 1  # more than one process's worth of other work
    return (f"a {m['cpu_count']}-core machine at load average {m['load_average_1m']:.1f}"
            + (", with other work running" if busy else ""))


def _wrap(text: str) -> str:
    return textwrap.fill(text, width=100, break_on_hyphens=False, break_long_words=False)


def quickstart_block(results: Path, text: str) -> str:
    """The paragraph on the two ``tops train`` runs of the README's quickstart."""
    runs = []
    for args in train_commands(text):
        name = Path(args[args.index("--out") + 1]).name
        final = rundir.read_final(results / name)
        if final is None:
            raise ValueError(f"{results / name} is not a finished run: run python -m studies.quickstart.run first")
        cfg = rundir.read_config(results / name)["config"]
        machine = json.loads((results / f"{name}.machine.json").read_text())
        runs.append((cfg, final["metrics"], rundir.read_seconds(results / name), machine))
    (c0, m0, s0, h0), (c1, m1, s1, h1) = sorted(runs, key=lambda r: r[0]["lam"])
    seeds = sorted({c0["seed"], c1["seed"]})
    point = lambda m: (f"mean {m['reward_mean_sigma']:.4f} and variance {m['reward_var_sigma']:.4f} "  # noqa: E731
                       f"(episode return {m['return_mean']:.2f} +- {m['return_std']:.2f})")
    less_mean = 1 - m1["reward_mean_sigma"] / m0["reward_mean_sigma"]
    var_share = m1["reward_var_sigma"] / m0["reward_var_sigma"]
    sampled = not (c0.get("eval_deterministic") or c1.get("eval_deterministic"))
    policy = ("the stochastic policy, as every tops evaluation by default; `tops evaluate RUN --deterministic` "
              "scores the mean action" if sampled else "the mean action")
    return _wrap(f"Each run ends with a summary of its final evaluation ({policy}). Measured on {h0['date']} (seed "
            f"{', '.join(map(str, seeds))}, {s0:.0f} s and {s1:.0f} s on {_machine(h0)}): at `lambda = "
            f"{c0['lam']:g}` the per-step reward had {point(m0)}; at `lambda = {c1['lam']:g}`, "
            f"{point(m1)}. The risk-averse policy gives up {less_mean:.0%} of the mean for "
            f"{var_share:.0%} of the variance: `J_lambda = mean - lambda x variance` is the trade it makes.")


def tabular_block(results: Path) -> str:
    """The note on the Python snippet's tabular part."""
    t = json.loads((results / "tabular.json").read_text())
    gap = f"{t['gap']:.1g}".replace("e-0", "e-")
    return _wrap(f"(The tabular part: {t['seconds']:.0f} s, ending at a normalised gap of {gap}, where 0 "
            f"is the optimum and 1 the uniform policy, on {_machine(t)}, {t['date']}.)")


def render(results: Path, text: str) -> str:
    """``text`` (the README) with both generated blocks rendered from ``results``."""
    text = generated.replace(text, marks("quickstart"), quickstart_block(results, text))
    return generated.replace(text, marks("tabular"), tabular_block(results))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("results", type=Path)
    p.add_argument("--write", action="store_true", help="replace the README's blocks (else print the README)")
    a = p.parse_args()
    new = render(a.results, README.read_text())
    if a.write:
        atomic_write(README, new)
    else:
        print(new, end="")


if __name__ == "__main__":
    main()
