"""TOPS with a search over the dual variable y: the global optimum where plain TOPS stalls."""

from __future__ import annotations

import dataclasses

import numpy as np
import torch

from ..models.policies import EnergyPolicy
from ..objective import j_lambda
from ..train_stats import SearchStats, UpdateStats
from .snapshot import restore, snapshot
from .tops import TOPS


class GlobalTOPS(TOPS):
    """TOPS preceded by a search over ``y``, for the global optimum of ``J_lambda``.

    Objective: ``J_lambda = E[R] - lambda Var(R)``, as TOPS. ``J_lambda`` is convex, not concave, in
    the occupancy, so plain TOPS can stop at a local optimum: a policy optimal for the augmented
    MDP of its own ``y`` but not globally. By the Fenchel form (Eq. 8) ``max_pi J_lambda =
    max_y max_pi J^y``, and for a fixed ``y`` the inner problem is an ordinary MDP (reward Eq. 9)
    without local optima. So, before TOPS proper:

    1. the first batch's reward range gives ``global_grid`` candidate values of ``y``, evenly spread
       (the optimum's ``y* = E_sigma[R]`` lies in the range of the rewards);
    2. each candidate trains from the initial weights (and optimiser states) for
       ``global_candidate_batches`` batches with its ``y`` frozen: TOPS's critic and actor steps on
       one augmented MDP, as MVPI's inner loop, with the energy policy's step
       ``global_search_step`` (gentler than TOPS's: a candidate must not commit to an action
       before its critic has seen the others);
    3. each is scored by ``mean(r) - lambda var(r)`` of its last batch, and TOPS continues, with
       ``y`` following each batch's mean again (Eq. 10), from the best candidate's weights.

    Every batch of the search is real environment steps and counts towards the budget.
    ``tops.tabular.exact_global_tops`` is the same search with exact expectations.
    """

    def __init__(self, policy, critic, actor, cfg, generator: torch.Generator):
        super().__init__(policy, critic, actor, cfg, generator)
        self.candidates: list[float] = []  # the grid of y, set by the first batch
        self.scores: list[float] = []  # J_lambda estimate of each finished candidate
        self.batches_done = 0  # of the current candidate
        self.start: dict | None = None  # the initial weights and optimiser states
        self.best: dict | None = None  # the best finished candidate's
        step = cfg.global_search_step
        self.search_cfg = (dataclasses.replace(cfg, npg_step=step, ppo_beta=1.0 / step)
                           if isinstance(policy, EnergyPolicy) else cfg)

    def budget_warning(self, target: int, batch_size: int) -> str | None:
        """Why training to step ``target`` would end inside the search, or None if it does not."""
        cfg = self.cfg
        needed = cfg.global_grid * cfg.global_candidate_batches * batch_size
        if target >= needed:
            return None
        return (f"{cfg.algo}'s search over y takes {needed:,} steps ({cfg.global_grid} candidates x "
                f"{cfg.global_candidate_batches} batches of {batch_size}); training to step {target:,} ends "
                f"inside it, so the policy will be one of the candidates. Train for more steps, or lower "
                f"global_grid / global_candidate_batches")

    @property
    def searching(self) -> bool:
        return not self.candidates or len(self.scores) < len(self.candidates)

    def update(self, batch) -> UpdateStats:
        """One batch of the search over ``y`` (the current candidate's step at its frozen ``y``), or of
        TOPS proper once every candidate is scored."""
        self.actor.cfg = self.search_cfg if self.searching else self.cfg
        if not self.searching:
            return super().update(batch)
        if not self.candidates:
            r = batch.rewards.double()
            self.candidates = np.linspace(float(r.min()), float(r.max()), self.cfg.global_grid).tolist()
            self.start = snapshot(self.policy, self.critic, self.actor)
        k = len(self.scores)
        self.y = self.candidates[k]
        stats = self.step(batch, self.y)  # Eqs. 9, 13, 11/12 at the frozen y
        self.batches_done += 1
        if self.batches_done == self.cfg.global_candidate_batches:
            score = j_lambda(batch.rewards, self.cfg.lam)
            if not self.scores or score > max(self.scores):
                self.best = snapshot(self.policy, self.critic, self.actor)
            self.scores.append(score)
            self.batches_done = 0
            restore(self.policy, self.critic, self.actor, self.start if self.searching else self.best)
            if not self.searching:
                self.start = None  # no longer needed
        return SearchStats(y=stats.y, critic_loss=stats.critic_loss, actor=stats.actor, candidate=float(k))

    def state_dict(self) -> dict:
        """``y`` and the search's progress (candidates, scores, the initial and best weights), as
        checkpoints keep them."""
        return {"y": self.y, "candidates": list(self.candidates), "scores": list(self.scores),
                "batches_done": self.batches_done, "start": self.start, "best": self.best}

    def load_state_dict(self, d: dict) -> None:
        """Restore a ``state_dict`` (or plain TOPS's, which holds ``y`` only)."""
        self.y = float(d["y"])
        if "candidates" in d:
            self.candidates = [float(v) for v in d["candidates"]]
            self.scores = [float(v) for v in d["scores"]]
            self.batches_done = int(d["batches_done"])
            self.start, self.best = d["start"], d["best"]
