"""Input checks shared by every public entry point.

Each checker raises :class:`activeclass.InvalidProblem` with the argument's name, the first
offending index and its value, so a user can find the bad entry without a debugger. The checks
an extension author needs are public as :mod:`activeclass.utils.validation` (this module is
their implementation); the size limits stay here, where raising them takes effect.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from activeclass.errors import InvalidArgument, InvalidProblem, LimitExceeded

#: Most elements of a batch of beliefs, ``n_batch x n_hypotheses`` (2**31 float64 = 16 GiB).
#: Raise ``activeclass._validation.MAX_BATCH_ELEMENTS`` to allow more.
MAX_BATCH_ELEMENTS = 2**31
#: Most rows of one :func:`activeclass.evaluate` table, ``episodes x (steps + 1)`` over all
#: policies (each row is about 100 bytes). Raise ``activeclass._validation.MAX_EVALUATION_ROWS``
#: to allow more.
MAX_EVALUATION_ROWS = 2**26

__all__ = [
    "MAX_BATCH_ELEMENTS",
    "MAX_EVALUATION_ROWS",
    "as_float_array",
    "as_index_array",
    "check_batch_elements",
    "check_evaluation_size",
    "check_finite",
    "check_int",
    "check_names",
    "check_nonnegative",
    "format_index",
    "is_masked",
]


def format_index(index: tuple[int, ...] | int) -> str:
    """An index as it is written after an argument's name in a message.

    >>> format_index((3, 1)), format_index(3)
    ('[3, 1]', '[3]')
    """
    if isinstance(index, tuple):
        return "[" + ", ".join(str(int(i)) for i in index) + "]"
    return f"[{int(index)}]"


def is_masked(value: object) -> bool:
    """Whether ``value`` is a numpy masked array, without importing ``numpy.ma``: a masked
    array exists only once that module was imported, and importing it costs start-up time."""
    ma = sys.modules.get("numpy.ma")
    return ma is not None and bool(ma.isMaskedArray(value))


def as_float_array(
    name: str, value: ArrayLike, *, ndim: int | tuple[int, ...] | None = None
) -> NDArray[np.float64]:
    """Convert ``value`` to a float64 array, naming ``name`` if that is impossible.

    Complex, masked and object arrays are refused rather than cast (a cast would drop the
    imaginary part or the mask, or run arbitrary ``__float__`` code), as are strings.

    Parameters
    ----------
    name : str
        The argument's name, for the message.
    value : array-like
        Real numbers (bools and integers are converted).
    ndim : int or tuple of int, optional
        The numbers of axes allowed.

    Returns
    -------
    ndarray of float64
        A new array, or ``value`` itself when it already is one.

    Raises
    ------
    InvalidProblem
        Not convertible, complex, masked, strings, too large for a float64, or the wrong
        number of axes.

    Examples
    --------
    >>> as_float_array("costs", [1, 2.5])
    array([1. , 2.5])
    >>> as_float_array("costs", [[1.0]], ndim=1)
    Traceback (most recent call last):
    ...
    activeclass.errors.InvalidProblem: costs: expected a 1-D array, got shape (1, 1)
    """
    if is_masked(value):
        raise InvalidProblem(
            f"{name}: a masked array is not accepted (its mask would be ignored); fill or drop "
            "the masked entries first"
        )
    if isinstance(value, np.ndarray) and value.dtype.kind not in "biuf":
        raise InvalidProblem(f"{name}: expected an array of real numbers, got dtype {value.dtype}")
    try:
        raw = np.asarray(value)
        if raw.dtype.kind == "c" or (
            raw.dtype == object and any(isinstance(x, complex) for x in raw.ravel()[:1000])
        ):
            raise InvalidProblem(f"{name}: expected real numbers, got complex values")
        if raw.dtype.kind in "USMmV":
            raise InvalidProblem(f"{name}: expected an array of numbers, got {value!r:.80}")
        arr = raw.astype(np.float64)
    except InvalidProblem:
        raise
    except OverflowError as exc:  # e.g. the Python integer 10**400
        raise InvalidProblem(f"{name}: a number is too large for a float64 ({exc})") from exc
    except (TypeError, ValueError) as exc:
        raise InvalidProblem(f"{name}: expected an array of numbers, got {value!r:.80}") from exc
    if ndim is not None:
        allowed = (ndim,) if isinstance(ndim, int) else ndim
        if arr.ndim not in allowed:
            want = " or ".join(f"{d}-D" for d in allowed)
            raise InvalidProblem(f"{name}: expected a {want} array, got shape {arr.shape}")
    return arr


def check_finite(name: str, arr: NDArray[np.float64]) -> None:
    """Reject NaN and infinite entries, naming the first one.

    Parameters
    ----------
    name : str
    arr : ndarray of float64, any shape

    Raises
    ------
    InvalidProblem
        ``name[i, j] = value: entries must be finite`` for the first bad entry.

    Examples
    --------
    >>> check_finite("quality", np.array([0.9, np.nan]))
    Traceback (most recent call last):
    ...
    activeclass.errors.InvalidProblem: quality[1] = nan: entries must be finite
    """
    bad = ~np.isfinite(arr)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        raise InvalidProblem(
            f"{name}{format_index(idx)} = {float(arr[idx])!r}: entries must be finite"
        )


def check_nonnegative(name: str, arr: NDArray[np.float64]) -> None:
    """Reject negative entries, naming the first one (call after :func:`check_finite`).

    Parameters
    ----------
    name : str
    arr : ndarray of float64, any shape

    Raises
    ------
    InvalidProblem
        ``name[i, j] = value: entries must be >= 0`` for the first bad entry.
    """
    bad = arr < 0
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        raise InvalidProblem(
            f"{name}{format_index(idx)} = {float(arr[idx])!r}: entries must be >= 0"
        )


def as_index_array(name: str, value: Any, size: int, *, what: str) -> NDArray[np.intp]:
    """Convert ``value`` to integer indices in ``[0, size)``.

    Parameters
    ----------
    name : str
        The argument's name, for the message.
    value : int or array-like of int
        Integral floats (``2.0``) are accepted; bools, NaN and fractions are not.
    size : int
        The number of valid indices.
    what : str
        What the indices count, for the message (``"view"``, ``"outcome"``).

    Returns
    -------
    ndarray of intp
        The shape of ``value`` (0-D for a scalar).

    Raises
    ------
    InvalidProblem
        Not integers, or the first index out of range with the valid range.

    Examples
    --------
    >>> as_index_array("views", [0, 2], 3, what="view")
    array([0, 2])
    >>> as_index_array("views", [0, 3], 3, what="view")
    Traceback (most recent call last):
    ...
    activeclass.errors.InvalidProblem: views[1] = 3: view index out of range (there are 3 views, valid indices 0..2)
    """
    if is_masked(value):
        raise InvalidProblem(f"{name}: a masked array is not accepted (its mask would be ignored)")
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged nesting
        raise InvalidProblem(f"{name}: expected integer {what} indices, got {value!r:.80}") from exc
    if np.issubdtype(arr.dtype, np.floating):
        # inf and NaN are not indices; np.mod(inf, 1) would also warn
        integral = bool(np.all(np.isfinite(arr))) and bool(np.all(np.mod(arr, 1) == 0))
    else:
        integral = arr.dtype != bool and np.issubdtype(arr.dtype, np.integer)
    if not integral:
        raise InvalidProblem(f"{name}: expected integer {what} indices, got {value!r:.80}")
    bad = (arr < 0) | (arr >= size)  # before the cast, so 1e300 is not reported wrapped
    if bad.any():
        pos = tuple(int(i) for i in np.argwhere(bad)[0]) if arr.ndim else ()
        val = arr[pos].item() if pos else arr.item()
        where = f"{name}{format_index(pos)}" if pos else name
        raise InvalidProblem(
            f"{where} = {val!r}: {what} index out of range (there are {size} {what}s, "
            f"valid indices 0..{size - 1})"
        )
    return arr.astype(np.intp)


def check_int(name: str, value: Any, *, minimum: int = 0) -> int:
    """An integer (not a bool) of at least ``minimum``, naming ``name`` otherwise.

    Parameters
    ----------
    name : str
    value : int or numpy integer
    minimum : int, default 0

    Returns
    -------
    int

    Raises
    ------
    InvalidArgument
        ``name = value: expected an integer >= minimum`` (an option, so not
        ``InvalidProblem``).
    """
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise InvalidArgument(f"{name} = {value!r}: expected an integer >= {minimum}")
    return int(value)


def root_seed(name: str, rng: np.random.Generator | int) -> int:
    """The root seed of a run given ``rng``: an integer ``>= 0`` is the seed itself; a
    :class:`numpy.random.Generator` gives one draw ``rng.integers(2**63)`` (so the run is
    reproducible from the generator's state, and consumes it).

    Raises
    ------
    InvalidArgument
        ``rng`` is neither (a bool, a float, a negative integer, a ``RandomState``).
    """
    if isinstance(rng, np.random.Generator):
        return int(rng.integers(2**63))
    if isinstance(rng, bool) or not isinstance(rng, (int, np.integer)) or rng < 0:
        raise InvalidArgument(
            f"{name} = {rng!r}: expected a numpy.random.Generator or an integer seed >= 0"
        )
    return int(rng)


def check_names(name: str, value: Sequence[str] | None, size: int, prefix: str) -> tuple[str, ...]:
    """Validate optional names (unique non-empty strings, one per item).

    Parameters
    ----------
    name : str
        The argument's name, for the message.
    value : sequence of str or None
        The names; ``None`` gives ``prefix0, prefix1, ...``.
    size : int
        How many names there must be.
    prefix : str

    Returns
    -------
    tuple of str

    Raises
    ------
    InvalidProblem
        A single string, the wrong number, an empty or non-string name (with its index), or
        a duplicate.

    Examples
    --------
    >>> check_names("classes", None, 2, "class")
    ('class0', 'class1')
    """
    if value is None:
        return tuple(f"{prefix}{i}" for i in range(size))
    if isinstance(value, str):
        raise InvalidProblem(
            f"{name}: expected a sequence of {size} names, got the string {value!r}"
        )
    try:
        names = tuple(value)
    except TypeError:
        raise InvalidProblem(
            f"{name}: expected a sequence of {size} names, got {value!r:.80}"
        ) from None
    if len(names) != size:
        raise InvalidProblem(f"{name}: expected {size} names, got {len(names)}")
    for i, n in enumerate(names):
        if not isinstance(n, str) or not n:
            raise InvalidProblem(f"{name}[{i}] = {n!r}: names must be non-empty strings")
    if len(set(names)) != size:
        dup = next(n for n in names if names.count(n) > 1)
        raise InvalidProblem(f"{name}: duplicate name {dup!r}")
    return names


def check_batch_elements(name: str, n_batch: int, n_hypotheses: int) -> None:
    """Refuse a batch of ``n_batch`` beliefs beyond :data:`MAX_BATCH_ELEMENTS` elements."""
    if n_batch * n_hypotheses > MAX_BATCH_ELEMENTS:
        raise LimitExceeded(
            f"{name} = {n_batch}: {n_batch} x {n_hypotheses} hypotheses is beyond the limit "
            f"MAX_BATCH_ELEMENTS = {MAX_BATCH_ELEMENTS} (raise "
            "activeclass._validation.MAX_BATCH_ELEMENTS to allow more)"
        )


def check_evaluation_size(
    problem: Any,
    policies: Sequence[Any],
    n_episodes: int,
    random_orderings: int,
    n_steps: int,
    batch_size: int,
) -> None:
    """Refuse an :func:`activeclass.evaluate` call whose memory is beyond the limits.

    Checked before anything is drawn: the table (``episodes x (n_steps + 1)`` rows over all
    policies) against :data:`MAX_EVALUATION_ROWS`; the worlds drawn up front (one outcome per
    view, per look with revisits, per episode) and a batch of beliefs against
    :data:`MAX_BATCH_ELEMENTS`.
    """
    eps = [max(n_episodes, random_orderings) if p.stochastic else n_episodes for p in policies]
    rows = sum(eps) * (n_steps + 1)
    if rows > MAX_EVALUATION_ROWS:
        raise LimitExceeded(
            f"n_episodes, n_views: {sum(eps)} episodes x {n_steps + 1} steps = {rows} table rows "
            f"is beyond the limit MAX_EVALUATION_ROWS = {MAX_EVALUATION_ROWS} (fewer episodes "
            "or views, or raise activeclass._validation.MAX_EVALUATION_ROWS)"
        )
    looks = max(n_steps, 1) if problem.allow_revisit else 1
    worlds = max(eps) * looks * problem.n_views
    if worlds > MAX_BATCH_ELEMENTS:
        raise LimitExceeded(
            f"n_episodes, n_views: {max(eps)} episodes x {looks} looks x {problem.n_views} views "
            f"= {worlds} drawn outcomes is beyond the limit MAX_BATCH_ELEMENTS = "
            f"{MAX_BATCH_ELEMENTS} (raise activeclass._validation.MAX_BATCH_ELEMENTS)"
        )
    check_batch_elements("batch_size", min(batch_size, max(eps)), problem.n_hypotheses)
