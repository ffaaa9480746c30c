"""Several runs of one configuration, differing only in their seed, trained in lockstep in one
process.

A training step of one run is a few dozen small array operations between env steps: on one core
that Python work costs about as much as a MuJoCo step. Run side by side, ``K`` runs share it:
one policy call, one env call and one normaliser update per step serve all of them (stacked
weights, ``tops.models.nets.STACKED``; the runs' envs joined into one vector), evaluation plays
every run's episodes in one loop, and each run's update runs in a thread of its own whose
minibatch loops are served together on stacked weights (``tops.models.batching``). Each run keeps everything of its own: envs and their
seeds, normaliser, generators, weights, optimisers, run directory and checkpoints. Run ``k``'s
numbers are the same bit for bit as when it is trained alone (the stacked kernels compute each
run's slice with the same calls on the same shapes; ``tests/unit/test_lockstep.py``).

What is not isolated: an env that draws from a process-wide generator (NumPy's or torch's global
RNG) instead of its own ``np_random`` sees the draws of the other runs' envs.
"""

from __future__ import annotations

from functools import partial
from typing import Any, Callable

from ..agent import Agent
from ..models.batching import Batcher
from ..sampling.evaluate import run_episodes_many
from ..sampling.checks import RunFailure
from ..sampling.sampler import collect
from ..threads import limit_threads


class LockstepError(Exception):
    """Run ``index`` of a lockstep loop failed (the cause is chained); the others' state is
    mid-step and should be reloaded from their checkpoints."""

    def __init__(self, index: int, seed: int):
        super().__init__(f"the run of seed {seed} (run {index} of the loop) failed")
        self.index = index


def check_lockstep(agents: list[Agent]) -> None:
    """Refuse runs that cannot share a loop: another algorithm or setting than the first run's
    (the seed aside), other spaces, another step count, or a repeated seed."""
    if not agents:
        raise ValueError("lockstep needs at least one agent")
    first = agents[0]
    base = {k: v for k, v in first.cfg.to_dict().items() if k != "seed"}
    seeds = [a.cfg.seed for a in agents]
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"runs in lockstep need distinct seeds, got {seeds}")
    for a in agents[1:]:
        mine = {k: v for k, v in a.cfg.to_dict().items() if k != "seed"}
        differ = sorted(k for k in base.keys() | mine.keys() if base.get(k) != mine.get(k))
        if differ:
            raise ValueError(f"runs in lockstep differ only in their seed; seed {a.cfg.seed} differs from seed "
                             f"{first.cfg.seed} in {', '.join(differ)}")
        if (a.obs_spec, a.act_spec) != (first.obs_spec, first.act_spec):
            raise ValueError(f"seed {a.cfg.seed} has other observation or action spaces than seed {first.cfg.seed}")
        if (a.num_timesteps, a.iterations) != (first.num_timesteps, first.iterations):
            raise ValueError(f"runs in lockstep must stand at the same step: seed {a.cfg.seed} is at step "
                             f"{a.num_timesteps}, seed {first.cfg.seed} at {first.num_timesteps}")


def learn(agents: list[Agent], total_steps: int, callback: Callable[[Agent], Any] | None = None) -> list[Agent]:
    """``Agent.learn(total_steps, callback)`` of every agent, in lockstep: ``callback(agent)`` runs
    for each agent after every iteration; if it returns ``False`` for any of them, all stop there
    (runs in lockstep stand at one step)."""
    check_lockstep(agents)
    if not isinstance(total_steps, int) or isinstance(total_steps, bool) or total_steps < 0:
        raise ValueError(f"total_steps must be a non-negative integer, got {total_steps!r}")
    first = agents[0]
    target = first.num_timesteps + total_steps
    for a in agents:
        a.warn_if_inside_search(target)
        a.sampler.label = f"the run of seed {a.cfg.seed}" if len(agents) > 1 else None
    with limit_threads():
        while first.num_timesteps < target:
            with _blame(agents, per_run=first.cfg.n_envs):
                batches = collect([a.sampler for a in agents], [a.policy for a in agents], first.cfg.n_steps,
                                  [a.gen for a in agents])
            if len(agents) == 1:
                first.train_on(batches[0])
            else:
                # each update in a thread of its own, its training kernels run stacked with the others'
                done = Batcher().work([partial(a.train_on, b) for a, b in zip(agents, batches)])
                for k, (_, exc) in enumerate(done):
                    if exc is not None:
                        with _blame(agents, k):
                            raise exc
            if callback is not None and any(r is False for r in [callback(a) for a in agents]):  # every one runs
                break
    return agents


class _blame:
    """Turns a failure of one run into ``LockstepError`` naming it: run ``k`` (whose update
    raised), the run a ``RunFailure`` names, or the run of the env that raised (its
    ``env_index`` in the joined vector of ``per_run`` envs a run, ``tops.envs.vector``); with one
    agent the failure passes unchanged."""

    def __init__(self, agents: list[Agent], k: int | None = None, per_run: int | None = None):
        self.agents, self.k, self.per_run = agents, k, per_run

    def __enter__(self) -> None:
        return None

    def __exit__(self, kind, exc, tb) -> bool:
        if exc is None or len(self.agents) == 1 or not isinstance(exc, Exception):
            return False
        if isinstance(exc, RunFailure):
            k = exc.run
        elif self.per_run and isinstance(getattr(exc, "env_index", None), int):
            k = exc.env_index // self.per_run
        else:
            k = self.k
        if k is None:
            return False
        raise LockstepError(k, self.agents[k].cfg.seed) from exc


def evaluate(agents: list[Agent], episodes: int | None = None, deterministic: bool | None = None,
             seeds: list[int | None] | None = None, lam: float | None = None) -> list[dict[str, float]]:
    """``Agent.evaluate`` of every agent, in lockstep (``seeds[k]`` reseeds run ``k``'s eval envs;
    conditioned agents act and are scored at ``lam``)."""
    check_lockstep(agents)
    features = [a.lam_features(lam) for a in agents]
    seeds = [None] * len(agents) if seeds is None else list(seeds)
    if len(seeds) != len(agents):
        raise ValueError(f"one eval seed per agent: {len(agents)} agents, {len(seeds)} seeds")
    setups = [a.eval_setup(episodes, deterministic, s) for a, s in zip(agents, seeds)]
    first = agents[0]
    with limit_threads(), _blame(agents, per_run=first.eval_envs.num_envs):
        played = run_episodes_many(
            [a.eval_envs for a in agents], [a.policy for a in agents], [a.normalizer for a in agents],
            first.obs_spec, first.act_spec, setups[0][0], setups[0][1], [a.eval_gen for a in agents],
            [s[2] for s in setups], features=None if features[0] is None else features,
        )
    scored_at = None if first.condition is None else lam
    return [a.eval_metrics(rewards, terminated, scored_at) for a, (rewards, terminated) in zip(agents, played)]
