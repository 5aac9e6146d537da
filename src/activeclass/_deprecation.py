"""Old spellings kept for one release: renamed keywords, attributes and command-line flags.

Every rename of the public vocabulary (``docs/guide/glossary.rst``) goes through these two
functions, so the warning reads the same everywhere, names the new spelling and the release
that removes the old one, and points at the caller's line (``stacklevel``). The warning is a
:class:`FutureWarning`, which Python shows by default (a ``DeprecationWarning`` is hidden
outside ``__main__`` and test runners, and users would meet the removal unwarned).
"""

from __future__ import annotations

import argparse
import sys
import warnings
from typing import Any

from activeclass.errors import InvalidArgument

__all__ = ["REMOVED_IN", "UNSET", "add_old_flag", "deprecated", "renamed", "renamed_seed"]

#: The release that removes the old spellings.
REMOVED_IN = "0.3"


class _Unset:
    """The default of an old keyword: distinguishes "not given" from ``None``."""

    _instance: _Unset | None = None

    def __new__(cls) -> _Unset:
        if cls._instance is None:
            cls._instance = super().__new__(cls)
        return cls._instance

    def __repr__(self) -> str:
        return "<unset>"

    def __bool__(self) -> bool:
        return False


#: Default of a deprecated keyword (never passed by a user on purpose).
UNSET: Any = _Unset()


def deprecated(old: str, new: str, *, stacklevel: int = 3) -> None:
    """Warn that ``old`` is spelled ``new`` now (a :class:`FutureWarning` naming both)."""
    warnings.warn(
        f"{old} is deprecated and will be removed in activeclass {REMOVED_IN}; use {new}",
        FutureWarning,
        stacklevel=stacklevel,
    )


def renamed(where: str, old: str, new: str, old_value: Any, new_value: Any, default: Any) -> Any:
    """The value of keyword ``new`` of ``where``, given under its old name ``old`` or the new.

    ``old_value`` is :data:`UNSET` unless the caller passed the old keyword; ``default`` is
    the new keyword's default (the new keyword counts as given when it differs from it).

    Raises
    ------
    InvalidArgument
        Both spellings were given.
    """
    if old_value is UNSET:
        return new_value
    if new_value is not default and not _same(new_value, default):
        raise InvalidArgument(
            f"{where}: give {new}= only ({old}= is its deprecated old name), not both"
        )
    deprecated(f"{where}({old}=...)", f"{new}=", stacklevel=4)
    return old_value


def _same(a: Any, b: Any) -> bool:
    try:
        return bool(type(a) is type(b) and a == b)
    except Exception:  # arrays and other values without a plain truth value
        return False


def renamed_seed(where: str, rng: Any, seed: Any) -> int:
    """The integer root seed of ``where`` from ``rng`` (a seed or a ``Generator``, drawn from
    once: :func:`~activeclass.utils.validation.root_seed`) or its old spelling ``seed``."""
    import numpy as np  # here: the CLI imports this module for its flags, before numpy

    from activeclass._validation import root_seed

    if seed is not UNSET and isinstance(rng, np.random.Generator):
        raise InvalidArgument(
            f"{where}: give rng= only (seed= is its deprecated old name), not both"
        )
    return root_seed("rng", renamed(where, "seed", "rng", seed, rng, 0))


class _OldFlag(argparse.Action):
    """An old command-line spelling: stores into the new flag's destination, says so on stderr."""

    def __init__(self, option_strings: Any, dest: str, new: str = "", **kwargs: Any) -> None:
        self.new = new
        super().__init__(option_strings, dest, **kwargs)

    def __call__(
        self, parser: Any, namespace: Any, values: Any, option_string: str | None = None
    ) -> None:
        sys.stderr.write(
            f"activeclass: warning: {option_string} is deprecated and will be removed in "
            f"activeclass {REMOVED_IN}; use {self.new}\n"
        )
        setattr(namespace, self.dest, values)


def add_old_flag(parser: Any, old: str, new: str, *, dest: str, type: Any = None) -> None:
    """Accept ``old`` as a hidden, deprecated spelling of the flag ``new`` (same ``dest``)."""
    parser.add_argument(old, dest=dest, type=type, action=_OldFlag, new=new, help=argparse.SUPPRESS)
