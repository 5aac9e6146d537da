"""Baselines: random views, a given ordering, and views sorted by a user score."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from activeclass._validation import as_float_array, as_index_array, check_finite
from activeclass.belief import Belief
from activeclass.errors import InvalidProblem
from activeclass.policies.base import Policy, StepContext
from activeclass.problem import Problem

__all__ = ["FixedOrder", "OrderedPolicy", "Random", "SortedBy"]


class Random(Policy):
    """Uniformly at random among the available views (the paper's baseline).

    The ``k``-th available view (in index order) is taken with ``k = floor(u * n_available)``,
    ``u`` the episode's uniform number for the step.
    """

    name = "random"
    stochastic = True

    def __init__(self) -> None:
        self._rng: np.random.Generator | None = None

    def reset(self, problem: Problem, *, rng: np.random.Generator) -> None:
        self._rng = rng

    def select_batch(self, problem: Problem, belief: Belief, ctx: StepContext) -> NDArray[np.intp]:
        avail = ctx.available
        count = avail.sum(axis=1)
        k = np.minimum((ctx.u * count).astype(np.intp), np.maximum(count - 1, 0))
        # index of the (k+1)-th True in each row
        rank = np.cumsum(avail, axis=1) - 1
        hit = avail & (rank == k[:, None])
        out = np.argmax(hit, axis=1).astype(np.intp)
        out[count == 0] = -1
        return out

    def _single_u(self) -> float:
        if self._rng is None:
            raise InvalidProblem("Random: call reset(problem, rng=...) before select")
        return float(self._rng.random())


class OrderedPolicy(Policy):
    """Takes views in a precomputed order, skipping those not available; stops when none is.

    With revisits allowed the order is followed step by step and cyclically
    (``order[step % len(order)]``; entries may repeat a view), and the episode stops when that
    entry is not available. Subclasses set ``self.order`` in :meth:`reset` through
    :meth:`_set_order`, which also sets :attr:`may_stop` (true with revisits, or when the order
    leaves views out).
    """

    order: NDArray[np.intp] | None = None

    def _set_order(self, problem: Problem, order: NDArray[np.intp]) -> None:
        self.order = order
        self.may_stop = problem.allow_revisit or np.unique(order).size < problem.n_views

    def select_batch(self, problem: Problem, belief: Belief, ctx: StepContext) -> NDArray[np.intp]:
        order = self.order
        if order is None:
            raise InvalidProblem(f"{self.name}: call reset(problem, rng=...) before select")
        if problem.allow_revisit:
            v = np.full(ctx.n_batch, order[ctx.step % order.size], dtype=np.intp)
            v[~ctx.available[np.arange(ctx.n_batch), v]] = -1
            return v
        ok = ctx.available[:, order]  # (B, len(order))
        first = np.argmax(ok, axis=1)
        out = order[first].astype(np.intp)
        out[~ok.any(axis=1)] = -1
        return out


class FixedOrder(OrderedPolicy):
    """A given ordering of views, e.g. the order the data arrived in (``fixed``).

    Parameters
    ----------
    order : sequence of int, optional
        Views in the order to take them; default ``0, 1, ..., M-1``. Views left out are never
        taken; the episode stops when the order is exhausted.
    name : str, default "fixed"
    """

    def __init__(
        self, order: Sequence[int] | ArrayLike | None = None, *, name: str = "fixed"
    ) -> None:
        self._given = None if order is None else np.asarray(order)
        self.name = name

    def reset(self, problem: Problem, *, rng: np.random.Generator) -> None:
        if self._given is None:
            self._set_order(problem, np.arange(problem.n_views, dtype=np.intp))
        else:
            order = as_index_array("order", self._given, problem.n_views, what="view").ravel()
            if order.size == 0:
                raise InvalidProblem("order: give at least one view")
            if not problem.allow_revisit and np.unique(order).size != order.size:
                raise InvalidProblem(
                    f"order: {order.tolist()} repeats a view, but the problem does not allow revisits"
                )
            self._set_order(problem, order)


class SortedBy(OrderedPolicy):
    """Views sorted once by a user score, e.g. distance or view angle (``sorted``).

    Parameters
    ----------
    key : array-like of shape (M,), or callable ``key(problem) -> (M,)``
        The score of each view.
    descending : bool, default True
        Highest score first (``False`` for e.g. minimum distance first). Ties keep index order.
    name : str, default "sorted"
    """

    def __init__(
        self,
        key: ArrayLike | Callable[[Problem], ArrayLike],
        *,
        descending: bool = True,
        name: str = "sorted",
    ) -> None:
        self.key = key
        self.descending = descending
        self.name = name

    def reset(self, problem: Problem, *, rng: np.random.Generator) -> None:
        raw = self.key(problem) if callable(self.key) else self.key
        score = as_float_array("key", raw, ndim=1)
        if score.shape != (problem.n_views,):
            raise InvalidProblem(
                f"key: expected one score per view, shape ({problem.n_views},), got {score.shape}"
            )
        check_finite("key", score)
        self._set_order(
            problem,
            np.argsort(-score if self.descending else score, kind="stable").astype(np.intp),
        )
