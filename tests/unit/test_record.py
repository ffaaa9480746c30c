"""A run's record of its settings (config.json's ``config``, ``AlgoSpec.record``): every setting
that applied and none that did not, from which the same agent is configured again."""

import dataclasses

import pytest

import tops
from tops.agent import configure
from tops.algorithms import REGISTRY
from tops.config import FIELD_NAMES, Config, unused_settings


def _record(algo, env, **settings):
    cfg, _, act = configure(algo, env, **settings)
    return cfg, act, REGISTRY[algo].record(cfg, act.discrete)


@pytest.mark.parametrize("algo,env,settings,present,absent", [
    ("tops-ppo", "Pendulum-v1", dict(critic="v"), {"critic", "gae_lambda", "max_grad_norm", "clip_range"},
     {"td_target", "td_hold", "critic_action_samples", "ppo_beta", "npg_step", "mvpi_inner", "varac_critics"}),
    ("tops-ppo", "Pendulum-v1", dict(critic="q", td_hold="epoch"), {"td_target", "td_hold", "critic_action_samples"},
     {"gae_lambda"}),
    ("tops-ppo", "Pendulum-v1", dict(critic="q", td_target="lambda"), {"gae_lambda"}, {"td_hold"}),
    ("tops-npg", "Pendulum-v1", dict(critic="q"), {"npg_max_kl", "cg_iters"}, {"max_grad_norm", "npg_step", "actor_lr"}),
    ("tops-npg", "CartPole-v1", {}, {"npg_step", "td_hold"}, {"npg_max_kl", "action_noise", "critic_action_samples"}),
    ("varac-ppo", "Pendulum-v1", {}, {"critic", "td_hold", "varac_critics"}, {"gae_lambda", "mvpi_inner"}),
    ("varac-npg", "Pendulum-v1", dict(critic="v"), {"critic", "gae_lambda", "max_grad_norm"}, {"td_target", "td_hold"}),
    ("mvpi-ppo", "Pendulum-v1", dict(critic="v"), {"mvpi_inner", "mvpi_inner_iters"}, {"mvpi_tol", "td_hold"}),
    ("mvp", "Pendulum-v1", {}, {"actor_lr", "ent_coef", "max_grad_norm"}, {"critic", "critic_lr", "td_hold", "y_estimate"}),
    ("ppo", "Pendulum-v1", dict(net="mlp"), {"hidden"}, {"width", "radius", "y_estimate"}),
])
def test_a_record_holds_what_applied_and_nothing_else(algo, env, settings, present, absent):
    _, _, rec = _record(algo, env, **settings)
    assert {"algo", "lam", "gamma", "seed"} <= set(rec)
    assert present <= set(rec), present - set(rec)
    assert not absent & set(rec), absent & set(rec)


@pytest.mark.parametrize("algo", sorted(REGISTRY))
@pytest.mark.parametrize("env", ["Pendulum-v1", "CartPole-v1"])
def test_every_algorithm_is_configured_again_from_its_record(algo, env):
    # what a record leaves out did not apply: filled back with any value, the run is the same
    cfg, act, rec = _record(algo, env)
    spec = REGISTRY[algo]
    settings = {k: v for k, v in rec.items() if k not in ("algo", "lam", "gamma", "seed")}
    again, _, _ = configure(algo, env, lam=None if spec.fixed else rec["lam"], gamma=rec["gamma"], seed=rec["seed"],
                            **settings)
    assert again == cfg
    assert set(rec) <= set(FIELD_NAMES) and not unused_settings(cfg, act.discrete, spec.actor) & set(rec)


def test_the_record_of_a_run_names_the_critic_that_ran(tmp_path):
    from tops.runs import rundir
    from tops.runs.train import train

    run = train("varac-ppo", "Pendulum-v1", 64, tmp_path / "r", eval_interval=64, eval_episodes=1,
                final_eval_episodes=1, progress=False, n_steps=64)
    meta = rundir.read_config(run)
    assert meta["config_record"] == rundir.RECORD
    assert meta["config"]["critic"] == "q" and "gae_lambda" not in meta["config"]


def test_a_config_of_before_the_record_reads_varac_as_the_q_critics_it_ran(tmp_path):
    import json

    from tops.runs import rundir

    cfg = dataclasses.asdict(Config(algo="varac-ppo", critic="v"))
    cfg["hidden"] = list(cfg["hidden"])
    for name, algo in (("varac", "varac-ppo"), ("tops", "tops-ppo")):
        (tmp_path / name).mkdir()
        (tmp_path / name / "config.json").write_text(json.dumps({"steps": 10, "config": {**cfg, "algo": algo}}))
    assert rundir.read_config(tmp_path / "varac")["config"]["critic"] == "q"  # VARAC never read "v" there
    assert rundir.read_config(tmp_path / "tops")["config"]["critic"] == "v"  # TOPS did
