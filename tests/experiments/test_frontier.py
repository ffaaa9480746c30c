"""The lam frontier: exact scoring of tabular runs from their stored policy, the fallback to
evaluations elsewhere, the summary, and the command."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

import tops
from tops.cli import app
from tops.analysis.frontier import frontier_points, frontier_records, frontier_summary
from tops.sweeps.execute import run_sweep


def _sweep(tmp_path, **kw):
    spec = {"name": "frontier", "algos": ["tops-npg"], "envs": ["tops/RiskChain-v0"], "seeds": 1, "steps": 30000,
            "eval_interval": 15000, "eval_episodes": 5, "final_eval_episodes": 10, "settings": {"gamma": 0.9},
            "grid": {"lam": [0.0, 5.0]}} | kw
    out = tmp_path / "sweep"
    run_sweep(spec, out, workers=1, report=lambda _: None)
    return out


@pytest.fixture(scope="module")
def chain_sweep(tmp_path_factory):
    return _sweep(tmp_path_factory.mktemp("chain"))


def test_tabular_runs_store_their_policy_and_are_scored_exactly(chain_sweep):
    finals = list(chain_sweep.glob("runs/*/final.json"))
    assert len(finals) == 2
    for f in finals:
        pi = np.array(json.loads(f.read_text())["policy"])
        assert pi.shape == (4, 2) and np.allclose(pi.sum(1), 1.0)
    records = {r["lam"]: r for r in frontier_records(frontier_points(chain_sweep))}
    assert {r["source"] for r in records.values()} == {"exact"}
    # RiskChain's optimum switches from the coin (a0) to the sure loss (a1) at lam = 2.11
    assert records[0.0]["step_mean"] == pytest.approx(0.0, abs=0.02)
    assert records[5.0]["step_mean"] == pytest.approx(-0.9 / 1.9, abs=0.02)
    assert records[5.0]["step_var"] < records[0.0]["step_var"] - 0.2
    assert max(r["gap"] for r in records.values()) < 0.05
    # the deterministic policy takes each state's likeliest action of the stored table
    import gymnasium as gym

    from tops.tabular import normalized_gap

    mdp = gym.make("tops/RiskChain-v0", gamma=0.9).unwrapped
    points = {p["lam"]: p for p in frontier_points(chain_sweep)}
    for f in finals:
        lam = json.loads((f.parent / "config.json").read_text())["config"]["lam"]
        greedy = np.eye(2)[np.array(json.loads(f.read_text())["policy"]).argmax(1)]
        gap = normalized_gap(mdp.P, mdp.R, mdp.mu0, mdp.gamma, lam, greedy)
        assert points[lam]["gap_deterministic"] == pytest.approx(gap, abs=1e-12)
        assert 0 <= gap < 0.05


def test_frontier_command_writes_figure_table_and_the_exact_switch(chain_sweep, tmp_path):
    res = CliRunner().invoke(app, ["frontier", str(chain_sweep), "--out", str(tmp_path / "fr")])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "fr" / "frontier.png").stat().st_size > 10_000
    md = (tmp_path / "fr" / "frontier.md").read_text()
    assert "| [0, 2.111] |" in md and "| [2.111, inf] |" in md
    assert "tops-npg | 5 | 1 |" in md


def test_untabular_tasks_use_the_evaluations(tmp_path):
    out = _sweep(tmp_path, envs=["CartPole-v1"], steps=1024, eval_interval=1024, settings={"n_steps": 128})
    points = frontier_points(out)
    assert {p["source"] for p in points} == {"evaluation"} and all(np.isnan(p["gap"]) for p in points)
    rows = [json.loads(f.read_text())["metrics"] for f in out.glob("runs/*/final.json")]
    assert sorted(p["step_var"] for p in points) == sorted(r["reward_var_sigma"] for r in rows)


def test_portfolio_runs_are_scored_exactly_by_their_env_and_drawn_beside_its_frontier(tmp_path):
    from tops.tasks.portfolio import PortfolioEnv, action_to_weights

    out = _sweep(tmp_path, envs=["tops/Portfolio-v0", "tops/CostlyPortfolio-v0"], steps=512, eval_interval=512,
                 settings={"gamma": 0.9, "n_envs": 2, "n_steps": 64}, grid={"lam": [0.0, 3.0]})
    finals = {f.parent.name: json.loads(f.read_text()) for f in out.glob("runs/*/final.json")}
    assert len(finals) == 4
    points = {(p["env"], p["lam"]): p for p in frontier_points(out)}
    env = PortfolioEnv()
    for lam in (0.0, 3.0):
        iid = points[("tops/Portfolio-v0", lam)]
        assert iid["source"] == "exact"  # from final.json's exact score, the same numbers
        (scored,) = [f["exact"] for n, f in finals.items() if "Costly" not in n and f"lam{lam:g}-0" in n]
        assert iid["step_var"] == scored["step_var"] and iid["gap"] == pytest.approx(scored["gap"])
        assert iid["gap"] == pytest.approx(env.objective_gap(lam, scored["step_mean"] - lam * scored["step_var"]))
        # an untrained policy (equal weights on average, and its own randomness on top) is far from the optimum
        assert iid["gap"] > 0.5
        costly = points[("tops/CostlyPortfolio-v0", lam)]
        assert costly["source"] == "evaluation" and costly["gap"] > 0  # below the frictionless bound
        # the mean action, scored exactly: the model's deterministic weights at the constant observation
        (run,) = [n for n in finals if "Costly" not in n and f"lam{lam:g}-0" in n]
        agent = tops.load(out / "runs" / run / "model.pt")
        w = action_to_weights(np.asarray(agent.act(np.zeros(1, np.float32), deterministic=True), np.float64))
        det = finals[run]["exact"]["deterministic"]
        assert det["step_mean"] == pytest.approx(w @ env.mu, abs=1e-12)
        assert det["step_var"] == pytest.approx(w @ env.sigma @ w, abs=1e-12)
        assert iid["gap_deterministic"] == pytest.approx(env.objective_gap(lam, det["j_lambda"]))
        assert iid["gap_deterministic"] < iid["gap"]  # the policy's own spread only costs
        assert np.isnan(costly["gap_deterministic"])  # no exact score on the costly task
    np.testing.assert_allclose(action_to_weights(np.zeros(4)), 0.25)
    res = CliRunner().invoke(app, ["frontier", str(out), "--out", str(tmp_path / "fr"), "--step-std"])
    assert res.exit_code == 0, res.output
    md = (tmp_path / "fr" / "frontier.md").read_text()
    assert "Exact optima of J_lambda on tops/Portfolio-v0" in md
    assert "Frictionless optima (upper bounds) of J_lambda on tops/CostlyPortfolio-v0" in md
    assert "| 3 | [0.306, 0.393, 0.024, 0.278] |" in md  # the Markowitz weights at lam = 3


def test_summary_counts_rises_of_risk_and_efficient_points():
    base = {"env": "e", "seeds": 1, "source": "x", "return_mean": 0.0, "return_std": 0.0, "gap": np.nan,
            "return_mean_se": 0.0, "return_std_se": 0.0, "step_mean_se": 0.0, "step_var_se": 0.0}
    records = [dict(base, algo="a", lam=lam, step_mean=m, step_var=v) for lam, m, v in
               ((0, 1.0, 1.0), (1, 0.8, 0.5), (3, 0.5, 0.2))]
    records += [dict(base, algo="b", lam=lam, step_mean=m, step_var=v) for lam, m, v in
                ((0, 0.9, 1.0), (1, 0.7, 1.2), (3, 0.6, 0.1), (10, 0.6, 0.1005))]
    summary = {s["algo"]: s for s in frontier_summary(records)}
    assert summary["a"]["step_var_rises"] == 0
    assert summary["b"]["step_var_rises"] == 1  # 1.0 -> 1.2; 0.1 -> 0.1005 is within 1%
    # b's first two points are dominated by a's first; b's third dominates a's last and ties b's fourth
    assert (summary["a"]["efficient_step"], summary["b"]["efficient_step"]) == (2, 2)
    noisy = [dict(r, step_var_se=0.2) for r in records if r["algo"] == "b"]
    assert frontier_summary(noisy)[0]["step_var_rises"] == 0  # a rise within twice the standard error


def test_frontier_refuses_a_directory_without_runs(tmp_path):
    res = CliRunner().invoke(app, ["frontier", str(tmp_path)])
    assert res.exit_code == 2 and "neither a sweep directory (no sweep.json) nor a run directory" in res.output


def test_runs_on_two_mdps_of_one_env_id_are_two_panels_with_their_own_optima(tmp_path):
    from tops.analysis.frontier import plot_frontier
    from tops.runs.train import train
    from tops.tabular import normalized_gap, random_mdp

    kw = dict(gamma=0.9, n_steps=16, eval_interval=256, eval_episodes=2, final_eval_episodes=2, progress=False)
    for instance in (0, 1):
        train("tops-npg", "tops/RandomMDP-v0", 256, tmp_path / f"mdp{instance}", lam=1.0,
              env_kwargs={"instance": instance}, **kw)
    points = frontier_points([tmp_path / "mdp0", tmp_path / "mdp1"])
    assert sorted(p["env"] for p in points) == ["tops/RandomMDP-v0 (instance=0)", "tops/RandomMDP-v0 (instance=1)"]
    _, md = plot_frontier([tmp_path / "mdp0", tmp_path / "mdp1"], tmp_path / "fig")
    table = md.read_text()
    for instance in (0, 1):  # each scored against its own MDP's optimum at lam = 1
        assert f"Exact optima of J_lambda on tops/RandomMDP-v0 (instance={instance})" in table
        P, R, mu0 = random_mdp(6, 3, rng=instance)
        pi = np.asarray(json.loads((tmp_path / f"mdp{instance}" / "final.json").read_text())["policy"])
        p = next(p for p in points if p["env"].endswith(f"={instance})"))
        assert p["source"] == "exact"
        assert p["gap"] == pytest.approx(normalized_gap(P, R, mu0, 0.9, 1.0, pi / pi.sum(1, keepdims=True)), abs=1e-9)
