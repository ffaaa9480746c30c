"""The sampled global-TOPS study's table (``studies.exact_mdps.global_report``)."""

import json

from studies.exact_mdps.global_report import read_groups, report_table, settings_of, settle_step


def test_settle_step_is_the_first_step_after_which_the_gap_stays_small():
    r = {"steps": [10, 20, 30, 40], "gaps": [0.5, 0.01, 0.2, 0.04]}
    assert settle_step(r) == 40  # the dip at 20 does not count: the gap rose again
    assert settle_step({"steps": [10, 20], "gaps": [0.01, 0.02]}) == 10
    assert settle_step({"steps": [10], "gaps": [0.3]}) is None


def test_settings_are_read_from_the_file_name_less_the_shared_ones():
    stem = ("tops-global-npg_lam3_mdp0_s0_gamma0.9_global_candidate_batches10_global_search_step5.0_"
            "n_actions3_n_states6_rewardnormal_steps400000")
    assert settings_of(stem, "tops-global-npg") == ("global_candidate_batches=10, global_search_step=5.0", 400000)
    assert settings_of("tops-npg_lam3_mdp4_s0_gamma0.9_n_actions3_n_states6_rewardnormal_steps600000",
                       "tops-npg") == ("defaults", 600000)


def test_the_table_counts_successes_and_names_the_misses(tmp_path):
    base = "_lam3_mdp{}_s0_gamma0.9_n_actions3_n_states6_rewardnormal_steps1000"
    for k, (final, exact) in enumerate([(0.01, 0.3), (0.2, 0.3), (0.0, 0.0)]):
        r = {"algo": "tops-npg", "instance": k, "steps": [500, 1000], "gaps": [0.5, final], "exact_gap": exact}
        (tmp_path / f"tops-npg{base.format(k)}.json").write_text(json.dumps(r))
    lines = report_table(read_groups(tmp_path)).splitlines()
    assert lines[2] == "| tops-npg | defaults | 1,000 | 3 | 67% | 1 of 2 | 1,000 | 1: 0.200 |"
