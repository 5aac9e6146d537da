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

import functools
import math
import sys
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from activeclass.errors import InfeasibleTarget, InvalidProblem, LimitExceeded
from activeclass.observation import neg_xlogx
from activeclass.policies.base import Policy
from activeclass.problem import Problem
from activeclass.theory._target import RISK_EPS, Target, cost_structure
from activeclass.theory.tree import FixedSequencePolicy, OptimalTreePolicy, PolicyNode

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

#: Exhaustive fixed-set search enumerates all 2^M subsets up to this many views.
MAX_EXHAUSTIVE_VIEWS = 18
#: The fixed-ordering DP over subsets (tau = 0) runs up to this many views.
MAX_ORDERING_VIEWS = 16
#: The fixed-ordering branch and bound over permutations (tau > 0) runs up to this many views.
MAX_PERMUTATION_VIEWS = 8
#: Noiseless version spaces are 64-bit masks.
MAX_NOISELESS_HYPOTHESES = 63

_ROUND = 11  # decimals of the posterior used as a memo key
_TOL = 1e-12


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
        n_views=problem.n_views)``)."""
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


# --------------------------------------------------------------------------------------------
# adaptive: noiseless (version-space bit masks)
# --------------------------------------------------------------------------------------------


class _MaskTables:
    """Prior mass and risk of version spaces given as integer bit masks, vectorized."""

    def __init__(self, problem: Problem) -> None:
        n = problem.n_hypotheses
        self.n = n
        p = problem.prior
        nbytes = (n + 7) // 8
        tbl = np.zeros((nbytes, 256))
        bits = (np.arange(256)[:, None] >> np.arange(8)[None, :]) & 1  # (256, 8)
        for k in range(nbytes):
            chunk = np.zeros(8)
            hi = min(n, 8 * k + 8)
            chunk[: hi - 8 * k] = p[8 * k : hi]
            tbl[k] = bits @ chunk
        self.tbl = tbl
        self.shifts = np.arange(n, dtype=np.int64)
        self.prior = p
        self.loss_t = problem.loss.T

    def mass(self, masks: NDArray[np.int64]) -> NDArray[np.float64]:
        out = np.zeros(masks.shape)
        for k in range(self.tbl.shape[0]):
            out += self.tbl[k][(masks >> (8 * k)) & 255]
        return out

    def members(self, masks: NDArray[np.int64]) -> NDArray[np.bool_]:
        return ((masks[..., None] >> self.shifts) & 1).astype(bool)

    def weighted_risk(self, masks: NDArray[np.int64]) -> NDArray[np.float64]:
        """``min_d sum_{h in S} loss[d, h] p(h)`` (unnormalized) per mask."""
        mem = self.members(masks)
        return ((mem * self.prior) @ self.loss_t).min(axis=-1)


class _LowerBound:
    """Admissible lower bound on the expected cost-to-go for ``tau = 0`` (else 0).

    At a stop with zero risk, the "component" of the truth is known, where components join
    hypotheses that share a zero-loss decision (and, in version-space mode, hypotheses no view
    can separate). Each view reveals at most ``log O_j`` nats about it, so reaching the target
    costs at least ``H(component | b) * min_j c_j / log O_j``.
    """

    def __init__(self, problem: Problem, target: Target, budget: float | None) -> None:
        from scipy.sparse import csr_matrix
        from scipy.sparse.csgraph import connected_components

        self.active = budget is None and target.tau == 0.0
        if not self.active:
            return
        zero = (problem.loss <= RISK_EPS).astype(np.int64)
        adj = (zero.T @ zero) > 0
        if target.vs_mode:
            table = np.argmax(problem.likelihood, axis=1)  # (M, N)
            _, cell = np.unique(table.T, axis=0, return_inverse=True)
            cell = np.asarray(cell).reshape(-1)
            adj |= cell[:, None] == cell[None, :]
        n_comp, labels = connected_components(csr_matrix(adj), directed=False)
        self.onehot = (labels[:, None] == np.arange(n_comp)[None, :]).astype(np.float64)
        n_out = (problem.likelihood > 0).any(axis=2).sum(axis=1)
        matrix, per_view = cost_structure(problem)
        if matrix:
            tc = problem.travel_costs.copy()
            np.fill_diagonal(tc, np.inf)
            cmin = np.minimum(tc.min(axis=0), problem.start_costs)
        else:
            cmin = per_view
        with np.errstate(divide="ignore"):
            ratio = np.where(n_out >= 2, cmin / np.log(np.maximum(n_out, 2)), np.inf)
        self.unit = float(ratio.min()) if np.isfinite(ratio).any() else 0.0
        # Noiseless views make a policy an O-ary prefix code over its leaves, which refine the
        # components, so c_min times the O-ary Huffman length of the component distribution is
        # a (tighter) bound as well.
        self.noiseless = target.noiseless
        self.arity = int(max(2, n_out.max()))
        self.cmin = float(cmin.min()) if cmin.size else 0.0
        self._huff: dict[int, float] = {}

    @property
    def useful(self) -> bool:
        """Whether the bound can prune (otherwise plain full evaluation is faster)."""
        return self.active and self.unit > 0.0

    def huffman(self, masks: NDArray[np.int64], q: NDArray[np.float64]) -> NDArray[np.float64]:
        """``c_min * L_Huffman(component distribution)`` per version-space mask (cached)."""
        out = np.empty(masks.size)
        for i, key in enumerate(masks.tolist()):
            hit = self._huff.get(key)
            if hit is None:
                hit = self.cmin * huffman_length(q[i], self.arity)
                self._huff[key] = hit
            out[i] = hit
        return out * (1.0 - 1e-9)

    def __call__(self, b: NDArray[np.float64]) -> NDArray[np.float64]:
        if not self.useful:
            return np.zeros(b.shape[0])
        q = b @ self.onehot
        h = neg_xlogx(q).sum(axis=1)
        return self.unit * np.maximum(h, 0.0) * (1.0 - 1e-9)


def huffman_length(p: NDArray[np.float64], arity: int = 2) -> float:
    """Expected codeword length of an optimal ``arity``-ary prefix code for ``p`` (Huffman).

    >>> huffman_length(np.array([0.5, 0.25, 0.25]))
    1.5
    """
    import heapq

    w = [float(x) for x in p if x > 0]
    if len(w) <= 1:
        return 0.0
    while (len(w) - 1) % (arity - 1):
        w.append(0.0)  # dummy symbols so every merge takes exactly `arity` nodes
    heapq.heapify(w)
    total = 0.0
    while len(w) > 1:
        merged = sum(heapq.heappop(w) for _ in range(arity))
        total += merged
        heapq.heappush(w, merged)
    return total


def _bnb(
    js: NDArray[np.intp],
    step: NDArray[np.float64],
    pw: NDArray[np.float64],
    kid: NDArray[np.intp],
    child_lb: NDArray[np.float64],
    solve_child: Any,
    ub: float,
) -> tuple[float, float, int, bool]:
    """Branch and bound over candidate views for the minimum expected cost.

    ``kid[a, o]`` indexes the child reached by view ``js[a]`` and outcome ``o`` (-1: none),
    ``pw`` its probability, ``child_lb`` admissible bounds on the children's values, and
    ``solve_child(k, ub) -> (value, loss, exact)`` solves child ``k`` exactly when its value is
    at most ``ub`` (otherwise returns a lower bound above ``ub`` and ``exact=False``). Returns
    ``(value, loss, view, exact)``; not exact means ``value`` is a lower bound above ``ub``.
    """
    val = child_lb.astype(np.float64).copy()
    exact = np.zeros(val.size, dtype=bool)
    loss = np.zeros(val.size)
    has = kid >= 0
    safe = np.where(has, kid, 0)
    lbj = step + np.where(has, pw * val[safe], 0.0).sum(axis=1)
    order = np.argsort(lbj, kind="stable")
    best, best_loss, best_a = math.inf, math.nan, -1
    for a in order:
        limit = min(best, ub)
        tol = 1e-9 * max(1.0, abs(limit)) if math.isfinite(limit) else 0.0
        if lbj[a] > limit + tol or (best_a >= 0 and lbj[a] >= best - tol):
            break
        outs = np.flatnonzero(has[a])
        outs = outs[np.argsort(-pw[a, outs], kind="stable")]
        acc = step[a] + float((pw[a, outs] * val[kid[a, outs]]).sum())
        complete = True
        for o in outs:
            k = int(kid[a, o])
            if exact[k]:
                continue
            p = float(pw[a, o])
            rest = acc - p * val[k]
            cub = (limit - rest) / p if math.isfinite(limit) else math.inf
            v, lo, ex = solve_child(k, cub + tol)
            if v > val[k]:
                acc += p * (v - val[k])
                val[k] = v
            if ex:
                exact[k] = True
                loss[k] = lo
            else:
                complete = False
                break
            if acc > limit + tol:
                complete = False
                break
        lbj[a] = max(lbj[a], acc)
        if complete and acc < best - (1e-9 * max(1.0, abs(best)) if best_a >= 0 else 0.0):
            best, best_a = acc, int(a)
            best_loss = float((pw[a, outs] * loss[kid[a, outs]]).sum())
    if best_a >= 0 and best <= ub + 1e-9 * max(1.0, abs(ub) if math.isfinite(ub) else 1.0):
        return best, best_loss, int(js[best_a]), True
    return float(lbj.min()), math.nan, -1, False


class _Solver:
    """What both adaptive solvers share: the problem, target, budget, state limit, the cost
    structure and the lower bound."""

    def __init__(
        self, problem: Problem, target: Target, budget: float | None, max_states: int
    ) -> None:
        self.problem = problem
        self.target = target
        self.budget = budget
        self.max_states = max_states
        self.matrix, self.per_view = cost_structure(problem)
        self.lb = _LowerBound(problem, target, budget)

    def step_costs(self, cur: int) -> NDArray[np.float64]:
        if not self.matrix:
            return self.per_view
        return self.problem.start_costs if cur < 0 else self.problem.travel_costs[cur]


class _NoiselessSolver(_Solver):
    def __init__(
        self,
        problem: Problem,
        target: Target,
        budget: float | None,
        max_states: int,
    ) -> None:
        n = problem.n_hypotheses
        if n > MAX_NOISELESS_HYPOTHESES:
            raise LimitExceeded(
                f"n_hypotheses = {n}: the noiseless solver uses 64-bit version spaces "
                f"(at most {MAX_NOISELESS_HYPOTHESES} hypotheses)"
            )
        super().__init__(problem, target, budget, max_states)
        table = np.argmax(problem.likelihood, axis=1)  # (M, N)
        o = problem.n_outcomes
        onehot = table[:, None, :] == np.arange(o)[None, :, None]  # (M, O, N)
        self.bits = (onehot.astype(np.int64) << np.arange(n, dtype=np.int64)).sum(-1)  # (M, O)
        self.mt = _MaskTables(problem)
        self.memo: dict[tuple[int, int, float | None], tuple[float, float, int, bool]] = {}
        root = 0
        for h in np.flatnonzero(problem.prior > 0):
            root |= 1 << int(h)
        self.root = root

    def _met(self, s: int, mass: float, split: bool) -> bool:
        if self.budget is not None:
            return False
        r = float(self.mt.weighted_risk(np.array([s], dtype=np.int64))[0]) / mass
        if r <= self.target.tau + RISK_EPS:
            return True
        return self.target.vs_mode and not split

    def solve(
        self, s: int, cur: int, rem: float | None, ub: float = math.inf
    ) -> tuple[float, float, int, bool]:
        """(expected cost, expected loss, best view, exact) conditional on version space ``s``;
        not exact: the cost is a lower bound above ``ub``."""
        key = (s, cur if self.matrix else -1, None if rem is None else round(rem, 9))
        hit = self.memo.get(key)
        if hit is not None and (hit[3] or hit[0] > ub):
            return hit
        if len(self.memo) >= self.max_states:
            raise LimitExceeded(
                f"max_states = {self.max_states}: the noiseless DP needs more version-space "
                "states; pass a larger max_states or a smaller problem"
            )
        s_arr = np.array([s], dtype=np.int64)
        mass = float(self.mt.mass(s_arr)[0])
        risk = float(self.mt.weighted_risk(s_arr)[0]) / mass
        child = self.bits & s  # (M, O)
        nonempty = child != 0
        split = nonempty.sum(axis=1) >= 2
        if self._met(s, mass, bool(split.any())):
            out = (0.0, risk, -1, True)
            self.memo[key] = out
            return out
        costs = self.step_costs(cur)
        cand = split.copy()
        if rem is not None:
            cand &= costs <= rem + 1e-9
        js = np.flatnonzero(cand)
        if js.size == 0:
            out = (0.0, risk, -1, True) if self.budget is not None else (math.inf, risk, -1, True)
            self.memo[key] = out
            return out
        sub = child[js]  # (J, O)
        pw = self.mt.mass(sub) / mass  # (J, O)
        if self.budget is None and self.lb.useful:
            nz = sub != 0
            kid = np.full(sub.shape, -1, dtype=np.intp)
            if self.matrix:
                ji, oi = np.nonzero(nz)
                kid[ji, oi] = np.arange(ji.size)
                masks, curs = sub[ji, oi], js[ji]
            else:
                uniq, inv = np.unique(sub[nz], return_inverse=True)
                kid[nz] = np.asarray(inv).reshape(-1)
                masks, curs = uniq, np.full(uniq.size, -1)
            mem = self.mt.members(masks) * self.mt.prior
            post = mem / mem.sum(axis=1, keepdims=True)
            lb = self.lb(post)
            if self.lb.useful and self.lb.cmin > 0:
                lb = np.maximum(lb, self.lb.huffman(masks, post @ self.lb.onehot))

            def solve_child(k: int, cub: float) -> tuple[float, float, bool]:
                c, lo, _, ex = self.solve(int(masks[k]), int(curs[k]), None, cub)
                return c, lo, ex

            out = _bnb(js, costs[js], pw, kid, lb, solve_child, ub)
            self.memo[key] = out
            return out
        vcost = np.zeros(sub.shape)
        vloss = np.zeros(sub.shape)
        for a, j in enumerate(js):
            nr = None if rem is None else rem - float(costs[j])
            for b in np.flatnonzero(sub[a]):
                c, lo, _, _ = self.solve(int(sub[a, b]), int(j), nr)
                vcost[a, b] = c
                vloss[a, b] = lo
        with np.errstate(invalid="ignore"):
            tot_cost = costs[js] + np.where(pw > 0, pw * vcost, 0.0).sum(axis=1)
        tot_loss = (pw * vloss).sum(axis=1)
        out = (
            *_choose(js, tot_cost, tot_loss, budget=self.budget is not None, stop=(0.0, risk)),
            True,
        )
        self.memo[key] = out
        return out

    def tree(self, s: int, cur: int, rem: float | None, prob: float) -> PolicyNode:
        _, _, j, _ = self.solve(s, cur, rem)
        s_arr = np.array([s], dtype=np.int64)
        mass = float(self.mt.mass(s_arr)[0])
        mem = self.mt.members(s_arr)[0]
        risks = (mem * self.mt.prior) @ self.mt.loss_t / mass
        if j < 0:
            return PolicyNode(-1, prob, float(risks.min()), int(risks.argmin()))
        costs = self.step_costs(cur)
        nr = None if rem is None else rem - float(costs[j])
        kids = []
        for o in range(self.bits.shape[1]):
            cs = int(self.bits[j, o]) & s
            if cs:
                pm = float(self.mt.mass(np.array([cs], dtype=np.int64))[0]) / mass
                kids.append((o, self.tree(cs, j, nr, prob * pm)))
        return PolicyNode(j, prob, float(risks.min()), int(risks.argmin()), tuple(kids))


def _choose(
    js: NDArray[np.intp],
    tot_cost: NDArray[np.float64],
    tot_loss: NDArray[np.float64],
    *,
    budget: bool,
    stop: tuple[float, float],
) -> tuple[float, float, int]:
    """Pick the best candidate: min cost then loss (target mode) or min loss then cost (budget
    mode, where stopping is also a candidate); ties to the lowest view index."""
    if budget:
        prim, sec = tot_loss, tot_cost
    else:
        prim, sec = tot_cost, tot_loss
    best = prim.min()
    if not np.isfinite(best):
        return (math.inf, stop[1], -1) if not budget else (0.0, stop[1], -1)
    tol = _TOL * max(1.0, abs(best))
    near = np.flatnonzero(prim <= best + tol)
    # among near-ties in the primary value: the smallest secondary, then the lowest view index
    sbest = sec[near].min()
    k = near[np.flatnonzero(sec[near] <= sbest + _TOL * max(1.0, abs(sbest)))[0]]
    if budget and stop[1] <= tot_loss[k] + _TOL * max(1.0, abs(stop[1])):
        return (0.0, stop[1], -1)
    return (float(tot_cost[k]), float(tot_loss[k]), int(js[k]))


# --------------------------------------------------------------------------------------------
# adaptive: general (posterior states)
# --------------------------------------------------------------------------------------------


class _GeneralSolver(_Solver):
    """DP over posteriors. A state is (posterior, views still available that could change it,
    current view under a travel matrix, remaining budget). Children are generated in one
    vectorized step per state; their memo keys hash the rounded posterior with two fixed
    irrational weight vectors."""

    def __init__(
        self, problem: Problem, target: Target, budget: float | None, max_states: int
    ) -> None:
        m = problem.n_views
        if m > 62:
            raise LimitExceeded(
                f"n_views = {m}: the noisy DP keeps available views in a 64-bit mask (at most 62)"
            )
        super().__init__(problem, target, budget, max_states)
        self.lik = problem.likelihood
        self.loss_t = problem.loss.T
        self.memo: dict[tuple[Any, ...], tuple[float, float, int, bool]] = {}
        self.pow2 = 1 << np.arange(m, dtype=np.int64)
        self.weights = _hash_weights(problem.n_hypotheses)

    def informative_bits(self, b: NDArray[np.float64]) -> NDArray[np.int64]:
        """Bit mask of the views that could change each belief of shape (K, N)."""
        sup = (b > 0)[:, None, None, :]
        hi = np.where(sup, self.lik[None], -np.inf).max(axis=-1)
        lo = np.where(sup, self.lik[None], np.inf).min(axis=-1)
        return ((hi > lo).any(axis=-1) * self.pow2).sum(axis=-1)

    def key(self, b: NDArray[np.float64], avail: int, cur: int, rem: float | None):
        h = np.round(b, _ROUND) @ self.weights
        return (
            float(h[0]),
            float(h[1]),
            int(avail),
            cur if self.matrix else -1,
            None if rem is None else round(rem, 9),
        )

    def root(self) -> tuple[NDArray[np.float64], int]:
        b0 = self.problem.prior.copy()
        avail = int(self.informative_bits(b0[None])[0])
        return b0, avail

    def expand(self, b: NDArray[np.float64], avail: int, cur: int, rem: float | None):
        """Candidate views, their step costs and children (posterior, avail, key, prob)."""
        costs = self.step_costs(cur)
        cand = (avail & self.pow2) != 0
        if rem is not None:
            cand &= costs <= rem + 1e-9
        js = np.flatnonzero(cand)
        if js.size == 0:
            return js, costs, None
        joint = b[None, None, :] * self.lik[js]  # (J, O, N)
        po = joint.sum(-1)  # (J, O)
        ji, oi = np.nonzero(po > 0)
        child = joint[ji, oi] / po[ji, oi][:, None]  # (K, N)
        # a child whose support did not shrink keeps the parent's informative views
        shrunk = (child > 0).sum(axis=1) < int((b > 0).sum())
        cavail = np.full(ji.size, avail, dtype=np.int64)
        if shrunk.any():
            cavail[shrunk] &= self.informative_bits(child[shrunk])
        cavail &= ~self.pow2[js[ji]]
        hashes = np.round(child, _ROUND) @ self.weights  # (K, 2)
        return js, costs, (ji, oi, child, cavail, hashes, po)

    def solve(
        self,
        b: NDArray[np.float64],
        avail: int,
        cur: int,
        rem: float | None,
        key: tuple[Any, ...] | None = None,
        ub: float = math.inf,
    ) -> tuple[float, float, int, bool]:
        if key is None:
            key = self.key(b, avail, cur, rem)
        hit = self.memo.get(key)
        if hit is not None and (hit[3] or hit[0] > ub):
            return hit
        if len(self.memo) >= self.max_states:
            raise LimitExceeded(
                f"max_states = {self.max_states}: the DP over observation histories needs more "
                f"states (it grows as (O + 1)^M = {self.problem.n_outcomes + 1}^"
                f"{self.problem.n_views}); pass a larger max_states or fewer views"
            )
        risk = float((b @ self.loss_t).min())
        if self.budget is None and risk <= self.target.tau + RISK_EPS:
            out = (0.0, risk, -1, True)
            self.memo[key] = out
            return out
        js, costs, kids = self.expand(b, avail, cur, rem)
        if kids is None:
            out = (0.0, risk, -1, True) if self.budget is not None else (math.inf, risk, -1, True)
            self.memo[key] = out
            return out
        ji, oi, child, cavail, hashes, po = kids
        mat = self.matrix
        nrs = [None if rem is None else round(rem - float(costs[j]), 9) for j in js]

        def child_key(k: int) -> tuple[Any, ...]:
            a = int(ji[k])
            return (
                float(hashes[k, 0]),
                float(hashes[k, 1]),
                int(cavail[k]),
                int(js[a]) if mat else -1,
                nrs[a],
            )

        if self.budget is None and self.lb.useful:
            kid = np.full(po.shape, -1, dtype=np.intp)
            kid[ji, oi] = np.arange(ji.size)

            def solve_child(k: int, cub: float) -> tuple[float, float, bool]:
                a = int(ji[k])
                c, lo, _, ex = self.solve(
                    child[k], int(cavail[k]), int(js[a]), nrs[a], child_key(k), cub
                )
                return c, lo, ex

            out = _bnb(js, costs[js], po, kid, self.lb(child), solve_child, ub)
            self.memo[key] = out
            return out
        vcost = np.zeros(po.shape)
        vloss = np.zeros(po.shape)
        for k in range(ji.size):
            a = int(ji[k])
            c, lo, _, _ = self.solve(child[k], int(cavail[k]), int(js[a]), nrs[a], child_key(k))
            vcost[a, oi[k]] = c
            vloss[a, oi[k]] = lo
        with np.errstate(invalid="ignore"):
            tot_cost = costs[js] + np.where(po > 0, po * vcost, 0.0).sum(axis=1)
        tot_loss = (po * vloss).sum(axis=1)
        out = (
            *_choose(js, tot_cost, tot_loss, budget=self.budget is not None, stop=(0.0, risk)),
            True,
        )
        self.memo[key] = out
        return out

    def tree(
        self,
        b: NDArray[np.float64],
        avail: int,
        cur: int,
        rem: float | None,
        prob: float,
    ) -> PolicyNode:
        _, _, j, _ = self.solve(b, avail, cur, rem)
        risks = b @ self.loss_t
        if j < 0:
            return PolicyNode(-1, prob, float(risks.min()), int(risks.argmin()))
        js, costs, kids = self.expand(b, avail, cur, rem)
        assert kids is not None
        ji, oi, child, cavail, _, po = kids
        a = int(np.flatnonzero(js == j)[0])
        nr = None if rem is None else round(rem - float(costs[j]), 9)
        out = []
        for k in np.flatnonzero(ji == a):
            pk = float(po[a, oi[k]])
            out.append((int(oi[k]), self.tree(child[k], int(cavail[k]), j, nr, prob * pk)))
        return PolicyNode(j, prob, float(risks.min()), int(risks.argmin()), tuple(out))


@functools.lru_cache(maxsize=64)
def _hash_weights(n: int) -> NDArray[np.float64]:
    """Two fixed weight vectors of shape (N, 2) with irrational-looking entries (no RNG)."""
    i = np.arange(1, n + 1, dtype=np.float64)
    w = np.stack([np.sqrt(i + 1.0) * 0.7071067811865476, np.log(i + 2.0) * 1.6180339887], 1)
    w.setflags(write=False)
    return w


def _infeasible(problem: Problem, target: Target) -> InfeasibleTarget:
    # the smallest tau that is reachable on every path when all views are taken
    worst = _all_views_worst_risk(problem)
    extra = f"; after every view the risk is still {worst:.6g} on some path" if worst else ""
    return InfeasibleTarget(
        f"tau = {target.tau:g}: the target ({target.describe()}) cannot be met on every path "
        f"even with all {problem.n_views} views{extra}"
    )


def _all_views_worst(problem: Problem) -> float:
    """The largest Bayes risk left on any path after every view (the smallest ``tau`` that
    every path can meet)."""
    rows, _ = _rows_after(problem, range(problem.n_views))
    return float((rows @ problem.loss.T).min(axis=1).max())


def _all_views_worst_risk(problem: Problem) -> float | None:
    if problem.n_outcomes**problem.n_views > 1 << 18:
        return None
    return _all_views_worst(problem)


def _adaptive(
    problem: Problem, target: Target, budget: float | None, max_states: int
) -> OptimalResult:
    lim = sys.getrecursionlimit()
    sys.setrecursionlimit(max(lim, 10 * problem.n_views + 1000))
    try:
        if target.noiseless:
            ns = _NoiselessSolver(problem, target, budget, max_states)
            cost, loss, _, _ = ns.solve(ns.root, -1, budget)
            n_states = len(ns.memo)
            if not math.isfinite(cost):
                raise _infeasible(problem, target)
            tree = ns.tree(ns.root, -1, budget, 1.0)
        else:
            gs = _GeneralSolver(problem, target, budget, max_states)
            b0, avail = gs.root()
            cost, loss, _, _ = gs.solve(b0, avail, -1, budget)
            n_states = len(gs.memo)
            if not math.isfinite(cost):
                raise _infeasible(problem, target)
            tree = gs.tree(b0, avail, -1, budget, 1.0)
    finally:
        sys.setrecursionlimit(lim)
    return OptimalResult(
        kind="adaptive",
        expected_cost=float(cost),
        expected_loss=float(loss),
        tau=None if budget is not None else target.tau,
        budget=budget,
        tree=tree,
        views=None,
        problem=problem,
        n_states=n_states,
        target=target.describe(),
    )


# --------------------------------------------------------------------------------------------
# non-adaptive: fixed sets and orderings
# --------------------------------------------------------------------------------------------


def _rows_after(
    problem: Problem, views: Any, b0: NDArray[np.float64] | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Distinct posteriors after observing every view of ``views``, with their probabilities:
    ``(rows (S, N), mass (S,))``. Identical posteriors are merged."""
    lik = problem.likelihood
    rows = (problem.prior if b0 is None else b0)[None, :].copy()
    mass = np.ones(1)
    for j in views:
        rows, mass = _extend(lik[int(j)], rows, mass)
    return rows, mass


