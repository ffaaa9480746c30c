"""Running a sweep's runs: each on local processes (several seeds of one grid point in lockstep in
one process, ``pack``) or as tasks on a Ray cluster, a failure recorded in its run directory and
never stopping the others, a run another process holds skipped; and, before any run starts, the
defaults and software that changed since the sweep's finished runs were made (``drifted_defaults``,
``software_changes``)."""

from __future__ import annotations

import contextlib
import json
import os
import time
import traceback
from dataclasses import asdict
from pathlib import Path
from typing import Callable

from ..runs import rundir, sweepdir
from ..runs.sweepdir import run_path
from .spec import MAX_RUNS, RunSpec, SweepSpec, expand


def run_group(runs: list[dict], sweep_dir: str) -> list[dict]:
    """Run (or resume) runs in their own directories in one process, those of one grid point
    that stand at the same step in lockstep (``tops.runs.lockstep``: each as it would go alone); never
    raises: failures are recorded per run (``error.txt``), and a run that another process holds
    is skipped (status "busy")."""
    from ..persist import RunBusy, run_lock
    from ..threads import one_thread
    from ..runs.train import LiveRun, loop_many

    one_thread()
    t0 = time.perf_counter()
    specs = [RunSpec(**r) for r in runs]
    status = {s.name: "failed" for s in specs}
    with contextlib.ExitStack() as stack:
        live: list[LiveRun] = []
        for spec in specs:
            try:
                run_dir = run_path(sweep_dir, spec.name)
                stack.enter_context(run_lock(run_dir))
            except RunBusy:
                status[spec.name] = "busy"
                continue
            except Exception:  # noqa: BLE001 - e.g. a run directory that cannot be made
                continue
            try:
                rundir.clear_error(run_dir)
                prepared = _prepare(spec, run_dir)
            except Exception:  # noqa: BLE001 - a failing run must not stop its sweep
                rundir.write_error(run_dir, traceback.format_exc())
                continue
            if isinstance(prepared, LiveRun):
                stack.callback(prepared.close)
                live.append(prepared)
            else:
                status[spec.name] = "done"
        try:
            done = loop_many(live)
        except Exception:  # noqa: BLE001 - not one run's failure: every run of the group records it
            text = traceback.format_exc()
            done = {r.run_dir: RuntimeError(text) for r in live}
        for r in live:
            error = done.get(r.run_dir)
            if error is None:
                status[r.run_dir.name] = "done"
            else:
                rundir.write_error(r.run_dir, "".join(traceback.format_exception(error)))
    seconds = (time.perf_counter() - t0) / max(len(specs), 1)
    return [{"name": s.name, "status": status[s.name], "seconds": seconds, "steps": s.steps} for s in specs]


def _prepare(spec: RunSpec, run_dir: Path):
    """A new run made ready, or this sweep's own run made ready to resume (or its directory when
    finished); a directory holding a run of other settings (same name, other fingerprint) is
    refused, never mixed into the sweep."""
    from ..agent import make
    from ..runs.train import RUN_DEFAULTS, check_run_options, prepare_new, prepare_resume

    if rundir.has_config(run_dir):
        have = rundir.read_config(run_dir).get("fingerprint")
        if have != spec.fingerprint:
            raise ValueError(f"{run_dir} holds a run of other settings (fingerprint {have}, this sweep's run "
                             f"is {spec.fingerprint}); move it away or use another sweep directory")
        return prepare_resume(run_dir, None)
    check_run_options(steps=spec.steps, **spec.run_args)
    agent = make(spec.algo, spec.env, seed=spec.seed, **spec.settings)  # lam is one of the settings
    try:
        args = {**RUN_DEFAULTS, **spec.run_args, "steps": spec.steps}
        return prepare_new(agent, spec.env, run_dir, args, ["tops", "sweep"], fingerprint=spec.fingerprint)
    except BaseException:
        agent.close()
        raise


def check_configurable(runs: list[RunSpec]) -> None:
    """Configure each distinct contender, env and setting of the runs as training will (its env
    built once, for its spaces) before any run starts: a setting the algorithm does not take, a
    value out of its choices or an env keyword the env refuses fails the sweep here, not after
    other runs have trained."""
    from ..agent import configure

    seen = set()
    for r in runs:
        key = json.dumps([r.algo, r.env, r.settings], sort_keys=True, default=repr)
        if key in seen:
            continue
        seen.add(key)
        try:
            configure(r.algo, r.env, seed=r.seed, **r.settings)
        except ValueError as exc:
            raise ValueError(f"{r.label} on {r.env}{f' at {r.grid_point}' if r.grid_point else ''}: {exc}; nothing "
                             f"of the sweep has run") from None


