"""The plan reads the study's protocol from the paper-scale preset: Appendix C.2's grids (four
NPG step sizes by three critic step sizes, three by three for PPO, MVP untuned), two tuning seeds,
and the final phase's ten seeds of 1e6 steps."""

from __future__ import annotations

from studies.paper_scale import plan


def test_the_tuning_runs_are_the_papers_grid_times_two_seeds():
    runs = plan.tuning_runs()
    assert runs["mvp"] == 2
    assert {runs[a] for a in ("tops-npg-q", "tops-npg-v", "mvpi-npg", "varac-npg", "npg")} == {4 * 3 * 2}
    assert {runs[a] for a in ("tops-ppo-q", "tops-ppo-v", "mvpi-ppo", "varac-ppo", "ppo")} == {3 * 3 * 2}
    assert (plan.FINAL.steps, plan.FINAL_SEEDS, plan.TUNE.steps) == (1_000_000, 10, 200_000)
