"""Throughput benchmark: tops against the raw environment rate and Stable-Baselines3 PPO.

Every contender runs in a fresh subprocess (one torch and one BLAS thread) so peak RSS is its own; rounds
alternate the contenders so machine noise hits them alike; medians and ratios are printed.

Contenders (``CONTENDERS``):
  env-random      the raw env rate: random actions (drawn before timing), same env (the limit)
  env-tops        the same through the envs tops builds (``envs.factory.lean_spec``: without
                  ``gym.make``'s pass-through checker and order enforcing); its rate over
                  env-random is what that saves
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
  protocol-<variant>   a whole run of the paper's protocol through ``tops.runs.train.train``:
                  ``max(steps, 1e5)`` training steps, 20 evaluation episodes every 1e4 steps and
                  at the end, its files and checkpoints; its rate counts training and evaluation
                  env steps, so ``env-random``'s rate over it is the run's cost in raw env time.
                  Variants (``PROTOCOL``): tops-npg-q, tops-npg-v, tops-ppo-q, tops-ppo-v (the Q~
                  critic of Eq. 13 or the V~ critic), mvpi-npg, varac-ppo
  protocol-<variant>-k10   the same for seeds 0-9 of the variant in one process, in lockstep
                  (``tops train --seeds 0-9``); its rate counts the env steps of all ten runs
  <contender>-x2  two processes of a contender side by side (one per core here): their summed
                  env steps over the longer one's time, so its rate over the contender's alone
                  (printed when both ran) is how throughput scales from one core to two
  contention      3 processes side by side, each training tops-ppo on a small tabular MDP
                  (``random_mdp(6, 3, rng=0)``, gamma 0.9, 8192 steps) with tops' thread limits
                  (``tops.threads``): per-process steps/s, and its ratio to the same run alone
  contention-unlimited   the same without tops' limits (``TOPS_NUM_THREADS=0``): default-sized
                  torch and BLAS pools in every process
                  (both also time a single-threaded pure-Python loop the same way: the share of
                  the cores any process got, which other load on the machine lowers)

The envpool contenders are skipped when envpool is not installed or lacks the task. The
contention contenders ignore ``env``, ``steps`` and ``n_envs``: their workload is fixed.
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import time

import numpy as np

PROTOCOL = {"tops-npg-q": ("tops-npg", {"critic": "q"}), "tops-npg-v": ("tops-npg", {"critic": "v"}),
            "tops-ppo-q": ("tops-ppo", {"critic": "q"}), "tops-ppo-v": ("tops-ppo", {"critic": "v"}),
            "mvpi-npg": ("mvpi-npg", {}), "varac-ppo": ("varac-ppo", {})}
PROTOCOL_STEPS = 100_000  # at least: the paper evaluates every 1e4 steps
PROTOCOL_EVAL = dict(eval_interval=10_000, eval_episodes=20, final_eval_episodes=20)
PROTOCOL_SEEDS = 10  # the -k10 contenders: the paper's seeds of one configuration in one process
CONTENDERS = ("env-random", "env-tops", "eval", "tops-ppo-sb3", "sb3-ppo", "tops-ppo", "tops-npg", "sweep-1w", "sweep-2w",
              "envpool-random", "tops-ppo-envpool", "tops-npg-envpool", "contention", "contention-unlimited",
              *(f"protocol-{v}" for v in PROTOCOL), *(f"protocol-{v}-k{PROTOCOL_SEEDS}" for v in PROTOCOL))
SIDE_BY_SIDE = 2  # processes of a "-x2" contender
ACCEPTED = (*CONTENDERS, *(f"{c}-x{SIDE_BY_SIDE}" for c in CONTENDERS if not c.startswith("contention")))


def _base(contender: str) -> str:
    """The contender a ``-x2`` name runs side by side (the name itself otherwise)."""
    return contender.removesuffix(f"-x{SIDE_BY_SIDE}")


ENVPOOL = ("envpool-random", "tops-ppo-envpool", "tops-npg-envpool")
CONTENTION = ("contention", "contention-unlimited")
SWEEP_RUNS = 4
CONTENTION_PROCESSES = 3  # more than this 2-core machine's cores: the case that oversubscribes
CONTENTION_STEPS = 8192
SPIN_ITERATIONS = 20_000_000  # about a second alone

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


def _spin_worker() -> None:
    """The yardstick of a contention measurement: a single-threaded pure-Python loop, so its
    ratio side by side is the share of a core this machine gives a process at that moment
    (``cores / processes`` on an idle one; less when other work runs on it)."""
    print("ready", flush=True)
    sys.stdin.readline()
    t0, cpu0 = time.perf_counter(), time.process_time()
    x = 0
    for i in range(SPIN_ITERATIONS):
        x += i
    dt, cpu = time.perf_counter() - t0, time.process_time() - cpu0
    print(json.dumps({"sps": SPIN_ITERATIONS / dt, "seconds": dt, "cpu_seconds": cpu, "threads": 1,
                      "rss_mb": _peak_rss_mb(children=False)}), flush=True)


def _contention_worker() -> None:
    """One process of a contention measurement: build and warm up, say ``ready``, wait for the
    go line on stdin (so every process times the same stretch of wall time), then time
    ``CONTENTION_STEPS`` steps of tops-ppo and print the result as JSON."""
    import torch

    import tops
    from .. import tabular

    P, R, mu0 = tabular.random_mdp(6, 3, rng=0)
    agent = tops.make("tops-ppo", tabular.make_env_fn(P, R, mu0, 0.9), gamma=0.9, lam=1.0, seed=0)
    threads: list[int] = []  # torch's thread count inside learn: what the limits made of it
    agent.learn(2048, callback=lambda a: threads.append(torch.get_num_threads()))
    print("ready", flush=True)
    sys.stdin.readline()
    t0, cpu0 = time.perf_counter(), time.process_time()
    agent.learn(CONTENTION_STEPS)
    dt, cpu = time.perf_counter() - t0, time.process_time() - cpu0
    steps = agent.num_timesteps - 2048
    out = {"sps": steps / dt, "seconds": dt, "cpu_seconds": cpu, "threads": threads[-1],
           "rss_mb": _peak_rss_mb(children=False)}
    print(json.dumps(out), flush=True)


def _side_by_side(processes: int, limited: bool, worker: str = "_contention_worker") -> list[dict]:
    """Run ``processes`` workers (``_contention_worker`` or ``_spin_worker``) at once; their results."""
    import os

    from ..threads import ENV_VAR, USER_VARS

    # the figure is about tops' own limits: none of the user's thread settings may leak in
    env = {k: v for k, v in os.environ.items() if k not in (ENV_VAR, *USER_VARS)}
    if not limited:
        env[ENV_VAR] = "0"
    cmd = [sys.executable, "-c", f"import tops.bench.measure as b; b.{worker}()"]
    procs = [subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env)
             for _ in range(processes)]
    try:
        for p in procs:
            if p.stdout.readline().strip() != "ready":
                raise RuntimeError("a contention worker failed before its timed run")
        for p in procs:
            p.stdin.write("go\n")
            p.stdin.flush()
        out = [json.loads(p.communicate()[0].strip().splitlines()[-1]) for p in procs]
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
    if any(p.returncode != 0 for p in procs):
        raise RuntimeError("a contention worker failed")
    return out


def _contention(name: str) -> dict:
    """Per-process steps/s of ``CONTENTION_PROCESSES`` workers side by side and of one alone.

    ``cpu_ratio`` is CPU seconds per process side by side over alone: near 1, the processes did
    the same work as alone and only waited for a core (other load on the machine counts too).
    ``threads`` is torch's thread count inside ``learn`` in every worker. ``share`` is the same
    ratio for ``_spin_worker``, measured right after: what any single-threaded process got."""
    import os

    limited = name == "contention"
    alone = _side_by_side(1, limited)[0]
    together = _side_by_side(CONTENTION_PROCESSES, limited)
    spin_alone = _side_by_side(1, limited, "_spin_worker")[0]["sps"]
    spin_together = statistics.median(r["sps"] for r in _side_by_side(CONTENTION_PROCESSES, limited, "_spin_worker"))
    sps = statistics.median(r["sps"] for r in together)
    return {"name": name, "steps": CONTENTION_STEPS, "seconds": statistics.median(r["seconds"] for r in together),
            "sps": sps, "alone_sps": alone["sps"], "ratio": sps / alone["sps"], "processes": CONTENTION_PROCESSES,
            "cpu_ratio": statistics.median(r["cpu_seconds"] for r in together) / alone["cpu_seconds"],
            "threads": sorted({r["threads"] for r in [alone, *together]}), "share": spin_together / spin_alone,
            "cores": os.cpu_count(), "rss_mb": max(r["rss_mb"] for r in [alone, *together]), "numpy": np.__version__}


def _protocol(variant: str, env, steps: int) -> tuple[int, float]:
    """Time one protocol run (training, evaluations, files) on ``env`` (an id or a factory), or
    ``PROTOCOL_SEEDS`` of them in lockstep for a ``-k10`` variant; the env steps of all its runs,
    training and evaluation together, and its seconds."""
    import tempfile

    from ..runs import rundir
    from ..runs.train import train_seeds

    base = variant.removesuffix(f"-k{PROTOCOL_SEEDS}")
    seeds = list(range(PROTOCOL_SEEDS if base != variant else 1))
    algo, settings = PROTOCOL[base]
    steps = max(steps, PROTOCOL_STEPS)
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        run_dirs = train_seeds(algo, env, steps, seeds, [f"{d}/seed-{s}" for s in seeds], lam=1.0, progress=False,
                               **PROTOCOL_EVAL, **settings)
        dt = time.perf_counter() - t0
        total = 0
        for run_dir in run_dirs:
            rows = rundir.read_rows(run_dir)
            total += rundir.read_final(run_dir)["steps"]
            total += sum(round(r.eval["episode_length"] * r.eval["episodes"]) for r in rows)
    return total, dt


def _command(name: str, env: str, steps: int, n_envs: int | None) -> list[str]:
    """The subprocess that measures one contender (``_child``) and prints its result as JSON."""
    return [sys.executable, "-c", f"import json, tops.bench.measure as b; "
            f"print(json.dumps(b._child({name!r}, {env!r}, {steps}, {n_envs!r})))"]


def _contender_side_by_side(name: str, env: str, steps: int, n_envs: int | None) -> dict:
    """``SIDE_BY_SIDE`` processes of contender ``name`` started together: their env steps summed
    over the longer one's own timed seconds (each times itself after its start-up)."""
    procs = [subprocess.Popen(_command(name, env, steps, n_envs), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True) for _ in range(SIDE_BY_SIDE)]
    outs = [p.communicate() for p in procs]
    for p, (_, err) in zip(procs, outs):
        if p.returncode != 0:
            raise RuntimeError(f"a side-by-side process of {name} failed:\n{err[-2000:]}")
    res = [json.loads(out.strip().splitlines()[-1]) for out, _ in outs]
    total, dt = sum(r["steps"] for r in res), max(r["seconds"] for r in res)
    return {"name": f"{name}-x{SIDE_BY_SIDE}", "steps": total, "seconds": dt, "sps": total / dt,
            "rss_mb": max(r["rss_mb"] for r in res), "numpy": np.__version__}