def pack(runs: list[RunSpec], size: int) -> list[list[RunSpec]]:
    """The runs in groups of at most ``size`` seeds of one grid point (one contender, env and set
    of settings), each group one process of seeds in lockstep; groups in the order of their first
    run."""
    if not isinstance(size, int) or isinstance(size, bool) or size < 1:
        raise ValueError(f"pack must be a positive integer (seeds per process), got {size!r}")
    points: dict[str, list[RunSpec]] = {}
    for r in runs:
        key = json.dumps([r.algo, r.label, r.env, r.steps, r.settings, r.run_args], sort_keys=True, default=str)
        points.setdefault(key, []).append(r)
    return [group[i : i + size] for group in points.values() for i in range(0, len(group), size)]


STARTED = ("done", "unfinished")  # runs whose config.json fixes their settings (an unfinished one resumes with it)


def drifted_defaults(runs: list[RunSpec], sweep_dir: Path) -> list[str]:
    """Where this code would configure a started run (finished, or unfinished: it resumes with
    its config.json) differently from how it was made: a default changed since (a fingerprint
    hashes only the sweep's explicit settings). One line per contender, env and setting, checked
    on the first started run of each group of seeds."""
    from ..agent import configure
    from ..algorithms import REGISTRY
    from ..config import with_predated
    from ..runs.train import same_value

    lines, seen = {}, set()  # a dict keeps the first of identical lines, in order
    for r in runs:
        group = (r.algo, r.env, json.dumps(r.settings, sort_keys=True, default=repr))
        run_dir = run_path(sweep_dir, r.name)
        if group in seen or rundir.status(run_dir) not in STARTED:
            continue
        seen.add(group)
        try:
            cfg, _, act_spec = configure(r.algo, r.env, seed=r.seed, **r.settings)
            now = REGISTRY[r.algo].record(cfg, act_spec.discrete)  # a setting that would not apply cannot drift
        except Exception:  # noqa: BLE001 - such a run fails on its own, with its own error
            continue
        meta = rundir.read_config(run_dir)
        was = meta["config"]
        # a field the run predates is left out (a new setting's default keeps the old behaviour)
        # unless PREDATED says how such runs behaved; so is one the algorithm does not read
        known = with_predated(was)
        for key in sorted(set(known) & set(now) & REGISTRY[r.algo].accepts):
            if not same_value(known[key], now[key]):
                lines[f"{r.label} on {r.env}: {key} was {known[key]!r} "
                      f"(commit {str(meta.get('git_commit'))[:7]}), now {now[key]!r}"] = None
    return list(lines)


def software_changes(runs: list[RunSpec], sweep_dir: Path) -> list[str]:
    """The packages (and machine) whose versions differ between this process and the finished
    runs of the sweep that recorded them."""
    from ..runs.provenance import software

    now, seen = software(), {}
    for r in runs:
        run_dir = run_path(sweep_dir, r.name)
        if rundir.status(run_dir) == "done":
            for name, was in rundir.read_config(run_dir).get("software", {}).items():
                if now.get(name) != was:
                    seen.setdefault(f"{name} {was} there, {now.get(name, 'not installed')} here", None)
    return list(seen)


def run_sweep(
    spec: dict | SweepSpec,
    sweep_dir: str | os.PathLike,
    workers: int = 1,
    backend: str = "local",
    address: str | None = None,
    report: Callable[[str], None] = print,
    allow_drift: bool = False,
    max_runs: int = MAX_RUNS,
    seeds_per_process: int = 1,
    start_within: float | None = None,
) -> list[dict]:
    """Run every unfinished run of ``spec`` under ``sweep_dir`` with the chosen backend.

    ``start_within`` (seconds, local backend): start no work item later than this after the
    call; the ones running then finish, the rest stay for the next call (a wall-clock limit: a
    batch job or a machine lent for hours leaves no run half-trained).

    ``seeds_per_process`` packs up to that many seeds of a grid point into one worker process,
    trained in lockstep (``tops.runs.lockstep``; each run's files are those it writes alone): fewer,
    longer work items, and the per-step work of a process shared by its seeds.

    Before running any, the finished runs are compared with how this code configures their
    settings: where a default has changed since they ran, the missing runs would silently train
    under other settings than the finished ones, so the sweep refuses (``allow_drift=True`` runs
    them anyway, and says which settings differ).
    """
    if backend not in ("local", "ray"):
        raise ValueError(f"backend must be 'local' or 'ray', got {backend!r}")
    if not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    if start_within is not None:
        if isinstance(start_within, bool) or not isinstance(start_within, (int, float)) or not start_within > 0:
            raise ValueError(f"start_within must be a positive number of seconds, got {start_within!r}")
        if backend == "ray":
            raise ValueError("start_within applies to the local backend (Ray schedules every run at once)")
    deadline = None if start_within is None else time.monotonic() + start_within
    pack([], seeds_per_process)  # a bad size is refused before anything is written
    spec = SweepSpec.parse(spec)
    runs = expand(spec, max_runs)
    check_configurable(runs)
    sweep_dir = Path(sweep_dir)
    record = {"spec": spec.to_dict(), "runs": [asdict(r) for r in runs]}
    with _sweep_lock(sweep_dir, record):
        sweepdir.write_sweep(sweep_dir, record)
        return _run_all(spec, runs, sweep_dir, workers, backend, address, report, allow_drift, seeds_per_process,
                        deadline)


