"""How many threads tops lets torch and the BLAS/OpenMP pools use.

tops' matrix products are small: threading them gains little even alone, and processes side by
side (a sweep, a benchmark, several scripts) each start a pool thread per core and oversubscribe
the machine; spinning pool threads then make every process many times slower. So ``Agent.learn``
and ``Agent.evaluate`` run inside ``limit_threads``: one thread, restored on the way out.

The user's own choice wins:

* ``TOPS_NUM_THREADS=N`` uses ``N`` threads instead of one; ``TOPS_NUM_THREADS=0`` leaves the
  pools as they are (then ``torch.set_num_threads`` called beforehand holds, which tops cannot
  tell apart from torch's default otherwise);
* with ``OMP_NUM_THREADS``, ``OPENBLAS_NUM_THREADS`` or ``MKL_NUM_THREADS`` set (and no
  ``TOPS_NUM_THREADS``) the pools are left as the libraries sized them from those variables.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator

ENV_VAR = "TOPS_NUM_THREADS"
USER_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def thread_limit() -> int | None:
    """The thread count ``limit_threads`` sets, or ``None`` to leave the pools alone."""
    raw = os.environ.get(ENV_VAR, "").strip()
    if raw:
        try:
            n = int(raw)
        except ValueError:
            n = -1
        if n < 0:
            raise ValueError(f"{ENV_VAR} must be an integer >= 0 (0: leave the thread pools alone), got {raw!r}")
        return n or None
    if any(os.environ.get(v, "").strip() for v in USER_VARS):
        return None
    return 1


@contextlib.contextmanager
def limit_threads() -> Iterator[None]:
    """Limit torch's intra-op threads and every BLAS/OpenMP pool to ``thread_limit()`` threads
    for the ``with`` block, and restore them after it.

    Cheap enough to enter once per ``learn`` or ``evaluate`` call (a fraction of a millisecond:
    threadpoolctl scans the loaded libraries).
    """
    n = thread_limit()
    if n is None:
        yield
        return
    import torch
    from threadpoolctl import threadpool_limits

    before = torch.get_num_threads()
    with threadpool_limits(n):
        torch.set_num_threads(n)
        try:
            yield
        finally:
            torch.set_num_threads(before)


def one_thread() -> None:
    """Limit torch and every BLAS/OpenMP pool of this process to one thread, for good (sweep and
    benchmark workers, which share the machine with their siblings)."""
    import torch
    from threadpoolctl import threadpool_limits

    torch.set_num_threads(1)
    threadpool_limits(1)
