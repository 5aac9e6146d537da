"""Sums over the hypotheses of each class: the grouped products behind the class objectives.

A grouped problem (``Problem(..., classes=...)``) asks questions about the class ``c(h)`` of
the hypothesis, so its objectives need, for every row ``k`` of a likelihood table and every
class, ``q[b, k, c] = sum_{h in c} L[k, h] b(h)``: ``O(K N)`` work, like the matrix-vector
product of the joint objective (a dense ``(N, C)`` indicator matrix would cost ``O(K N C)``).
The hypotheses are laid out class by class, each class padded with zero columns to the size
of the largest (the padding is at most the table again; unknown-pose problems, where every
class has one hypothesis per start view, need none), and the product is one batched matrix
product over classes. Rows of a batch are computed together (BLAS), so they agree with the
single-belief values to rounding, not bit for bit, as the joint objective's batches do.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from activeclass._validation import check_names
from activeclass.errors import InvalidProblem

__all__ = [
    "ClassLayout",
    "check_classes",
    "class_groups",
    "class_layout",
    "class_sums",
    "grouped_product",
]

# Pad classes to the largest one while the padded layout is at most this many times N;
# beyond it (very unequal classes) each class is its own matrix product.
_MAX_PAD_RATIO = 2.0


@dataclass(frozen=True, eq=False)
class ClassLayout:
    """Hypotheses arranged class by class.

    Attributes
    ----------
    classes : ndarray of int, shape (N,)
    counts : ndarray of int, shape (C,)
    index : ndarray of int, shape (C, n_max)
        ``index[c, j]``: the ``j``-th hypothesis of class ``c``, or ``N`` (a zero column) past
        the class's size.
    members : tuple of C int arrays
        The hypotheses of each class, in index order.
    padded : bool
        Whether the product runs on the padded layout (one batched matrix product).
    """

    classes: NDArray[np.intp]
    counts: NDArray[np.intp]
    index: NDArray[np.intp]
    members: tuple[NDArray[np.intp], ...]
    padded: bool
    order: NDArray[np.intp]
    starts: NDArray[np.intp]
    _tables: dict[int, tuple[NDArray[np.float64], NDArray[np.float64]]] = field(
        default_factory=dict, repr=False
    )

    @property
    def n_classes(self) -> int:
        """Number of classes ``C``."""
        return len(self.counts)


def class_layout(classes: NDArray[np.intp]) -> ClassLayout:
    """The :class:`ClassLayout` of a validated class array (every class non-empty)."""
    cls = np.asarray(classes, dtype=np.intp)
    n = len(cls)
    counts = np.bincount(cls).astype(np.intp)
    c = len(counts)
    order = np.argsort(cls, kind="stable").astype(np.intp)
    starts = np.concatenate(([0], np.cumsum(counts)[:-1]))
    n_max = int(counts.max())
    index = np.full((c, n_max), n, dtype=np.intp)
    rank = np.arange(n) - np.repeat(starts, counts)  # position of each sorted hypothesis
    index[np.repeat(np.arange(c), counts), rank] = order
    members = tuple(order[s : s + k] for s, k in zip(starts, counts, strict=True))
    return ClassLayout(cls, counts, index, members, c * n_max <= _MAX_PAD_RATIO * n, order, starts)


def class_groups(classes: NDArray[np.intp]) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """``(order, starts)``: the hypotheses sorted by class (stable) and where each class
    begins, for ``np.add.reduceat(x[..., order], starts, axis=-1)`` class sums. Any labels:
    a pruned support may miss whole classes, which
    :func:`class_layout` (every class non-empty) does not allow."""
    order = np.argsort(classes, kind="stable")
    return order, np.unique(classes[order], return_index=True)[1]


def class_sums(x: NDArray[np.float64], layout: ClassLayout) -> NDArray[np.float64]:
    """``out[..., c] = sum_{h in c} x[..., h]``: ``(..., N)`` -> ``(..., C)``, elementwise."""
    out: NDArray[np.float64] = np.add.reduceat(x[..., layout.order], layout.starts, axis=-1)
    return out


def grouped_product(
    flat: NDArray[np.float64], probs: NDArray[np.float64], layout: ClassLayout
) -> NDArray[np.float64]:
    """``q[..., k, c] = sum_{h in c} flat[k, h] probs[..., h]``.

    Parameters
    ----------
    flat : ndarray of shape (K, N)
        Rows of a likelihood table (kept by ``layout``: pass the same array each call).
    probs : ndarray of shape (N,) or (B, N)
    layout : ClassLayout

    Returns
    -------
    ndarray of shape (K, C) or (B, K, C)
    """
    single = probs.ndim == 1
    p = probs[None] if single else probs
    k = flat.shape[0]
    c = layout.n_classes
    if layout.padded:
        key = id(flat)
        cached = layout._tables.get(key)
        if cached is None or cached[0] is not flat:
            ext = np.concatenate((flat, np.zeros((k, 1))), axis=1)
            # (C, K, n_max): class c's columns of the table, zero past its size
            blocks = np.ascontiguousarray(ext[:, layout.index].transpose(1, 0, 2))
            layout._tables.clear()  # one table per layout: its model's
            layout._tables[key] = cached = (flat, blocks)
        blocks = cached[1]
        pe = np.concatenate((p, np.zeros((len(p), 1))), axis=1)
        pp = np.ascontiguousarray(pe[:, layout.index].transpose(1, 2, 0))  # (C, n_max, B)
        out = np.matmul(blocks, pp).transpose(2, 1, 0)  # (B, K, C)
    else:
        out = np.empty((len(p), k, c))
        for j, idx in enumerate(layout.members):
            out[:, :, j] = p[:, idx] @ flat[:, idx].T
    return out[0] if single else out


def check_classes(
    classes: ArrayLike | None, class_names: Sequence[str] | None, n: int
) -> tuple[NDArray[np.intp], tuple[str, ...]] | None:
    """``Problem(classes=, class_names=)`` checked: the ``(N,)`` class indices and the ``C``
    names, or None without classes.

    Raises
    ------
    InvalidProblem
        A wrong length, non-integer, negative or unknown class index, an empty class, or bad
        names; the message names the argument, the index and the value.
    """
    if classes is None:
        if class_names is not None:
            raise InvalidProblem(
                "class_names: given without classes (pass classes=, the class index of "
                "each hypothesis)"
            )
        return None
    if np.ma.isMaskedArray(classes):
        raise InvalidProblem("classes: a masked array is not accepted (its mask would be ignored)")
    try:
        raw = np.asarray(classes)
    except (TypeError, ValueError):  # ragged nesting
        raw = np.asarray(None)
    if raw.ndim != 1 or raw.shape[0] != n:
        raise InvalidProblem(
            f"classes: expected shape ({n},), one class index per hypothesis, got "
            f"{'a scalar' if raw.ndim == 0 else f'shape {raw.shape}'}"
        )
    if raw.dtype == bool or not (
        np.issubdtype(raw.dtype, np.integer)
        or (
            np.issubdtype(raw.dtype, np.floating)
            and bool(np.all(np.isfinite(raw)))
            and bool(np.all(np.mod(raw, 1) == 0))
        )
    ):
        raise InvalidProblem(
            f"classes: expected integer class indices (0..C-1), got {classes!r:.80}"
        )
    if (raw < 0).any():
        i = int(np.flatnonzero(raw < 0)[0])
        raise InvalidProblem(f"classes[{i}] = {raw[i].item()!r}: class indices must be >= 0")
    if class_names is None:
        if (raw >= n).any():  # C <= N when no class is empty: refuse before any allocation
            i = int(np.flatnonzero(raw >= n)[0])
            raise InvalidProblem(
                f"classes[{i}] = {raw[i].item()!r}: unknown class (without class_names the "
                f"classes are 0..C-1 with C <= {n} hypotheses, each non-empty)"
            )
        n_classes = int(raw.max()) + 1
    else:
        if isinstance(class_names, str):
            raise InvalidProblem(
                f"class_names: expected a sequence of names, got the string {class_names!r}"
            )
        try:
            n_classes = len(class_names)
        except TypeError:
            raise InvalidProblem(
                f"class_names: expected a sequence of names, got {class_names!r:.80}"
            ) from None
        if n_classes < 1:
            raise InvalidProblem("class_names: needs at least one name")
        if (raw >= n_classes).any():
            i = int(np.flatnonzero(raw >= n_classes)[0])
            raise InvalidProblem(
                f"classes[{i}] = {raw[i].item()!r}: unknown class (class_names has "
                f"{n_classes} names, valid class indices 0..{n_classes - 1})"
            )
    cls = raw.astype(np.intp)
    names = check_names("class_names", class_names, n_classes, "c")
    counts = np.bincount(cls, minlength=n_classes)
    empty = np.flatnonzero(counts == 0)
    if empty.size:
        c = int(empty[0])
        raise InvalidProblem(
            f"classes: class {c} ({names[c]!r}) has no hypothesis; every class needs at "
            f"least one ({empty.size} of {n_classes} classes are empty)"
        )
    return cls, names