def _extend(
    lik_j: NDArray[np.float64], rows: NDArray[np.float64], mass: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    joint = rows[:, None, :] * lik_j[None]  # (S, O, N)
    po = joint.sum(-1)
    si, oi = np.nonzero(po > 0)
    new = joint[si, oi] / po[si, oi][:, None]
    w = mass[si] * po[si, oi]
    if new.shape[0] > 1:
        h = np.round(new, _ROUND) @ _hash_weights(new.shape[1])
        _, first, inv = np.unique(h[:, 0] + 1e-3 * h[:, 1], return_index=True, return_inverse=True)
        inv = np.asarray(inv).reshape(-1)
        merged = np.bincount(inv, weights=w, minlength=first.size).astype(np.float64)
        return new[first], merged
    return new, w


def _set_costs(
    problem: Problem, masks: NDArray[np.int64], m: int
) -> tuple[NDArray[np.float64], tuple[NDArray[np.float64], NDArray[np.intp]] | None]:
    """Travel cost of taking every view of each subset (cheapest order under a matrix)."""
    matrix, per_view = cost_structure(problem)
    bits = ((masks[:, None] >> np.arange(m)[None, :]) & 1).astype(bool)
    if not matrix:
        return bits @ per_view, None
    if m > MAX_ORDERING_VIEWS:
        raise LimitExceeded(
            f"n_views = {m}: the cheapest path through a fixed set under a travel matrix is "
            f"solved by Held-Karp up to {MAX_ORDERING_VIEWS} views"
        )
    hk, arg = _held_karp(problem, m)
    best = hk[masks].min(axis=1)
    best[masks == 0] = 0.0
    return best, (hk, arg)


def _held_karp(problem: Problem, m: int) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
    """``hk[S, j]``: cheapest path from the start through every view of ``S`` ending at ``j``."""
    full = 1 << m
    hk = np.full((full, m), np.inf)
    arg = np.full((full, m), -1, dtype=np.intp)
    travel, start = problem.travel_costs, problem.start_costs
    for j in range(m):
        hk[1 << j, j] = start[j]
    for s in range(1, full):
        row = hk[s]
        if not np.isfinite(row).any():
            continue
        outside = [j for j in range(m) if not (s >> j) & 1]
        if not outside:
            continue
        # extend every end i in s by every j outside s
        cand = row[:, None] + travel[:, outside]  # (m, |outside|)
        best_i = cand.argmin(axis=0)
        best = cand[best_i, np.arange(len(outside))]
        for k, j in enumerate(outside):
            t = s | (1 << j)
            if best[k] < hk[t, j]:
                hk[t, j] = best[k]
                arg[t, j] = best_i[k]
    return hk, arg


def _hk_order(hk: NDArray[np.float64], arg: NDArray[np.intp], mask: int) -> tuple[int, ...]:
    if mask == 0:
        return ()
    j = int(hk[mask].argmin())
    order = []
    s = mask
    while j >= 0:
        order.append(j)
        pj = int(arg[s, j])
        s &= ~(1 << j)
        j = pj
    return tuple(reversed(order))


def _needed_pairs(problem: Problem, target: Target) -> NDArray[np.bool_]:
    """(N, N) pairs that must be told apart with certainty for risk 0 (no shared zero-loss
    decision), restricted in vs-mode to pairs some view can separate."""
    pos = problem.prior > 0
    zero = problem.loss <= RISK_EPS  # (D, N)
    share = (zero.T.astype(int) @ zero.astype(int)) > 0  # (N, N)
    need = ~share & pos[:, None] & pos[None, :]
    np.fill_diagonal(need, False)
    return need


def _certain_separation(problem: Problem) -> NDArray[np.bool_]:
    """``sep[m, h, h']``: view ``m`` tells ``h`` from ``h'`` with certainty (disjoint supports)."""
    sup = problem.likelihood > 0  # (M, O, N)
    overlap = np.einsum("moh,mok->mhk", sup.astype(np.int8), sup.astype(np.int8)) > 0
    return ~overlap


def _fixed_set_tau0_milp(
    problem: Problem, target: Target, time_limit: float
) -> tuple[tuple[int, ...], float] | None:
    from scipy.optimize import Bounds, LinearConstraint, milp

    need = _needed_pairs(problem, target)
    sep = _certain_separation(problem)  # (M, N, N)
    iu = np.triu_indices(problem.n_hypotheses, 1)
    need_p = need[iu]
    a = sep[:, iu[0], iu[1]].T[need_p]  # (P, M)
    separable = a.any(axis=1)
    if target.vs_mode:
        a = a[separable]
    elif not separable.all():
        k = int(np.flatnonzero(~separable)[0])
        h1, h2 = int(iu[0][need_p][k]), int(iu[1][need_p][k])
        raise InfeasibleTarget(
            f"tau = 0: no view tells hypothesis {problem.hypotheses[h1]!r} from "
            f"{problem.hypotheses[h2]!r} with certainty, so zero risk is out of reach"
        )
    _, per_view = cost_structure(problem)
    m = problem.n_views
    if a.shape[0] == 0:
        return (), 0.0
    # A valid cut that makes the LP bound useful: k hypotheses that must all be told apart
    # pairwise (a clique of needed pairs) need at least k outcome cells, and a set of views
    # yields at most prod_j O_j of them: sum_j x_j log O_j >= log k.
    pair_need = np.zeros((problem.n_hypotheses,) * 2, dtype=bool)
    rows_i, rows_j = iu[0][need_p], iu[1][need_p]
    if target.vs_mode:
        rows_i, rows_j = rows_i[separable], rows_j[separable]
    pair_need[rows_i, rows_j] = pair_need[rows_j, rows_i] = True
    k = _greedy_clique(pair_need)
    n_out = np.maximum((problem.likelihood > 0).any(axis=2).sum(axis=1), 1)
    cons = [LinearConstraint(a.astype(float), lb=1.0, ub=np.inf)]
    if k > 1:
        cons.append(LinearConstraint(np.log(n_out)[None, :], lb=math.log(k) - 1e-9, ub=np.inf))
    res = milp(
        c=per_view,
        constraints=cons,
        integrality=np.ones(m),
        bounds=Bounds(0, 1),
        options={"time_limit": float(time_limit)},
    )
    if res.status == 1:
        raise LimitExceeded(
            f"time_limit = {time_limit:g} s: the set-cover MILP ({a.shape[0]} pairs, {m} views) "
            "did not prove optimality in time; pass a larger time_limit"
        )
    if res.status != 0 or res.x is None:
        raise InvalidProblem(f"set cover: scipy.optimize.milp failed: {res.message}")
    chosen = tuple(int(j) for j in np.flatnonzero(res.x > 0.5))
    return chosen, float(per_view[list(chosen)].sum())


def _greedy_clique(adj: NDArray[np.bool_]) -> int:
    """Size of a clique of ``adj`` found greedily by degree (a lower bound on the largest)."""
    order = np.argsort(-adj.sum(axis=1), kind="stable")
    clique: list[int] = []
    for v in order:
        if all(adj[v, u] for u in clique):
            clique.append(int(v))
    return len(clique)


def _set_outcome(problem: Problem, target: Target, views: tuple[int, ...]) -> tuple[bool, float]:
    rows, mass = _rows_after(problem, views)
    ok = bool(target.met_batch(rows).all())
    return ok, float((mass * np.asarray(target.risk(rows))).sum())


def _exhaustive_sets(
    problem: Problem, target: Target, budget: float | None
) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
    """Feasibility and expected loss of every subset (index = bit mask), by DFS."""
    m = problem.n_views
    if m > MAX_EXHAUSTIVE_VIEWS:
        raise LimitExceeded(
            f"n_views = {m}: exhaustive fixed-set search enumerates 2^M subsets, refused beyond "
            f"{MAX_EXHAUSTIVE_VIEWS} views"
        )
    lik = problem.likelihood
    feas = np.zeros(1 << m, dtype=bool)
    eloss = np.zeros(1 << m)

    def visit(mask: int, start: int, rows: NDArray[np.float64], mass: NDArray[np.float64]):
        r = np.asarray(target.risk(rows))
        eloss[mask] = float((mass * r).sum())
        feas[mask] = bool(target.met_batch(rows).all()) if budget is None else True
        for j in range(start, m):
            nr, nm = _extend(lik[j], rows, mass)
            visit(mask | (1 << j), j + 1, nr, nm)

    visit(0, 0, problem.prior[None, :].copy(), np.ones(1))
    return feas, eloss


def _fixed_set(
    problem: Problem,
    target: Target,
    budget: float | None,
    *,
    with_ordering: bool,
    time_limit: float = 60.0,
) -> OptimalResult:
    m = problem.n_views
    matrix, _ = cost_structure(problem)
    views: tuple[int, ...] | None = None
    n_states = 0
    if budget is None and target.tau == 0.0 and not matrix:
        found = _fixed_set_tau0_milp(problem, target, time_limit)
        if found is not None:
            covered, _ = _set_outcome(problem, target, found[0])
            if covered:
                views = found[0]
                n_states = 1
    if views is None:
        feas, eloss = _exhaustive_sets(problem, target, budget)
        masks = np.arange(1 << m, dtype=np.int64)
        costs, hk = _set_costs(problem, masks, m)
        n_states = int(masks.size)
        if budget is not None:
            ok = costs <= budget + 1e-9
            if not ok.any():
                raise InfeasibleTarget(f"budget = {budget:g}: no view fits")
            score = np.where(ok, eloss, np.inf)
            best = score.min()
            near = np.flatnonzero(score <= best + _TOL * max(1.0, abs(best)))
            pick = int(near[np.argmin(costs[near])])
        else:
            if not feas.any():
                raise _infeasible(problem, target)
            score = np.where(feas, costs, np.inf)
            best = score.min()
            near = np.flatnonzero(score <= best + _TOL * max(1.0, abs(best)))
            pick = int(near[np.argmin(eloss[near])])
        if hk is not None:
            views = _hk_order(hk[0], hk[1], pick)
        else:
            views = tuple(int(j) for j in range(m) if (pick >> j) & 1)
    cost = problem.path_cost(views) if views else 0.0
    _, loss = _set_outcome(problem, target, views)
    from activeclass.theory.tree import evaluate_exactly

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
        return _ordering_dp(problem, target, matrix, per_view)
    if m > MAX_PERMUTATION_VIEWS:
        raise LimitExceeded(
            f"n_views = {m}: with tau > 0 the fixed ordering is found by searching permutations, "
            f"refused beyond {MAX_PERMUTATION_VIEWS} views"
        )
    return _ordering_bnb(problem, target)


def _ordering_dp(
    problem: Problem, target: Target, matrix: bool, per_view: NDArray[np.float64]
) -> OptimalResult:
    m = problem.n_views
    lik = problem.likelihood
    full = 1 << m
    running = np.zeros(full)  # P(target not met after the views of the mask)

    def visit(mask: int, start: int, rows: NDArray[np.float64], mass: NDArray[np.float64]):
        met = target.met_batch(rows) if rows.shape[0] else np.zeros(0, dtype=bool)
        rows, mass = rows[~met], mass[~met]
        running[mask] = float(mass.sum())
        for j in range(start, m):
            if rows.shape[0] == 0:
                break
            nr, nm = _extend(lik[j], rows, mass)
            visit(mask | (1 << j), j + 1, nr, nm)

    visit(0, 0, problem.prior[None, :].copy(), np.ones(1))
    if running[full - 1] > RISK_EPS:
        raise _infeasible(problem, target)
    running[running <= RISK_EPS] = 0.0
    bits = np.arange(m)
    if not matrix:
        g = np.zeros(full)
        choice = np.full(full, -1, dtype=np.intp)
        for s in range(full - 1, -1, -1):
            if running[s] == 0.0:
                continue
            out = ((s >> bits) & 1) == 0
            js = bits[out]
            vals = per_view[js] * running[s] + g[s | (1 << js)]
            k = int(np.argmin(vals))
            g[s], choice[s] = vals[k], js[k]
        order, s = [], 0
        while choice[s] >= 0:
            order.append(int(choice[s]))
            s |= 1 << int(choice[s])
        cost = float(g[0])
    else:
        travel, start = problem.travel_costs, problem.start_costs
        g2 = np.zeros((full, m))
        ch2 = np.full((full, m), -1, dtype=np.intp)
        for s in range(full - 1, 0, -1):
            if running[s] == 0.0:
                continue
            out = ((s >> bits) & 1) == 0
            js = bits[out]
            nxt = g2[s | (1 << js), js]  # (J,)
            vals = travel[:, js] * running[s] + nxt[None, :]  # (last, J)
            k = vals.argmin(axis=1)
            g2[s] = vals[np.arange(m), k]
            ch2[s] = js[k]
        vals0 = start * running[0] + g2[1 << bits, bits]
        j = int(np.argmin(vals0)) if running[0] > 0 else -1
        cost = float(vals0[j]) if j >= 0 else 0.0
        order, s = [], 0
        while j >= 0:
            order.append(j)
            s |= 1 << j
            j = int(ch2[s, j]) if running[s] > 0 else -1
    return _ordering_result(problem, target, tuple(order), cost, full)


def _ordering_bnb(problem: Problem, target: Target) -> OptimalResult:
    m = problem.n_views
    lik = problem.likelihood
    matrix, per_view = cost_structure(problem)
    best: list[Any] = [math.inf, None]
    count = [0]

    def step_cost(last: int, j: int) -> float:
        if not matrix:
            return float(per_view[j])
        return float(problem.start_costs[j] if last < 0 else problem.travel_costs[last, j])

    def dfs(order: list[int], rows, mass, cost: float) -> None:
        count[0] += 1
        met = target.met_batch(rows)
        rows, mass = rows[~met], mass[~met]
        run = float(mass.sum())
        if run <= RISK_EPS:
            if cost < best[0] - _TOL:
                best[0], best[1] = cost, tuple(order)
            return
        if len(order) == m:
            return
        last = order[-1] if order else -1
        for j in range(m):
            if j in order:
                continue
            c = cost + step_cost(last, j) * run
            if c >= best[0] - _TOL:
                continue
            nr, nm = _extend(lik[j], rows, mass)
            dfs([*order, j], nr, nm, c)

    dfs([], problem.prior[None, :].copy(), np.ones(1), 0.0)
    if best[1] is None:
        raise _infeasible(problem, target)
    return _ordering_result(problem, target, best[1], float(best[0]), count[0])


def _ordering_result(
    problem: Problem, target: Target, order: tuple[int, ...], cost: float, n_states: int
) -> OptimalResult:
    from activeclass.theory.tree import evaluate_exactly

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


# --------------------------------------------------------------------------------------------
# public entry points
# --------------------------------------------------------------------------------------------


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
        return _adaptive(problem, target, budget, int(max_states))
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
    >>> g = adaptivity_gap(binary_search_instance(16))
    >>> g.adaptive_cost, g.fixed_set_cost, g.gap_fixed_set
    (4.0, 15.0, 3.75)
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
