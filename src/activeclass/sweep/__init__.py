"""Experiment sweeps at scale: sweep files, a durable SQLite results store, local and Dask runs.

>>> from activeclass.sweep import parse_sweep
>>> sweep = parse_sweep({
...     "problems": [{"generator": "random", "grid": {"noise": [0.1, 0.2]}}],
...     "policies": ["ig-adaptive", "random"],
...     "stop": {"max_views": 2},
...     "seeds": {"count": 3},
... })
>>> len(sweep)   # 2 problems x 2 policies x 1 stop rule x 3 seeds
12

Run it with :func:`run_sweep` (``activeclass sweep SWEEP.yaml --store results.sqlite``);
read it back with :class:`Store`. Nothing here imports Dask or matplotlib until it is used.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from activeclass._lazy import lazy_names

if TYPE_CHECKING:  # what the names are, for type checkers; loaded on first use below
    from activeclass.sweep.errors import StoreError, SweepError, SweepFileError
    from activeclass.sweep.run import RunReport, run_sweep
    from activeclass.sweep.sources import random_problem, register_generator
    from activeclass.sweep.spec import Sweep, Trial, load_sweep, parse_sweep
    from activeclass.sweep.store import Store, StoreStatus
    from activeclass.sweep.trial import run_trial

__all__ = [
    "RunReport",
    "Store",
    "StoreError",
    "StoreStatus",
    "Sweep",
    "SweepError",
    "SweepFileError",
    "Trial",
    "load_sweep",
    "parse_sweep",
    "random_problem",
    "register_generator",
    "run_sweep",
    "run_trial",
]

# Public name -> the module that defines it (nothing heavy loads before a name is used).
_LAZY: dict[str, str] = {
    "StoreError": "activeclass.sweep.errors",
    "SweepError": "activeclass.sweep.errors",
    "SweepFileError": "activeclass.sweep.errors",
    "RunReport": "activeclass.sweep.run",
    "run_sweep": "activeclass.sweep.run",
    "random_problem": "activeclass.sweep.sources",
    "register_generator": "activeclass.sweep.sources",
    "Sweep": "activeclass.sweep.spec",
    "Trial": "activeclass.sweep.spec",
    "load_sweep": "activeclass.sweep.spec",
    "parse_sweep": "activeclass.sweep.spec",
    "Store": "activeclass.sweep.store",
    "StoreStatus": "activeclass.sweep.store",
    "run_trial": "activeclass.sweep.trial",
}

__getattr__, __dir__ = lazy_names(__name__, _LAZY)
