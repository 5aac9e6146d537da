"""Errors of the sweep subpackage, rooted at :class:`activeclass.Error` (CLI exit code 2)."""

from __future__ import annotations

from activeclass.errors import Error

__all__ = ["StoreError", "SweepError", "SweepFileError"]


class SweepError(Error):
    """A sweep could not be run (e.g. the Dask scheduler is unreachable, a worker pool died)."""


class SweepFileError(SweepError, ValueError):
    """A sweep file is malformed; the message names the file and the offending key."""


class StoreError(SweepError):
    """A results store cannot be used (corrupt, foreign, or from a newer version).

    Raised before anything is written to the file.
    """
