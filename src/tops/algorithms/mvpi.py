"""MVPI (Zhang et al. 2021), Algorithm 3: for each fixed y, maximise the augmented objective."""

from __future__ import annotations

import dataclasses

import torch

from ..objective import augmented_reward
from ..train_stats import FreshMVPIStats, MVPIStats, UpdateStats
from .tops import TOPS

DEFAULT_TOL = 1e-5


class MVPI(TOPS):
    """Mean-Variance Policy Iteration, on-policy, with the same pieces as TOPS (Algorithm 3).

    Objective: the same ``J_lambda`` as TOPS. It differs from TOPS only in what happens for a fixed
    ``y`` (Eq. 10): TOPS takes one critic update and one actor step, MVPI keeps improving the
    policy on the augmented MDP (Eq. 9) before ``y`` moves. Two honest ways for an on-policy method
    (``mvpi_inner``):

    * "batch" (Algorithm 3 as written): repeat critic update (Eq. 13) + actor step (Eq. 11 / 12) on
      the batch that set ``y``, until the refitted critic scores the last step's gain below
      ``mvpi_tol`` or ``mvpi_inner_iters`` rounds ran. The Q critic evaluates each inner policy
      from the fixed transitions (its bootstrap draws come from the current policy), so the
      inner loop stays in a trust region around the sampling policy (``mvpi_max_kl``, 0.3 for
      Discrete actions; for Box actions by default the actor's own: ``npg_max_kl``,
      ``1.5 target_kl`` for PPO): a round after the first that leaves it is pulled back along its
      step until it is inside, and ends the loop (the first round is TOPS's own step, on-policy,
      and is kept). Actors that learn
      from the taken action (Box) also take their ratios, clip and KL from the sampling policy.
      Without a trust region for Discrete actions the rounds made the policy deterministic on the
      values of actions the batch barely held, before ``y`` had settled, and MVPI stalled where
      the exact MVPI iteration (``tops.tabular.exact_mvpi``) does not.
    * "fresh": ``y`` is held for ``mvpi_inner_iters`` consecutive batches, each collected by the
      current policy, with one critic + actor step per batch (any critic), or until the policy
      has moved ``mvpi_max_kl`` from where ``y`` was set (mean KL over that batch's states;
      default 0.3 for Discrete actions, no limit for Box actions). Holding ``y`` for all ten
      batches fixed the energy policies on a stale ``y`` just as the unbounded rounds on one batch
      did.

    Only real environment steps are counted; the "batch" rounds take none.
    """

    @classmethod
    def configure(cls, cfg):
        inner = cfg.mvpi_inner or ("batch" if cfg.critic == "q" else "fresh")
        if inner == "batch" and cfg.critic != "q":
            raise ValueError(
                f"mvpi_inner='batch' re-uses one batch for every inner round, which needs a critic that "
                f"can evaluate the updated policy from it (critic='q'); critic={cfg.critic!r} only evaluates "
                f"the policy that collected the data: use mvpi_inner='fresh' or critic='q'"
            )
        if inner == "batch" and cfg.td_target == "lambda":
            raise ValueError(
                "mvpi_inner='batch' evaluates each inner policy from one batch off-policy, but "
                "td_target='lambda' follows the batch's own actions (an on-policy target): use "
                "td_target='expected' or 'sample', or mvpi_inner='fresh'"
            )
        if inner == "fresh" and cfg.mvpi_tol is not None:
            raise ValueError("mvpi_tol applies to mvpi_inner='batch' only; 'fresh' runs mvpi_inner_iters batches")
        if inner == "batch" and cfg.ppo_loss in ("clip", "kl") and cfg.algo.endswith("ppo") and cfg.target_kl is None:
            raise ValueError(
                "mvpi-ppo's inner rounds re-use one batch and are held within 1.5 x target_kl of the "
                "policy that collected it; target_kl=None would leave them unbounded: set target_kl"
            )
        tol = DEFAULT_TOL if inner == "batch" and cfg.mvpi_tol is None else cfg.mvpi_tol
        return dataclasses.replace(cfg, mvpi_inner=inner, mvpi_tol=tol)

    def __init__(self, policy, critic, actor, cfg, generator: torch.Generator):
        super().__init__(policy, critic, actor, cfg, generator)
        self.rounds_left = 0  # "fresh": batches left at the current y
        self.held = None  # "fresh": (states, the policy there) where the current y was set

    def update(self, batch) -> UpdateStats:
        """One batch of MVPI: inner rounds on it ("batch") or one step at the held ``y`` ("fresh")."""
        if self.cfg.mvpi_inner == "fresh":
            return self._fresh(batch)
        return self._on_batch(batch)

    def _fresh(self, batch) -> FreshMVPIStats:
        cfg, policy = self.cfg, self.policy
        if self.rounds_left == 0:
            self.y = self.estimate_y(batch)  # Eq. 10, then fixed for up to mvpi_inner_iters batches
            self.rounds_left = cfg.mvpi_inner_iters
            self.held = None if cfg.mvpi_max_kl is None else (batch.obs, policy.snapshot(batch.obs))
        self.rounds_left -= 1
        stats = self.step(batch, self.y)
        moved = None
        if self.held is not None:
            obs, snap = self.held
            with torch.no_grad():
                moved = float(policy.kl(snap, obs))
            if moved > cfg.mvpi_max_kl:  # the policy left the region where y was set: a new y next batch
                self.rounds_left = 0
        return FreshMVPIStats(y=stats.y, critic_loss=stats.critic_loss, actor=stats.actor, kl_since_y=moved,
                              inner_rounds_left=float(self.rounds_left))

    def _on_batch(self, batch) -> MVPIStats:
        cfg, policy = self.cfg, self.policy
        self.y = self.estimate_y(batch)  # Eq. 10, fixed for the whole inner loop
        r_aug = augmented_reward(batch.rewards, self.y, cfg.lam)  # Eq. 9
        anchor = self.actor.anchor(policy, batch)
        if cfg.mvpi_max_kl is not None:
            anchor = dataclasses.replace(anchor, limit=cfg.mvpi_max_kl)
        obs = batch.obs.numpy()
        before, gain, stats = None, float("nan"), None
        for inner in range(1, cfg.mvpi_inner_iters + 1):
            critic_loss = self.critic.update(batch, r_aug, policy, self.gen)  # Eq. 13
            if before is not None:
                gain = self.critic.improvement(batch, policy, before, self.gen)
                if gain < cfg.mvpi_tol:
                    break  # J^y stopped improving: the inner maximisation has converged
            before = self.critic.action_snapshot(obs, policy, self.gen)
            signal = self.critic.signal(batch, self.y, cfg.lam, policy, self.gen)
            saved = {k: v.clone() for k, v in policy.state_dict().items()}
            stats = self.actor.update(policy, batch, signal, anchor)  # Eq. 11 / Eq. 12
            if anchor is not None and anchor.kl(policy, batch.obs) > anchor.limit:
                if inner > 1:  # the first round is TOPS's on-policy step: MVPI never moves less
                    self._pull_back(saved, anchor, batch)  # this round left the trust region
                break
            if stats.kl_stop or stats.step_fraction == 0.0:
                break  # the actor reached the trust region's edge
        kl = anchor.kl(policy, batch.obs) if anchor is not None else float("nan")
        return MVPIStats(y=self.y, critic_loss=critic_loss, actor=stats, inner_iterations=inner, last_gain=gain,
                         kl_to_sampling=kl)

    def _pull_back(self, saved: dict, anchor, batch, halvings: int = 10) -> None:
        """Move the policy back along this round's step, halving it until it is inside the trust
        region again (the round's start if no fraction is)."""
        policy = self.policy
        end = {k: v.clone() for k, v in policy.state_dict().items()}
        for k in range(1, halvings + 1):
            frac = 0.5**k
            policy.load_state_dict({n: saved[n] + frac * (end[n] - saved[n]) for n in saved})
            if anchor.kl(policy, batch.obs) <= anchor.limit:
                return
        policy.load_state_dict(saved)

    def state_dict(self) -> dict:
        """``y`` and the "fresh" form's rounds left and held states, as checkpoints keep them."""
        return {"y": self.y, "rounds_left": self.rounds_left, "held": self.held}

    def load_state_dict(self, d: dict) -> None:
        """Restore a ``state_dict``."""
        self.y = float(d["y"])
        self.rounds_left = int(d.get("rounds_left", 0))
        self.held = d.get("held")
