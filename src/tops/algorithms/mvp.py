"""MVP: mean-variance policy optimisation by block coordinate ascent (Xie et al. 2018)."""

from __future__ import annotations

import torch

from ..train_stats import EpisodicStats, UpdateStats
from .tops import Algorithm


class MVP(Algorithm):
    """Block coordinate ascent on ``E[G] - lambda Var(G)`` from whole episodes (Xie et al. 2018).

    With the Fenchel dual ``Var(G) = min_y ...``, each block sets ``y = E[G] + 1/(2 lambda)`` from
    the episodes completed in the batch, then takes a policy-gradient step with per-episode
    weight ``2 y G - G^2`` on ``sum_t grad log pi(a_t|s_t)`` (plus an entropy bonus), RMSprop.
    ``lambda = 0`` is plain REINFORCE with weight ``G``. Episodes running across batches are kept
    and used when they finish, so every environment step counts. No critic.
    It needs whole trajectories (``segment_length`` is refused).
    """

    @classmethod
    def needs_trajectories(cls, cfg) -> bool:
        return True

    def __init__(self, policy, critic, actor, cfg, generator: torch.Generator):
        self.policy, self.actor, self.cfg, self.gen = policy, actor, cfg, generator
        self.y = 0.0
        self._open: dict[int, list] = {}  # env -> [obs rows, action rows, rewards] of the open episode

    @staticmethod
    def y_update(returns: torch.Tensor, lam: float) -> float:
        """The closed-form maximiser of the block: ``y = E[G] + 1 / (2 lambda)``."""
        return float(returns.mean()) + (1.0 / (2.0 * lam) if lam > 0 else 0.0)

    def _episodes(self, batch):
        """Completed episodes ``(obs, actions, G)``, using the open ones carried across batches."""
        n, e = batch.n_steps, batch.n_envs
        obs = batch.obs.view(n, e, -1)
        act = batch.actions.view(n, e, *batch.actions.shape[1:])
        rew = batch.rewards.view(n, e)
        ends = batch.ends.view(n, e).bool()
        done = []
        for env in range(e):
            o, a, r = self._open.pop(env, ([], [], []))
            start = 0
            for t in torch.nonzero(ends[:, env]).flatten().tolist() + [None]:
                stop = n if t is None else t + 1
                o, a, r = o + [obs[start:stop, env]], a + [act[start:stop, env]], r + [rew[start:stop, env]]
                if t is None:
                    self._open[env] = (o, a, r)
                else:
                    rewards = torch.cat(r).double()
                    disc = self.cfg.gamma ** torch.arange(len(rewards), dtype=torch.float64)
                    done.append((torch.cat(o), torch.cat(a), float((disc * rewards).sum())))
                    o, a, r = [], [], []
                start = stop
        return done

    def update(self, batch) -> UpdateStats:
        """One block: ``y`` from the episodes completed in ``batch``, then a policy-gradient step with
        the centred weights ``2 y G - G^2`` (``G`` at ``lam = 0``)."""
        episodes = self._episodes(batch)
        if not episodes:
            return EpisodicStats(y=self.y, batch_episodes=0.0)
        lam = self.cfg.lam
        returns = torch.tensor([g for _, _, g in episodes], dtype=torch.float64)
        self.y = self.y_update(returns, lam)
        weights = 2 * self.y * returns - returns**2 if lam > 0 else returns
        weights = weights - weights.mean() if len(episodes) > 1 else weights  # baseline
        stats = self.actor.update(self.policy, episodes, weights.float())
        return EpisodicStats(y=self.y, batch_episodes=float(len(episodes)),
                             batch_discounted_return=float(returns.mean()), actor=stats)

    def state_dict(self) -> dict:
        """``y`` and the episodes still open at the batch's end, as checkpoints keep them."""
        # the episodes still running at the batch's end: their first part is in earlier batches
        return {"y": self.y, "open": {str(env): [torch.cat(part) for part in parts] for env, parts in self._open.items()}}

    def load_state_dict(self, d: dict) -> None:
        """Restore a ``state_dict``."""
        self.y = float(d["y"])
        self._open = {int(env): tuple([t] for t in parts) for env, parts in d.get("open", {}).items()}
