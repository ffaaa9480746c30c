"""Episodic policy gradient (REINFORCE-style) for MVP."""

from __future__ import annotations

import numpy as np
import torch

from ..models.nets import project_all
from ..models.stacked import clip_rows
from ..train_stats import ActorStats


class EpisodicPG:
    """One RMSprop step on ``-mean_episodes w_i sum_t log pi(a_t|s_t) - ent_coef * H``."""

    def __init__(self, policy, cfg):
        self.cfg = cfg
        self.opt = torch.optim.RMSprop(policy.parameters(), lr=cfg.actor_lr, alpha=0.99, eps=1e-5)

    def anchor(self, policy, batch) -> None:
        """None: MVP takes one step per block, with no inner rounds to anchor."""
        return None  # MVP takes one step per block: no inner rounds to anchor

    def update(self, policy, batch, signal: torch.Tensor, anchor: None = None) -> ActorStats:
        """``batch``: the episodes completed in the sampled batch, ``(obs, actions, G)`` each;
        ``signal``: one weight per episode (MVP's ``2 y G - G^2``, centred)."""
        episodes, weights = batch, signal
        obs = torch.cat([o for o, _, _ in episodes])
        actions = torch.cat([a for _, a, _ in episodes])
        w = torch.cat([weights[i].expand(len(o)) for i, (o, _, _) in enumerate(episodes)])
        logp = policy.log_prob(obs, actions)
        entropy = policy.entropy(obs).mean()
        loss = -(w * logp).sum() / len(episodes) - self.cfg.ent_coef * entropy
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        grads = [p.grad for p in policy.parameters() if p.grad is not None]
        flat = np.concatenate([g.numpy().reshape(-1) for g in grads])[None]
        clip_rows(flat, self.cfg.max_grad_norm)
        off = 0
        for g in grads:
            g.copy_(torch.from_numpy(flat[0, off : off + g.numel()]).view_as(g))
            off += g.numel()
        self.opt.step()
        project_all(policy)
        return ActorStats(entropy=float(entropy.detach()))
