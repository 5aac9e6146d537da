"""Certified bounds on the optimal expected cost, for problems beyond the exact solvers.

:func:`bounds` runs an anytime heuristic search over beliefs (in the manner of heuristic search
value iteration, HSVI, and AO*) that keeps, for every belief it has met, a **lower bound** that
is admissible (never above the optimal value) and an **upper bound** that is the value of a
policy it can write down. At any time ``lower <= OPT <= upper`` holds at the prior; when the
search finishes, the two meet at the value :func:`~activeclass.theory.optimal_policy` computes.

Semantics are those of :func:`~activeclass.theory.optimal_policy`: with ``budget=None`` the
value is the expected travel cost of reaching the per-path target (posterior Bayes risk at most
``tau``, or the noiseless version-space target at ``tau = 0``); with ``budget=B`` it is the
minimum expected final Bayes risk with travel cost at most ``B`` on every path. Each view is
taken at most once, and views that cannot change the belief are pruned.

Bounds used
-----------
Upper bounds come from policies evaluated exactly (:func:`~activeclass.theory.evaluate_exactly`):
the seed policies (greedy information gain, EC2, lookahead, ... by registry name) are expanded
over every outcome and every belief on their trees records the seed's cost-to-go; the search
then improves them by Bellman backups ``U(b) = min_j c_j + sum_o p(o | b, j) U(b_o)``. Under a
budget, stopping is always allowed, so ``U(b) <= risk(b)`` as well.

Lower bounds (target mode) are information-theoretic. Every view ``j`` reveals in expectation
at most its channel capacity ``C_j`` nats about the class (computed as the Blahut-Arimoto upper
bound ``max_h D(P(. | h) || q)``, which is never below the capacity), and every belief that meets
the target has entropy at most ``H_tau(S)``: the largest entropy of a distribution on the
current support ``S`` whose Bayes risk is at most ``tau`` (a maximum-entropy problem with one
linear constraint per decision, solved by bisection). By the chain rule the expected cost is
therefore at least ``(H(b) - H_tau(S)) * min_j c_j / C_j``. At ``tau = 0`` the component
entropy bound of the exact solver is used as well (in the noiseless version-space mode only it,
since a path may stop there with a high-entropy posterior). Under a budget with 0/1 loss the
entropy that the ``r`` affordable views can remove is at most the sum of the ``r`` largest
capacities, and Fano's inequality turns the entropy left into a lower bound on the Bayes risk
(``phi^{-1}`` is convex, so Jensen's inequality keeps it valid in expectation); for other losses
the lower bound at an unexpanded belief is 0. Expanded beliefs take ``L(b) = min_j c_j + sum_o
p(o) L(b_o)`` (the Bellman backup of admissible bounds is admissible).

Search: repeated trials from the prior, each following the view with the smallest lower bound
and, below it, the outcome with the largest probability-weighted gap ``p (U - L)``, expanding
the belief it ends at and backing up both bounds on the way back (HSVI's trial). Beliefs are
memoized on (rounded posterior, informative views left, current view under a travel matrix,
budget left), as in the exact solver.

Fixed sets (``adaptive=False``): the exact fixed-set optimum where it runs (MILP or exhaustive
search), otherwise the adaptive lower bound (every fixed set is an adaptive policy) and the value
of the greedy fixed set, evaluated exactly, as the upper bound.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from activeclass._validation import check_int
from activeclass.errors import InfeasibleTarget, InvalidArgument, LimitExceeded
from activeclass.observation import neg_xlogx
from activeclass.policies.base import Policy
from activeclass.problem import Problem
from activeclass.theory._target import RISK_EPS, Target, cost_structure
from activeclass.theory.optimal import _hash_weights, _LowerBound, optimal_policy
from activeclass.theory.tree import OptimalTreePolicy, PolicyNode, evaluate_exactly

__all__ = [
    "DEFAULT_SEEDS",
    "BoundsResult",
    "bounds",
    "channel_capacity_bound",
    "max_entropy_at_risk",
]

#: Seed policies evaluated exactly for the first upper bounds.
DEFAULT_SEEDS: tuple[str, ...] = ("ig-adaptive", "ec2", "lookahead-2")
_ROUND = 11
_GAP_TOL = 1e-12


# --------------------------------------------------------------------------------------------
# the information-theoretic ingredients
# --------------------------------------------------------------------------------------------


def channel_capacity_bound(
    likelihood: NDArray[np.float64], *, iters: int = 200
) -> NDArray[np.float64]:
    """An upper bound on the capacity of every view's channel ``P(o | h)``, in nats.

    Blahut-Arimoto iterations on the input distribution ``r``; for any output law ``q`` the
    value ``max_h D(P(. | h) || q)`` is at least the capacity, so the returned number is a
    certified upper bound whatever the number of iterations (more iterations: tighter).

    Parameters
    ----------
    likelihood : ndarray of shape (M, O, N)
        ``likelihood[j, o, h] = P(o | h, view j)``.

    Returns
    -------
    ndarray of shape (M,)
        Never above ``log`` of the number of outcomes a view can show.
    """
    lik = np.asarray(likelihood, dtype=np.float64)
    m, _, n = lik.shape
    p = np.transpose(lik, (0, 2, 1))  # (M, N, O)
    with np.errstate(divide="ignore"):
        logp = np.where(p > 0, np.log(np.where(p > 0, p, 1.0)), 0.0)
    r = np.full((m, n), 1.0 / n)
    best = np.full(m, np.inf)
    for _ in range(iters):
        q = np.einsum("mn,mno->mo", r, p)  # (M, O)
        with np.errstate(divide="ignore"):
            logq = np.log(np.where(q > 0, q, 1.0))
        d = (p * (logp - logq[:, None, :])).sum(axis=2)  # (M, N) = D(P(.|h) || q)
        best = np.minimum(best, d.max(axis=1))
        r = r * np.exp(d - d.max(axis=1, keepdims=True))
        r /= r.sum(axis=1, keepdims=True)
    n_out = (lik > 0).any(axis=2).sum(axis=1)
    cap = np.minimum(best, np.log(np.maximum(n_out, 1)))
    return np.maximum(cap, 0.0)


def max_entropy_at_risk(loss: NDArray[np.float64], support: NDArray[np.bool_], tau: float) -> float:
    """The largest entropy (nats) of a distribution on ``support`` with Bayes risk ``<= tau``.

    For each decision ``d`` the maximizer of ``H(b)`` subject to ``sum_h loss[d, h] b(h) <= tau``
    is uniform on the support when that meets the constraint, otherwise ``b ∝ exp(-lam
    loss[d])`` with ``lam`` found by bisection; the result is the largest over decisions, and
    ``-inf`` when no distribution on the support meets the target. Bisection stops with the
    constraint met, so the entropy returned is that of a feasible distribution up to a margin of
    ``1e-12`` in ``lam`` (and a relative ``1e-12`` is added to keep the bound on the safe side).

    Parameters
    ----------
    loss : ndarray of shape (D, N)
    support : ndarray of bool, shape (N,)
    tau : float
    """
    ls = np.asarray(loss, dtype=np.float64)[:, support]  # (D, S)
    k = ls.shape[1]
    if k == 0:
        return -math.inf
    best = -math.inf
    for row in ls:
        lo_val = float(row.min())
        if lo_val > tau + RISK_EPS:
            continue
        if float(row.mean()) <= tau + RISK_EPS:
            return math.log(k)
        shifted = row - lo_val
        n_min = int((shifted <= 0).sum())

        def risk_at(
            lam: float, row: NDArray[np.float64] = row, shifted: NDArray[np.float64] = shifted
        ) -> tuple[float, NDArray[np.float64]]:
            w = np.exp(-lam * shifted)
            w /= w.sum()
            return float(w @ row), w

        lo, hi = 0.0, 1.0
        while risk_at(hi)[0] > tau + RISK_EPS and hi < 1e6:
            hi *= 2.0
        if risk_at(hi)[0] > tau + RISK_EPS:
            h = math.log(n_min)  # the limit lam -> inf: uniform on the cheapest hypotheses
        else:
            for _ in range(100):
                mid = 0.5 * (lo + hi)
                if risk_at(mid)[0] > tau + RISK_EPS:
                    lo = mid
                else:
                    hi = mid
            # entropy decreases with lam, so the lower end (risk just above tau) bounds it above
            _, w = risk_at(lo)
            h = float(neg_xlogx(w).sum())
        best = max(best, h)
    return best * (1.0 + 1e-12) + 1e-15 if best > -math.inf else best


def _fano_inverse(h: NDArray[np.float64], k: NDArray[np.float64]) -> NDArray[np.float64]:
    """Smallest error ``e`` with ``h_b(e) + e log(k - 1) >= h`` (0/1 loss, ``k`` classes)."""
    h = np.asarray(h, dtype=np.float64)
    k = np.maximum(np.asarray(k, dtype=np.float64), 1.0)
    lo = np.zeros(h.shape)
    hi = np.where(k > 1, 1.0 - 1.0 / k, 0.0)
    logk1 = np.log(np.maximum(k - 1.0, 1.0))

    def phi(e: NDArray[np.float64]) -> NDArray[np.float64]:
        return neg_xlogx(e) + neg_xlogx(1.0 - e) + e * logk1

    for _ in range(60):
        mid = 0.5 * (lo + hi)
        low = phi(mid) < h
        lo = np.where(low, mid, lo)
        hi = np.where(low, hi, mid)
    return np.where(h > 0, lo, 0.0)


class _Heuristic:
    """Admissible lower bounds on the value of a batch of beliefs."""

    def __init__(self, problem: Problem, target: Target, budget: float | None) -> None:
        self.problem = problem
        self.target = target
        self.budget = budget
        self.cap = channel_capacity_bound(problem.likelihood)
        matrix, per_view = cost_structure(problem)
        if matrix:
            tc = problem.travel_costs.copy()
            np.fill_diagonal(tc, np.inf)
            cmin = np.minimum(tc.min(axis=0), problem.start_costs)
        else:
            cmin = per_view.copy()
        self.cmin = cmin
        with np.errstate(divide="ignore"):
            ratio = np.where(self.cap > 1e-15, cmin / np.maximum(self.cap, 1e-300), np.inf)
        self.unit = float(ratio.min()) if np.isfinite(ratio).any() else 0.0
        self.exact_lb = _LowerBound(problem, target, budget) if budget is None else None
        self.zero_one = bool(problem.is_01_loss)
        self._hmax: dict[bytes, float] = {}

    def hmax(self, support: NDArray[np.bool_]) -> float:
        key = np.packbits(support).tobytes()
        hit = self._hmax.get(key)
        if hit is None:
            hit = max_entropy_at_risk(self.problem.loss, support, self.target.tau)
            self._hmax[key] = hit
        return hit

    def target_lb(self, b: NDArray[np.float64]) -> NDArray[np.float64]:
        out = np.zeros(b.shape[0])
        if self.exact_lb is not None and self.exact_lb.useful:
            out = np.maximum(out, self.exact_lb(b))
        if self.target.vs_mode or self.unit <= 0.0:
            return out
        h = neg_xlogx(b).sum(axis=1)
        sup = b > 0
        hm = np.array([self.hmax(s) for s in sup])
        gap = np.where(np.isfinite(hm), np.maximum(h - hm, 0.0), 0.0)
        return np.maximum(out, self.unit * gap * (1.0 - 1e-9))

    def budget_lb(
        self, b: NDArray[np.float64], avail: NDArray[np.bool_], rem: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        if not self.zero_one:
            return np.zeros(b.shape[0])
        # r(b): most views affordable (cheapest first); entropy removable: the r largest caps
        cost = np.where(avail, self.cmin[None, :], np.inf)
        csum = np.cumsum(np.sort(cost, axis=1), axis=1)
        r = (csum <= rem[:, None] + 1e-9).sum(axis=1)
        caps = -np.sort(-np.where(avail, self.cap[None, :], 0.0), axis=1)
        csum_cap = np.concatenate([np.zeros((b.shape[0], 1)), np.cumsum(caps, axis=1)], axis=1)
        removable = csum_cap[np.arange(b.shape[0]), r]
        h = neg_xlogx(b).sum(axis=1)
        left = np.maximum(h - removable, 0.0)
        return _fano_inverse(left, (b > 0).sum(axis=1)) * (1.0 - 1e-9)


# --------------------------------------------------------------------------------------------
# the search
# --------------------------------------------------------------------------------------------


class _Search:
    def __init__(self, problem: Problem, target: Target, budget: float | None) -> None:
        self.problem = problem
        self.target = target
        self.budget = budget
        self.lik = problem.likelihood
        self.loss_t = problem.loss.T
        self.matrix, self.per_view = cost_structure(problem)
        self.weights = _hash_weights(problem.n_hypotheses)
        self.heur = _Heuristic(problem, target, budget)
        self.ids: dict[tuple[Any, ...], int] = {}
        self.beliefs: list[NDArray[np.float64]] = []
        self.state: list[tuple[NDArray[np.bool_], int, float | None]] = []  # (avail, cur, rem)
        self.risk: list[float] = []
        self.kids: list[
            tuple[NDArray[np.intp], NDArray[np.float64], NDArray[np.intp], NDArray[np.float64]]
            | None
        ] = []
        self.terminal: list[bool] = []
        self.lo = np.zeros(1024)
        self.up = np.zeros(1024)
        self.act = np.zeros(1024, dtype=np.intp)  # U's action: view, -1 stop, -2 seed
        self.seed_tree: dict[int, tuple[PolicyNode, float]] = {}
        self.n_expanded = 0

    # -- nodes ---------------------------------------------------------------------------
    def informative(self, b: NDArray[np.float64]) -> NDArray[np.bool_]:
        sup = (b > 0)[:, None, None, :]
        hi = np.where(sup, self.lik[None], -np.inf).max(axis=-1)
        lo = np.where(sup, self.lik[None], np.inf).min(axis=-1)
        return (hi > lo).any(axis=-1)

    def step_costs(self, cur: int) -> NDArray[np.float64]:
        if not self.matrix:
            return self.per_view
        return self.problem.start_costs if cur < 0 else self.problem.travel_costs[cur]

    def _key(
        self, h: NDArray[np.float64], avail: bytes, cur: int, rem: float | None
    ) -> tuple[Any, ...]:
        return (
            float(h[0]),
            float(h[1]),
            avail,
            cur if self.matrix else -1,
            None if rem is None else round(rem, 9),
        )

    def _grow(self) -> None:
        if len(self.beliefs) >= self.lo.size:
            self.lo = np.concatenate([self.lo, np.zeros(self.lo.size)])
            self.up = np.concatenate([self.up, np.zeros(self.up.size)])
            self.act = np.concatenate([self.act, np.zeros(self.act.size, dtype=np.intp)])

    def add_nodes(
        self,
        b: NDArray[np.float64],
        avail: NDArray[np.bool_],
        cur: NDArray[np.intp],
        rem: Sequence[float | None],
    ) -> NDArray[np.intp]:
        """Node ids of beliefs ``b`` (K, N), creating (and bounding) the new ones."""
        hashes = np.round(b, _ROUND) @ self.weights
        packed = np.packbits(avail, axis=1)
        out = np.empty(b.shape[0], dtype=np.intp)
        new: list[int] = []
        for k in range(b.shape[0]):
            key = self._key(hashes[k], packed[k].tobytes(), int(cur[k]), rem[k])
            nid = self.ids.get(key)
            if nid is None:
                nid = len(self.beliefs)
                self._grow()
                self.ids[key] = nid
                self.beliefs.append(b[k])
                self.state.append((avail[k].copy(), int(cur[k]), rem[k]))
                self.kids.append(None)
                new.append(k)
            out[k] = nid
        if new:
            idx = np.asarray(new)
            nb = b[idx]
            risks = (nb @ self.loss_t).min(axis=1)
            ids = out[idx]
            availb = avail[idx]
            if self.budget is None:
                met = self.target.met_batch(nb)
                term = met | ~availb.any(axis=1)
                lb = self.heur.target_lb(nb)
                lo = np.where(met, 0.0, np.where(term, math.inf, lb))
                up = np.where(met, 0.0, math.inf)
            else:
                rems = np.array([float(rem[k]) for k in new])  # type: ignore[arg-type]
                afford = np.zeros_like(availb)
                for i, k in enumerate(new):
                    afford[i] = availb[i] & (self.step_costs(int(cur[k])) <= rems[i] + 1e-9)
                term = ~afford.any(axis=1)
                lb = np.minimum(self.heur.budget_lb(nb, afford, rems), risks)
                lo = np.where(term, risks, lb)
                up = risks
            self.lo[ids] = lo
            self.up[ids] = up
            self.act[ids] = -1
            self.risk.extend(float(x) for x in risks)
            self.terminal.extend(bool(t) for t in term)
        return out

    def expand(self, nid: int) -> None:
        b = self.beliefs[nid]
        avail, cur, rem = self.state[nid]
        costs = self.step_costs(cur)
        cand = avail.copy()
        if rem is not None:
            cand &= costs <= rem + 1e-9
        js = np.flatnonzero(cand)
        joint = b[None, None, :] * self.lik[js]  # (J, O, N)
        po = joint.sum(-1)  # (J, O)
        ji, oi = np.nonzero(po > 0)
        child = joint[ji, oi] / po[ji, oi][:, None]
        shrunk = (child > 0).sum(axis=1) < int((b > 0).sum())
        cavail = np.repeat(avail[None, :], ji.size, axis=0)
        if shrunk.any():
            cavail[shrunk] &= self.informative(child[shrunk])
        cavail[np.arange(ji.size), js[ji]] = False
        ccur = js[ji].astype(np.intp)
        crem = [None if rem is None else round(rem - float(costs[js[a]]), 9) for a in ji]
        ids = self.add_nodes(child, cavail, ccur, crem)
        kid = np.full(po.shape, -1, dtype=np.intp)
        kid[ji, oi] = ids
        self.kids[nid] = (js, costs[js].astype(np.float64), kid, po)
        self.n_expanded += 1

    def q_values(self, nid: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        kids = self.kids[nid]
        assert kids is not None
        _, step, kid, po = kids
        has = kid >= 0
        safe = np.where(has, kid, 0)
        with np.errstate(invalid="ignore"):
            ql = np.where(has, po * self.lo[safe], 0.0).sum(axis=1)
            qu = np.where(has, po * self.up[safe], 0.0).sum(axis=1)
        if self.budget is None:
            ql = ql + step
            qu = qu + step
        return ql, qu

    def backup(self, nid: int) -> NDArray[np.float64]:
        ql, qu = self.q_values(nid)
        js = self.kids[nid][0]  # type: ignore[index]
        lo = float(ql.min()) if ql.size else math.inf
        if self.budget is not None:
            lo = min(lo, self.risk[nid])
        if lo > self.lo[nid]:
            self.lo[nid] = lo
        if qu.size:
            a = int(np.argmin(qu))
            cur_up = self.up[nid]
            if qu[a] < cur_up and (
                not math.isfinite(cur_up) or qu[a] < cur_up - 1e-15 * max(1.0, abs(qu[a]))
            ):
                self.up[nid] = float(qu[a])
                self.act[nid] = int(js[a])
        if self.lo[nid] > self.up[nid]:  # rounding: the bounds have met
            self.lo[nid] = self.up[nid]
        return ql

    def gap(self, ids: NDArray[np.intp]) -> NDArray[np.float64]:
        lo, up = self.lo[ids], self.up[ids]
        with np.errstate(invalid="ignore"):
            g = np.where(up == lo, 0.0, up - lo)
            tiny = g <= _GAP_TOL * np.maximum(1.0, np.abs(np.where(np.isfinite(up), up, 0.0)))
        return np.where(tiny, 0.0, np.nan_to_num(g, nan=0.0))

    def trial(self, nid: int) -> None:
        """One HSVI trial from ``nid``: down the view with the least lower bound and the
        outcome with the largest ``p (U - L)`` to an unexpanded belief, then back up."""
        path: list[int] = []
        while True:
            if self.terminal[nid]:
                break
            if self.kids[nid] is None:
                self.expand(nid)
            ql = self.backup(nid)
            path.append(nid)
            if self.gap(np.array([nid]))[0] <= 0.0:
                break
            kids = self.kids[nid]
            assert kids is not None
            _, _, kid, po = kids
            a = int(np.argmin(ql))
            row = kid[a]
            has = row >= 0
            if not has.any():
                break
            w = np.where(has, po[a] * self.gap(np.where(has, row, 0)), -1.0)
            o = int(np.argmax(w))
            if w[o] <= 0.0:
                break
            nid = int(row[o])
        for p in reversed(path):
            self.backup(p)

    # -- seeds ---------------------------------------------------------------------------
    def add_seed(self, root: int, tree: PolicyNode) -> float:
        """Walk a seed policy's tree from the root belief; record its cost-to-go as upper
        bounds. Returns the seed's value at the root."""
        b0 = self.beliefs[root]
        avail, cur, rem = self.state[root]
        return self._walk(tree, b0, avail, cur, rem, root)

    def _walk(
        self,
        node: PolicyNode,
        b: NDArray[np.float64],
        avail: NDArray[np.bool_],
        cur: int,
        rem: float | None,
        nid: int,
    ) -> float:
        risk = float((b @ self.loss_t).min())
        if node.is_leaf:
            if self.budget is not None:
                val = risk
            else:
                val = 0.0 if bool(self.target.met_batch(b[None])[0]) else math.inf
        else:
            j = node.view
            step = float(self.step_costs(cur)[j])
            nrem = None if rem is None else round(rem - step, 9)
            joint = b[None, :] * self.lik[j]  # (O, N)
            po = joint.sum(-1)
            kids = dict(node.children)
            val = 0.0 if self.budget is not None else step
            outs = np.flatnonzero(po > 0)
            child = joint[outs] / po[outs][:, None]
            shrunk = (child > 0).sum(axis=1) < int((b > 0).sum())
            cavail = np.repeat(avail[None, :], outs.size, axis=0)
            if shrunk.any():
                cavail[shrunk] &= self.informative(child[shrunk])
            cavail[:, j] = False
            ids = self.add_nodes(child, cavail, np.full(outs.size, j), [nrem] * outs.size)
            for i, o in enumerate(outs):
                sub = kids.get(int(o))
                if sub is None:  # the seed stopped where we do not (cannot happen on its tree)
                    return math.inf
                val += float(po[o]) * self._walk(sub, child[i], cavail[i], j, nrem, int(ids[i]))
        if val < self.up[nid] and (
            not math.isfinite(self.up[nid]) or val < self.up[nid] - 1e-15 * max(1.0, abs(val))
        ):
            self.up[nid] = val
            self.act[nid] = -2
            self.seed_tree[nid] = (node, val)
        return val

    # -- the best policy found -----------------------------------------------------------
    def tree(self, nid: int, prob: float, budget_nodes: list[int]) -> PolicyNode:
        budget_nodes[0] -= 1
        if budget_nodes[0] < 0:
            raise LimitExceeded("the best policy's tree has too many nodes to write down")
        b = self.beliefs[nid]
        risks = b @ self.loss_t
        a = int(self.act[nid])
        if a == -2:
            node, _ = self.seed_tree[nid]
            return _rescaled(node, prob / node.probability if node.probability > 0 else 0.0)
        kids = self.kids[nid]
        if a < 0 or kids is None:
            return PolicyNode(-1, prob, float(risks.min()), int(risks.argmin()))
        js, _, kid, po = kids
        k = int(np.flatnonzero(js == a)[0])
        out = []
        for o in np.flatnonzero(kid[k] >= 0):
            out.append((int(o), self.tree(int(kid[k, o]), prob * float(po[k, o]), budget_nodes)))
        return PolicyNode(a, prob, float(risks.min()), int(risks.argmin()), tuple(out))


