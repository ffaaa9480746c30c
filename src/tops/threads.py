"""One thread per worker process.

A sweep or benchmark worker shares the machine's cores with its siblings; torch's intra-op pool
and the BLAS pool under NumPy would each start a thread per core and oversubscribe them (and
tiny matrix products are slower threaded anyway).
"""

from __future__ import annotations


def one_thread() -> None:
    """Limit torch and every BLAS/OpenMP pool of this process to one thread."""
    import torch
    from threadpoolctl import threadpool_limits

    torch.set_num_threads(1)
    threadpool_limits(1)
