"""The tabular routes page (``studies.risk.routes``): each run's learnt choice beside the
exact optima of both objectives."""

import json

import numpy as np

from tests.helpers import fake_run
from tops.runs import rundir
from studies.risk.routes import CHAIN, routes_report


def test_each_seeds_choice_sits_beside_the_exact_optima(tmp_path):
    runs = []
    coin, sure = np.eye(2)[np.zeros(4, int)].tolist(), np.eye(2)[np.ones(4, int)].tolist()
    for lam, policies in ((0.0, [coin, coin]), (10.0, [sure, coin])):
        for seed, pi in enumerate(policies):
            name = f"tops-npg__chain__lam{lam}__s{seed}"
            d = tmp_path / "runs" / name
            fake_run(d, [(0, "periodic", {}), (100, "final", {})], 100)
            final = rundir.read_final(d)
            final["policy"] = pi
            (d / "final.json").write_text(json.dumps(final))
            runs.append({"name": name, "algo": "tops-npg", "label": "tops-npg", "env": CHAIN, "seed": seed,
                         "steps": 100, "settings": {"lam": lam}, "grid_point": {"lam": lam}})
    fake_run(tmp_path / "runs" / "unfinished", [(0, "periodic", {})], 100, final=False)
    runs.append({"name": "unfinished", "algo": "tops-npg", "label": "tops-npg", "env": CHAIN, "seed": 5,
                 "steps": 100, "settings": {"lam": 0.0}, "grid_point": {"lam": 0.0}})
    (tmp_path / "sweep.json").write_text(json.dumps({"spec": {}, "runs": runs}))
    page = routes_report(tmp_path).splitlines()
    assert f"### {CHAIN}" in page
    # RiskChain's coin is best in mean, the sure loss once variance weighs (both objectives agree here)
    assert "| 0 | coin, coin | coin | coin |" in page
    assert "| 10 | sure loss, coin | sure loss | sure loss |" in page
    assert not any("GuardedMaze" in line for line in page)  # no maze runs: no maze table