def _rescaled(node: PolicyNode, factor: float) -> PolicyNode:
    return PolicyNode(
        node.view,
        node.probability * factor,
        node.risk,
        node.decision,
        tuple((o, _rescaled(c, factor)) for o, c in node.children),
    )


# --------------------------------------------------------------------------------------------
# results and the entry point
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class BoundsResult:
    """Certified bounds on the optimal value of a problem.

    Attributes
    ----------
    lower, upper : float
        ``lower <= OPT <= upper``: expected travel cost to meet the target (``budget=None``) or
        the minimum expected final Bayes risk within the budget.
    kind : str
        ``"adaptive"`` or ``"fixed-set"``.
    tau, budget : float or None
    seeds : dict of str to float
        Each seed policy's exact value (``inf``: it misses the target on some path; absent
        when its tree was too large to evaluate, see ``notes``).
    n_states, n_expanded : int
        Beliefs met and beliefs expanded by the search.
    seconds : float
        Wall time spent.
    exact : bool
        Whether the bounds met (``upper - lower <= 1e-9 max(1, |upper|)``).
    tree : PolicyNode or None
        The tree of the policy whose value is ``upper`` (None when too large to write down).
    notes : tuple of str
    """

    lower: float
    upper: float
    kind: str
    tau: float | None
    budget: float | None
    seeds: dict[str, float]
    n_states: int
    n_expanded: int
    seconds: float
    exact: bool
    tree: PolicyNode | None
    problem: Problem = field(repr=False)
    notes: tuple[str, ...] = ()
    views: tuple[int, ...] | None = None

    @property
    def width(self) -> float:
        """``upper - lower``."""
        return self.upper - self.lower

    @property
    def relative_width(self) -> float:
        """``(upper - lower) / upper`` (0 when both are 0)."""
        if self.upper == self.lower:
            return 0.0
        return self.width / abs(self.upper) if self.upper else math.inf

    def policy(self, name: str | None = None) -> Policy:
        """The policy whose value is ``upper``, runnable in ``ac.evaluate``.

        Raises
        ------
        LimitExceeded
            When its tree was too large to write down.
        """
        if self.tree is None:
            raise LimitExceeded(
                "the best policy found has no tree (too many nodes); see BoundsResult.notes"
            )
        return OptimalTreePolicy(self.tree, name=name or f"bounds-{self.kind}")

    def summary(self) -> str:
        """A few lines for the terminal: the goal, the interval, each seed policy's exact value."""
        goal = (
            f"minimum expected loss with travel cost <= {self.budget:g}"
            if self.budget is not None
            else f"minimum expected cost, per-path target tau = {self.tau:g}"
        )
        lines = [
            f"{self.kind} optimum ({goal})",
            f"  certified interval [{self.lower:.6g}, {self.upper:.6g}]"
            f" (width {self.relative_width:.3%} of the upper bound"
            f"{', exact' if self.exact else ''})",
        ]
        for name, v in self.seeds.items():
            lines.append(f"  seed {name}: exact value {v:.6g}")
        lines.append(f"  {self.n_states} beliefs, {self.n_expanded} expanded, {self.seconds:.2f} s")
        lines.extend(f"  note: {n}" for n in self.notes)
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.summary()


