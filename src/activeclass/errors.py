"""The exception tree: every error the package raises on purpose derives from :class:`Error`.

Catch ``activeclass.Error`` to handle anything this package rejects; the subclasses also derive
from the built-in exception a Python user would expect (``ValueError`` for bad values), so code
that already catches ``ValueError`` keeps working.
"""

from __future__ import annotations

__all__ = [
    "Error",
    "ImpossibleObservation",
    "InfeasibleTarget",
    "InvalidProblem",
    "LimitExceeded",
]


class Error(Exception):
    """Root of every exception raised on purpose by :mod:`activeclass`."""


class InvalidProblem(Error, ValueError):
    """An argument, array entry or file entry is not what the model allows.

    The message names the argument, the offending index and the value.
    """


class ImpossibleObservation(Error, ValueError):
    """An outcome has probability zero under every hypothesis the belief still allows."""


class InfeasibleTarget(Error, ValueError):
    """No policy can meet the requested loss threshold or budget on this problem."""


class LimitExceeded(Error, ValueError):
    """An exact computation was refused because the instance is beyond its documented limit."""
