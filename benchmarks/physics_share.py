"""How much of a paper-protocol run is MuJoCo's own physics, against the raw env's random actions.

    python benchmarks/physics_share.py --algo varac-ppo --env HalfCheetah-v5 --steps 30000

Trains ``--seeds`` seeds in lockstep (the protocol of ``tops bench``'s ``protocol-*-k10``
contenders: 20 evaluation episodes every 1e4 steps and at the end, lam 1)
with every ``mujoco.mj_step`` call timed, then steps the raw env (``gym.make``, uniform random
actions) the same way. It prints microseconds per env step: the run's total, its time in
``mj_step``, and the rest (tops' own work: sampler, update, evaluation, files, the env's Python);
and the raw env's total and ``mj_step``. The physics costs more per step under the learning
policies than under random actions on some tasks, which no code outside MuJoCo can change.
One thread.
"""

from __future__ import annotations

import argparse
import tempfile
import time

from tops.threads import one_thread

one_thread()

import gymnasium as gym  # noqa: E402
import mujoco  # noqa: E402

from tops.runs import rundir  # noqa: E402
from tops.bench.measure import PROTOCOL, PROTOCOL_EVAL  # noqa: E402
from tops.runs.train import train_seeds  # noqa: E402

_step = mujoco.mj_step
_spent = [0.0]


def _timed_step(model, data, nstep=1):
    t0 = time.perf_counter()
    _step(model, data, nstep=nstep)
    _spent[0] += time.perf_counter() - t0


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--algo", default="varac-ppo", choices=sorted(PROTOCOL), help="a protocol variant")
    p.add_argument("--env", default="HalfCheetah-v5")
    p.add_argument("--steps", type=int, default=30_000, help="training steps per seed")
    p.add_argument("--seeds", type=int, default=10)
    p.add_argument("--raw-steps", type=int, default=30_000)
    a = p.parse_args()
    mujoco.mj_step = _timed_step  # before any env is built: the lean steps bind it then
    algo, settings = PROTOCOL[a.algo]
    seeds = list(range(a.seeds))
    with tempfile.TemporaryDirectory() as d:
        dirs = [f"{d}/seed-{s}" for s in seeds]
        t0 = time.perf_counter()
        train_seeds(algo, a.env, a.steps, seeds, dirs, lam=1.0, progress=False, **PROTOCOL_EVAL, **settings)
        total = time.perf_counter() - t0
        steps = 0
        for run_dir in dirs:
            steps += rundir.read_final(run_dir)["steps"]
            steps += sum(round(r.eval["episode_length"] * r.eval["episodes"]) for r in rundir.read_rows(run_dir))
    physics = _spent[0]
    env = gym.make(a.env)
    env.reset(seed=0)
    actions = [env.action_space.sample() for _ in range(a.raw_steps)]
    _spent[0] = 0.0
    t0 = time.perf_counter()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    raw = time.perf_counter() - t0
    us = 1e6 / steps
    print(f"{a.algo} on {a.env}, {a.seeds} seeds in lockstep, {a.steps} steps each: {steps} env steps")
    print(f"  run: {total * us:6.1f} us per env step, mj_step {physics * us:6.1f}, the rest {(total - physics) * us:6.1f}")
    print(f"  raw env, random actions: {raw / a.raw_steps * 1e6:6.1f} us per step, mj_step "
          f"{_spent[0] / a.raw_steps * 1e6:6.1f}")
    print(f"  run / raw: {total * us / (raw / a.raw_steps * 1e6):.2f}x")


if __name__ == "__main__":
    main()
