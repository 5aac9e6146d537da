"""The thread pool of the experiments: the serial loop's results, in order."""

from __future__ import annotations

import threading

import pytest

from activeclass.errors import InvalidArgument
from activeclass.experiments._threads import available_cores, thread_map


def test_thread_map_keeps_the_order_and_uses_threads() -> None:
    names: set[str] = set()
    barrier = threading.Barrier(2, timeout=10)

    def work(x: int) -> int:
        names.add(threading.current_thread().name)
        if x < 2:
            barrier.wait()  # both first items run at the same time, or this times out
        return x * x

    assert thread_map(work, range(8), workers=2) == [x * x for x in range(8)]
    assert len(names) == 2 and all(n.startswith("activeclass") for n in names)


def test_thread_map_serial_and_bad_workers() -> None:
    main = threading.current_thread().name
    assert thread_map(lambda x: (x, threading.current_thread().name), [3, 1], workers=1) == [
        (3, main),
        (1, main),
    ]
    assert thread_map(str, [], workers=4) == []
    assert available_cores() >= 1
    for bad in (0, -1, 1.5, True, "2"):
        with pytest.raises(InvalidArgument, match="workers = "):
            thread_map(str, [1], workers=bad)  # type: ignore[arg-type]


def test_thread_map_propagates_an_error() -> None:
    def boom(x: int) -> int:
        if x == 3:
            raise ValueError("three")
        return x

    with pytest.raises(ValueError, match="three"):
        thread_map(boom, range(6), workers=2)


def _blas_threads() -> list[int]:
    import numpy  # noqa: F401  (loads numpy's BLAS)
    from threadpoolctl import threadpool_info

    return [d["num_threads"] for d in threadpool_info() if d["user_api"] == "blas"]


def test_parallel_map_keeps_blas_to_one_thread_per_worker_and_does_not_nest() -> None:
    from activeclass.experiments._threads import parallel_map

    before = _blas_threads()
    assert before  # numpy's BLAS is visible to threadpoolctl
    barrier = threading.Barrier(2, timeout=10)
    seen: list[tuple[str, list[int], list[str]]] = []

    def work(x: int) -> int:
        if x < 2:
            barrier.wait()  # the first two run side by side
        # a nested call runs in this worker's thread, serially
        inner = parallel_map(lambda _: threading.current_thread().name, range(3), workers=2)
        seen.append((threading.current_thread().name, _blas_threads(), inner))
        return -x

    assert parallel_map(work, range(4), workers=2) == [0, -1, -2, -3]
    for name, blas, inner in seen:
        assert name.startswith("activeclass") and inner == [name] * 3
        assert all(t == 1 for t in blas)
    assert _blas_threads() == before  # restored after the pool
    main = threading.current_thread().name
    assert parallel_map(lambda _: threading.current_thread().name, [1], workers=2) == [main]