def _child(name: str, env: str, steps: int, n_envs: int | None = None) -> dict:
    """Runs inside the subprocess: warm up, then time ``steps`` environment steps. ``n_envs``
    (with ``n_steps = 2048 / n_envs``) applies to the raw rates and to tops' own defaults."""
    from ..threads import one_thread

    if name in CONTENTION:  # before one_thread: the workers must not inherit its limits
        return _contention(name)
    one_thread()
    warm = 2048
    own = {} if n_envs is None else {"n_envs": n_envs, "n_steps": max(1, 2048 // n_envs)}
    if name == "env-random":
        import gymnasium as gym

        from ..envs.vector import VectorEnv

        steps, dt = _random_rate(VectorEnv(lambda: gym.make(env), n_envs or 1), steps)
    elif name == "env-tops":
        from ..envs.factory import env_factory
        from ..envs.vector import VectorEnv

        steps, dt = _random_rate(VectorEnv(env_factory(env, {}), n_envs or 1), steps)
    elif name == "envpool-random":
        from ..envs.envpool import EnvpoolVectorEnv

        steps, dt = _random_rate(EnvpoolVectorEnv(env, n_envs or 1, {}), steps)
    elif name.startswith("protocol-"):
        steps, dt = _protocol(name.removeprefix("protocol-"), env, steps)
    elif name.startswith("sweep-"):
        import tempfile

        from ..sweeps.execute import run_sweep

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
    """Measure ``contenders`` on ``env`` for ``rounds`` alternating rounds of ``steps`` steps and
    ``report`` a table of medians and ratios; returns the medians, peak RSS and raw results."""
    if n_envs is not None and (not isinstance(n_envs, int) or isinstance(n_envs, bool) or n_envs < 1):
        raise ValueError(f"n_envs must be a positive integer or None, got {n_envs!r}")
    unknown = [c for c in contenders if c not in ACCEPTED]
    if unknown:
        raise ValueError(f"unknown contender(s) {unknown}; accepted: {', '.join(CONTENDERS)}, and any of them but "
                         f"contention with -x{SIDE_BY_SIDE}")
    if any(_base(c) == "sb3-ppo" for c in contenders):
        try:
            import stable_baselines3  # noqa: F401
        except ImportError:
            report("stable-baselines3 not installed (pip install 'tops[sb3]'): skipping sb3-ppo")
            contenders = [c for c in contenders if _base(c) != "sb3-ppo"]
    if any(_base(c) in ENVPOOL for c in contenders):
        from ..envs.envpool import envpool_ids

        try:
            missing = env not in envpool_ids() and f"envpool has no task {env}"
        except ValueError as exc:
            missing = str(exc)
        if missing:
            report(f"{missing}: skipping the envpool contenders")
            contenders = [c for c in contenders if _base(c) not in ENVPOOL]
    results: dict[str, list[dict]] = {c: [] for c in contenders}
    for r in range(rounds):
        for c in contenders:
            if c.endswith(f"-x{SIDE_BY_SIDE}"):
                res = _contender_side_by_side(c.removesuffix(f"-x{SIDE_BY_SIDE}"), env, steps, n_envs)
            else:
                out = subprocess.run(_command(c, env, steps, n_envs), capture_output=True, text=True)
                if out.returncode != 0:
                    raise RuntimeError(f"benchmark of {c} failed:\n{out.stderr[-2000:]}")
                res = json.loads(out.stdout.strip().splitlines()[-1])
            results[c].append(res)
            side = f" per process of {res['processes']} ({res['ratio']:.2f}x alone)" if c in CONTENTION else ""
            report(f"round {r + 1}/{rounds} {c:>16s}: {res['sps']:8.0f} steps/s{side}, peak RSS {res['rss_mb']:.0f} MB")
    med = {c: statistics.median(x["sps"] for x in v) for c, v in results.items()}
    rss = {c: max(x["rss_mb"] for x in v) for c, v in results.items()}
    vec = f", {n_envs} envs per process" if n_envs else ""
    report(f"\n{env}, {steps} steps per measurement{vec}, {rounds} rounds (medians):")
    report(f"{'contender':>16s} {'steps/s':>9s} {'x env':>7s} {'x sb3':>7s} {'peak RSS MB':>12s}")
    for c in contenders:
        other_task = c in CONTENTION  # a tabular MDP, not env: no ratio to env-random or sb3-ppo
        x_env = med[c] / med["env-random"] if "env-random" in med and not other_task else float("nan")
        x_sb3 = med[c] / med["sb3-ppo"] if "sb3-ppo" in med and not other_task else float("nan")
        report(f"{c:>16s} {med[c]:9.0f} {x_env:7.2f} {x_sb3:7.2f} {rss[c]:12.0f}")
    for c in (c for c in contenders if c.startswith("protocol-") and not c.endswith(f"-x{SIDE_BY_SIDE}")
              and "env-random" in med):
        report(f"{c}: a paper-protocol run costs {med['env-random'] / med[c]:.2f}x the raw env time of its "
               f"{statistics.median(x['steps'] for x in results[c]):.0f} env steps (training and evaluation)")
    for c in (c for c in contenders if c.endswith(f"-x{SIDE_BY_SIDE}") and c.removesuffix(f"-x{SIDE_BY_SIDE}") in med):
        report(f"{c}: {SIDE_BY_SIDE} processes side by side give {med[c] / med[c.removesuffix(f'-x{SIDE_BY_SIDE}')]:.2f}x "
               f"the throughput of one")
    if "sweep-1w" in med and "sweep-2w" in med:
        report(f"sweep scaling, 2 workers / 1 worker: {med['sweep-2w'] / med['sweep-1w']:.2f}x")
    for c in (c for c in contenders if c in CONTENTION):
        last = results[c][-1]
        alone = statistics.median(x["alone_sps"] for x in results[c])
        ratio = statistics.median(x["ratio"] for x in results[c])
        cpu = statistics.median(x["cpu_ratio"] for x in results[c])
        share = statistics.median(x["share"] for x in results[c])
        report(f"{c}: {last['processes']} tops-ppo processes on {last['cores']} cores (tabular MDP): "
               f"{med[c]:.0f} steps/s each, {alone:.0f} alone: {ratio:.2f}x of the rate alone "
               f"(CPU time per process {cpu:.2f}x; a single-threaded loop got {share:.2f}x, "
               f"{min(1, last['cores'] / last['processes']):.2f}x on an idle machine)")
    return {"env": env, "steps": steps, "rounds": rounds, "n_envs": n_envs, "median_sps": med, "peak_rss_mb": rss, "raw": results}
