"""Threads for the independent, deterministic pieces of one stage (frames, renders).

numpy's array loops and OpenCV's detectors release the GIL, so a small thread pool puts the
machine's cores to work on rendering and feature extraction without another process. The
results are those of the serial loop: each piece reads only its own inputs (its own random
stream, if any) and writes only its own outputs, and ``map`` keeps the order.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from concurrent.futures import ThreadPoolExecutor
from typing import TypeVar

from activeclass.errors import InvalidArgument

__all__ = ["available_cores", "thread_map"]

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
