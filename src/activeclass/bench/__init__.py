"""The performance suite behind ``activeclass bench`` (planning cheap enough to run onboard).

Every row is a ratio of two timings taken in the same process run, each the median of repeated
calls, with BLAS fixed to one thread (threadpoolctl) on both sides unless the row says
otherwise: absolute times drift on shared machines, ratios measured side by side do not.
"""

from __future__ import annotations

from activeclass.bench.timing import blas_info, median_time, paired_times

__all__ = ["blas_info", "median_time", "paired_times"]
