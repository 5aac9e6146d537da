"""Shared test configuration: a deterministic hypothesis profile so CI cannot flake.

The default profile ``ci`` derandomizes hypothesis (examples are derived from each test's
source, not from a random seed) and uses no example database, so every run tests the same
examples. Set ``ACTIVECLASS_HYPOTHESIS_PROFILE=explore`` to search with fresh random examples
and more of them.

Random problems and beliefs for property tests live in ``tests/strategies.py``.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from hypothesis import HealthCheck, settings

# ``from strategies import ...`` must work under every pytest import mode (with
# ``--import-mode=importlib`` pytest does not put ``tests/`` on sys.path itself).
_TESTS = str(Path(__file__).resolve().parent)
if _TESTS not in sys.path:
    sys.path.insert(0, _TESTS)

settings.register_profile(
    "ci",
    derandomize=True,
    database=None,
    max_examples=40,
    deadline=None,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile(
    "explore", derandomize=False, max_examples=500, deadline=None, print_blob=True
)
settings.load_profile(os.environ.get("ACTIVECLASS_HYPOTHESIS_PROFILE", "ci"))
