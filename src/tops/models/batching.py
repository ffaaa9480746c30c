"""Kernel calls of several runs gathered into one stacked call (``tops.runs.lockstep``).

A lockstep loop runs each run's update in a thread of its own, so every algorithm keeps its
plain one-run code. Where that code reaches a training kernel (a critic's minibatch fit, PPO's
surrogate epochs), it hands the request to the loop's ``Batcher`` and waits. Once every run's
thread is waiting or done, the batcher runs the waiting requests of one kind and shape as one
call over the stacked runs, and wakes them. The stacked kernels compute each run's slice as
they compute it alone, so what a run gets does not depend on who shared the call.

Outside a lockstep loop (or in a loop of one run) a request runs at once, as a call of one.
"""

from __future__ import annotations

import threading
from typing import Any, Callable

_local = threading.local()


def run(many: Callable[[list], list], key: Any, request: Any) -> Any:
    """``many([request])[0]``, or, inside a lockstep worker, the same as one slice of a stacked
    call of ``many`` over the requests of equal ``key`` that the other runs made meanwhile."""
    batcher = getattr(_local, "batcher", None)
    if batcher is None:
        return many([request])[0]
    return batcher.submit(many, key, request)


class Batcher:
    """Serves the kernel requests of ``n`` worker threads (``work``) from the calling thread."""

    def __init__(self) -> None:
        self.cond = threading.Condition()
        self.pending: list[tuple[Callable, Any, Any, dict]] = []
        self.live = 0

    def submit(self, many: Callable, key: Any, request: Any) -> Any:
        """Queue ``request`` for the serving thread and wait; returns its slice of the stacked call of
        ``many`` (or raises that call's error)."""
        slot: dict = {}
        with self.cond:
            self.pending.append((many, key, request, slot))
            self.cond.notify_all()
            while "done" not in slot:
                self.cond.wait()
        if "error" in slot:
            raise slot["error"]
        return slot["result"]

    def work(self, jobs: list[Callable[[], Any]]) -> list[tuple[Any, BaseException | None]]:
        """Run each job in a thread of its own, serving their kernel requests batched; returns
        each job's result and exception (None when it returned)."""
        out: list[tuple[Any, BaseException | None]] = [(None, None)] * len(jobs)

        def worker(i: int, job: Callable[[], Any]) -> None:
            _local.batcher = self
            try:
                out[i] = (job(), None)
            except BaseException as exc:  # noqa: BLE001 - handed to the caller, never lost
                out[i] = (None, exc)
            finally:
                _local.batcher = None
                with self.cond:
                    self.live -= 1
                    self.cond.notify_all()

        threads = [threading.Thread(target=worker, args=(i, job), daemon=True) for i, job in enumerate(jobs)]
        with self.cond:
            self.live = len(jobs)
        for t in threads:
            t.start()
        with self.cond:
            while True:
                while self.live and len(self.pending) < self.live:
                    self.cond.wait()
                if not self.live:
                    break
                waiting, self.pending = self.pending, []
                groups: dict[tuple, list] = {}
                for many, key, request, slot in waiting:
                    groups.setdefault((many, key), []).append((request, slot))
                for (many, _), members in groups.items():
                    try:
                        results = many([r for r, _ in members])
                        for (_, slot), res in zip(members, results):
                            slot["result"] = res
                    except BaseException as exc:  # noqa: BLE001 - each waiting run gets it
                        for _, slot in members:
                            slot["error"] = exc
                    for _, slot in members:
                        slot["done"] = True
                self.cond.notify_all()
        for t in threads:
            t.join()
        return out
