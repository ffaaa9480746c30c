"""How much the two TOPS critics' advantages agree, batch by batch, on one MuJoCo run.

    python scripts/critic_signal_probe.py --env Hopper-v5 --steps 100000 --seeds 2 3 --out results/reproduction/probe

One agent trains as configured (``--drive v``: TOPS-PPO with the V~/GAE critic; ``--drive q``: with
the Q~ critic of Eq. 13); a shadow critic of the other kind is fit on the same batches, with the
same augmented reward, and never steers the actor. Before each batch's fit both critics give
their advantage of the batch's actions, and the script records, per batch:

* ``corr``: the correlation of the Q~ advantage ``Q(s, a) - E_pi Q(s, .)`` with the GAE advantage;
* ``corr_td``: the same against the one-step TD residual ``(1-gamma) r~ + gamma V(s') - V(s)`` of
  the V~ critic (an advantage estimate that shares no multi-step rewards with GAE);
* ``action_share``: the spread of ``Q(s, .)`` over 8 actions drawn from ``pi(s)``, relative to
  the spread of the GAE advantage (how much of the action's effect the Q~ critic has learned).

At the end of training (``--states M``, default 48) a ground truth: ``M`` states visited by the
policy, two actions ``a1, a2 ~ pi(s)`` at each, and ``Q(s, a)`` of the augmented reward (at the
agent's last ``y``) estimated by ``--rollouts`` Monte-Carlo rollouts of ``--horizon`` steps from
the restored MuJoCo state, with common random numbers for the two branches. ``truth_corr`` is the
correlation over states of the critic's ``Q~(s, a1) - Q~(s, a2)`` with the rollouts' difference,
``truth_sign`` the share of states where their signs agree, and ``truth_reliability`` the
correlation of the rollouts' difference between two halves of the rollouts (how well the
reference itself resolves the differences).

PPO normalises advantages per minibatch, so only their direction matters to the actor: a
correlation near 0 means the Q~ critic's signal is mostly noise. Prints medians per 25k steps and
writes ``probe.csv`` (one row per batch) and ``summary.json`` to ``--out/<drive>-<env>-s<seed>/``.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
from pathlib import Path

import numpy as np
import torch

import tops
from tops.envs.factory import env_factory
from tops.models.critics import QCritic, VCritic
from tops.models.nets import net_kwargs
from tops.objective import augmented_reward
from tops.persist import atomic_write

# The reproduction study's selected Hopper-v5 settings for tops-ppo-v / tops-ppo-q.
SETTINGS = {"v": dict(critic="v", actor_lr=7.5e-4), "q": dict(critic="q", actor_lr=2.5e-4)}


def _corr(a: np.ndarray, b: np.ndarray) -> float:
    a, b = a - a.mean(), b - b.mean()
    den = float(np.sqrt((a @ a) * (b @ b)))
    return float(a @ b) / den if den > 0 else float("nan")


def probe(env: str, seed: int, steps: int, drive: str, critic_lr: float) -> list[dict]:
    agent = tops.make("tops-ppo", env, lam=1.0, seed=seed, action_noise=0.1, critic_lr=critic_lr, **SETTINGS[drive])
    cfg, gen = agent.cfg, torch.Generator().manual_seed(seed + 7)
    shadow_cfg = dataclasses.replace(cfg, critic="v" if drive == "q" else "q")
    shadow_cls = VCritic if drive == "q" else QCritic
    shadow = shadow_cls(agent.obs_spec.dim, agent.act_spec, net_kwargs(cfg, 1.0), shadow_cfg,
                        torch.Generator().manual_seed(seed + 11))
    qc, vc = (agent.critic, shadow) if drive == "q" else (shadow, agent.critic)
    rows: list[dict] = []
    update = agent.algorithm.update

    def probed(batch):
        y = agent.algorithm.estimate_y(batch)
        r_aug = augmented_reward(batch.rewards, y, cfg.lam)
        a_gae = vc.gae(batch, r_aug)
        obs, nxt = batch.obs.numpy(), batch.next_obs.numpy()
        td = ((1 - cfg.gamma) * r_aug.numpy() + cfg.gamma * (1 - batch.terminated.numpy()) * vc.v(nxt) - vc.v(obs))
        a_q = qc.advantage(batch, agent.policy, gen)
        draws = qc.q_draws(obs, [qc.action_snapshot(obs, agent.policy, gen, True)[1] for _ in range(8)])
        rows.append({"step": agent.num_timesteps, "corr": _corr(a_q, a_gae), "corr_td": _corr(a_q, td),
                     "corr_gae_td": _corr(a_gae, td),
                     "action_share": float(draws.std(0).mean() / (a_gae.std() + 1e-12)), "y": y})
        shadow.update(batch, r_aug, agent.policy, gen)
        return update(batch)

    agent.algorithm.update = probed
    agent.learn(steps)
    return agent, qc, rows


def _discounted(agent, env, state, first_action, seed: int, horizon: int) -> float:
    """``(1 - gamma) sum_t gamma^t r~_t`` from a restored state, ``first_action`` first, then pi."""
    cfg, y = agent.cfg, agent.algorithm.y
    env.reset(seed=seed)
    env.unwrapped.set_state(*state)
    gen = torch.Generator().manual_seed(seed)
    total, discount, a = 0.0, 1.0 - cfg.gamma, first_action
    for _ in range(horizon):
        obs, r, terminated, truncated, _ = env.step(a)
        total += discount * float(augmented_reward(np.float64(r), y, cfg.lam))
        if terminated or truncated:
            break
        discount *= cfg.gamma
        with torch.no_grad():
            a = agent.policy.sample(agent._encode(obs)[0], gen).numpy()[0]
    return total


def ground_truth(agent, qc, env_id: str, n_states: int, rollouts: int, horizon: int, seed: int) -> dict:
    env = env_factory(env_id, {}, agent.cfg.action_noise)()
    rng, gen = np.random.default_rng(seed), torch.Generator().manual_seed(seed)
    states, pairs, obs_list = [], [], []
    while len(states) < n_states:  # states the policy visits, after a random number of its steps
        obs, _ = env.reset(seed=int(rng.integers(1 << 30)))
        for _ in range(int(rng.integers(0, 200))):
            with torch.no_grad():
                a = agent.policy.sample(agent._encode(obs)[0], gen).numpy()[0]
            obs, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                break
        else:
            x = agent._encode(obs)[0]
            with torch.no_grad():
                pairs.append((agent.policy.sample(x, gen).numpy()[0], agent.policy.sample(x, gen).numpy()[0]))
            states.append((env.unwrapped.data.qpos.copy(), env.unwrapped.data.qvel.copy()))
            obs_list.append(x.numpy()[0])
    mc = np.array([[_discounted(agent, env, st, a1, 1000 * i + k, horizon) - _discounted(agent, env, st, a2, 1000 * i + k, horizon)
                    for k in range(rollouts)] for i, (st, (a1, a2)) in enumerate(zip(states, pairs))])
    obs = np.stack(obs_list).astype(np.float32)
    critic = qc.q(obs, np.stack([p[0] for p in pairs])) - qc.q(obs, np.stack([p[1] for p in pairs]))
    truth, half = mc.mean(1), rollouts // 2
    env.close()
    return {"truth_corr": _corr(critic, truth), "truth_sign": float(np.mean(np.sign(critic) == np.sign(truth))),
            "truth_reliability": _corr(mc[:, :half].mean(1), mc[:, half:].mean(1)),
            "truth_spread": float(truth.std()), "critic_spread": float(critic.std())}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--env", default="Hopper-v5")
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--seeds", type=int, nargs="+", default=[2, 3])
    ap.add_argument("--drive", choices=("v", "q"), nargs="+", default=["v", "q"])
    ap.add_argument("--critic-lr", type=float, default=2.5e-3)
    ap.add_argument("--states", type=int, default=48)
    ap.add_argument("--rollouts", type=int, default=8)
    ap.add_argument("--horizon", type=int, default=300)
    ap.add_argument("--out", type=Path, default=Path("results/reproduction/probe"))
    a = ap.parse_args()
    keys = ("corr", "corr_td", "corr_gae_td", "action_share")
    for drive in a.drive:
        for seed in a.seeds:
            agent, qc, rows = probe(a.env, seed, a.steps, drive, a.critic_lr)
            truth = ground_truth(agent, qc, a.env, a.states, a.rollouts, a.horizon, seed) if a.states else {}
            agent.close()
            d = a.out / f"{drive}-{a.env}-s{seed}"
            d.mkdir(parents=True, exist_ok=True)
            with open(d / "probe.csv.tmp", "w", newline="") as f:
                w = csv.DictWriter(f, fieldnames=list(rows[0]))
                w.writeheader()
                w.writerows(rows)
            (d / "probe.csv.tmp").replace(d / "probe.csv")
            summary = {k: float(np.nanmedian([r[k] for r in rows])) for k in keys}
            atomic_write(d / "summary.json", json.dumps({"env": a.env, "seed": seed, "drive": drive, "steps": a.steps,
                                                          "median": summary, "ground_truth": truth}, indent=2))
            print(f"actor driven by {drive}, {a.env}, seed {seed}: median over batches " +
                  ", ".join(f"{k} {v:.3f}" for k, v in summary.items()))
            if truth:
                print("  ground truth at the end: " + ", ".join(f"{k} {v:.3f}" for k, v in truth.items()))
            for lo in range(0, a.steps, 25_000):
                part = [r for r in rows if lo < r["step"] + 2048 <= lo + 25_000] or [r for r in rows if r["step"] >= lo][:1]
                print(f"  steps {lo:>6}-{lo + 25_000:<6} " + " ".join(f"{k} {np.nanmedian([r[k] for r in part]):6.3f}" for k in keys))


if __name__ == "__main__":
    main()
