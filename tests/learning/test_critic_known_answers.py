"""Known answers for every critic mode (``tops.verify.critics``): a fixed policy on random
6-state MDPs at gamma 0.99, the critic fit batch after batch at the MuJoCo studies' batch, epochs
and minibatch, against the exact ``V~`` and advantage ``Q~ - V~`` of the augmented MDP.

The margins come from a measurement of every mode on MDPs 0-3 (docs/guide/algorithms.md, "Known answers
for the critics"): at critic_lr 1e-3 the advantage correlated with the exact one at 0.67 to 0.99 and
its worst error was at most 1.2 times the largest exact advantage; a critic that has lost the
action, as the one-step Q~ critics do at 1e-2, correlates near 0 or below and errs by 3 to 19 times.
"""

import numpy as np
import pytest

from tops.verify.critics import MODES, critic_fit

FAST_MDPS, ALL_MDPS = (0, 1, 2), tuple(range(6))


def _fits(mode: str, lr: float, mdps) -> list:
    algo, settings = MODES[mode]
    return [critic_fit(algo, {**settings, "critic_lr": lr}, m) for m in mdps]


def _knows_the_answer(fits) -> None:
    for f in fits:
        assert f.v_err < 0.1, fits  # V~ within 10% of its size everywhere
        assert f.a_corr > 0.6, fits  # the action's part of Q~, not only the state's
        assert f.a_err < 1.5, fits
    assert np.mean([f.a_corr for f in fits]) > 0.8, fits


@pytest.mark.parametrize("mode", list(MODES))
def test_every_critic_mode_fits_the_exact_values_and_advantages(mode):
    _knows_the_answer(_fits(mode, 1e-3, FAST_MDPS))


@pytest.mark.slow
@pytest.mark.parametrize("mode", list(MODES))
def test_every_critic_mode_fits_the_exact_values_and_advantages_on_six_mdps(mode):
    _knows_the_answer(_fits(mode, 1e-3, ALL_MDPS))


def test_the_v_critic_keeps_the_advantage_at_the_grids_largest_step():
    _knows_the_answer(_fits("V~ (GAE)", 1e-2, FAST_MDPS))


@pytest.mark.parametrize("mode", ["Q~, expected target, per minibatch", "Q~, expected target, per epoch"])
def test_a_one_step_q_critic_loses_the_advantage_at_the_grids_largest_step(mode):
    # the measurement docs/guide/algorithms.md reports: at critic_lr 1e-2 Adam's steps swamp advantages
    # of 1% of the values, on some MDP, whether the target moves every minibatch or every epoch
    fits = _fits(mode, 1e-2, range(4))
    assert min(f.a_corr for f in fits) < 0.3, fits
    assert max(f.a_err for f in fits) > 3.0, fits
