"""The exception tree: every error the package raises on purpose derives from :class:`Error`.

Catch ``activeclass.Error`` to handle anything this package rejects; the subclasses also derive
from the built-in exception a Python user would expect (``ValueError`` for bad values), so code
that already catches ``ValueError`` keeps working.
"""

from __future__ import annotations

__all__ = [
    "ConformanceError",
    "Error",
    "ImpossibleObservation",
    "InfeasibleTarget",
    "InvalidArgument",
    "InvalidProblem",
    "LimitExceeded",
]


class Error(Exception):
    """Root of every exception raised on purpose by :mod:`activeclass`."""


class InvalidArgument(Error, ValueError):
    """An argument or option is not what the function or command accepts.

    The message names the argument, the offending index and the value. Raised for bad input
    that is not a problem description: a policy or experiment name, a plot option, a command's
    setting.
    """


class InvalidProblem(InvalidArgument):
    """An argument, array entry or file entry is not what the model allows.

    The message names the argument, the offending index and the value.
    """


class ImpossibleObservation(Error, ValueError):
    """An outcome has probability zero under every hypothesis the belief still allows."""


class InfeasibleTarget(Error, ValueError):
    """No policy can meet the requested loss threshold or budget on this problem."""


class LimitExceeded(Error, ValueError):
    """An exact computation was refused because the instance is beyond its documented limit."""


class ConformanceError(Error, AssertionError):
    """A policy or observation model breaks its contract (:mod:`activeclass.utils` checkers).

    The message names the check, the subject and the counterexample (episode, step, view,
    belief row, the values that disagree). ``check`` holds the check's name and ``details``
    the counterexample as a dictionary. It derives from :class:`AssertionError` so test
    runners report it as a failed test rather than an error.
    """

    def __init__(self, check: str, message: str, details: dict[str, object] | None = None):
        super().__init__(f"{check}: {message}")
        self.check = check
        self.details = dict(details or {})
