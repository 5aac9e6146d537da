"""Problem generators for the sweep tests, importable by worker processes as
``sweep_testlib:NAME`` (the tests put this folder on ``PYTHONPATH``)."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import numpy as np

from activeclass.sweep.sources import random_problem

HERE = str(Path(__file__).resolve().parent)


def slow(delay: float = 0.1, n_hypotheses: int = 4, *, rng: np.random.Generator):
    """A random problem that takes ``delay`` seconds to make (to land a kill mid-run)."""
    time.sleep(delay)
    return random_problem(n_hypotheses, 5, 2, 0.1, rng=rng)


def crash_once(marker: str, *, rng: np.random.Generator):
    """SIGKILL the process running it the first time (writing its pid to ``marker``)."""
    path = Path(marker)
    if not path.exists():
        path.write_text(str(os.getpid()))
        os.kill(os.getpid(), signal.SIGKILL)
    return random_problem(4, 5, 2, 0.1, rng=rng)


def fails(message: str = "boom", *, rng: np.random.Generator):
    """Always raises."""
    raise ValueError(message)


def barrier(ready_dir: str, go: str, delay: float = 0.03, *, rng: np.random.Generator):
    """Report this process as ready, wait until ``go`` exists, then act like :func:`slow`.

    Lets a test start two sweeps and release them at the same moment.
    """
    Path(ready_dir, str(os.getpid())).touch()
    deadline = time.monotonic() + 60
    while not Path(go).exists() and time.monotonic() < deadline:
        time.sleep(0.01)
    return slow(delay, rng=rng)


def counted(log_dir: str, ready_dir: str, go: str, *, rng: np.random.Generator):
    """Like :func:`barrier`, and leave one file in ``log_dir`` per execution."""
    Path(log_dir, f"{os.getpid()}-{time.monotonic_ns()}").touch()
    return barrier(ready_dir, go, 0.02, rng=rng)
