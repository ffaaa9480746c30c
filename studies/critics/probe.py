"""What the Q~ critic's advantage knows about the actions, under each TD target, on one policy.

    python -m studies.critics.signal_probe --env Hopper-v5 --steps 100000 --seeds 2 3 --out results/reproduction/probe

runs ``probe`` per seed.
TOPS-PPO with the V~/GAE critic (the reproduction study's selected Hopper-v5 settings) trains as
usual. Beside it, one shadow Q~ critic per ``--targets`` entry (``TARGET[@HOLD][:CRITIC_LR]``:
tops' ``td_target``, its ``td_hold`` and step size if given; "expected" is
Eq. 13's one-step target, "lambda" the lambda-return) is fit on the same batches with the same
augmented reward; the shadows never steer the actor, so every critic is judged on the same policy
and the same data. Per batch, before the fits:

* ``corr``: the correlation over the batch of the shadow's advantage ``Q(s, a) - E_pi Q(s, .)``
  with the GAE advantage of the driving V~ critic;
* ``corr_td``: the same against the V~ critic's one-step TD residual
  ``(1-gamma) r~ + gamma V(s') - V(s)``.

At the end, a ground truth on the same states for every critic: ``--states`` states the policy
visits, two actions ``a1, a2 ~ pi(s)`` at each, and the difference of their values under ``r~``
(at the agent's last ``y``) from ``--rollouts`` Monte-Carlo rollouts of ``--horizon`` steps from the
restored MuJoCo state, with common random numbers for the two branches. ``truth_corr`` is the
correlation over states of a critic's ``Q~(s, a1) - Q~(s, a2)`` with the rollouts' difference,
``truth_sign`` the share of states where the signs agree; ``truth_reliability`` is the
correlation between the rollouts' differences from two halves of the rollouts, a measure of how
well the reference itself resolves the differences.

Writes ``probe.csv`` (one row per batch) and ``summary.json`` to ``--out/<env>-s<seed>/``.
"""

from __future__ import annotations

import csv
import dataclasses
import json
from pathlib import Path

import numpy as np
import torch

from tops import make
from tops.envs.factory import env_factory
from tops.models.critics import QCritic
from tops.models.nets import net_kwargs
from tops.objective import augmented_reward
from tops.persist import atomic_write

SETTINGS = dict(critic="v", actor_lr=7.5e-4, critic_lr=2.5e-3)  # the study's tops-ppo-v on Hopper-v5


def corr(a: np.ndarray, b: np.ndarray) -> float:
    """Pearson's correlation of ``a`` and ``b`` (NaN where either is constant)."""
    a, b = a - a.mean(), b - b.mean()
    den = float(np.sqrt((a @ a) * (b @ b)))
    return float(a @ b) / den if den > 0 else float("nan")


def shadow_settings(spec: str) -> dict:
    """A shadow's ``TARGET[@HOLD][:CRITIC_LR]`` as settings: ``"expected@epoch:0.01"`` is
    ``td_target="expected"``, ``td_hold="epoch"``, ``critic_lr=0.01`` (unset: the driving agent's)."""
    head, _, lr = spec.partition(":")
    target, _, hold = head.partition("@")
    out: dict = {"td_target": target}
    if hold:
        out["td_hold"] = hold
    if lr:
        try:
            out["critic_lr"] = float(lr)
        except ValueError:
            raise ValueError(f"shadow {spec!r}: the step size after ':' must be a number") from None
    return out


def train(env: str, seed: int, steps: int, targets: list[str]):
    """TOPS-PPO trained with one shadow Q~ critic per ``targets`` entry beside it
    (``shadow_settings``): the agent, the shadows and one row of correlations per batch."""
    from tops.config import validate

    agent = make("tops-ppo", env, lam=1.0, seed=seed, action_noise=0.1, **SETTINGS)
    cfg, gen = agent.cfg, torch.Generator().manual_seed(seed + 7)
    configs = {t: dataclasses.replace(cfg, critic="q", **shadow_settings(t)) for t in targets}
    for c in configs.values():
        validate(c, agent.act_spec.discrete)  # a bad hold or step size is refused by name
    shadows = {t: QCritic(agent.obs_spec.dim, agent.act_spec, net_kwargs(c, 1.0), c,
                          torch.Generator().manual_seed(seed + 11)) for t, c in configs.items()}
    rows: list[dict] = []
    update, vc = agent.algorithm.update, agent.critic

    def probed(batch):
        r_aug = augmented_reward(batch.rewards, agent.algorithm.estimate_y(batch), cfg.lam)
        a_gae = vc.gae(batch, r_aug)
        obs, nxt = batch.obs.numpy(), batch.next_obs.numpy()
        td = (1 - cfg.gamma) * r_aug.numpy() + cfg.gamma * (1 - batch.terminated.numpy()) * vc.v(nxt) - vc.v(obs)
        row = {"step": agent.num_timesteps}
        for t, q in shadows.items():
            a_q = q.advantage(batch, agent.policy, gen)
            row |= {f"{t}:corr": corr(a_q, a_gae), f"{t}:corr_td": corr(a_q, td)}
            q.update(batch, r_aug, agent.policy, gen)
        rows.append(row)
        return update(batch)

    agent.algorithm.update = probed
    agent.learn(steps)
    return agent, shadows, rows


