"""Timing helpers: medians of repeated calls, alternating pairs, the BLAS in use."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
from threadpoolctl import threadpool_info

__all__ = ["blas_info", "median_time", "paired_times"]


def median_time(func: Callable[[], Any], *, repeats: int, min_time: float = 0.0) -> float:
    """Median wall time of ``func()`` in seconds over ``repeats`` calls (after one warm-up call).

    With ``min_time`` > 0 the calls continue past ``repeats`` until that many seconds were spent.
    """
    func()
    times: list[float] = []
    spent = 0.0
    while len(times) < repeats or spent < min_time:
        t0 = time.perf_counter()
        func()
        dt = time.perf_counter() - t0
        times.append(dt)
        spent += dt
    return float(np.median(times))


def paired_times(
    first: Callable[[], Any],
    second: Callable[[], Any],
    *,
    repeats: int,
    rounds: int = 5,
    min_time: float = 0.0,
) -> tuple[float, float]:
    """Medians of ``first`` and ``second`` timed in alternating rounds.

    Alternating makes a load spike from another process hit both sides alike, so their ratio
    is stable even when the absolute times are not.
    """
    a: list[float] = []
    b: list[float] = []
    per_round = max(1, repeats // rounds)
    for _ in range(rounds):
        a.append(median_time(first, repeats=per_round, min_time=min_time / rounds / 2))
        b.append(median_time(second, repeats=per_round, min_time=min_time / rounds / 2))
    return float(np.median(a)), float(np.median(b))


def blas_info() -> str:
    """One line per BLAS library numpy loaded, as threadpoolctl reports it."""
    rows = [i for i in threadpool_info() if i.get("user_api") == "blas"]
    return "; ".join(
        f"{i.get('internal_api')} {i.get('version')} ({i.get('architecture')}, "
        f"{i.get('threading_layer')}, {i.get('num_threads')} threads by default)"
        for i in rows
    )
