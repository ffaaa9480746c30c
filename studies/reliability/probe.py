"""A probe of tops' hostile cases: each case runs one command in a fresh directory (a subprocess
with one thread, an address-space cap and a time limit) and is classed by ``classify``; the
results go to OUT/probe.json, which ``report`` renders as docs/reliability.md.

    python -m studies.reliability.probe --out results/reliability
    python -m studies.reliability.report results/reliability > docs/reliability.md
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import resource
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

from studies.reliability.cases import CASES, TINY, Case, tops_cmd
from studies.reliability.classify import Outcome, classify, error_line
from tops.persist import atomic_write

MEMORY_CAP = 3 * 2**30  # bytes of address space a case may take
TIME_LIMIT = 120  # seconds a case may run


def _cap() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_CAP, MEMORY_CAP))


def _run(argv: list[str], cwd: Path) -> tuple[int | None, str]:
    env = {**os.environ, "TOPS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
           "MKL_NUM_THREADS": "1"}
    try:
        p = subprocess.run(argv, cwd=cwd, capture_output=True, text=True, timeout=TIME_LIMIT, env=env,
                           preexec_fn=_cap)
    except subprocess.TimeoutExpired:
        return None, ""
    return p.returncode, p.stdout + p.stderr


def _files(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*") if p.is_file()}


def _fill(arg: str, values: dict) -> str:
    """``arg`` with ``{name}`` replaced by each value (other braces, as in JSON, left alone)."""
    for k, v in values.items():
        arg = arg.replace("{" + k + "}", str(v))
    return arg


def run_case(case: Case, root: Path, fixtures: dict) -> dict:
    """One case in ``root/cases/<name>``: its outcome, class, seconds and message line."""
    d = root / "cases" / case.name
    d.mkdir(parents=True)
    if case.setup is not None:
        case.setup(d, fixtures)
    before = _files(root)
    argv = [_fill(a, {"dir": d, **fixtures}) for a in case.argv]
    t0 = time.perf_counter()
    rc, output = _run(argv, d)
    seconds = time.perf_counter() - t0
    escaped = sorted(f for f in _files(root) - before if not f.startswith(f"cases/{case.name}/"))
    output = output.replace(f"{d}/", "").replace(f"{root}/", "")  # paths in messages, relative to the case
    check = case.check(d, fixtures) if case.check is not None and rc is not None else None
    outcome = Outcome(rc, output, escaped, check, case.check_class)
    return {"case": case.name, "probes": case.probes, "class": classify(outcome, case.expect_rc, case.words),
            "rc": rc, "seconds": round(seconds, 1), "message": error_line(output)[:300], "escaped": escaped[:5]}


def prepare(root: Path) -> dict:
    """The runs the cases start from: two finished CartPole runs of other algorithms and seeds, with
    their checkpoints, and a small sweep over lam."""
    fx = {"fin": root / "fix" / "npg", "fin_ppo": root / "fix" / "ppo", "sweep": root / "fix" / "sweep"}
    for key, algo, seed in (("fin", "tops-npg", "3"), ("fin_ppo", "tops-ppo", "0")):
        rc, out = _run(tops_cmd("train", "--algo", algo, "--env", "CartPole-v1", "--seed", seed, *TINY,
                                "--out", str(fx[key])), root)
        if rc != 0:
            raise RuntimeError(f"preparing {key} failed: {out[-2000:]}")
    rc, out = _run(tops_cmd("sweep", "--algo", "tops-npg", "--env", "tops/RiskChain-v0", "--seeds", "2", "--steps",
                            "512", "--set", "gamma=0.9", "--grid", "lam=0,5", "--out", str(fx["sweep"])), root)
    if rc != 0:
        raise RuntimeError(f"preparing the sweep failed: {out[-2000:]}")
    return fx


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=Path("results/reliability"))
    a = p.parse_args()
    root = Path(tempfile.mkdtemp(prefix="tops-probe-"))
    try:
        fixtures = prepare(root)
        results = []
        for case in CASES:
            results.append(run_case(case, root, fixtures))
            r = results[-1]
            print(f"{r['class']:>28}  {r['case']}  ({r['seconds']} s)  {r['message'][:120]}", flush=True)
    finally:
        shutil.rmtree(root, ignore_errors=True)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    record = {"date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d"), "commit": commit,
              "cpu_count": os.cpu_count(), "load_average_1m": round(os.getloadavg()[0], 2),
              "memory_cap_gib": MEMORY_CAP / 2**30, "time_limit_s": TIME_LIMIT, "results": results}
    a.out.mkdir(parents=True, exist_ok=True)
    atomic_write(a.out / "probe.json", json.dumps(record, indent=1) + "\n")


if __name__ == "__main__":
    main()