@contextlib.contextmanager
def _sweep_lock(sweep_dir: Path, record: dict):
    """Hold ``SWEEP_DIR/.sweep.lock`` while the sweep runs. A second process of the same sweep
    joins in (each run has its own lock); one of another definition is refused, since it would
    replace the sweep.json the first one reads. The first process, alone in the sweep, removes the
    temp files that killed writes of the sweep's own files left (each run cleans its own)."""
    from ..persist import try_lock

    lock = sweepdir.sweep_lock_file(sweep_dir)
    fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        if try_lock(fd):
            for f in sweep_dir.glob(".*.tmp"):  # a selected/ sweep has its own lock and cleans its own
                f.unlink(missing_ok=True)
        else:
            try:
                running = sweepdir.read_sweep(sweep_dir)
            except rundir.RunFileError:
                running = None
            if running is None or json.loads(json.dumps(running.get("spec"))) != json.loads(json.dumps(record["spec"])):
                raise ValueError(f"another tops sweep of another definition is running in {sweep_dir} (it holds "
                                 f"{lock}); wait for it to end, or give this sweep another --out") from None
        yield
    finally:
        os.close(fd)


def _run_all(spec: SweepSpec, runs: list[RunSpec], sweep_dir: Path, workers: int, backend: str,
             address: str | None, report: Callable[[str], None], allow_drift: bool,
             seeds_per_process: int = 1, deadline: float | None = None) -> list[dict]:
    """``run_sweep`` once the sweep's record is written."""
    # seed by seed: an interrupted sweep holds the first seeds of every contender, not all of a few
    statuses = [rundir.status(run_path(sweep_dir, r.name)) for r in runs]
    todo = sorted((r for r, st in zip(runs, statuses) if st != "done"),
                  key=lambda r: r.seed)  # a stable sort keeps each seed's runs in order
    # runs trained afresh would take today's defaults beside started runs made under others
    if "new" in statuses and any(st in STARTED for st in statuses):
        drift = drifted_defaults(runs, sweep_dir)
        if drift:
            listing = "\n  ".join(drift)
            if not allow_drift:
                raise ValueError(
                    f"the started runs under {sweep_dir / 'runs'} were made with other defaults than this "
                    f"code resolves, so the {statuses.count('new')} runs to train afresh would not match them:\n"
                    f"  {listing}\nrun the sweep from the commit named (each run's config.json records it), or "
                    f"name these settings in the sweep (new fingerprints: every run is trained afresh), or pass "
                    f"--allow-drift to mix them knowingly")
            report(f"warning: started runs were made with other defaults (--allow-drift):\n  {listing}")
    if todo and len(todo) < len(runs):
        changed = software_changes(runs, sweep_dir)
        if changed:  # not refused: the settings match, only the floating-point results may differ
            report(f"note: finished runs of this sweep ran under other software ({'; '.join(changed)}); "
                   f"the missing runs cannot reproduce them bit for bit")
    report(f"{len(runs)} runs: {len(runs) - len(todo)} already done, {len(todo)} to run ({backend}, {workers} workers)")
    others = sorted(sweepdir.run_names(sweep_dir) - {r.name for r in runs})
    if others:  # runs of earlier settings keep their directories; the sweep neither uses nor mixes them
        report(f"note: {len(others)} run director{'y' if len(others) == 1 else 'ies'} under {sweep_dir / rundir.RUNS} "
               f"belong to other settings and are not part of this sweep")
    results: list[dict] = []
    t0, steps_done = time.perf_counter(), 0

    def progress(res: dict) -> None:
        nonlocal steps_done
        results.append(res)
        steps_done += res["steps"] if res["status"] == "done" else 0
        failed = sum(r["status"] == "failed" for r in results)
        busy = sum(r["status"] == "busy" for r in results)
        running = min(workers, len(todo) - len(results))
        status = "skipped: another process is running it" if res["status"] == "busy" else res["status"]
        report(f"[{len(results)}/{len(todo)}] {res['name']}: {status} ({res['seconds']:.0f} s) | "
               f"done {len(results) - failed - busy}, running {running}, failed {failed}, skipped {busy}, "
               f"{steps_done / max(time.perf_counter() - t0, 1e-9):.0f} steps/s")

    payloads = [[asdict(r) for r in group] for group in pack(todo, seeds_per_process)]
    may_start = (lambda: True) if deadline is None else (lambda: time.monotonic() < deadline)
    if backend == "ray":
        _run_ray(payloads, str(sweep_dir), address, progress)
        left = []
    elif workers == 1:
        left = list(payloads)
        while left and may_start():
            for res in run_group(left.pop(0), str(sweep_dir)):
                progress(res)
    else:
        left = _run_processes(payloads, str(sweep_dir), workers, progress, may_start)
    if left:
        n = sum(len(p) for p in left)
        report(f"{n} run(s) not started: the time to start runs (start_within) is over; run the sweep again "
               f"to train them")
    return results


