"""Observation models: what a view can show and how likely each outcome is under each hypothesis.

Every planner in the package talks to the world through the small :class:`ObservationModel`
protocol, so a feature-level or continuous model plugs into every policy unchanged. The first
implementation, :class:`TabularModel`, holds an explicit likelihood array
``likelihood[m, o, h] = P(O_m = o | H = h)``.

Information gain is computed as

.. math:: I(H; O_m \\mid b) = \\mathbb{H}(O_m \\mid b) - \\sum_h b(h)\\, \\mathbb{H}(O_m \\mid h),

where the second term's per-hypothesis entropies :math:`\\mathbb{H}(O_m \\mid h)` do not depend
on the belief and are precomputed. One step is one matrix-vector (or, for a batch, one
matrix-matrix) product with a precomputed ``(M * O + 1, N)`` block followed by an elementwise
entropy: the block holds, for every view, the likelihood rows of all outcomes but one, then the
``M`` rows :math:`\\mathbb{H}(O_m \\mid h)`, then a row of ones (giving :math:`\\sum_h b(h)`). The
left-out outcome's predictive probability is :math:`\\sum_h b(h)` minus the others', so the
product reads as many numbers as ``likelihood.reshape(M * O, N) @ b`` itself. Per view the
left-out outcome is the one with the largest mean likelihood over hypotheses, never a padded
(zero) outcome. The subtraction leaves an absolute rounding error of a few ulps in that
probability, so the gain can differ from the outcome-by-outcome sum by a few 1e-15 nats (at
most about 2e-15 measured on random problems against the enumerated reference of the tests).

The same computation also exists in C (``activeclass._kernels``, built at install when a compiler
is present; see :func:`activeclass.information_gain`), which the public
:func:`~activeclass.information_gain` uses for a plain :class:`TabularModel`, reading this block
where it is; this numpy code is the reference and the fallback. Set the environment variable ``ACTIVECLASS_NO_KERNEL=1`` before
importing activeclass to use numpy everywhere.
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from activeclass._classes import (
    ClassLayout,
    class_groups,
    class_layout,
    class_sums,
    grouped_product,
)
from activeclass._validation import (
    as_float_array,
    as_index_array,
    check_finite,
    check_nonnegative,
)
from activeclass.errors import InvalidProblem, LimitExceeded

__all__ = [
    "LIKELIHOOD_TOL",
    "MAX_TABLE_ELEMENTS",
    "ObservationModel",
    "TabularModel",
    "check_table_size",
    "is_enumerable",
    "neg_xlogx",
    "outcome_shape",
    "tabulate",
]

#: Most elements of one table a problem or model builds (a likelihood table after padding, a
#: travel-cost matrix, a Monte Carlo table of outcome samples): 2**28 (2 GiB of float64 per
#: copy). Checked from the shapes before the memory is asked for, so a broadcast view of 10**10
#: elements is refused, not copied. Raise ``activeclass.observation.MAX_TABLE_ELEMENTS`` to
#: allow more.
MAX_TABLE_ELEMENTS = 2**28


def check_table_size(name: str, shape: Sequence[int], what: str = "a table") -> None:
    """Refuse building ``what`` of ``shape`` beyond :data:`MAX_TABLE_ELEMENTS`, naming
    ``name`` and the number of elements (:class:`~activeclass.errors.LimitExceeded`)."""
    dims = tuple(int(d) for d in shape)
    n = 1
    for d in dims:
        n *= d
    if n > MAX_TABLE_ELEMENTS:
        raise LimitExceeded(
            f"{name}: {what} of shape {dims} has {n} elements, beyond the limit "
            f"MAX_TABLE_ELEMENTS = {MAX_TABLE_ELEMENTS} (raise "
            "activeclass.observation.MAX_TABLE_ELEMENTS to allow more)"
        )


#: Tolerance on ``sum_o likelihood[m, o, h] == 1``.
LIKELIHOOD_TOL = 1e-9


def _load_kernels() -> Any:
    """The compiled ``activeclass._kernels``, or None if it was not built or is switched off."""
    if os.environ.get("ACTIVECLASS_NO_KERNEL", "") not in ("", "0"):
        return None
    try:  # import_module: typed Any, whether or not the extension exists when mypy runs
        return importlib.import_module("activeclass._kernels")
    except ImportError:  # no compiler at install time: the numpy path serves
        return None


_kernels = _load_kernels()

# Chunk the (B, M*O, D) temporaries of the general expected-loss path to about this many floats.
_CHUNK_FLOATS = 1 << 23


@runtime_checkable
class ObservationModel(Protocol):
    """What every planner needs from an observation model.

    Shapes: ``N`` hypotheses, ``M`` views, ``B`` beliefs in a batch. ``probs`` arguments are
    validated, normalized probability arrays of shape ``(N,)`` or ``(B, N)``; the result has the
    matching leading shape. Outcomes are in the model's own representation (integers for
    tabular models; arrays of feature values for feature models).

    Run :func:`activeclass.utils.check_observation_model` on a model of your own: it checks
    the shapes, ``0 <= IG <= H(b)``, the objectives against the sum over outcomes, the
    normalization, the sampler against the likelihood and the outcome-space hooks below.

    Notes
    -----
    **The outcome space** (declared capabilities, optional). Planners ask the model what its outcomes are instead of guessing, as numpyro asks a
    distribution for its ``support`` and ``event_shape``. Read them through
    :func:`is_enumerable`, :func:`outcome_shape` and :func:`tabulate`, which supply the
    defaults for a model that does not declare them:

    ``enumerable : bool``
        Whether every view's outcomes can be listed (finitely many), so that planners which
        enumerate outcomes (exact lookahead, set objectives over joint outcomes) apply.
        Default: ``n_outcomes > 0`` (the convention before the hook: integer outcomes
        ``0 .. n_outcomes - 1``; ``n_outcomes == 0`` meant continuous). ``n_outcomes`` stays
        the outcome count of an enumerable model and is 0 otherwise.
    ``outcome_shape : tuple of int``
        The shape of one outcome: ``()`` for an integer outcome, ``(K,)`` for a feature
        vector. Default: ``()`` for an enumerable model, unknown (``None``) otherwise.
    ``to_tabular() -> TabularModel``
        An enumerable model's table (outcome ``o`` of view ``m`` is the model's ``o``-th
        outcome there); may raise :class:`~activeclass.LimitExceeded` when the table is too
        big. Default for an enumerable model without it: the table read off
        ``log_likelihood`` at the integer outcomes ``0 .. n_outcomes - 1``.
    """

    @property
    def n_hypotheses(self) -> int:
        """Number of hypotheses ``N``."""

    @property
    def n_views(self) -> int:
        """Number of views ``M``."""

    @property
    def n_outcomes(self) -> int:
        """Number of discrete outcomes per view (0 when outcomes are continuous)."""
        ...

    def log_likelihood(self, views: NDArray[np.intp], outcomes: Any) -> NDArray[np.float64]:
        """``log P(outcome_b | view_b, h)`` of shape ``(B, N)`` for ``B`` (view, outcome) pairs."""
        ...

    def sample(
        self, views: NDArray[np.intp], hypotheses: NDArray[np.intp], *, rng: np.random.Generator
    ) -> Any:
        """One outcome per pair ``(views[b], hypotheses[b])``, drawn from the model."""
        ...

    def check_outcomes(self, name: str, outcomes: Any, n: int) -> Any:
        """Validate ``n`` outcomes in the model's representation and return them."""
        ...

    def information_gain(self, probs: NDArray[np.float64]) -> NDArray[np.float64]:
        """``I(H; O_m | b)`` in nats for every view, shape ``(M,)`` or ``(B, M)``, not yet clipped."""
        ...

    def expected_loss_after(
        self, probs: NDArray[np.float64], loss: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Expected Bayes risk after viewing each view, shape ``(M,)`` or ``(B, M)``."""
        ...


def is_enumerable(model: ObservationModel) -> bool:
    """The model's declared ``enumerable``, or ``n_outcomes > 0`` when it declares none."""
    declared = getattr(model, "enumerable", None)
    if declared is None:
        return int(model.n_outcomes) > 0
    return bool(declared)


def outcome_shape(model: ObservationModel) -> tuple[int, ...] | None:
    """The model's declared ``outcome_shape``; undeclared: ``()`` when enumerable, else ``None``
    (unknown)."""
    declared = getattr(model, "outcome_shape", None)
    if declared is None:
        return () if is_enumerable(model) else None
    return tuple(int(d) for d in declared)


def tabulate(model: ObservationModel) -> TabularModel:
    """The table of an enumerable model: ``model.to_tabular()``, or read off
    ``log_likelihood`` at the integer outcomes ``range(n_outcomes)`` of every view when the
    model has no ``to_tabular``.

    Raises
    ------
    InvalidProblem
        The model is not enumerable (the message names the model and its outcome shape), or its
        likelihood over the enumerated outcomes does not make a valid table.
    LimitExceeded
        The model's own ``to_tabular`` refuses a table this big.
    """
    if isinstance(model, TabularModel):
        return model
    name = type(model).__name__
    if not is_enumerable(model):
        shape = outcome_shape(model)
        what = "" if shape is None else f" (outcome shape {shape})"
        raise InvalidProblem(
            f"this problem's model is a {name} whose outcomes{what} are not enumerable; "
            "a planner that enumerates outcomes needs a tabular model"
        )
    compile_ = getattr(model, "to_tabular", None)
    if compile_ is not None:
        table = compile_()
        if not isinstance(table, TabularModel):
            raise InvalidProblem(
                f"{name}.to_tabular() returned {type(table).__name__}, not a table"
            )
        return table
    m, o = int(model.n_views), int(model.n_outcomes)
    outcomes = model.check_outcomes("outcomes", np.tile(np.arange(o), m), m * o)
    ll = np.asarray(model.log_likelihood(np.repeat(np.arange(m), o), outcomes), dtype=np.float64)
    lik = np.exp(ll).reshape(m, o, -1)
    return TabularModel(lik)


def _pad_likelihood(value: ArrayLike | Sequence[ArrayLike]) -> NDArray[np.float64]:
    """Accept ``(M, O, N)`` or a sequence of per-view ``(O_m, N)`` arrays padded to ``max O_m``.

    Sizes are checked from the shapes before anything is copied (:func:`check_table_size`).
    """
    if isinstance(value, np.ndarray) or not isinstance(value, Sequence):
        if hasattr(value, "shape"):
            check_table_size("likelihood", np.shape(value), "the likelihood table")
        return as_float_array("likelihood", value, ndim=3)
    for m, v in enumerate(value):
        if hasattr(v, "shape"):
            check_table_size(f"likelihood[{m}]", np.shape(v), "a view's table")
    views = [as_float_array(f"likelihood[{m}]", v, ndim=2) for m, v in enumerate(value)]
    if not views:
        raise InvalidProblem("likelihood: the view set is empty (need at least one view)")
    n_hyp = {v.shape[1] for v in views}
    if len(n_hyp) != 1:
        raise InvalidProblem(
            "likelihood: views disagree on the number of hypotheses: "
            + ", ".join(f"view {m} has {v.shape[1]}" for m, v in enumerate(views))
        )
    n_out = max(v.shape[0] for v in views)
    check_table_size("likelihood", (len(views), n_out, views[0].shape[1]), "the padded table")
    out = np.zeros((len(views), n_out, views[0].shape[1]))
    for m, v in enumerate(views):
        out[m, : v.shape[0]] = v
    return out


class TabularModel:
    """An explicit likelihood table ``likelihood[m, o, h] = P(O_m = o | H = h)``.

    Parameters
    ----------
    likelihood : array-like of shape (n_views, n_outcomes, n_hypotheses), or a sequence of
        ``n_views`` arrays of shape (n_outcomes_m, n_hypotheses)
        Views with fewer outcomes are padded with zero-probability outcomes.

    Examples
    --------
    >>> import numpy as np
    >>> model = TabularModel([[[0.9, 0.2], [0.1, 0.8]]])
    >>> model.n_views, model.n_outcomes, model.n_hypotheses
    (1, 2, 2)

    Under a uniform belief ``P(o=0) = 0.55``, so ``H(O) = 0.688139``; ``H(O | h0) = H(0.9) =
    0.325083`` and ``H(O | h1) = H(0.2) = 0.500402``, so the gain is
    ``0.688139 - (0.325083 + 0.500402) / 2 = 0.275396`` nats:

    >>> round(float(model.information_gain(np.array([0.5, 0.5]))[0]), 6)
    0.275396
    """

    __slots__ = (
        "_class_cache",
        "_cond_entropy",
        "_flat",
        "_ig_block",
        "_likelihood",
        "_log_likelihood",
    )

    def __init__(self, likelihood: ArrayLike | Sequence[ArrayLike]) -> None:
        arr = _pad_likelihood(likelihood)
        m, o, n = arr.shape
        for size, what in ((m, "view"), (o, "outcome"), (n, "hypothesis")):
            if size == 0:
                raise InvalidProblem(
                    f"likelihood: the {what} set is empty (shape {arr.shape}; need at least one)"
                )
        check_finite("likelihood", arr)
        check_nonnegative("likelihood", arr)
        sums = arr.sum(axis=1)  # (M, N)
        err = np.abs(sums - 1.0)
        worst = np.unravel_index(int(np.argmax(err)), err.shape)
        if err[worst] > LIKELIHOOD_TOL:
            vw, hy = int(worst[0]), int(worst[1])
            raise InvalidProblem(
                f"likelihood[{vw}][:, {hy}]: probabilities over outcomes for view {vw}, "
                f"hypothesis {hy} sum to {sums[vw, hy]:.12g} (must sum to 1 within "
                f"{LIKELIHOOD_TOL:g}; this is the worst of {int((err > LIKELIHOOD_TOL).sum())} "
                "such columns)"
            )
        flat = arr.reshape(m * o, n).copy()  # never a view of the caller's array
        flat.setflags(write=False)
        self._flat = flat
        self._likelihood = flat.reshape(m, o, n)
        # The information-gain block (see the module docstring): rows [0, K), K = M*(O-1), are
        # the likelihood rows of every outcome but the one with the largest mean likelihood
        # (view-major, O-1 per view); rows [K, K+M) are H(O_m | h); the last row is all ones.
        left_out = arr.mean(axis=2).argmax(axis=1)  # (M,)
        keep = np.ones((m, o), dtype=bool)
        keep[np.arange(m), left_out] = False
        k = m * (o - 1)
        block = np.empty((k + m + 1, n))
        block[:k] = arr[keep]
        block[k : k + m] = neg_xlogx(arr).sum(axis=1)
        block[-1] = 1.0
        block.setflags(write=False)
        self._ig_block = block
        # the class layout of the last partition asked about (class_information_gain)
        self._class_cache: tuple[NDArray[np.intp], ClassLayout] | None = None
        self._cond_entropy = block[k : k + m]
        with np.errstate(divide="ignore"):
            log_l = np.log(self._likelihood)
        log_l.setflags(write=False)
        self._log_likelihood = log_l

    # -- shape -------------------------------------------------------------------------------
    @property
    def n_views(self) -> int:
        """Number of views ``M``."""
        return int(self._likelihood.shape[0])

    @property
    def enumerable(self) -> bool:
        """``True``: the outcomes of every view are the integers ``range(O)``."""
        return True

    @property
    def outcome_shape(self) -> tuple[int, ...]:
        """``()``: an outcome is one integer."""
        return ()

    def to_tabular(self) -> TabularModel:
        """The table itself."""
        return self

    @property
    def n_outcomes(self) -> int:
        """Number of outcomes ``O`` per view."""
        return int(self._likelihood.shape[1])

    @property
    def n_hypotheses(self) -> int:
        """Number of hypotheses ``N``."""
        return int(self._likelihood.shape[2])

    @property
    def likelihood(self) -> NDArray[np.float64]:
        """Read-only ``(M, O, N)`` likelihood table."""
        return self._likelihood

    @property
    def log_likelihood_table(self) -> NDArray[np.float64]:
        """Read-only ``(M, O, N)`` natural log of the likelihood (``-inf`` where it is 0)."""
        return self._log_likelihood

    @property
    def conditional_entropy(self) -> NDArray[np.float64]:
        """Read-only ``(M, N)`` entropy ``H(O_m | H = h)`` in nats."""
        return self._cond_entropy

    def __getstate__(self) -> tuple[dict[str, Any] | None, dict[str, Any]]:
        # the class layout is a cache (its padded blocks can be as large as the table): rebuilt
        # where it is used, never shipped. object.__getstate__ gives (__dict__ or None, every
        # slot of the MRO) for slotted classes.
        state: tuple[dict[str, Any] | None, dict[str, Any]] = object.__getstate__(self)  # type: ignore[assignment]
        return state[0], {**state[1], "_class_cache": None}

    def __repr__(self) -> str:
        return f"TabularModel(n_views={self.n_views}, n_outcomes={self.n_outcomes}, n_hypotheses={self.n_hypotheses})"

    # -- protocol ----------------------------------------------------------------------------
    def check_outcomes(self, name: str, outcomes: Any, n: int) -> NDArray[np.intp]:
        """Integer outcome indices: a scalar (one outcome for all ``n``) or shape ``(n,)``."""
        out = as_index_array(name, outcomes, self.n_outcomes, what="outcome")
        if out.ndim != 0 and out.shape != (n,):
            raise InvalidProblem(
                f"{name}: expected one outcome index or an array of shape ({n},), "
                f"got shape {out.shape}"
            )
        return out

    def log_likelihood(self, views: NDArray[np.intp], outcomes: Any) -> NDArray[np.float64]:
        """``log P(outcome | view, h)`` per (view, outcome) pair, shape ``(..., N)``."""
        return self._log_likelihood[views, outcomes]

    def sample(
        self, views: NDArray[np.intp], hypotheses: NDArray[np.intp], *, rng: np.random.Generator
    ) -> NDArray[np.intp]:
        """One outcome per (view, hypothesis) pair, drawn from ``rng``."""
        views = np.asarray(views, dtype=np.intp)
        p = self._likelihood[views, :, np.asarray(hypotheses, dtype=np.intp)]  # (..., O)
        cdf = np.cumsum(p, axis=-1)
        cdf /= cdf[..., -1:]  # last entry exactly 1, so a zero-probability tail is never drawn
        u = rng.random(views.shape)
        # number of CDF entries <= u: skips zero-probability outcomes by construction
        return (cdf <= u[..., None]).sum(axis=-1).astype(np.intp)

    def predictive(self, probs: NDArray[np.float64]) -> NDArray[np.float64]:
        """``P(O_m = o | b)`` of shape ``(M, O)`` or ``(B, M, O)``."""
        m, o = self.n_views, self.n_outcomes
        p = probs @ self._flat.T
        return p.reshape(*probs.shape[:-1], m, o)

    def information_gain(self, probs: NDArray[np.float64]) -> NDArray[np.float64]:
        """Information gain of every view, shape ``(..., M)``, for beliefs ``probs`` ``(..., N)``."""
        m, o = self.n_views, self.n_outcomes
        k = m * (o - 1)
        # (..., K + M + 1): predictive probabilities of the kept outcomes, sum_h b(h) H(O_m | h),
        # and sum_h b(h)
        r = probs @ self._ig_block.T
        kept = r[..., :k]
        # The left-out outcome's probability, and the sum of each view's O - 1 kept terms, by
        # O - 1 strided adds: a reduction over a short last axis (reshape(..., M, O-1).sum(-1))
        # was 4x slower than the entropy itself at B = 1024. The first subtraction and the
        # first term start the sums (the same floating-point operations in the same order as
        # starting from r[..., -1] and from zeros), and one -x log x covers the kept and the
        # left-out probabilities: fewer numpy calls, which dominate at small sizes (~1 us each).
        if o == 1:  # one outcome: nothing to learn, H(O_m | b) = -1 log 1 = 0
            return neg_xlogx(np.repeat(r[..., -1:], m, axis=-1)) - r[..., k : k + m]
        p_left = r[..., -1:] - kept[..., 0 :: o - 1]
        for j in range(1, o - 1):
            p_left -= kept[..., j :: o - 1]
        # a negative rounding residue of p_left counts as 0
        all_terms = neg_xlogx(np.concatenate((kept, p_left), axis=-1))
        terms = all_terms[..., :k]
        h_o = terms[..., 0 :: o - 1] if o == 2 else terms[..., 0 :: o - 1].copy()
        for j in range(1, o - 1):
            h_o += terms[..., j :: o - 1]
        h_o += all_terms[..., k:]
        h_o -= r[..., k : k + m]
        return h_o

    def _layout(self, classes: NDArray[np.intp]) -> ClassLayout:
        cached = self._class_cache
        if cached is None or not (cached[0] is classes or np.array_equal(cached[0], classes)):
            cached = (classes, class_layout(classes))
            self._class_cache = cached
        return cached[1]

    def class_predictive(
        self, probs: NDArray[np.float64], classes: NDArray[np.intp]
    ) -> NDArray[np.float64]:
        """``P(O_m = o, C = c | b) = sum_{h in c} b(h) P(o | m, h)``: ``(M, O, C)`` or ``(B, M, O, C)``.

        ``classes`` ``(N,)`` is the class of each hypothesis (0..C-1, none empty).
        """
        q = grouped_product(self._flat, probs, self._layout(classes))  # (..., M*O, C)
        return q.reshape(*probs.shape[:-1], self.n_views, self.n_outcomes, q.shape[-1])

    def class_information_gain(
        self, probs: NDArray[np.float64], classes: NDArray[np.intp]
    ) -> NDArray[np.float64]:
        """``I(C; O_m | b)`` of every view for the partition ``classes`` ``(N,)``, ``(..., M)``,
        not yet clipped.

        Exact: with ``q[m, o, c] = P(o, c | b)``, ``I = H(O_m) - H(O_m | C) = sum_o -P(o) log
        P(o) + sum_{o,c} q log q - sum_c b(c) log b(c)``, where ``p(o | c) = sum_{h in c}
        b(h | c) P(o | h)``. ``O(M O N)`` per belief, as the joint gain.
        """
        layout = self._layout(classes)
        m, o = self.n_views, self.n_outcomes
        p2 = probs[None] if probs.ndim == 1 else probs
        out = np.empty((p2.shape[0], m))
        # a belief on few hypotheses reads only their columns (the rest add exact zeros):
        # ``O(M O K)`` for ``K`` held hypotheses instead of ``O(M O N)``
        held = np.count_nonzero(p2, axis=1)
        sharp = held * _SHARP_SHARE <= p2.shape[1]
        for i in np.flatnonzero(sharp):
            out[i] = _class_gain_on_support(self._flat, p2[i], classes, m, o)
        wide = np.flatnonzero(~sharp)
        c = layout.n_classes
        for s in _chunks(len(wide), m * o * c):
            rows = wide[s]
            q = grouped_product(self._flat, p2[rows], layout).reshape(-1, m, o, c)
            held_c = class_sums(p2[rows], layout) > 0  # (B', C)
            every = held_c.all(axis=1)
            out[rows[every]] = _class_gain_of(q[every])
            for i in np.flatnonzero(~every):  # the entropies over the classes it holds
                out[rows[i]] = _class_gain_of(q[i][..., held_c[i]])
        return out[0] if probs.ndim == 1 else out

    def expected_loss_after(
        self, probs: NDArray[np.float64], loss: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Expected Bayes risk after each view, shape ``(..., M)``, under ``loss`` ``(D, N)``."""
        m, o = self.n_views, self.n_outcomes
        single = probs.ndim == 1
        p2 = probs[None] if single else probs
        n_batch = p2.shape[0]
        d, n = loss.shape
        if d == n and np.array_equal(loss, 1.0 - np.eye(n)):
            # 0/1 loss: risk of outcome o is P(o) - max_h P(o, h), no decision axis needed.
            out = np.empty((n_batch, m))
            for s in _chunks(n_batch, m * o * n):
                joint = self._likelihood[None] * p2[s, None, None, :]  # (b, M, O, N)
                out[s] = (joint.sum(-1) - joint.max(-1)).sum(-1)
        else:
            # risk[b, m, o, d] = sum_h L[m, o, h] loss[d, h] b(h)
            out = np.empty((n_batch, m))
            for s in _chunks(n_batch, m * o * d):
                weighted = p2[s, :, None] * loss.T[None]  # (b, N, D)
                risk = np.matmul(self._flat[None], weighted)  # (b, M*O, D)
                out[s] = risk.min(-1).reshape(-1, m, o).sum(-1)
        return out[0] if single else out


def _ig_kernel_args(model: object) -> tuple[NDArray[np.float64], int, int] | None:
    """``(block, n_outcomes, n_views)`` for the compiled information gain, or None.

    Only a plain :class:`TabularModel` qualifies: a subclass may override
    :meth:`~TabularModel.information_gain`, which the kernel would silently bypass. The kernel
    reads the model's own ``(M * O + 1, N)`` block (C-contiguous), so no model holds a second
    copy at any size.
    """
    if _kernels is None or type(model) is not TabularModel:
        return None
    return model._ig_block, model.n_outcomes, model.n_views


def neg_xlogx(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """``-x log x`` elementwise for ``x >= 0``, with ``0 log 0 = 0``; a new array.

    Same values as :func:`scipy.special.entr` on non-negative input, about twice as fast.
    """
    out = np.zeros_like(x)
    np.log(x, out=out, where=x > 0)
    out *= x
    np.negative(out, out=out)
    return out


#: A belief holding at most ``1 / _SHARP_SHARE`` of the hypotheses takes the support path of
#: :meth:`TabularModel.class_information_gain` (a gather of its columns instead of the
#: product over all of them).
_SHARP_SHARE = 4


def _class_gain_of(q: NDArray[np.float64]) -> NDArray[np.float64]:
    """``I(C; O_m)`` of every view from ``q[..., m, o, c] = P(o, c | b)``: ``(..., M)``."""
    h_o = neg_xlogx(q.sum(axis=-1)).sum(axis=-1)  # H(O_m)
    h_oc = neg_xlogx(q).sum(axis=(-2, -1))  # H(O_m, C)
    h_c = neg_xlogx(q.sum(axis=-2)).sum(axis=-1)  # H(C), from each view's own sums
    out: NDArray[np.float64] = h_o - h_oc + h_c
    return out


def _class_gain_on_support(
    flat: NDArray[np.float64], p: NDArray[np.float64], classes: NDArray[np.intp], m: int, o: int
) -> NDArray[np.float64]:
    """:func:`_class_gain_of` of one belief ``p`` ``(N,)`` over the classes it holds, from the
    columns of ``flat`` ``(M O, N)`` it holds: the same sums without the exact zeros."""
    sup = np.flatnonzero(p)
    order, starts = class_groups(classes[sup])
    sup = sup[order]
    q = np.add.reduceat(flat[:, sup] * p[sup], starts, axis=1)  # (M O, C')
    return _class_gain_of(q.reshape(m, o, len(starts)))


def _chunks(n_batch: int, per_item: int) -> list[slice]:
    step = max(1, _CHUNK_FLOATS // max(per_item, 1))
    return [slice(i, min(i + step, n_batch)) for i in range(0, n_batch, step)]