def rollout_value(agent, env, state, first_action, seed: int, horizon: int) -> float:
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
            a = agent.policy.sample(agent.policy_input(obs), gen).numpy()[0]
    return total


def ground_truth(agent, shadows, env_id: str, n_states: int, rollouts: int, horizon: int, seed: int) -> dict:
    """Each shadow's action-value differences against Monte-Carlo rollouts on visited states."""
    env = env_factory(env_id, {}, agent.cfg.action_noise)()
    rng, gen = np.random.default_rng(seed), torch.Generator().manual_seed(seed)
    states, pairs, xs = [], [], []
    while len(states) < n_states:  # states the policy visits, after a random number of its steps
        obs, _ = env.reset(seed=int(rng.integers(1 << 30)))
        for _ in range(int(rng.integers(0, 200))):
            with torch.no_grad():
                a = agent.policy.sample(agent.policy_input(obs), gen).numpy()[0]
            obs, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                break
        else:
            x = agent.policy_input(obs)
            with torch.no_grad():
                pairs.append((agent.policy.sample(x, gen).numpy()[0], agent.policy.sample(x, gen).numpy()[0]))
            states.append((env.unwrapped.data.qpos.copy(), env.unwrapped.data.qvel.copy()))
            xs.append(x.numpy()[0])
    # the two branches of rollout k share its seed: common random numbers for the difference
    mc = np.array([[rollout_value(agent, env, st, a1, 1000 * i + k, horizon)
                    - rollout_value(agent, env, st, a2, 1000 * i + k, horizon) for k in range(rollouts)]
                   for i, (st, (a1, a2)) in enumerate(zip(states, pairs))])
    env.close()
    obs, a1, a2 = np.stack(xs).astype(np.float32), np.stack([p[0] for p in pairs]), np.stack([p[1] for p in pairs])
    truth, half = mc.mean(1), rollouts // 2
    out = {"truth_reliability": corr(mc[:, :half].mean(1), mc[:, half:].mean(1)), "truth_spread": float(truth.std())}
    for t, q in shadows.items():
        diff = q.q(obs, a1) - q.q(obs, a2)
        out |= {f"{t}:truth_corr": corr(diff, truth), f"{t}:truth_sign": float(np.mean(np.sign(diff) == np.sign(truth))),
                f"{t}:spread": float(diff.std())}
    return out


def probe(env: str, seed: int, steps: int, targets: list[str], states: int, rollouts: int, horizon: int,
          out: Path) -> dict:
    """One seed's probe: ``probe.csv`` and ``summary.json`` written to ``out/<env>-s<seed>/``;
    returns the summary."""
    agent, shadows, rows = train(env, seed, steps, targets)
    truth = ground_truth(agent, shadows, env, states, rollouts, horizon, seed)
    agent.close()
    d = Path(out) / f"{env}-s{seed}"
    d.mkdir(parents=True, exist_ok=True)
    with open(d / "probe.csv.tmp", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    (d / "probe.csv.tmp").replace(d / "probe.csv")
    summary = {"env": env, "seed": seed, "steps": steps, "settings": SETTINGS, **summarise(rows, steps),
               "ground_truth": truth}
    atomic_write(d / "summary.json", json.dumps(summary, indent=2))
    return summary


def summarise(rows: list[dict], steps: int) -> dict:
    """The median of each column over all batches, and over each quarter of the steps."""
    keys = [k for k in rows[0] if k != "step"]
    q = steps // 4
    quarters = {f"{lo}-{lo + q}": {k: float(np.nanmedian([r[k] for r in rows if lo < r["step"] <= lo + q])) for k in keys}
                for lo in range(0, steps, q)}
    return {"median": {k: float(np.nanmedian([r[k] for r in rows])) for k in keys}, "median_by_steps": quarters}
