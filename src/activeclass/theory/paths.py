"""Path-constrained informative planning: recursive greedy (Chekuri and Pal, FOCS 2005; Singh,
Krause, Guestrin and Kaiser, JAIR 2009), exhaustive search and greedy-by-ratio.

A path is a sequence of views ``start = v_0, v_1, ..., v_k`` whose travel cost
``sum_i d(v_{i-1}, v_i)`` is at most the budget ``B``; its value is the information gain
``F(A) = I(H; O_A)`` of the set of views on it (the start is observed). The travel costs must be
a metric: :func:`metric_closure` checks the triangle inequality and otherwise replaces ``d`` by
its shortest-path closure (moving along a shortest path passes intermediate views without
observing them).

Recursive greedy with recursion depth ``i`` tries every middle view ``v`` and every split of the
budget, plans the first half recursively, then the second half recursively given what the first
half observes. With ``i = ceil(log2 k)`` (``k`` the number of views on an optimal path) and all
integer budget splits it guarantees

.. math:: F(A_{rg}) \\ge \\frac{F(A_{opt})}{1 + \\lceil \\log_2 k \\rceil}

for monotone submodular ``F`` (Chekuri and Pal's bound; the paper quotes ``F(A_opt) /
log|A_opt|``). Its running time is quasi-polynomial, ``O((M B)^i)`` evaluations of ``F``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from activeclass.errors import InvalidProblem, LimitExceeded
from activeclass.problem import Problem

__all__ = [
    "PathResult",
    "exhaustive_path",
    "greedy_ratio_path",
    "metric_closure",
    "recursive_greedy",
]

_EPS = 1e-9


@dataclass(frozen=True)
class PathResult:
    """A planned path.

    Attributes
    ----------
    path : tuple of int
        Views in visiting order, starting at the start view.
    value : float
        ``F`` of the set of views on the path (nats for information gain).
    cost : float
        Travel cost of the path under the (closed) metric.
    method : str
    n_evaluations : int
        Distinct sets ``F`` was evaluated on.
    """

    path: tuple[int, ...]
    value: float
    cost: float
    method: str
    n_evaluations: int = 0


def metric_closure(costs: NDArray[np.float64]) -> tuple[NDArray[np.float64], bool]:
    """``(d, was_metric)``: the shortest-path closure of a travel-cost matrix (zero diagonal)
    and whether the input already satisfied the triangle inequality."""
    from scipy.sparse.csgraph import shortest_path

    d = np.array(costs, dtype=np.float64)
    if d.ndim != 2 or d.shape[0] != d.shape[1]:
        raise InvalidProblem(f"costs: expected a square matrix, got shape {d.shape}")
    np.fill_diagonal(d, 0.0)
    closed = shortest_path(d, method="FW", directed=True)
    return closed, bool(np.allclose(closed, d))


class _SetValue:
    """Memoized ``F`` over sets of views."""

    def __init__(self, problem: Problem, objective: str | Callable[[tuple[int, ...]], float]):
        self.problem = problem
        self.cache: dict[frozenset[int], float] = {}
        if callable(objective):
            self.fn = objective
        elif objective == "information-gain":
            from activeclass.setfunctions import set_information_gain

            self.fn = lambda views: set_information_gain(problem, views, max_tuples=1 << 16)
        else:
            raise InvalidProblem(
                f"objective = {objective!r}: expected 'information-gain' or a callable"
            )

    def __call__(self, views: Sequence[int] | frozenset[int]) -> float:
        key = frozenset(int(v) for v in views)
        hit = self.cache.get(key)
        if hit is None:
            hit = float(self.fn(tuple(sorted(key))))
            self.cache[key] = hit
        return hit


def _setup(problem: Problem, budget: float, start: int, end: int | None):
    m = problem.n_views
    if not np.isfinite(budget) or budget < 0:
        raise InvalidProblem(f"budget = {budget!r}: must be finite and >= 0")
    for nm, v in (("start", start), ("end", end)):
        if v is not None and not (0 <= int(v) < m):
            raise InvalidProblem(f"{nm} = {v}: view index out of range (0..{m - 1})")
    d, _ = metric_closure(problem.travel_costs)
    return d


def _path_cost(d: NDArray[np.float64], path: Sequence[int]) -> float:
    p = np.asarray(path, dtype=np.intp)
    return float(d[p[:-1], p[1:]].sum()) if p.size > 1 else 0.0


def recursive_greedy(
    problem: Problem,
    budget: float,
    start: int,
    end: int | None = None,
    *,
    depth: int | None = None,
    splits: int | str = "auto",
    objective: str | Callable[[tuple[int, ...]], float] = "information-gain",
    max_evaluations: int = 2_000_000,
) -> PathResult:
    """Recursive greedy path from ``start`` (to ``end``, or ending anywhere) within ``budget``.

    Parameters
    ----------
    problem : Problem
        Its ``travel_costs`` give ``d`` (closed under shortest paths if not metric).
    budget : float
    start, end : int
    depth : int, optional
        Recursion depth ``i``; default ``ceil(log2(M))``.
    splits : "auto", "integer" or int
        Budget splits tried for the first half: every integer ``0..floor(B)`` ("integer";
        "auto" picks it when every cost and the budget are integers) or ``splits + 1`` evenly
        spaced values.
    objective : "information-gain" or callable on a tuple of views
    max_evaluations : int
        Refuse (``LimitExceeded``) runs that need more recursive calls.
    """
    d = _setup(problem, budget, start, end)
    m = problem.n_views
    f = _SetValue(problem, objective)
    i0 = max(1, math.ceil(math.log2(max(m, 2)))) if depth is None else int(depth)
    if i0 < 0:
        raise InvalidProblem(f"depth = {depth}: must be >= 0")
    integral = bool(np.allclose(d, np.round(d))) and float(budget) == math.floor(budget)
    if splits == "auto":
        splits = "integer" if integral else 4
    if splits == "integer":
        grid = np.arange(0, math.floor(budget) + 1, dtype=np.float64)
    elif isinstance(splits, (int, np.integer)) and not isinstance(splits, bool) and splits >= 1:
        grid = np.linspace(0.0, float(budget), int(splits) + 1)
    else:
        raise InvalidProblem(f"splits = {splits!r}: expected 'auto', 'integer' or a positive int")
    calls = [0]
    memo: dict[tuple[int, int, float, frozenset[int], int], tuple[int, ...] | None] = {}

    def rg(s: int, t: int, b: float, x: frozenset[int], i: int) -> tuple[int, ...] | None:
        if d[s, t] > b + _EPS:
            return None
        key = (s, t, round(b, 9), x, i)
        if key in memo:
            return memo[key]
        calls[0] += 1
        if calls[0] > max_evaluations:
            raise LimitExceeded(
                f"max_evaluations = {max_evaluations}: recursive greedy needs more calls; lower "
                "depth or splits"
            )
        best: tuple[int, ...] = (s,) if s == t else (s, t)
        best_v = f(x | set(best))
        if i > 0:
            for v in range(m):
                if d[s, v] + d[v, t] > b + _EPS:
                    continue
                for b1 in grid:
                    if b1 > b + _EPS or b1 + _EPS < d[s, v]:
                        continue
                    p1 = rg(s, v, float(b1), x, i - 1)
                    if p1 is None:
                        continue
                    rest = b - _path_cost(d, p1)
                    p2 = rg(v, t, rest, x | set(p1), i - 1)
                    if p2 is None:
                        continue
                    cand = p1 + p2[1:]
                    val = f(x | set(cand))
                    if val > best_v + 1e-12:
                        best, best_v = cand, val
        memo[key] = best
        return best

    ends = range(m) if end is None else [int(end)]
    best_path: tuple[int, ...] | None = None
    best_val = -math.inf
    for t in ends:
        p = rg(int(start), t, float(budget), frozenset(), i0)
        if p is not None and f(p) > best_val + 1e-12:
            best_path, best_val = p, f(p)
    if best_path is None:
        raise InvalidProblem(f"end = {end}: not reachable from start = {start} within {budget}")
    return PathResult(
        best_path, best_val, _path_cost(d, best_path), f"recursive-greedy(i={i0})", len(f.cache)
    )


def exhaustive_path(
    problem: Problem,
    budget: float,
    start: int,
    end: int | None = None,
    *,
    objective: str | Callable[[tuple[int, ...]], float] = "information-gain",
    max_views: int = 10,
) -> PathResult:
    """The best simple path within the budget by depth-first enumeration (``M <= max_views``)."""
    d = _setup(problem, budget, start, end)
    m = problem.n_views
    if m > max_views:
        raise LimitExceeded(f"n_views = {m}: exhaustive path search is limited to {max_views}")
    f = _SetValue(problem, objective)
    best: list[object] = [-math.inf, None]

    def dfs(path: list[int], cost: float) -> None:
        last = path[-1]
        if end is None or last == end:
            v = f(path)
            if v > best[0] + 1e-12:  # type: ignore[operator]
                best[0], best[1] = v, tuple(path)
        for j in range(m):
            if j in path:
                continue
            c = cost + d[last, j]
            tail = 0.0 if end is None or j == end else d[j, end]
            if c + tail <= budget + _EPS:
                path.append(j)
                dfs(path, c)
                path.pop()

    dfs([int(start)], 0.0)
    if best[1] is None:
        raise InvalidProblem(f"end = {end}: not reachable from start = {start} within {budget}")
    p = best[1]
    return PathResult(p, float(best[0]), _path_cost(d, p), "exhaustive", len(f.cache))  # type: ignore[arg-type]


def greedy_ratio_path(
    problem: Problem,
    budget: float,
    start: int,
    end: int | None = None,
    *,
    objective: str | Callable[[tuple[int, ...]], float] = "information-gain",
) -> PathResult:
    """Append the view of largest marginal gain per unit travel while the budget (and the
    return to ``end``) allows; the baseline recursive greedy improves on."""
    d = _setup(problem, budget, start, end)
    m = problem.n_views
    f = _SetValue(problem, objective)
    path = [int(start)]
    cost = 0.0
    while True:
        last = path[-1]
        base = f(path)
        best_j, best_s = -1, 0.0
        for j in range(m):
            if j in path:
                continue
            c = d[last, j]
            tail = 0.0 if end is None else d[j, end]
            if cost + c + tail > budget + _EPS:
                continue
            gain = f([*path, j]) - base
            s = gain / max(c, 1e-12)
            if gain > 1e-12 and s > best_s:
                best_j, best_s = j, s
        if best_j < 0:
            break
        cost += d[last, best_j]
        path.append(best_j)
    if end is not None and path[-1] != end:
        if cost + d[path[-1], end] > budget + _EPS:
            raise InvalidProblem(f"end = {end}: not reachable from start = {start} within {budget}")
        path.append(int(end))
    return PathResult(tuple(path), f(path), _path_cost(d, path), "greedy-ratio", len(f.cache))
