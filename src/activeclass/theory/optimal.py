"""Exact optimal policies for small active-classification problems, and the adaptivity gap.

The problem (Hollinger, Mitra and Sukhatme 2010, Problem 1) is to minimize the expected cost of
observation subject to a loss target. The solvers here use the per-path rule: **stop as soon as
the posterior Bayes risk is at most tau** (for a noiseless problem and ``tau = 0``, also stop
once no view can shrink the version space: the target of Section 3.1 when the views cannot
separate every hypothesis). For ``tau = 0`` this is the paper's Problem 1 exactly. The paper's
constraint on the *expected* loss, ``l(pi) <= tau``, would need a Lagrangian relaxation and
possibly randomized policies; it is not offered. Each view is taken at most once (revisits are
ignored even if the problem allows them).

* ``adaptive=True``: the optimal policy tree, by dynamic programming over observation
  histories, memoized. For noiseless problems the state is the version space (a bit mask, with
  the current view under a travel matrix); otherwise it is the posterior together with the
  views still available that could change it (views that cannot change the posterior are never
  worth their cost and are pruned). For ``tau = 0`` the DP is a branch and bound with
  admissible bounds: ``H(component) min_j c_j / log O_j`` (each view reveals at most
  ``log O_j`` nats) and, noiseless, ``c_min`` times the O-ary Huffman length of the component
  distribution (a noiseless policy is a prefix code); components join hypotheses that share a
  zero-loss decision. This is what makes the theorem's N = 32 instance and noiseless problems
  with 60 hypotheses and 200 views solve in well under a second.
* ``adaptive=False``: the cheapest fixed set of views, all taken, after which the target holds
  on every path (the paper's non-adaptive policy). For ``tau = 0`` and costs that do not
  depend on the previous view, this is a set cover over the pairs of hypotheses that must be
  told apart with certainty, solved exactly by ``scipy.optimize.milp``; otherwise exhaustive
  search over subsets. The result also carries the cheapest fixed **ordering** that stops as
  soon as the target is met (the second non-adaptive variant), when it is within limits.
* ``budget=B``: the dual of the paper's footnote: minimum expected loss with travel cost at
  most ``B`` on every path, adaptive (DP) or fixed set (exhaustive).

This module is the front door and packages the results; the searches live in
``_dp`` (adaptive), ``_fixed`` (fixed sets and orderings) and ``_search`` (the
pieces they share with :func:`~activeclass.theory.bounds`).

Limits (refused with :class:`~activeclass.LimitExceeded` and a message):

* adaptive, noiseless: at most 63 hypotheses and ``max_states`` DP states;
* adaptive, noisy: at most 62 views and ``max_states`` DP states (the state space grows as
  ``(O + 1)^M``; with ``tau > 0`` no bound prunes it);
* fixed set by exhaustive search: at most :data:`MAX_EXHAUSTIVE_VIEWS` views;
* fixed ordering: ``tau = 0`` at most :data:`MAX_ORDERING_VIEWS` views (DP over subsets);
  ``tau > 0`` at most :data:`MAX_PERMUTATION_VIEWS` views (the target is not monotone along a
  path, so orderings are searched by branch and bound).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from activeclass.errors import InvalidProblem, LimitExceeded
from activeclass.policies.base import Policy
from activeclass.problem import Problem
from activeclass.theory._dp import solve_adaptive
from activeclass.theory._fixed import (
    MAX_EXHAUSTIVE_VIEWS,
    MAX_ORDERING_VIEWS,
    MAX_PERMUTATION_VIEWS,
    cheapest_fixed_set,
    ordering_bnb,
    ordering_dp,
    set_outcome,
)
from activeclass.theory._target import Target, cost_structure
from activeclass.theory.tree import (
    FixedSequencePolicy,
    OptimalTreePolicy,
    PolicyNode,
    evaluate_exactly,
)

__all__ = [
    "MAX_EXHAUSTIVE_VIEWS",
    "MAX_ORDERING_VIEWS",
    "MAX_PERMUTATION_VIEWS",
    "AdaptivityGap",
    "OptimalResult",
    "adaptivity_gap",
    "optimal_ordering",
    "optimal_policy",
]


@dataclass(frozen=True, eq=False)
class OptimalResult:
    """An exact optimum.

    Attributes
    ----------
    kind : str
        ``"adaptive"`` (policy tree), ``"fixed-set"`` (all views of ``views`` taken) or
        ``"fixed-order"`` (``views`` in order, stopping once the target is met).
    expected_cost, expected_loss : float
        Expected travel cost and expected final Bayes risk.
    tau, budget : float or None
        The target that was optimized (``budget`` set: minimum loss within the budget).
    tree : PolicyNode or None
        The policy tree (every kind has one: a fixed set's tree branches only on outcomes).
    views : tuple of int or None
        The fixed set (in the order it is taken) or the ordering.
    ordering : OptimalResult or None
        For ``kind="fixed-set"``: the cheapest fixed ordering, when computed.
    ordering_note : str
        Why ``ordering`` is missing, if it is.
    n_states : int
        DP states (or subsets) examined.
    target : str
        What "target met" means here.
    """

    kind: str
    expected_cost: float
    expected_loss: float
    tau: float | None
    budget: float | None
    tree: PolicyNode | None
    views: tuple[int, ...] | None
    problem: Problem = field(repr=False)
    ordering: OptimalResult | None = None
    ordering_note: str = ""
    n_states: int = 0
    target: str = ""

    def policy(self, name: str | None = None) -> Policy:
        """A harness policy that executes this result (``ac.evaluate(problem, [result.policy()],
        max_views=problem.n_views)``)."""
        if self.kind == "adaptive":
            assert self.tree is not None
            return OptimalTreePolicy(self.tree, name=name or "optimal-adaptive")
        assert self.views is not None
        if self.kind == "fixed-set":
            return FixedSequencePolicy(self.views, tau=None, name=name or "optimal-fixed-set")
        return FixedSequencePolicy(
            self.views,
            tau=self.tau if self.tau is not None else 0.0,
            name=name or "optimal-fixed-order",
        )

    def summary(self) -> str:
        """A one-paragraph description of the result."""
        goal = (
            f"minimum expected loss with travel cost <= {self.budget:g}"
            if self.budget is not None
            else f"minimum expected cost; target: {self.target}"
        )
        lines = [
            f"{self.kind} optimum ({goal})",
            f"  expected cost {self.expected_cost:.6g}, expected loss {self.expected_loss:.6g}",
        ]
        if self.views is not None:
            names = ", ".join(self.problem.views[v] for v in self.views)
            lines.append(f"  views: [{names}]")
        if self.ordering is not None:
            lines.append(
                f"  fixed ordering (second non-adaptive variant): expected cost "
                f"{self.ordering.expected_cost:.6g}, order "
                f"[{', '.join(self.problem.views[v] for v in self.ordering.views or ())}]"
            )
        elif self.kind == "fixed-set" and self.ordering_note:
            lines.append(f"  fixed ordering: not computed ({self.ordering_note})")
        return "\n".join(lines)

    def __str__(self) -> str:
        out = self.summary()
        if self.tree is not None and self.kind == "adaptive":
            out += "\n" + self.tree.format(self.problem)
        return out


# -- the fixed ordering and the fixed set as results ------------------------------------------


def optimal_ordering(problem: Problem, *, tau: float = 0.0) -> OptimalResult:
    """The cheapest fixed ordering of views, followed until the target is met on each path.

    The second non-adaptive variant: the order is chosen in advance, but each path stops as soon
    as its posterior meets the target. For ``tau = 0`` the target, once met, stays met along a
    path, so the probability that a path is still running after the views ``A`` depends only on
    the set ``A`` and a DP over subsets is exact (with the last view in the state under a
    travel matrix). For ``tau > 0`` a later outcome can push the risk back above ``tau``, so
    orderings are searched exhaustively by branch and bound.

    Raises
    ------
    LimitExceeded
        Beyond :data:`MAX_ORDERING_VIEWS` (``tau = 0``) or :data:`MAX_PERMUTATION_VIEWS` views.
    InfeasibleTarget
        When even all views leave the target unmet on some path.
    """
    target = Target(problem, tau)
    m = problem.n_views
    matrix, per_view = cost_structure(problem)
    if target.tau == 0.0:
        if m > MAX_ORDERING_VIEWS:
            raise LimitExceeded(
                f"n_views = {m}: the fixed-ordering DP runs over 2^M subsets, refused beyond "
                f"{MAX_ORDERING_VIEWS} views"
            )
        order, cost, n_states = ordering_dp(problem, target, matrix, per_view)
        return _ordering_result(problem, target, order, cost, n_states)
    if m > MAX_PERMUTATION_VIEWS:
        raise LimitExceeded(
            f"n_views = {m}: with tau > 0 the fixed ordering is found by searching permutations, "
            f"refused beyond {MAX_PERMUTATION_VIEWS} views"
        )
    order, cost, n_states = ordering_bnb(problem, target)
    return _ordering_result(problem, target, order, cost, n_states)


def _ordering_result(
    problem: Problem, target: Target, order: tuple[int, ...], cost: float, n_states: int
) -> OptimalResult:
    ev = evaluate_exactly(
        problem, FixedSequencePolicy(order, tau=target.tau), tau=target.tau, max_nodes=1 << 20
    )
    return OptimalResult(
        kind="fixed-order",
        expected_cost=float(ev.expected_cost),
        expected_loss=float(ev.expected_loss),
        tau=target.tau,
        budget=None,
        tree=ev.tree,
        views=order,
        problem=problem,
        n_states=n_states,
        target=target.describe(),
    )


def _fixed_set(
    problem: Problem,
    target: Target,
    budget: float | None,
    *,
    with_ordering: bool,
    time_limit: float = 60.0,
) -> OptimalResult:
    """The cheapest fixed set as a result: its cost, loss, tree (up to 10 views) and, unless
    under a budget, the cheapest fixed ordering when it is within limits."""
    views, n_states = cheapest_fixed_set(problem, target, budget, time_limit)
    cost = problem.path_cost(views) if views else 0.0
    _, loss = set_outcome(problem, target, views)
    tree = (
        evaluate_exactly(
            problem, FixedSequencePolicy(views, tau=None), tau=None, max_nodes=1 << 20
        ).tree
        if len(views) <= 10
        else None
    )
    ordering: OptimalResult | None = None
    note = ""
    if with_ordering and budget is None:
        try:
            ordering = optimal_ordering(problem, tau=target.tau)
        except LimitExceeded as exc:
            note = str(exc)
    elif budget is not None:
        note = "not defined under a budget"
    return OptimalResult(
        kind="fixed-set",
        expected_cost=float(cost),
        expected_loss=float(loss),
        tau=None if budget is not None else target.tau,
        budget=budget,
        tree=tree,
        views=views,
        problem=problem,
        ordering=ordering,
        ordering_note=note,
        n_states=n_states,
        target=target.describe(),
    )


# -- the entry points ---------------------------------------------------------------------------


def optimal_policy(
    problem: Problem,
    *,
    tau: float = 0.0,
    adaptive: bool = True,
    budget: float | None = None,
    max_states: int = 500_000,
    ordering: bool = True,
    time_limit: float = 60.0,
) -> OptimalResult:
    """The exact optimal policy of a small problem (see the module docstring for semantics).

    Parameters
    ----------
    problem : Problem
        A tabular problem with unit, per-view or travel-matrix costs.
    tau : float, default 0.0
        Per-path target on the posterior Bayes risk (ignored when ``budget`` is given).
    adaptive : bool, default True
        Policy tree (``True``) or fixed set (``False``; the result's ``ordering`` holds the
        cheapest fixed ordering when it is within limits).
    budget : float, optional
        Minimize the expected loss subject to travel cost at most ``budget`` on every path.
    max_states : int, default 500000
        Refuse (``LimitExceeded``) adaptive problems that need more DP states.
    ordering : bool, default True
        With ``adaptive=False``, also compute the cheapest fixed ordering.
    time_limit : float, default 60
        Seconds the set-cover MILP may take to prove optimality (``LimitExceeded`` after).

    Returns
    -------
    OptimalResult

    Raises
    ------
    InfeasibleTarget
        The target cannot be met on every path even after every view (or nothing fits the
        budget).
    LimitExceeded
        The instance is beyond the documented limits.

    Examples
    --------
    The adaptivity-gap theorem's instance with 8 hypotheses: binary search takes 3 views, a
    fixed set needs all 7.

    >>> from activeclass.theory import binary_search_instance
    >>> p = binary_search_instance(8)
    >>> optimal_policy(p).expected_cost
    3.0
    >>> optimal_policy(p, adaptive=False).expected_cost
    7.0
    """
    if budget is not None:
        budget = float(budget)
        if not np.isfinite(budget) or budget < 0:
            raise InvalidProblem(f"budget = {budget!r}: must be finite and >= 0")
    if (
        isinstance(max_states, bool)
        or not isinstance(max_states, (int, np.integer))
        or (max_states < 1)
    ):
        raise InvalidProblem(f"max_states = {max_states!r}: expected a positive integer")
    target = Target(problem, tau)
    if adaptive:
        cost, loss, tree, n_states = solve_adaptive(problem, target, budget, int(max_states))
        return OptimalResult(
            kind="adaptive",
            expected_cost=cost,
            expected_loss=loss,
            tau=None if budget is not None else target.tau,
            budget=budget,
            tree=tree,
            views=None,
            problem=problem,
            n_states=n_states,
            target=target.describe(),
        )
    return _fixed_set(problem, target, budget, with_ordering=ordering, time_limit=time_limit)


@dataclass(frozen=True)
class AdaptivityGap:
    """Cost of the best non-adaptive policies relative to the best adaptive one.

    Attributes
    ----------
    adaptive_cost : float
    fixed_set_cost : float
        The paper's non-adaptive policy: a set chosen in advance and all taken.
    fixed_order_cost : float or None
        The second variant: an ordering chosen in advance, stopped once the target is met
        (``None`` when beyond its limits; see ``fixed_order_note``).
    gap_fixed_set, gap_fixed_order : float or None
        ``fixed_set_cost / adaptive_cost`` and ``fixed_order_cost / adaptive_cost`` (``1.0``
        when both costs are 0).
    """

    adaptive_cost: float
    fixed_set_cost: float
    fixed_order_cost: float | None
    gap_fixed_set: float
    gap_fixed_order: float | None
    tau: float
    fixed_order_note: str = ""

    def __str__(self) -> str:
        lines = [
            f"adaptivity gap at tau = {self.tau:g}",
            f"  optimal adaptive expected cost:          {self.adaptive_cost:.6g}",
            f"  optimal fixed set (all taken):           {self.fixed_set_cost:.6g}"
            f"  gap {self.gap_fixed_set:.4g}",
        ]
        if self.fixed_order_cost is not None:
            lines.append(
                f"  optimal fixed ordering (stop at target): {self.fixed_order_cost:.6g}"
                f"  gap {self.gap_fixed_order:.4g}"
            )
        else:
            lines.append(f"  optimal fixed ordering: not computed ({self.fixed_order_note})")
        return "\n".join(lines)


def _ratio(a: float, b: float) -> float:
    if b == 0.0:
        return 1.0 if a == 0.0 else math.inf
    return a / b


def adaptivity_gap(
    problem: Problem, tau: float = 0.0, *, max_states: int = 500_000
) -> AdaptivityGap:
    """``c(fixed set) / c(adaptive)`` and ``c(fixed ordering) / c(adaptive)`` at target ``tau``.

    >>> from activeclass.theory import binary_search_instance
    >>> g = adaptivity_gap(binary_search_instance(8))
    >>> g.adaptive_cost, g.fixed_set_cost, g.gap_fixed_set
    (3.0, 7.0, 2.333)
    """
    ad = optimal_policy(problem, tau=tau, adaptive=True, max_states=max_states)
    fx = optimal_policy(problem, tau=tau, adaptive=False)
    fo = fx.ordering
    return AdaptivityGap(
        adaptive_cost=ad.expected_cost,
        fixed_set_cost=fx.expected_cost,
        fixed_order_cost=None if fo is None else fo.expected_cost,
        gap_fixed_set=_ratio(fx.expected_cost, ad.expected_cost),
        gap_fixed_order=None if fo is None else _ratio(fo.expected_cost, ad.expected_cost),
        tau=float(tau),
        fixed_order_note=fx.ordering_note,
    )
