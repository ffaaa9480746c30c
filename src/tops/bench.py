"""Throughput benchmark: tops against the raw environment rate and Stable-Baselines3 PPO.

Every contender runs in a fresh subprocess (one torch and one BLAS thread) so peak RSS is its own; rounds
alternate the contenders so machine noise hits them alike; medians and ratios are printed.

Contenders (``CONTENDERS``):
  env-random      the raw env rate: random actions (drawn before timing), same env (the limit)
  eval            ``Agent.evaluate`` of an untrained tops-ppo (batched over eval envs)
  tops-ppo-sb3    tops-ppo at SB3 PPO's default settings (2048 x 1 env, 10 epochs, minibatch 64,
                  64x64 tanh MLPs, GAE critic, clipped surrogate, no KL stop, no obs normalisation)
  sb3-ppo         Stable-Baselines3 PPO with its defaults (the ``bench`` extra)
  tops-ppo        tops-ppo with its own defaults
  tops-npg        tops-npg with its own defaults
  sweep-1w        a local ``tops sweep`` of 4 tops-ppo runs with 1 worker: total training steps/s
  sweep-2w        the same sweep with 2 workers (the scaling is sweep-2w / sweep-1w)
  envpool-random  the raw rate of envpool's implementation of the task (1 env, random actions)
  tops-ppo-envpool / tops-npg-envpool   the defaults on ``env_backend="envpool"``

The envpool contenders are skipped when envpool is not installed or lacks the task.
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import time

import numpy as np

CONTENDERS = ("env-random", "eval", "tops-ppo-sb3", "sb3-ppo", "tops-ppo", "tops-npg", "sweep-1w", "sweep-2w",
              "envpool-random", "tops-ppo-envpool", "tops-npg-envpool")
ENVPOOL = ("envpool-random", "tops-ppo-envpool", "tops-npg-envpool")
SWEEP_RUNS = 4

SB3_IDENTICAL = dict(
    net="mlp", hidden=(64, 64), critic="v", ppo_loss="clip", n_envs=1, n_steps=2048, actor_epochs=10,
    actor_minibatch=64, critic_epochs=10, critic_minibatch=64, critic_lr=3e-4, actor_lr=3e-4,
    clip_range=0.2, target_kl=None, gae_lambda=0.95, normalize_obs=False, ent_coef=0.0, max_grad_norm=0.5,
)


def _peak_rss_mb(children: bool) -> float:
    """Peak resident memory of this process (``VmHWM``: ``ru_maxrss`` would carry over the
    parent's peak through fork and exec), and of its finished children when asked."""
    import resource

    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    try:
        with open("/proc/self/status") as f:
            peak = next(int(line.split()[1]) for line in f if line.startswith("VmHWM")) / 1024
    except (OSError, StopIteration):
        pass
    if children:
        peak = max(peak, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024)
    return peak


def _random_rate(vec, steps: int) -> tuple[int, float]:
    """Step ``vec`` with random actions drawn before the clock starts: the env's own rate."""
    vec.reset(seed=0)
    vec.action_space.seed(0)
    n = vec.num_envs
    actions = [np.stack([vec.action_space.sample() for _ in range(n)]) for _ in range(-(-steps // n))]
    t0 = time.perf_counter()
    for a in actions:
        vec.step(a)  # a finished env is reset inside the step
    return len(actions) * n, time.perf_counter() - t0


def _child(name: str, env: str, steps: int, n_envs: int | None = None) -> dict:
    """Runs inside the subprocess: warm up, then time ``steps`` environment steps. ``n_envs``
    (with ``n_steps = 2048 / n_envs``) applies to the raw rates and to tops' own defaults."""
    from tops.threads import one_thread

    one_thread()
    warm = 2048
    own = {} if n_envs is None else {"n_envs": n_envs, "n_steps": max(1, 2048 // n_envs)}
    if name == "env-random":
        import gymnasium as gym

        from tops.vector import VectorEnv

        steps, dt = _random_rate(VectorEnv(lambda: gym.make(env), n_envs or 1), steps)
    elif name == "envpool-random":
        from tops.vector import EnvpoolVectorEnv

        steps, dt = _random_rate(EnvpoolVectorEnv(env, n_envs or 1, {}), steps)
    elif name.startswith("sweep-"):
        import tempfile

        from tops.sweep import run_sweep

        spec = {"name": "bench", "algos": ["tops-ppo"], "envs": [env], "seeds": SWEEP_RUNS, "steps": steps,
                "eval_interval": steps, "eval_episodes": 1, "final_eval_episodes": 1, "settings": own}
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            res = run_sweep(spec, d, workers=int(name[6]), report=lambda _: None)
            dt = time.perf_counter() - t0
        if any(r["status"] != "done" for r in res):
            raise RuntimeError(f"a benchmark sweep run failed: {res}")
        steps *= SWEEP_RUNS
    elif name == "sb3-ppo":
        from stable_baselines3 import PPO

        model = PPO("MlpPolicy", env, seed=0, device="cpu", verbose=0)
        model.learn(warm)
        t0 = time.perf_counter()
        model.learn(steps, reset_num_timesteps=False)
        dt = time.perf_counter() - t0
    else:
        import tops

        settings = SB3_IDENTICAL if name == "tops-ppo-sb3" else {} if name == "eval" else own
        base = name.removesuffix("-envpool")
        if base != name:
            settings = {**own, "env_backend": "envpool"}
        algo = "tops-ppo" if name in ("tops-ppo-sb3", "eval") else base
        agent = tops.make(algo, env, lam=1.0, seed=0, **settings)
        if name == "eval":
            agent.evaluate(2)
            t0 = time.perf_counter()
            n = 0
            while n < steps:
                m = agent.evaluate(10)
                n += int(m["episode_length"] * m["episodes"])
            steps, dt = n, time.perf_counter() - t0
        else:
            agent.learn(warm)
            t0 = time.perf_counter()
            agent.learn(steps)
            dt = time.perf_counter() - t0
            steps = agent.num_timesteps - warm
    rss_mb = _peak_rss_mb(children=name.startswith("sweep-"))
    return {"name": name, "steps": steps, "seconds": dt, "sps": steps / dt, "rss_mb": rss_mb,
            "numpy": np.__version__}


def run(env: str = "Hopper-v5", steps: int = 20_480, rounds: int = 3, contenders=CONTENDERS, report=print,
        n_envs: int | None = None) -> dict:
    if n_envs is not None and (not isinstance(n_envs, int) or isinstance(n_envs, bool) or n_envs < 1):
        raise ValueError(f"n_envs must be a positive integer or None, got {n_envs!r}")
    unknown = [c for c in contenders if c not in CONTENDERS]
    if unknown:
        raise ValueError(f"unknown contender(s) {unknown}; accepted: {', '.join(CONTENDERS)}")
    if "sb3-ppo" in contenders:
        try:
            import stable_baselines3  # noqa: F401
        except ImportError:
            report("stable-baselines3 not installed (pip install 'tops[bench]'): skipping sb3-ppo")
            contenders = [c for c in contenders if c != "sb3-ppo"]
    if any(c in ENVPOOL for c in contenders):
        from .vector import envpool_ids

        try:
            missing = env not in envpool_ids() and f"envpool has no task {env}"
        except ValueError as exc:
            missing = str(exc)
        if missing:
            report(f"{missing}: skipping the envpool contenders")
            contenders = [c for c in contenders if c not in ENVPOOL]
    results: dict[str, list[dict]] = {c: [] for c in contenders}
    for r in range(rounds):
        for c in contenders:
            out = subprocess.run(
                [sys.executable, "-c", f"import json, tops.bench as b; print(json.dumps(b._child({c!r}, {env!r}, {steps}, {n_envs!r})))"],
                capture_output=True, text=True,
            )
            if out.returncode != 0:
                raise RuntimeError(f"benchmark of {c} failed:\n{out.stderr[-2000:]}")
            res = json.loads(out.stdout.strip().splitlines()[-1])
            results[c].append(res)
            report(f"round {r + 1}/{rounds} {c:>16s}: {res['sps']:8.0f} steps/s, peak RSS {res['rss_mb']:.0f} MB")
    med = {c: statistics.median(x["sps"] for x in v) for c, v in results.items()}
    rss = {c: max(x["rss_mb"] for x in v) for c, v in results.items()}
    vec = f", {n_envs} envs per process" if n_envs else ""
    report(f"\n{env}, {steps} steps per measurement{vec}, {rounds} rounds (medians):")
    report(f"{'contender':>16s} {'steps/s':>9s} {'x env':>7s} {'x sb3':>7s} {'peak RSS MB':>12s}")
    for c in contenders:
        x_env = med[c] / med["env-random"] if "env-random" in med else float("nan")
        x_sb3 = med[c] / med["sb3-ppo"] if "sb3-ppo" in med else float("nan")
        report(f"{c:>16s} {med[c]:9.0f} {x_env:7.2f} {x_sb3:7.2f} {rss[c]:12.0f}")
    if "sweep-1w" in med and "sweep-2w" in med:
        report(f"sweep scaling, 2 workers / 1 worker: {med['sweep-2w'] / med['sweep-1w']:.2f}x")
    return {"env": env, "steps": steps, "rounds": rounds, "n_envs": n_envs, "median_sps": med, "peak_rss_mb": rss, "raw": results}