def bounds(
    problem: Problem,
    *,
    tau: float = 0.0,
    adaptive: bool = True,
    budget: float | None = None,
    seconds: float = 10.0,
    seeds: Sequence[str | Policy] = DEFAULT_SEEDS,
    max_states: int = 2_000_000,
    max_seed_nodes: int = 50_000,
    max_tree_nodes: int = 200_000,
) -> BoundsResult:
    """Certified lower and upper bounds on the optimal expected cost (see the module docstring).

    Parameters
    ----------
    problem : Problem
        A tabular problem with unit, per-view or travel-matrix costs.
    tau : float, default 0.0
        Per-path Bayes-risk target (ignored when ``budget`` is given).
    adaptive : bool, default True
        Bounds on the best policy tree (``True``) or on the best fixed set (``False``).
    budget : float, optional
        Bound the minimum expected loss with travel cost at most ``budget`` on every path.
    seconds : float, default 10
        Wall-time budget (the search stops earlier when the bounds meet). The seeds are
        evaluated first; each is bounded by ``max_seed_nodes``, not by time, and seeds after
        the first attempt are skipped once the time is spent, so a slow seed can overrun it.
    seeds : sequence of registry names or deterministic policies
        Policies evaluated exactly for the first upper bounds; one too large to evaluate within
        ``max_seed_nodes`` tree nodes is skipped (with a note).
    max_states : int
        Beliefs the search may keep in memory.
    max_seed_nodes, max_tree_nodes : int
        Largest seed tree evaluated, and largest best-policy tree written down.

    Returns
    -------
    BoundsResult

    Raises
    ------
    InvalidArgument
        A negative or non-finite ``seconds`` or ``budget``.
    InvalidProblem
        A non-tabular problem or a bad ``tau`` (as in ``optimal_policy``).
    InfeasibleTarget
        The search proved the target unreachable on some path (lower bound ``inf``).

    Examples
    --------
    >>> from activeclass.theory import binary_search_instance
    >>> r = bounds(binary_search_instance(8), seconds=5)
    >>> r.lower, r.upper, r.exact
    (3.0, 3.0, True)
    """
    seconds = float(seconds)
    if not math.isfinite(seconds) or seconds < 0:
        raise InvalidArgument(f"seconds = {seconds!r}: must be finite and >= 0")
    if budget is not None:
        budget = float(budget)
        if not math.isfinite(budget) or budget < 0:
            raise InvalidArgument(f"budget = {budget!r}: must be finite and >= 0")
    check_int("max_states", max_states, minimum=1)
    target = Target(problem, tau)
    t0 = time.perf_counter()
    if not adaptive:
        return _fixed(problem, target, budget, seconds, seeds, max_states, t0)
    lim = sys.getrecursionlimit()
    sys.setrecursionlimit(max(lim, 10 * problem.n_views + 1000))
    try:
        return _adaptive(
            problem,
            target,
            budget,
            seconds,
            seeds,
            max_states,
            max_seed_nodes,
            max_tree_nodes,
            t0,
        )
    finally:
        sys.setrecursionlimit(lim)


