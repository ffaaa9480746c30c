"""Where each random stream of a run starts, from the run's ``seed``.

A run draws from several streams: torch's global RNG, the generator of its weights and training
actions, its training envs, its evaluation envs and the generator of its evaluation actions. A
vector of ``n`` envs started at ``s`` seeds env ``i`` with ``s + i`` (``tops.envs.vector.VectorEnv``), so
streams started at nearby integers overlap: under the old ``"offset"`` scheme seed ``s + 1``'s
evaluation env ``i`` replayed seed ``s``'s env ``i + 1`` (the same initial state and action-noise
draws), and seed ``s``'s evaluation actions drew seed ``s + 1``'s weight stream. Runs that a
statistical test treats as independent were not.

The ``"independent"`` scheme starts every stream at a 63-bit number that
``numpy.random.SeedSequence`` derives from ``(seed, stream, index)``: two runs, or two streams of
one run, overlap only if two such numbers fall within a vector's width of each other (odds of
about ``2 n / 2**63`` per pair). ``"offset"`` is kept so that runs made before it can be
re-trained exactly.
"""

from __future__ import annotations

import numpy as np

SCHEMES = ("independent", "offset")
STREAMS = ("torch", "policy", "train-envs", "eval-envs", "eval-rounds", "eval-actions", "lam-draws")
"""``torch``: torch's global RNG. ``policy``: the generator of the initial weights and training
actions. ``train-envs``: the training envs, ``index`` the iteration at which they are (re)built.
``eval-envs``: ``Agent.evaluate``'s envs, ``index`` their number. ``eval-rounds``: the envs of a
training run's evaluation, ``index`` the evaluation's number (a resumed run evaluates as an
uninterrupted one). ``eval-actions``: the generator of sampled evaluation actions. ``lam-draws``:
the ``lam`` of each env and batch of a conditioned run (``tops.conditioning``)."""


def _offset(seed: int, stream: str, index: int) -> int:
    # the scheme of tops' earlier releases, exactly
    return {"torch": seed, "policy": seed, "eval-actions": seed + 1, "train-envs": seed + 1000 * index,
            "eval-envs": seed + 10_000 + index, "eval-rounds": seed + 10_000 + 7919 * index,
            "lam-draws": seed + 20_000}[stream]


def stream_seed(seed: int, stream: str, scheme: str = "independent", index: int = 0) -> int:
    """The number that ``stream`` of the run of ``seed`` starts from under ``scheme``."""
    if stream not in STREAMS:
        raise ValueError(f"unknown random stream {stream!r}; streams: {', '.join(STREAMS)}")
    if scheme not in SCHEMES:
        raise ValueError(f"seeding must be one of {', '.join(SCHEMES)}, got {scheme!r}")
    if not isinstance(index, (int, np.integer)) or index < 0:
        raise ValueError(f"a stream's index must be a non-negative integer, got {index!r}")
    if scheme == "offset":
        return _offset(seed, stream, index)
    hi, lo = np.random.SeedSequence([seed, STREAMS.index(stream), int(index)]).generate_state(2, np.uint32)
    return (int(hi) << 31) | (int(lo) >> 1)
