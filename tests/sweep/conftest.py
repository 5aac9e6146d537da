"""Make ``sweep_testlib`` importable by the tests and by the worker processes they spawn
(spawned pool and Dask workers inherit ``sys.path``; subprocesses get ``PYTHONPATH``)."""

from __future__ import annotations

import sys
from pathlib import Path

HERE = str(Path(__file__).resolve().parent)
if HERE not in sys.path:
    sys.path.insert(0, HERE)