def _adaptive(
    problem: Problem,
    target: Target,
    budget: float | None,
    seconds: float,
    seeds: Sequence[str | Policy],
    max_states: int,
    max_seed_nodes: int,
    max_tree_nodes: int,
    t0: float,
) -> BoundsResult:
    from activeclass.policies import make

    s = _Search(problem, target, budget)
    b0 = problem.prior.copy()
    avail0 = s.informative(b0[None])
    root = int(s.add_nodes(b0[None], avail0, np.array([-1]), [budget])[0])
    notes: list[str] = []
    seed_vals: dict[str, float] = {}
    deadline = t0 + seconds
    for spec in seeds:
        pol = make(spec)
        if time.perf_counter() > deadline and (seed_vals or notes):
            notes.append(f"seed {pol.name}: skipped, the time was spent")
            continue
        try:
            ev = evaluate_exactly(
                problem,
                pol,
                tau=None if budget is not None else target.tau,
                budget=budget,
                max_nodes=max_seed_nodes,
            )
        except LimitExceeded:
            notes.append(f"seed {pol.name}: tree larger than max_seed_nodes = {max_seed_nodes}")
            continue
        seed_vals[pol.name] = s.add_seed(root, ev.tree)
    while True:
        if s.gap(np.array([root]))[0] <= 0.0:
            break
        if s.terminal[root] or time.perf_counter() > deadline:
            break
        if len(s.beliefs) >= max_states:
            notes.append(f"stopped at max_states = {max_states} beliefs")
            break
        s.trial(root)
    lo, up = float(s.lo[root]), float(s.up[root])
    if math.isinf(lo):
        raise InfeasibleTarget(
            f"tau = {target.tau:g}: the target ({target.describe()}) cannot be met on every path"
        )
    tree: PolicyNode | None = None
    if math.isfinite(up):
        try:
            tree = s.tree(root, 1.0, [max_tree_nodes])
        except LimitExceeded:
            notes.append(f"best policy's tree has more than max_tree_nodes = {max_tree_nodes}")
    exact = up == lo or (math.isfinite(up) and up - lo <= 1e-9 * max(1.0, abs(up)))
    return BoundsResult(
        lower=lo,
        upper=up,
        kind="adaptive",
        tau=None if budget is not None else target.tau,
        budget=budget,
        seeds=seed_vals,
        n_states=len(s.beliefs),
        n_expanded=s.n_expanded,
        seconds=time.perf_counter() - t0,
        exact=bool(exact),
        tree=tree,
        problem=problem,
        notes=tuple(notes),
    )