def _run_processes(payloads: list[dict], sweep_dir: str, workers: int, progress,
                   may_start: Callable[[], bool] = lambda: True) -> list:
    """Each group of runs (``pack``) in a worker process of its own, ``workers`` at a time, while
    ``may_start()``; returns the groups not started. A worker that dies (an out-of-memory kill, a
    crash in native code) fails its runs alone, with an error.txt; the others go on. Workers die
    with the sweep's process (``PR_SET_PDEATHSIG`` on Linux)."""
    import multiprocessing
    from multiprocessing.connection import wait as wait_any

    ctx = multiprocessing.get_context()
    queue, running = list(payloads), {}
    while (queue and may_start()) or running:
        while queue and len(running) < workers and may_start():
            payload = queue.pop(0)
            recv, send = ctx.Pipe(duplex=False)
            proc = ctx.Process(target=_worker, args=(payload, sweep_dir, send, os.getpid()), daemon=True)
            proc.start()
            send.close()
            running[proc.sentinel] = (proc, payload, recv)
        for sentinel in wait_any(list(running)):
            proc, payload, recv = running.pop(sentinel)
            proc.join()
            try:
                result = recv.recv() if recv.poll() else None
            except EOFError:  # the worker died before it sent a result
                result = None
            recv.close()
            for res in result if result is not None else [_worker_died(p, sweep_dir, proc.exitcode) for p in payload]:
                progress(res)
    return queue


def _worker(payload: list[dict], sweep_dir: str, conn, parent: int) -> None:
    _die_with_parent(parent)
    conn.send(run_group(payload, sweep_dir))
    conn.close()


def _die_with_parent(parent: int) -> None:
    """Have the kernel kill this process when its parent dies (Linux), so a killed sweep leaves
    no workers behind training on; elsewhere a no-op."""
    import ctypes
    import signal
    import sys

    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        return
    if os.getppid() != parent:  # the parent died before the request took effect
        os._exit(1)


def _worker_died(payload: dict, sweep_dir: str, exitcode: int | None) -> dict:
    how = (f"was killed by signal {-exitcode}" + (" (SIGKILL, as an out-of-memory kill does)" if exitcode == -9 else "")
           if exitcode is not None and exitcode < 0 else f"exited with code {exitcode} without a result")
    text = (f"the worker process training this run {how}. The other runs of the sweep went on; rerunning the "
            f"sweep resumes this run from its last checkpoint.\n")
    try:
        rundir.write_error(run_path(sweep_dir, payload["name"]), text)
    except OSError:
        pass
    return {"name": payload["name"], "status": "failed", "seconds": 0.0, "steps": payload["steps"]}


def _run_ray(payloads: list[dict], sweep_dir: str, address: str | None, progress) -> None:
    try:
        import ray
    except ImportError as exc:  # pragma: no cover - depends on the extra
        raise ValueError("the ray backend needs Ray: pip install 'tops[ray]'") from exc
    started = not ray.is_initialized()
    if started:
        ray.init(address=address, ignore_reinit_error=True, log_to_driver=False)
    try:
        # one task per group; a task whose worker dies is retried, and run_group resumes from checkpoints
        remote = ray.remote(num_cpus=1, max_retries=3)(run_group)
        pending = {remote.remote(p, sweep_dir): p for p in payloads}
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                for res in _ray_result(ray, ref, pending.pop(ref), sweep_dir):
                    progress(res)
    finally:
        if started:
            ray.shutdown()


def _ray_result(ray, ref, payload: list[dict], sweep_dir: str) -> list[dict]:
    """A task's results; a task that failed past its retries fails its runs alone, as a run that
    raises does on the local backend."""
    try:
        return ray.get(ref)
    except Exception:  # noqa: BLE001 - e.g. ray.exceptions.WorkerCrashedError
        text = "the Ray task of this run failed past its retries:\n" + traceback.format_exc()
        for p in payload:
            rundir.write_error(run_path(sweep_dir, p["name"]), text)
        return [{"name": p["name"], "status": "failed", "seconds": 0.0, "steps": p["steps"]} for p in payload]
