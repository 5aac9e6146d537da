"""The performance suite behind ``activeclass bench`` (planning cheap enough to run onboard).

Every row is a ratio of two timings taken in the same process run, each the median of repeated
calls, with BLAS fixed to one thread (threadpoolctl) on both sides unless the row says
otherwise: absolute times drift on shared machines, ratios measured side by side do not.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from activeclass._lazy import lazy_names

if TYPE_CHECKING:  # what the names are, for type checkers; loaded on first use below
    from activeclass.bench.timing import blas_info, median_time, paired_times

__all__ = ["blas_info", "median_time", "paired_times"]

# Public name -> the module that defines it (nothing heavy loads before a name is used).
_LAZY: dict[str, str] = {
    "blas_info": "activeclass.bench.timing",
    "median_time": "activeclass.bench.timing",
    "paired_times": "activeclass.bench.timing",
}

__getattr__, __dir__ = lazy_names(__name__, _LAZY)