def _greedy_fixed_set(
    problem: Problem, target: Target, budget: float | None, max_rows: int = 1 << 17
) -> tuple[tuple[int, ...], float] | None:
    """The greedy fixed set (each step: the view that most lowers the expected Bayes risk,
    ties to information gain) and its exact value, or None when the posterior rows explode."""
    from activeclass.theory.optimal import _extend

    lik = problem.likelihood
    m = problem.n_views
    matrix, per_view = cost_structure(problem)
    if matrix:
        return None
    rows, mass = problem.prior[None, :].copy(), np.ones(1)
    chosen: list[int] = []
    spent = 0.0
    while True:
        met = target.met_batch(rows)
        risk = float((mass * np.asarray(target.risk(rows))).sum())
        if budget is None and met.all():
            return tuple(chosen), spent
        left = [j for j in range(m) if j not in chosen]
        if budget is not None:
            left = [j for j in left if spent + per_view[j] <= budget + 1e-9]
        if not left:
            return (tuple(chosen), risk) if budget is not None else None
        joint = rows[:, None, None, :] * lik[left][None]  # (S, J, O, N)
        po = joint.sum(-1)
        post_risk = (joint @ problem.loss.T).min(axis=-1)  # (S, J, O): unnormalized risk
        exp_risk = (mass[:, None] * post_risk.sum(-1)).sum(0)
        h = np.where(po > 0, neg_xlogx(joint / np.where(po > 0, po, 1.0)[..., None]).sum(-1), 0)
        exp_h = (mass[:, None] * (po * h).sum(-1)).sum(0)
        score = exp_risk / np.maximum(per_view[left], 1e-300)
        best = np.lexsort((exp_h, score))[0]
        j = left[int(best)]
        chosen.append(j)
        spent += float(per_view[j])
        rows, mass = _extend(lik[j], rows, mass)
        if rows.shape[0] > max_rows:
            return None


