"""The y-bias table of the segment study (``studies.risk.ybias``)."""

import json
import math

from tests.helpers import fake_run
from tops.runs.rundir import Row
from studies.risk.ybias import last_third, y_bias_table


def test_last_third_averages_the_last_finite_third():
    rows = [Row(s, "periodic", {"return_mean": 0.0}, {"y": v}) for s, v in enumerate([9.0, 9.0, float("nan"), 9.0,
                                                                                        1.0, 3.0, 5.0])]
    assert last_third(rows, "y") == 4.0  # six finite values: the last two
    assert last_third(rows[:1], "y") == 9.0
    assert math.isnan(last_third([Row(0, "periodic", {"return_mean": 0.0})], "y"))


def test_the_table_sets_training_y_against_the_evaluations_mean_reward(tmp_path):
    runs = []
    for seed, (final, sigma) in enumerate([(10.0, 0.2), (20.0, 0.4)]):
        name = f"tops-ppo__A-v0__s{seed}"
        evaluations = [(step, "periodic", {"return_mean": final, "reward_mean_sigma": sigma,
                                           "j_lambda_sigma": final / 100}) for step in (0, 100, 200)]
        evaluations.append((200, "final", {"return_mean": final, "j_lambda_sigma": final / 100}))
        fake_run(tmp_path / "runs" / name, evaluations, 200, algo="tops-ppo")  # y = 0.5 after step 0
        runs.append({"name": name, "algo": "tops-ppo", "label": "tops-ppo", "env": "A-v0", "seed": seed,
                     "steps": 200, "grid_point": {}})
    fake_run(tmp_path / "runs" / "unfinished", [(0, "periodic", {"return_mean": 1e6})], 200, final=False)
    runs.append({"name": "unfinished", "algo": "tops-npg", "label": "tops-ppo", "env": "A-v0", "seed": 9,
                 "steps": 200, "grid_point": {}})
    (tmp_path / "sweep.json").write_text(json.dumps({"spec": {}, "runs": runs}))
    lines = y_bias_table(tmp_path).splitlines()
    # seeds 0 and 1 only; ± = sd(10, 20) / sqrt(2) = 5; y - E_sigma[R] = 0.5 - 0.3
    assert lines[2] == "| A-v0 | tops-ppo | 2 | 15.0 ± 5.0 | 0.150 | 0.500 | 0.300 | +0.200 |"
    assert lines[-1].startswith("Means over seeds")
