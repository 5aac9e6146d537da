"""Input checks shared by every public entry point.

Each checker raises :class:`activeclass.InvalidProblem` with the argument's name, the first
offending index and its value, so a user can find the bad entry without a debugger.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from activeclass.errors import InvalidProblem

__all__ = [
    "as_float_array",
    "as_index_array",
    "check_finite",
    "check_int",
    "check_names",
    "check_nonnegative",
    "format_index",
]


def format_index(index: tuple[int, ...] | int) -> str:
    """``(3, 1)`` -> ``'[3, 1]'``; ``3`` -> ``'[3]'``."""
    if isinstance(index, tuple):
        return "[" + ", ".join(str(int(i)) for i in index) + "]"
    return f"[{int(index)}]"


def as_float_array(
    name: str, value: ArrayLike, *, ndim: int | tuple[int, ...] | None = None
) -> NDArray[np.float64]:
    """Convert ``value`` to a float64 array, naming ``name`` if that is impossible."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidProblem(f"{name}: expected an array of numbers, got {value!r:.80}") from exc
    if ndim is not None:
        allowed = (ndim,) if isinstance(ndim, int) else ndim
        if arr.ndim not in allowed:
            want = " or ".join(f"{d}-D" for d in allowed)
            raise InvalidProblem(f"{name}: expected a {want} array, got shape {arr.shape}")
    return arr


def check_finite(name: str, arr: NDArray[np.float64]) -> None:
    """Reject NaN and infinite entries, naming the first one."""
    bad = ~np.isfinite(arr)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        raise InvalidProblem(
            f"{name}{format_index(idx)} = {float(arr[idx])!r}: entries must be finite"
        )


def check_nonnegative(name: str, arr: NDArray[np.float64]) -> None:
    """Reject negative entries, naming the first one (call after :func:`check_finite`)."""
    bad = arr < 0
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        raise InvalidProblem(
            f"{name}{format_index(idx)} = {float(arr[idx])!r}: entries must be >= 0"
        )


def as_index_array(name: str, value: Any, size: int, *, what: str) -> NDArray[np.intp]:
    """Convert ``value`` to integer indices in ``[0, size)``.

    ``what`` names the index set in the message ("view", "outcome").
    """
    arr = np.asarray(value)
    if np.issubdtype(arr.dtype, np.floating):
        # inf and NaN are not indices; np.mod(inf, 1) would also warn
        integral = bool(np.all(np.isfinite(arr))) and bool(np.all(np.mod(arr, 1) == 0))
    else:
        integral = arr.dtype != bool and np.issubdtype(arr.dtype, np.integer)
    if not integral:
        raise InvalidProblem(f"{name}: expected integer {what} indices, got {value!r:.80}")
    out = arr.astype(np.intp)
    bad = (out < 0) | (out >= size)
    if bad.any():
        pos = tuple(int(i) for i in np.argwhere(bad)[0]) if out.ndim else ()
        val = out[pos] if pos else out
        where = f"{name}{format_index(pos)}" if pos else name
        raise InvalidProblem(
            f"{where} = {int(val)}: {what} index out of range (there are {size} {what}s, "
            f"valid indices 0..{size - 1})"
        )
    return out


def check_int(name: str, value: Any, *, minimum: int = 0) -> int:
    """An integer (not a bool) of at least ``minimum``, naming ``name`` otherwise."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise InvalidProblem(f"{name} = {value!r}: expected an integer >= {minimum}")
    return int(value)


def check_names(name: str, value: Sequence[str] | None, size: int, prefix: str) -> tuple[str, ...]:
    """Validate optional names (unique strings, one per item); default ``prefix0, prefix1, ...``."""
    if value is None:
        return tuple(f"{prefix}{i}" for i in range(size))
    if isinstance(value, str):
        raise InvalidProblem(
            f"{name}: expected a sequence of {size} names, got the string {value!r}"
        )
    names = tuple(value)
    if len(names) != size:
        raise InvalidProblem(f"{name}: expected {size} names, got {len(names)}")
    for i, n in enumerate(names):
        if not isinstance(n, str) or not n:
            raise InvalidProblem(f"{name}[{i}] = {n!r}: names must be non-empty strings")
    if len(set(names)) != size:
        dup = next(n for n in names if names.count(n) > 1)
        raise InvalidProblem(f"{name}: duplicate name {dup!r}")
    return names