def _fixed_subsets_within_budget(
    problem: Problem,
    target: Target,
    budget: float,
    *,
    max_sets: int = 200_000,
    max_rows: int = 1 << 16,
) -> tuple[tuple[int, ...], float, int] | None:
    """The exact best fixed set within ``budget`` (per-view costs) by enumerating every
    affordable set, or None when there are more than ``max_sets`` of them or a set's posterior
    rows exceed ``max_rows``. A set's value is the expected Bayes risk after all its views."""
    from math import comb

    from activeclass.theory.optimal import _extend

    matrix, per_view = cost_structure(problem)
    if matrix:
        return None
    m = problem.n_views
    positive = per_view[per_view > 0]
    k_max = m if positive.size < m else int(min(m, budget // max(positive.min(), 1e-300)))
    if sum(comb(m, k) for k in range(k_max + 1)) > max_sets:
        return None
    lik = problem.likelihood
    best: list[Any] = [math.inf, (), 0]

    def visit(
        start: int,
        chosen: list[int],
        spent: float,
        rows: NDArray[np.float64],
        mass: NDArray[np.float64],
    ) -> bool:
        best[2] += 1
        val = float((mass * np.asarray(target.risk(rows))).sum())
        if val < best[0] - 1e-12 * max(1.0, abs(val)):
            best[0], best[1] = val, tuple(chosen)
        for j in range(start, m):
            if spent + per_view[j] > budget + 1e-9:
                continue
            nr, nm = _extend(lik[j], rows, mass)
            if nr.shape[0] > max_rows:
                return False
            if not visit(j + 1, [*chosen, j], spent + float(per_view[j]), nr, nm):
                return False
        return True

    if not visit(0, [], 0.0, problem.prior[None, :].copy(), np.ones(1)):
        return None
    return best[1], float(best[0]), int(best[2])


def _exact_fixed(
    problem: Problem,
    tau: float | None,
    budget: float | None,
    value: float,
    views: tuple[int, ...] | None,
    tree: PolicyNode | None,
    n_states: int,
    note: str,
    t0: float,
) -> BoundsResult:
    return BoundsResult(
        lower=value,
        upper=value,
        kind="fixed-set",
        tau=tau,
        budget=budget,
        seeds={},
        n_states=n_states,
        n_expanded=0,
        seconds=time.perf_counter() - t0,
        exact=True,
        tree=tree,
        problem=problem,
        notes=(note,),
        views=views,
    )


def _fixed(
    problem: Problem,
    target: Target,
    budget: float | None,
    seconds: float,
    seeds: Sequence[str | Policy],
    max_states: int,
    t0: float,
) -> BoundsResult:
    notes: list[str] = []
    if budget is not None:
        found = _fixed_subsets_within_budget(problem, target, budget)
        if found is not None:
            views, val, n_sets = found
            note = f"exact: every affordable set enumerated ({n_sets} sets)"
            return _exact_fixed(problem, None, budget, val, views, None, n_sets, note, t0)
        notes.append("exact fixed set: too many affordable sets or posterior rows to enumerate")
    else:
        matrix, _ = cost_structure(problem)
        # the exact solver's exhaustive search keeps every posterior row of a set: only run it
        # when they are few (or the MILP applies), never to exhaust memory
        small = problem.n_outcomes**problem.n_views <= 1 << 20
        if (target.tau == 0.0 and not matrix) or small:
            try:
                ex = optimal_policy(
                    problem,
                    tau=target.tau,
                    adaptive=False,
                    ordering=False,
                    time_limit=max(seconds, 1.0),
                )
                return _exact_fixed(
                    problem,
                    target.tau,
                    None,
                    ex.expected_cost,
                    ex.views,
                    ex.tree,
                    ex.n_states,
                    "exact fixed-set optimum",
                    t0,
                )
            except LimitExceeded as exc:
                notes.append(f"exact fixed set refused: {exc}")
        else:
            notes.append("exact fixed set: O^M posterior rows, beyond the exact search")
    ad = _adaptive(problem, target, budget, seconds / 2, seeds, max_states, 200_000, 0, t0)
    lower = ad.lower
    notes.append("lower bound: the adaptive lower bound (a fixed set is an adaptive policy)")
    greedy = _greedy_fixed_set(problem, target, budget)
    fixed_views: tuple[int, ...] | None = None
    if greedy is None:
        upper = math.inf
        notes.append("upper bound: the greedy fixed set could not be evaluated exactly")
    else:
        fixed_views, upper = greedy
        notes.append(f"upper bound: the greedy fixed set {list(fixed_views)}, evaluated exactly")
    return BoundsResult(
        lower=lower,
        upper=upper,
        kind="fixed-set",
        tau=None if budget is not None else target.tau,
        budget=budget,
        seeds={},
        n_states=ad.n_states,
        n_expanded=ad.n_expanded,
        seconds=time.perf_counter() - t0,
        exact=bool(upper - lower <= 1e-9 * max(1.0, abs(upper))),
        tree=None,
        problem=problem,
        notes=tuple(notes),
        views=fixed_views,
    )
