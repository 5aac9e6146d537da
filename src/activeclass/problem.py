"""The active-classification problem: hypotheses, views, outcomes, costs and the decision loss.

An unknown object has one of ``N`` hypotheses ``h`` with prior ``P(h)``. Viewing it from view
``m`` (one of ``M``) yields an outcome ``o`` with probability ``P(o | m, h)``; moving to view
``j`` right after view ``i`` costs ``d_ij``; deciding ``d`` when ``h`` is true costs
``l(d, h)``. This is the model of Hollinger, Mitra and Sukhatme (ISER 2010), Section 3.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from activeclass._classes import check_classes
from activeclass._validation import (
    as_float_array,
    as_index_array,
    check_batch_elements,
    check_finite,
    check_names,
    check_nonnegative,
    format_index,
    is_masked,
)
from activeclass.belief import Belief
from activeclass.errors import InvalidProblem, LimitExceeded
from activeclass.observation import (
    ObservationModel,
    TabularModel,
    _ig_kernel_args,
    check_table_size,
    is_enumerable,
    outcome_shape,
    tabulate,
)

__all__ = ["MAX_DENSE_LOSS_ELEMENTS", "MAX_MAGNITUDE", "PRIOR_TOL", "Problem", "check_magnitude"]

#: Tolerance on ``sum_h prior[h] == 1``.
PRIOR_TOL = 1e-9
#: Most elements :attr:`Problem.loss` builds for the implicit default 0/1 loss (``N x N``); the
#: library itself never needs the matrix (see :meth:`Problem.decision_loss`). Raise
#: ``activeclass.problem.MAX_DENSE_LOSS_ELEMENTS`` to allow more.
MAX_DENSE_LOSS_ELEMENTS = 2**24
#: Largest cost, loss or metric entry, ``2**960`` (about 9.7e288): a sum of up to ``2**63`` of
#: them (a path's cost, an expectation over a belief, a mean over episodes or over a sweep's
#: trials) stays below the float64 maximum (about ``2**1024``), so no total becomes ``inf``.
MAX_MAGNITUDE = 2.0**960


def check_magnitude(name: str, arr: NDArray[np.float64]) -> None:
    """Refuse entries above :data:`MAX_MAGNITUDE` (call after the finiteness check)."""
    bad = np.abs(arr) > MAX_MAGNITUDE
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        raise InvalidProblem(
            f"{name}{format_index(idx)} = {float(arr[idx])!r}: beyond MAX_MAGNITUDE = 2**960 "
            "(about 9.7e288), so that sums over paths, beliefs and episodes stay finite"
        )


def _readonly(arr: NDArray[Any]) -> NDArray[Any]:
    arr = np.array(arr, copy=True)
    arr.setflags(write=False)
    return arr


def _current_views(current: ArrayLike, n_views: int) -> NDArray[np.intp]:
    """Validate ``current`` view indices, where ``-1`` means "not at any view yet"."""
    if is_masked(current):
        raise InvalidProblem("current: a masked array is not accepted (its mask would be ignored)")
    try:
        cur = np.asarray(current)
    except (TypeError, ValueError):  # ragged nesting
        cur = np.asarray(None)
    if np.issubdtype(cur.dtype, np.floating):
        integral = bool(np.all(np.isfinite(cur))) and bool(np.all(np.mod(cur, 1) == 0))
    else:
        integral = cur.dtype != bool and np.issubdtype(cur.dtype, np.integer)
    if not integral:
        raise InvalidProblem(
            f"current: expected integer view indices (-1 = not at any view yet), "
            f"got {current!r:.80}"
        )
    bad = (cur < -1) | (cur >= n_views)  # before the cast, so 1e300 is not reported wrapped
    if bad.any():
        pos = tuple(int(i) for i in np.argwhere(bad)[0]) if cur.ndim else ()
        where = f"current{format_index(pos)}" if pos else "current"
        raise InvalidProblem(
            f"{where} = {cur[pos].item()!r}: view index out of range (valid: -1 = not at any "
            f"view yet, or 0..{n_views - 1})"
        )
    return cur.astype(np.intp)


class Problem:
    """An active-classification problem.

    Parameters
    ----------
    likelihood : array-like of shape (n_views, n_outcomes, n_hypotheses), a sequence of
        per-view arrays of shape (n_outcomes_m, n_hypotheses), or an :class:`ObservationModel`
        ``likelihood[m, o, h] = P(outcome o at view m | h)``. Views with fewer outcomes are padded
        with zero-probability outcomes.
    prior : array-like of shape (n_hypotheses,), optional
        Default uniform. Must be non-negative and sum to 1 within ``PRIOR_TOL``.
    costs : None, array-like of shape (n_views,) or (n_views, n_views), optional
        ``None``: every view costs 1. ``(M,)``: view ``j`` costs ``costs[j]`` wherever the vehicle
        comes from. ``(M, M)``: ``costs[i, j]`` is the cost of view ``j`` right after view ``i``.
    start_costs : array-like of shape (n_views,), optional
        Cost of the first view. Default: 0 with a matrix ``costs``, otherwise the per-view cost.
    loss : array-like of shape (n_decisions, n_hypotheses), optional
        ``loss[d, h]``, the cost of deciding ``d`` when ``h`` is true; non-negative. Default:
        0/1 loss with one decision per hypothesis, kept implicit (no ``N x N`` matrix), so
        problems with many hypotheses fit in memory.
    hypotheses, views, decisions : sequence of str, optional
        Names used in tables and figures. Default ``h0, h1, ...``, ``v0, ...``; decisions default
        to the hypothesis names (the class names when ``classes`` is given) under the default
        loss, otherwise ``d0, ...``.
    allow_revisit : bool, default False
        Whether a view may be taken again (a repeated, conditionally independent noisy look).
    classes : array-like of int, shape (n_hypotheses,), optional
        The class of each hypothesis, ``classes[h]`` in ``0..C-1``, every class with at least
        one hypothesis: hypotheses that differ only in a nuisance (an unknown pose, a start
        view) share a class. The class is then what the problem is about: the default loss is
        the 0/1 loss on the class (``C`` decisions, ``loss[d, h] = [d != classes[h]]``, kept
        implicit), :func:`~activeclass.information_gain` and the information-gain planners
        measure ``I(C; O | b)`` by default, and :class:`~activeclass.policies.EC2` cuts edges
        between classes. Default: every hypothesis is its own class.
    class_names : sequence of str, optional
        The ``C`` class names (with ``classes`` only). Default ``c0, c1, ...``.

    Raises
    ------
    InvalidProblem
        Any argument of the wrong type, shape, dtype (complex, masked and object arrays are
        refused) or value; the message names the argument, the index and the value.

    Examples
    --------
    Two hypotheses, one view that reports the truth with probability 0.9:

    >>> import activeclass as ac
    >>> p = ac.Problem([[[0.9, 0.1], [0.1, 0.9]]], hypotheses=["mine", "rock"])
    >>> p.n_views, p.n_outcomes, p.n_hypotheses, p.n_decisions
    (1, 2, 2, 2)
    >>> p.decisions
    ('mine', 'rock')

    Grouped hypotheses: two classes, each seen in one of two poses; the decision is the class.

    >>> g = ac.Problem(np.full((1, 2, 4), 0.5), classes=[0, 0, 1, 1], class_names=["mine", "rock"])
    >>> g.n_hypotheses, g.n_classes, g.decisions
    (4, 2, ('mine', 'rock'))
    """

    __slots__ = (
        "_allow_revisit",
        "_class_names",
        "_class_order",
        "_class_starts",
        "_classes",
        "_decisions",
        "_dense_loss",
        "_hypotheses",
        "_ig_kernel",
        "_is_01",
        "_log_prior",
        "_loss",
        "_model",
        "_prior",
        "_start_costs",
        "_table",
        "_travel_costs",
        "_unit_costs",
        "_views",
    )

    def __init__(
        self,
        likelihood: ArrayLike | Sequence[ArrayLike] | ObservationModel,
        *,
        prior: ArrayLike | None = None,
        costs: ArrayLike | None = None,
        start_costs: ArrayLike | None = None,
        loss: ArrayLike | None = None,
        hypotheses: Sequence[str] | None = None,
        views: Sequence[str] | None = None,
        decisions: Sequence[str] | None = None,
        allow_revisit: bool = False,
        classes: ArrayLike | None = None,
        class_names: Sequence[str] | None = None,
    ) -> None:
        if isinstance(likelihood, ObservationModel) and not isinstance(
            likelihood, (np.ndarray, list, tuple)
        ):
            model: ObservationModel = likelihood
        else:
            model = TabularModel(likelihood)
        self._model = model
        self._table: TabularModel | None = model if isinstance(model, TabularModel) else None
        n, m = model.n_hypotheses, model.n_views
        if n < 1:
            raise InvalidProblem("likelihood: the hypothesis set is empty")
        if m < 1:
            raise InvalidProblem("likelihood: the view set is empty")
        check_table_size("likelihood", (m, m), f"the travel-cost matrix of {m} views")
        self._set_classes(classes, class_names, n)
        # what activeclass.information_gain hands the compiled kernel for its default target
        # (None: the numpy path; a grouped problem's default target is the class, not the table)
        self._ig_kernel = None if self._classes is not None else _ig_kernel_args(model)

        self._set_prior(prior, n)
        self._set_costs(costs, start_costs, m)
        n_dec = self._set_loss(loss, n)
        self._set_names(hypotheses, views, decisions, n, m, n_dec, loss is None)
        if not isinstance(allow_revisit, (bool, np.bool_)):
            raise InvalidProblem(
                f"allow_revisit = {allow_revisit!r}: expected True or False (a bool, so that "
                "'false' is not taken as true)"
            )
        self._allow_revisit = bool(allow_revisit)

    def _set_prior(self, prior: ArrayLike | None, n: int) -> None:
        """The prior (uniform when ``None``), checked, and its log."""
        if prior is None:
            pri = np.full(n, 1.0 / n)
        else:
            pri = as_float_array("prior", prior, ndim=1)
            if pri.shape != (n,):
                raise InvalidProblem(
                    f"prior: expected shape ({n},) to match {n} hypotheses, got {pri.shape}"
                )
            check_finite("prior", pri)
            check_nonnegative("prior", pri)
            total = float(pri.sum())
            if abs(total - 1.0) > PRIOR_TOL:
                raise InvalidProblem(
                    f"prior: sums to {total:.12g}, must sum to 1 within {PRIOR_TOL:g}"
                )
        self._prior = _readonly(pri)
        with np.errstate(divide="ignore"):
            self._log_prior = _readonly(np.log(pri))

    def _set_costs(self, costs: ArrayLike | None, start_costs: ArrayLike | None, m: int) -> None:
        """Travel costs ``(M,)`` (per view) or ``(M, M)`` (between views), and start costs."""
        self._unit_costs = costs is None
        if costs is None:
            travel = np.ones((m, m))
            start = np.ones(m)
        else:
            c = as_float_array("costs", costs, ndim=(1, 2))
            if c.ndim == 1:
                if c.shape != (m,):
                    raise InvalidProblem(
                        f"costs: expected shape ({m},) or ({m}, {m}), got {c.shape}"
                    )
                check_finite("costs", c)
                check_nonnegative("costs", c)
                check_magnitude("costs", c)
                travel = np.broadcast_to(c, (m, m)).copy()
                start = c.copy()
            else:
                if c.shape != (m, m):
                    raise InvalidProblem(
                        f"costs: expected shape ({m}, {m}) or ({m},), got {c.shape}"
                    )
                check_finite("costs", c)
                check_nonnegative("costs", c)
                check_magnitude("costs", c)
                travel = c
                start = np.zeros(m)
        if start_costs is not None:
            s = as_float_array("start_costs", start_costs, ndim=1)
            if s.shape != (m,):
                raise InvalidProblem(f"start_costs: expected shape ({m},), got {s.shape}")
            check_finite("start_costs", s)
            check_nonnegative("start_costs", s)
            check_magnitude("start_costs", s)
            start = s
        self._travel_costs = _readonly(travel)
        self._start_costs = _readonly(start)

    def _set_loss(self, loss: ArrayLike | None, n: int) -> int:
        """The loss (``None``: the implicit 0/1 loss) and whether it is 0/1; returns the number
        of decisions."""
        lo: NDArray[np.float64] | None = None
        if loss is not None:
            lo = as_float_array("loss", loss, ndim=2)
            if lo.shape[1] != n or lo.shape[0] < 1:
                raise InvalidProblem(
                    f"loss: expected shape (n_decisions, {n}) with n_decisions >= 1, got {lo.shape}"
                )
            check_finite("loss", lo)
            check_nonnegative("loss", lo)
            check_magnitude("loss", lo)
        self._loss = None if lo is None else _readonly(lo)
        self._dense_loss: NDArray[np.float64] | None = self._loss
        n_target = n if self._classes is None else len(self._class_starts)
        if lo is None:
            self._is_01 = True
        elif self._classes is None:
            self._is_01 = lo.shape[0] == n and bool(np.array_equal(lo, 1.0 - np.eye(n)))
        else:
            self._is_01 = lo.shape[0] == n_target and bool(
                np.array_equal(lo, self._class_01_loss())
            )
        return n_target if lo is None else int(lo.shape[0])

    def _set_names(
        self,
        hypotheses: Sequence[str] | None,
        views: Sequence[str] | None,
        decisions: Sequence[str] | None,
        n: int,
        m: int,
        n_dec: int,
        default_loss: bool,
    ) -> None:
        """Names of hypotheses, views and decisions (decisions default to the hypotheses, or
        the classes, under the implicit loss)."""
        self._hypotheses = check_names("hypotheses", hypotheses, n, "h")
        self._views = check_names("views", views, m, "v")
        if decisions is None and default_loss:
            self._decisions = self._hypotheses if self._class_names is None else self._class_names
        else:
            self._decisions = check_names("decisions", decisions, n_dec, "d")

    def _set_classes(
        self, classes: ArrayLike | None, class_names: Sequence[str] | None, n: int
    ) -> None:
        """Validate ``classes`` / ``class_names`` (:func:`activeclass._classes.check_classes`)
        and keep the class order for grouped sums."""
        self._classes: NDArray[np.intp] | None = None
        self._class_names: tuple[str, ...] | None = None
        self._class_order: NDArray[np.intp] | None = None
        self._class_starts: NDArray[np.intp] = np.arange(n, dtype=np.intp)
        checked = check_classes(classes, class_names, n)
        if checked is None:
            return
        cls, names = checked
        counts = np.bincount(cls, minlength=len(names))
        self._classes = _readonly(cls)
        self._class_names = names
        order = np.argsort(cls, kind="stable").astype(np.intp)
        self._class_order = None if bool(np.array_equal(order, np.arange(n))) else _readonly(order)
        self._class_starts = _readonly(
            np.concatenate(([0], np.cumsum(counts)[:-1])).astype(np.intp)
        )

    def _class_01_loss(self) -> NDArray[np.float64]:
        """The dense ``(C, N)`` 0/1 loss on the class (grouped problems)."""
        assert self._classes is not None  # internal: grouped problems only
        c = len(self._class_starts)
        out: NDArray[np.float64] = (np.arange(c)[:, None] != self._classes[None, :]).astype(
            np.float64
        )
        return out

    # -- classes -------------------------------------------------------------------------
    @property
    def classes(self) -> NDArray[np.intp] | None:
        """Read-only ``(N,)`` class index of each hypothesis, or None (each its own class)."""
        return self._classes

    @property
    def has_classes(self) -> bool:
        """Whether hypotheses are grouped into classes (``classes`` was given)."""
        return self._classes is not None

    @property
    def n_classes(self) -> int:
        """Number of classes ``C`` (``N`` when every hypothesis is its own class)."""
        return len(self._class_starts)

    @property
    def class_names(self) -> tuple[str, ...]:
        """Class names (the hypothesis names when every hypothesis is its own class)."""
        return self._hypotheses if self._class_names is None else self._class_names

    def class_of(self, hypotheses: ArrayLike) -> NDArray[np.intp]:
        """Class index of each of ``hypotheses`` (valid indices, not checked: a fast path)."""
        h = np.asarray(hypotheses, dtype=np.intp)
        return h if self._classes is None else self._classes[h]

    def class_probs(self, probs: NDArray[np.float64]) -> NDArray[np.float64]:
        """Class masses ``b(c) = sum_{h in c} b(h)`` of probabilities ``(..., N)``: ``(..., C)``.

        Elementwise sums along the last axis (no BLAS), so a row's masses do not depend on its
        batch. Ungrouped problems return ``probs`` itself.
        """
        if self._classes is None:
            return probs
        p = probs if self._class_order is None else probs[..., self._class_order]
        out: NDArray[np.float64] = np.add.reduceat(p, self._class_starts, axis=-1)
        return out

    # -- sizes and arrays --------------------------------------------------------------------
    @property
    def model(self) -> ObservationModel:
        """The observation model every planner goes through."""
        return self._model

    @property
    def n_hypotheses(self) -> int:
        """Number of hypotheses ``N``."""
        return int(self._model.n_hypotheses)

    @property
    def n_views(self) -> int:
        """Number of views ``M``."""
        return int(self._model.n_views)

    @property
    def n_outcomes(self) -> int:
        """Number of outcomes ``O`` per view of an enumerable model, 0 otherwise (ask
        :attr:`enumerable`, not this number, whether outcomes can be listed)."""
        return int(self._model.n_outcomes)

    @property
    def enumerable(self) -> bool:
        """Whether the model's outcomes can be listed (its declared ``enumerable``; see
        :func:`activeclass.observation.is_enumerable` for the default)."""
        return is_enumerable(self._model)

    @property
    def outcome_shape(self) -> tuple[int, ...] | None:
        """Shape of one outcome (``()`` for an integer outcome), ``None`` when the model does
        not say (:func:`activeclass.observation.outcome_shape`)."""
        return outcome_shape(self._model)

    @property
    def n_decisions(self) -> int:
        """Number of decisions ``D`` (``C`` under the default loss of a grouped problem)."""
        return self.n_classes if self._loss is None else int(self._loss.shape[0])

    @property
    def is_tabular(self) -> bool:
        """Whether the model is an explicit likelihood table (``problem.likelihood`` exists)."""
        return isinstance(self._model, TabularModel)

    @property
    def likelihood(self) -> NDArray[np.float64]:
        """Read-only ``(M, O, N)`` likelihood table (tabular models only)."""
        if not isinstance(self._model, TabularModel):
            raise InvalidProblem(
                f"likelihood: this problem's model is a {type(self._model).__name__}, not a table; "
                "compile it first (e.g. FeatureModel.to_problem())"
            )
        return self._model.likelihood

    def tabular(self) -> TabularModel:
        """The observation model as a table, for planners that enumerate outcomes.

        A tabular model is returned as is; an :attr:`enumerable` model is compiled once
        (:func:`activeclass.observation.tabulate`: its ``to_tabular()``, e.g. an
        all-categorical :class:`~activeclass.models.FeatureModel`) and cached. Outcome ``o`` of
        the table is the model's ``o``-th enumerated outcome; planners use the table only to
        score views from beliefs, so episodes keep the model's own outcomes.

        Raises
        ------
        InvalidProblem
            The model's outcomes are not enumerable.
        LimitExceeded
            The model refuses a table this big.
        """
        if self._table is None:
            self._table = tabulate(self._model)
        return self._table

    def tabular_reason(self) -> str | None:
        """``None`` when :meth:`tabular` gives a table, else why not (the error it raises).

        What a policy's :meth:`~activeclass.policies.Policy.supports` reads when it enumerates
        outcomes; a successful compile is cached as :meth:`tabular` caches it.
        """
        try:
            self.tabular()
        except (InvalidProblem, LimitExceeded) as exc:
            return str(exc)
        return None

    @property
    def prior(self) -> NDArray[np.float64]:
        """Read-only ``(N,)`` prior."""
        return self._prior

    @property
    def log_prior(self) -> NDArray[np.float64]:
        """Log of the prior, shape ``(N,)``."""
        return self._log_prior

    @property
    def loss(self) -> NDArray[np.float64]:
        """Read-only ``(D, N)`` loss matrix ``loss[d, h]``.

        For the default 0/1 loss (on the hypothesis, or on the class of a grouped problem) the
        matrix is built on first use (and kept), within :data:`MAX_DENSE_LOSS_ELEMENTS`; code
        that may meet many hypotheses uses :meth:`decision_loss` and :attr:`is_01_loss` instead.

        Raises
        ------
        LimitExceeded
            The implicit 0/1 loss would need more than ``MAX_DENSE_LOSS_ELEMENTS`` elements.
        """
        if self._dense_loss is None:
            n, d = self.n_hypotheses, self.n_decisions
            if d * n > MAX_DENSE_LOSS_ELEMENTS:
                raise LimitExceeded(
                    f"loss: the default 0/1 loss of {n} hypotheses is implicit; a dense {d} x {n} "
                    f"matrix has {d * n} elements, beyond the limit MAX_DENSE_LOSS_ELEMENTS = "
                    f"{MAX_DENSE_LOSS_ELEMENTS} (use decision_loss(), or raise "
                    "activeclass.problem.MAX_DENSE_LOSS_ELEMENTS)"
                )
            dense = 1.0 - np.eye(n) if self._classes is None else self._class_01_loss()
            self._dense_loss = _readonly(dense)
        return self._dense_loss

    @property
    def has_default_loss(self) -> bool:
        """True when ``loss`` was left at its default (the implicit 0/1 loss)."""
        return self._loss is None

    def decision_loss(self, decisions: ArrayLike, hypotheses: ArrayLike) -> NDArray[np.float64]:
        """``loss[decisions, hypotheses]`` elementwise (broadcast), without a dense 0/1 matrix.

        Parameters
        ----------
        decisions, hypotheses : int array-likes of broadcastable shapes
            Valid decision and hypothesis indices (not checked: an internal fast path).
        """
        d = np.asarray(decisions, dtype=np.intp)
        h = np.asarray(hypotheses, dtype=np.intp)
        if self._loss is None:
            return (d != self.class_of(h)).astype(np.float64)
        out: NDArray[np.float64] = self._loss[d, h]
        return out

    @property
    def is_01_loss(self) -> bool:
        """Whether the loss is the 0/1 loss on the target: the hypothesis, or the class of a
        grouped problem (its risk of deciding ``d`` is then ``1 - b(d)``)."""
        return self._is_01

    @property
    def travel_costs(self) -> NDArray[np.float64]:
        """Read-only ``(M, M)``: ``travel_costs[i, j]`` = cost of view ``j`` right after ``i``."""
        return self._travel_costs

    @property
    def start_costs(self) -> NDArray[np.float64]:
        """Read-only ``(M,)`` cost of each view when it is the first one."""
        return self._start_costs

    @property
    def has_unit_costs(self) -> bool:
        """True when ``costs`` was left at its default (every view costs 1)."""
        return self._unit_costs

    @property
    def hypotheses(self) -> tuple[str, ...]:
        """Hypothesis names."""
        return self._hypotheses

    @property
    def views(self) -> tuple[str, ...]:
        """View names."""
        return self._views

    @property
    def decisions(self) -> tuple[str, ...]:
        """Decision names."""
        return self._decisions

    @property
    def allow_revisit(self) -> bool:
        """Whether a view may be taken again."""
        return self._allow_revisit

    # -- helpers -----------------------------------------------------------------------------
    def initial_belief(self, n_batch: int | None = None) -> Belief:
        """The prior as a :class:`~activeclass.Belief`, of shape ``(N,)`` or ``(n_batch, N)``."""
        if n_batch is None:
            return Belief.from_normalized(self._log_prior)
        if isinstance(n_batch, bool) or not isinstance(n_batch, (int, np.integer)) or n_batch < 1:
            raise InvalidProblem(f"n_batch: expected a positive integer, got {n_batch!r}")
        check_batch_elements("n_batch", int(n_batch), self.n_hypotheses)
        return Belief.from_normalized(
            np.broadcast_to(self._log_prior, (int(n_batch), self.n_hypotheses))
        )

    def step_cost(self, current: ArrayLike, view: ArrayLike) -> NDArray[np.float64]:
        """Cost of taking ``view`` from ``current`` (``-1`` = not yet at any view), vectorized."""
        cur = _current_views(current, self.n_views)
        nxt = as_index_array("view", view, self.n_views, what="view")
        try:
            np.broadcast_shapes(cur.shape, nxt.shape)
        except ValueError:
            raise InvalidProblem(
                f"current, view: shapes {cur.shape} and {nxt.shape} do not broadcast "
                "(give one view per current view, or a scalar)"
            ) from None
        at_start = cur < 0
        return np.where(
            at_start, self._start_costs[nxt], self._travel_costs[np.maximum(cur, 0), nxt]
        )

    def step_costs_from(self, current: ArrayLike) -> NDArray[np.float64]:
        """Cost of every view from each of ``B`` current views (``-1`` = not yet at any view).

        Returns
        -------
        ndarray of shape (B, M)
            Row ``b`` is ``start_costs`` when ``current[b] == -1``, else
            ``travel_costs[current[b]]``.
        """
        cur = _current_views(current, self.n_views).reshape(-1)
        return np.where(
            (cur < 0)[:, None], self._start_costs[None, :], self._travel_costs[np.maximum(cur, 0)]
        )

    def path_cost(self, views: Sequence[int] | ArrayLike) -> float:
        """Total cost of taking ``views`` in order from the start."""
        v = as_index_array("views", views, self.n_views, what="view").ravel()
        if v.size == 0:
            return 0.0
        return float(self._start_costs[v[0]] + self._travel_costs[v[:-1], v[1:]].sum())

    def with_prior(self, prior: ArrayLike) -> Problem:
        """A copy of this problem with another prior."""
        return Problem(
            self._model,
            prior=prior,
            costs=None if self._unit_costs else self._travel_costs,
            start_costs=self._start_costs,
            loss=self._loss,
            hypotheses=self._hypotheses,
            views=self._views,
            decisions=self._decisions,
            allow_revisit=self._allow_revisit,
            classes=self._classes,
            class_names=self._class_names,
        )

    def __getstate__(self) -> tuple[dict[str, Any] | None, dict[str, Any]]:
        # _ig_kernel refers to the model's kernel cache and to this process's kernel: rebuilt
        # on unpickling (another process may have no kernel, or ACTIVECLASS_NO_KERNEL set).
        # object.__getstate__ gives (__dict__ or None, every slot of the MRO) for slotted classes.
        state: tuple[dict[str, Any] | None, dict[str, Any]] = object.__getstate__(self)  # type: ignore[assignment]
        return state[0], {**state[1], "_ig_kernel": None}

    def __setstate__(self, state: tuple[dict[str, Any] | None, dict[str, Any]]) -> None:
        inst, slots = state
        if inst:
            vars(self).update(inst)
        for name, value in slots.items():
            object.__setattr__(self, name, value)
        self._ig_kernel = None if self._classes is not None else _ig_kernel_args(self._model)

    def __repr__(self) -> str:
        grouped = f"n_classes={self.n_classes}, " if self._classes is not None else ""
        return (
            f"Problem(n_hypotheses={self.n_hypotheses}, {grouped}n_views={self.n_views}, "
            f"n_outcomes={self.n_outcomes}, n_decisions={self.n_decisions}, "
            f"model={type(self._model).__name__}, allow_revisit={self._allow_revisit})"
        )
