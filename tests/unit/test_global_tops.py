"""tops-global-*: the search schedule over y, the restarts from the initial weights, the hand-over
to TOPS from the best candidate, and its state in checkpoints."""

from __future__ import annotations

import warnings

import pytest
import torch

import tops

KW = dict(gamma=0.9, lam=3.0, n_envs=2, n_steps=32, global_grid=3, global_candidate_batches=2)


def _weights(agent) -> torch.Tensor:
    return torch.cat([p.detach().flatten().clone() for p in agent.policy.state_dict().values()])


@pytest.mark.parametrize("algo", ["tops-global-npg", "tops-global-ppo"])
def test_search_freezes_each_candidate_y_restarts_from_the_start_and_resumes_from_the_best(algo):
    agent = tops.make(algo, "tops/RiskChain-v0", seed=1, **KW)
    start = _weights(agent)
    seen = []

    def record(a):
        alg = a.algorithm
        seen.append((a.last_stats["y"], a.last_stats.get("candidate"), _weights(a), list(alg.scores)))

    agent.learn(7 * 64, callback=record)
    alg = agent.algorithm
    assert len(alg.candidates) == 3 and alg.candidates[0] == -1.0 and alg.candidates[-1] == 1.0  # RiskChain's rewards
    assert [s[1] for s in seen[:6]] == [0, 0, 1, 1, 2, 2]
    assert [s[0] for s in seen[:6]] == [alg.candidates[k] for k in (0, 0, 1, 1, 2, 2)]
    # after a candidate's last batch the weights are back at the start, after the last the best's
    assert torch.equal(seen[1][2], start) and torch.equal(seen[3][2], start)
    assert not torch.equal(seen[0][2], start)
    assert len(alg.scores) == 3 and not alg.searching and alg.start is None
    best = torch.cat([p.flatten() for p in alg.best["policy"].values()])  # kept at the best candidate's end
    assert torch.equal(seen[5][2], best) and not torch.equal(best, start)
    # then plain TOPS: y is the batch mean again
    assert "candidate" not in agent.last_stats and agent.last_stats["y"] not in alg.candidates


def test_search_state_survives_a_checkpoint(tmp_path):
    agent = tops.make("tops-global-npg", "tops/RiskChain-v0", seed=2, **KW)
    with pytest.warns(UserWarning, match="ends inside it"):
        agent.learn(3 * 64)  # mid-search: candidate 1, one batch done
    agent.save(tmp_path / "m.pt")
    again = tops.load(tmp_path / "m.pt", env="tops/RiskChain-v0")
    a, b = agent.algorithm, again.algorithm
    assert (a.candidates, a.scores, a.batches_done) == (b.candidates, b.scores, b.batches_done)
    assert torch.equal(_weights(agent), _weights(again))
    again.learn(4 * 64)
    assert len(again.algorithm.scores) == 3 and not again.algorithm.searching


def test_every_search_step_is_counted():
    agent = tops.make("tops-global-npg", "tops/RiskChain-v0", seed=0, **KW).learn(6 * 64)
    assert agent.num_timesteps == 6 * 64 and not agent.algorithm.searching


def test_search_settings_apply_to_the_global_variants_only():
    with pytest.raises(ValueError, match="global_grid does not apply to tops-npg"):
        tops.make("tops-npg", "tops/RiskChain-v0", global_grid=3)
    with pytest.raises(ValueError, match="global_candidate_batches must be"):
        tops.make("tops-global-npg", "tops/RiskChain-v0", global_candidate_batches=0)



@pytest.mark.parametrize("algo", ["tops-global-npg", "tops-global-ppo"])
def test_candidates_take_the_gentler_search_step_and_tops_its_own(algo):
    # the energy policy's inverse temperature grows by the step each iteration (Eq. 11; 1/beta, Eq. 12)
    agent = tops.make(algo, "tops/RiskChain-v0", seed=3, global_search_step=0.5, **KW)
    alpha0, alphas = float(agent.policy.alpha), []
    agent.learn(9 * 64, callback=lambda a: alphas.append(float(a.policy.alpha)))
    # two batches per candidate at step 0.5, then back to the start (restored), then the best's
    assert alphas[:6:2] == [alpha0 + 0.5] * 3
    assert alphas[6:] == [alpha0 + 1.0 + 5.0 * k for k in (1, 2, 3)]  # TOPS at its own step, 5
    assert agent.cfg.npg_step == 5.0 and agent.cfg.ppo_beta == 0.2


def test_candidate_batches_default_by_action_space():
    # Discrete candidates learn at the gentler search step, so they get twice the batches
    assert tops.make("tops-global-npg", "tops/RiskChain-v0").cfg.global_candidate_batches == 20
    assert tops.make("tops-global-ppo", "Pendulum-v1").cfg.global_candidate_batches == 10


def test_a_budget_that_ends_inside_the_search_warns_once():
    agent = tops.make("tops-global-npg", "tops/RiskChain-v0", seed=0, **KW)  # search: 3 x 2 x 64 steps
    with pytest.warns(UserWarning, match=r"search over y takes 384 steps .* ends inside it"):
        agent.learn(100)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        agent.learn(100)  # said once
        tops.make("tops-global-npg", "tops/RiskChain-v0", seed=0, **KW).learn(6 * 64)  # covers it
