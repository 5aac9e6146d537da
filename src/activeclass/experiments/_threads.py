"""Threads for the independent, deterministic pieces of one stage (frames, renders).

numpy's array loops and OpenCV's detectors release the GIL, so a small thread pool puts the
machine's cores to work on rendering and feature extraction without another process. The
results are those of the serial loop: each piece reads only its own inputs (its own random
stream, if any) and writes only its own outputs, and ``map`` keeps the order.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Iterable
from concurrent.futures import ThreadPoolExecutor
from typing import TypeVar

from activeclass.errors import InvalidArgument

__all__ = ["available_cores", "parallel_map", "thread_map"]

T = TypeVar("T")
R = TypeVar("R")


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity where the OS reports one)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def thread_map(fn: Callable[[T], R], items: Iterable[T], *, workers: int | None = None) -> list[R]:
    """``[fn(x) for x in items]``, on up to ``workers`` threads (default :func:`available_cores`).

    Raises
    ------
    InvalidArgument
        ``workers`` is not a positive integer.
    """
    todo = list(items)
    if workers is not None and (
        isinstance(workers, bool) or not isinstance(workers, int) or workers < 1
    ):
        raise InvalidArgument(f"workers = {workers!r}: expected a positive integer or None")
    n = min(available_cores() if workers is None else workers, len(todo))
    if n <= 1:
        return [fn(x) for x in todo]
    with ThreadPoolExecutor(max_workers=n, thread_name_prefix="activeclass") as pool:
        return list(pool.map(fn, todo))


_worker = threading.local()


def parallel_map(
    fn: Callable[[T], R], items: Iterable[T], *, workers: int | None = None
) -> list[R]:
    """:func:`thread_map` for pieces that are numpy and BLAS work (a policy's replay, a
    candidate's held-out replay): while the pool runs, BLAS keeps to one thread per worker
    (threadpoolctl), so the workers share the cores instead of each asking for all of them;
    called from inside a worker it runs serially (no pool within a pool, and the BLAS limit
    is set and restored by the outermost call alone)."""
    from threadpoolctl import threadpool_limits

    todo = list(items)
    n = min(available_cores() if workers is None else workers, len(todo))
    if n <= 1 or getattr(_worker, "active", False):
        return [fn(x) for x in todo]

    def run(x: T) -> R:
        _worker.active = True
        try:
            return fn(x)
        finally:
            _worker.active = False

    with threadpool_limits(limits=1, user_api="blas"):
        return thread_map(run, todo, workers=n)
