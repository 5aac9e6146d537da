"""Information gain of a *set* of views, and greedy (plain or lazy) maximization of it.

For conditionally independent outcomes, ``F(A) = I(H; O_A | b)`` is monotone submodular in the
set of views ``A`` (Krause and Guestrin, UAI 2005), so greedy selection is within ``1 - 1/e`` of
the best set of the same size. By the chain rule the marginal gain of a view is an expected
one-step gain over what the set could show,

.. math:: F(A \\cup \\{m\\}) - F(A) = I(H; O_m \\mid O_A, b)
          = \\sum_{o_A} P(o_A \\mid b)\\, I(H; O_m \\mid b_{o_A}),

which is computed over a weighted batch of posteriors ``b_{o_A}``: every joint outcome of ``A``
while there are at most ``max_tuples`` of them (exact), otherwise ``n_samples`` joint draws of
(hypothesis, outcomes) from the belief (a seeded Monte Carlo estimate; once switched, the set
stays on samples; lazy evaluation then refreshes every candidate each round, because sampled
gains are not submodular). A model that cannot be tabulated (continuous features) is sampled from the
start through the observation-model protocol (``sample``, ``log_likelihood`` and the model's own
one-step ``information_gain``). Each sample is a history drawn jointly with its hypothesis, so a
model that gives the gain of one stratum (``stratum_information_gain``, the score models) is
asked only for the stratum each history was drawn from: the same expectation when the samples
and the likelihood are one model, at ``M S N`` per history instead of the ``M S K^2`` of the
model's whole stratified sum (with unknown pose at ``N = 1,200`` the difference between minutes
and hours a plan). Gains are reduced with elementwise sums along fixed axes, so the gain of a
view does not depend on which other views are evaluated with it: lazy and plain greedy see
bit-identical numbers and choose identical orders, in the exact and in the sampled regime.
"""

from __future__ import annotations

import heapq
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from activeclass._ties import TIE_TOL
from activeclass._validation import as_index_array
from activeclass.belief import Belief, as_probs
from activeclass.errors import InvalidProblem, LimitExceeded
from activeclass.observation import neg_xlogx as entr
from activeclass.problem import Problem

__all__ = ["GreedyResult", "SetGain", "greedy_order", "set_information_gain"]

# Bound the (S, V, O, N) temporaries of a gain evaluation to about this many floats.
_CHUNK_FLOATS = 1 << 22


class SetGain:
    """Incremental ``I(H; O_A | b)`` for a growing set (or, with revisits, multiset) ``A``.

    With ``target="class"`` (the default for a problem with classes) it is ``I(C; O_A | b)``,
    the information about the class: the same chain rule over the same posteriors, each
    posterior's one-step gain taken about the class. That objective is monotone but not
    submodular (views are independent given the hypothesis, not given the class), so
    :func:`greedy_order` re-evaluates every candidate each round for it.

    Parameters
    ----------
    problem : Problem
        A tabular problem, or one whose model compiles to a table (``problem.tabular()``).
    belief : Belief or array-like of shape (N,), optional
        The belief the set is planned from; default the prior.
    max_tuples : int, default 4096
        Enumerate joint outcomes exactly while there are at most this many with non-zero
        probability.
    n_samples : int, default 2048
        Monte Carlo sample size once enumeration would exceed ``max_tuples``.
    rng : numpy.random.Generator, optional
        Needed only if the Monte Carlo regime is reached; a missing ``rng`` then raises.
    target : {"class", "hypothesis"} or None, default None
        What the information is about (:data:`activeclass.objectives.TARGETS`; None: the class
        when the problem has classes).
    """

    def __init__(
        self,
        problem: Problem,
        belief: Belief | ArrayLike | None = None,
        *,
        max_tuples: int = 4096,
        n_samples: int = 2048,
        rng: np.random.Generator | None = None,
        target: str | None = None,
    ) -> None:
        from activeclass.objectives import target_is_class

        self._classes = problem.classes if target_is_class(problem, target) else None
        self._class_gains: tuple[int, NDArray[np.float64]] | None = None
        self._model_gains: tuple[int, NDArray[np.float64]] | None = None
        try:
            table = problem.tabular()  # compiles an enumerable feature model
        except (InvalidProblem, LimitExceeded):
            table = None  # continuous outcomes: Monte Carlo through the model's protocol
        self._model = problem.model
        self._lik = None if table is None else table.likelihood  # (M, O, N)
        self._cond = None if table is None else table.conditional_entropy  # (M, N)
        p = problem.prior if belief is None else as_probs(problem, belief)
        if p.ndim != 1:
            raise InvalidProblem(f"belief: expected one belief of shape (N,), got {p.shape}")
        if max_tuples < 1 or n_samples < 1:
            raise InvalidProblem(
                f"max_tuples={max_tuples}, n_samples={n_samples}: both must be positive"
            )
        self._problem = problem
        self._max_tuples = int(max_tuples)
        self._n_samples = int(n_samples)
        self._rng = rng
        self._post = p[None, :].copy()  # (S, N) posteriors b_{o_A}
        self._w = np.ones(1)  # (S,) weights P(o_A | b), or 1/S on samples
        self._h: NDArray[np.intp] | None = None  # (S,) true hypothesis of each sample
        self.views: list[int] = []
        self.value = 0.0
        self.n_evaluations = 0
        if self._lik is None:
            self._to_samples()

    @property
    def exact(self) -> bool:
        """Whether the value is an exact enumeration (no Monte Carlo yet)."""
        return self._h is None

    @property
    def submodular(self) -> bool:
        """Whether stale marginal gains are upper bounds (exact joint gain; lazy greedy's
        premise): not for Monte Carlo estimates, nor for the information about a class."""
        return self._h is None and self._classes is None

    @property
    def n_support(self) -> int:
        """Number of posteriors (joint outcomes or samples) the set is represented by."""
        return int(self._w.size)

    def gains(self, views: Sequence[int] | NDArray[np.intp]) -> NDArray[np.float64]:
        """Marginal gains ``I(H; O_m | O_A, b)`` in nats for each of ``views``."""
        v = as_index_array("views", views, self._problem.n_views, what="view").reshape(-1)
        self.n_evaluations += int(v.size)
        if self._classes is not None:
            return self._class_set_gains()[v]
        if self._lik is None:
            return self._model_set_gains()[v]
        lik, cond_h = self._lik, self._cond
        assert lik is not None and cond_h is not None  # internal: the tabular branch
        s, n = self._post.shape
        o = lik.shape[1]
        out = np.empty(v.size)
        step = max(1, _CHUNK_FLOATS // max(1, s * o * n))
        for i in range(0, v.size, step):
            vv = v[i : i + step]
            pred = (self._post[:, None, None, :] * lik[vv][None]).sum(axis=-1)  # (S,V,O)
            cond = (self._post[:, None, :] * cond_h[vv][None]).sum(axis=-1)  # (S, V)
            per = entr(pred).sum(axis=-1) - cond  # (S, V) one-step IG of each posterior
            out[i : i + step] = (self._w[:, None] * per).sum(axis=0)
        return np.maximum(out, 0.0)

    def _class_set_gains(self) -> NDArray[np.float64]:
        """Marginal ``I(C; O_m | O_A, b)`` of every view (all at once, kept until the next add)."""
        if self._lik is None:
            return self._model_set_gains()
        key = len(self.views)
        if self._class_gains is None or self._class_gains[0] != key:
            assert self._classes is not None
            per = self._problem.tabular().class_information_gain(self._post, self._classes)
            per = np.asarray(per)  # (S, M) one-step class gain of each posterior
            self._class_gains = (key, np.maximum((self._w[:, None] * per).sum(axis=0), 0.0))
        return self._class_gains[1]

    def _model_set_gains(self) -> NDArray[np.float64]:
        """Marginal gains of every view from the model itself (all views at once, so a view's
        value never depends on which others are asked for; kept until the next add): each
        history's stratum when the model gives it, else each posterior's whole one-step gain."""
        key = len(self.views)
        if self._model_gains is None or self._model_gains[0] != key:
            stratum = getattr(self._model, "stratum_information_gain", None)
            if stratum is not None:
                per = stratum(self._post, self._h, self._classes)
            elif self._classes is not None:
                per = self._model.class_information_gain(self._post, self._classes)  # type: ignore[attr-defined]
            else:
                per = self._model.information_gain(self._post)
            gain = np.maximum((self._w[:, None] * np.asarray(per)).sum(axis=0), 0.0)
            self._model_gains = (key, gain)
        return self._model_gains[1]

    def add(self, view: int) -> float:
        """Add ``view`` to the set; returns its marginal gain."""
        view = int(as_index_array("view", view, self._problem.n_views, what="view"))
        if not self._problem.allow_revisit and view in self.views:
            raise InvalidProblem(
                f"view {view} is already in the set and the problem does not allow revisits"
            )
        g = float(self.gains([view])[0])
        self.n_evaluations -= 1  # the gain of the chosen view is bookkeeping, not a search step
        if self._lik is None:
            self._model_add(int(view))
            self.views.append(int(view))
            self.value += g
            return g
        lik = self._lik[int(view)]  # (O, N)
        if self._h is None:
            joint = self._post[:, None, :] * lik[None]  # (S, O, N) P(h | o_A) P(o_m | h)
            pm = joint.sum(axis=-1)  # (S, O) P(o_m | o_A)
            w = (self._w[:, None] * pm).reshape(-1)
            keep = w > 0
            if int(keep.sum()) <= self._max_tuples:
                post = joint.reshape(-1, joint.shape[-1])[keep]
                self._post = post / post.sum(axis=-1, keepdims=True)
                self._w = w[keep]
            else:
                self._to_samples()
                self._sample_add(lik)
        else:
            self._sample_add(lik)
        self.views.append(int(view))
        self.value += g
        return g

    def _to_samples(self) -> None:
        if self._rng is None:
            raise InvalidProblem(
                "rng: the set's joint outcomes exceed max_tuples, so a Monte Carlo estimate is "
                "needed; pass rng=np.random.default_rng(seed)"
            )
        rng = self._rng
        s = rng.choice(self._w.size, size=self._n_samples, p=self._w / self._w.sum())
        post = self._post[s]
        cdf = np.cumsum(post, axis=-1)
        cdf /= cdf[:, -1:]
        h = (cdf <= rng.random(self._n_samples)[:, None]).sum(axis=-1)
        self._post = post
        self._w = np.full(self._n_samples, 1.0 / self._n_samples)
        self._h = h.astype(np.intp)

    def _model_add(self, view: int) -> None:
        assert self._h is not None and self._rng is not None  # internal invariant
        views = np.full(self._h.size, view, dtype=np.intp)
        o = self._model.sample(views, self._h, rng=self._rng)
        with np.errstate(divide="ignore"):
            lp = np.log(self._post) + self._model.log_likelihood(views, o)
        lp -= lp.max(axis=-1, keepdims=True)
        post = np.exp(lp)
        self._post = post / post.sum(axis=-1, keepdims=True)

    def _sample_add(self, lik: NDArray[np.float64]) -> None:
        assert self._h is not None and self._rng is not None  # internal invariant
        p = lik[:, self._h].T  # (S, O)
        cdf = np.cumsum(p, axis=-1)
        cdf /= cdf[:, -1:]
        o = (cdf <= self._rng.random(self._h.size)[:, None]).sum(axis=-1)
        post = self._post * lik[o]  # (S, N)
        self._post = post / post.sum(axis=-1, keepdims=True)


def set_information_gain(
    problem: Problem,
    views: Sequence[int],
    belief: Belief | ArrayLike | None = None,
    *,
    max_tuples: int = 1 << 16,
    n_samples: int = 4096,
    rng: np.random.Generator | None = None,
    target: str | None = None,
) -> float:
    """``I(H; O_A | b)`` in nats for the (multi)set of ``views``, by the chain rule.

    Exact while the joint outcomes with non-zero probability number at most ``max_tuples``.
    ``target="class"`` (the default when the problem has classes) gives ``I(C; O_A | b)``.

    Examples
    --------
    Two looks at a view that reports the truth with probability 0.9, uniform prior: the pair
    shows (0,0) or (1,1) with probability 0.41 each and (0,1) or (1,0) with 0.09 each, so
    ``H(O_1, O_2) = 1.164542`` and ``I = 1.164542 - 2 H(0.9) = 0.514375`` nats; the second look
    adds 0.146311, less than the first's 0.368064 (diminishing returns).

    >>> import activeclass as ac
    >>> p = ac.Problem([[[0.9, 0.1], [0.1, 0.9]]], allow_revisit=True)
    >>> round(set_information_gain(p, [0]), 6), round(set_information_gain(p, [0, 0]), 6)
    (0.368064, 0.514375)
    """
    sg = SetGain(
        problem, belief, max_tuples=max_tuples, n_samples=n_samples, rng=rng, target=target
    )
    for v in as_index_array("views", views, problem.n_views, what="view").reshape(-1):
        sg.add(int(v))
    return sg.value


@dataclass(frozen=True)
class GreedyResult:
    """An ordering chosen by greedy set-IG maximization.

    Attributes
    ----------
    order : tuple of int
        Views in the order chosen.
    gains : tuple of float
        Marginal gain (nats) of each view when it was chosen.
    n_evaluations : int
        Single-view gain evaluations spent searching.
    exact : bool
        Whether every gain was computed by exact enumeration.
    """

    order: tuple[int, ...]
    gains: tuple[float, ...]
    n_evaluations: int
    exact: bool

    @property
    def value(self) -> float:
        """``I(H; O_A)`` of the whole ordering's set, the sum of the marginal gains."""
        return float(sum(self.gains))


def greedy_order(
    problem: Problem,
    k: int | None = None,
    belief: Belief | ArrayLike | None = None,
    *,
    lazy: bool = True,
    candidates: Sequence[int] | None = None,
    max_tuples: int = 4096,
    n_samples: int = 2048,
    rng: np.random.Generator | None = None,
    target: str | None = None,
) -> GreedyResult:
    """Greedy maximization of ``I(H; O_A | b)`` over ``k`` views (default: every view once).

    With ``lazy=True`` this is Minoux's accelerated greedy: stale marginal gains are upper bounds
    (submodularity), so a candidate whose freshly recomputed gain still tops the heap is the
    greedy choice without re-evaluating the rest. Ties go to the lowest view index, exactly as
    in plain greedy. Revisits follow ``problem.allow_revisit``. ``target`` as in
    :class:`SetGain` (the class of a grouped problem by default; that objective is not
    submodular, so every candidate is re-evaluated each round, as plain greedy does).
    """
    m = problem.n_views
    if candidates is None:
        pool = list(range(m))
    else:
        pool = sorted(
            set(as_index_array("candidates", candidates, m, what="view").reshape(-1).tolist())
        )
    revisit = problem.allow_revisit
    if k is None:
        k = len(pool)
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)):
        raise InvalidProblem(f"k = {k!r}: expected an integer number of views")
    if k < 0 or (not revisit and k > len(pool)) or (k > 0 and not pool):
        raise InvalidProblem(f"k = {k}: must lie in 0..{len(pool)} (views available)")
    sg = SetGain(
        problem, belief, max_tuples=max_tuples, n_samples=n_samples, rng=rng, target=target
    )
    order: list[int] = []
    gains: list[float] = []
    if lazy:
        # heap of (-upper bound, view, round the bound was computed in)
        init = sg.gains(pool) if pool else np.empty(0)
        heap = [(-float(g), v, 0) for g, v in zip(init, pool, strict=True)]
        heapq.heapify(heap)
        for rnd in range(k):
            if not sg.submodular:
                # Monte Carlo gains, and gains about a class, are not submodular (each add draws
                # new outcomes; views are independent given the hypothesis, not the class), so
                # stale bounds are not upper bounds: refresh every candidate, as plain greedy.
                cands = sorted({e[1] for e in heap})
                fresh = sg.gains(cands)
                heap = [(-float(x), c, rnd) for x, c in zip(fresh, cands, strict=True)]
                heapq.heapify(heap)
            while True:
                neg, v, when = heapq.heappop(heap)
                if when == rnd:
                    break
                g = float(sg.gains([v])[0])
                heapq.heappush(heap, (-g, v, rnd))
            # Plain greedy takes the lowest index among gains within TIE_TOL of the best. Every
            # other entry's bound is <= best, so only entries whose bound is within tolerance can
            # tie: pop them all, refresh stale ones, keep the lowest-index tie.
            best = -neg
            tol = TIE_TOL * max(1.0, abs(best))
            near: list[tuple[float, int, int]] = []
            while heap and -heap[0][0] >= best - tol:
                neg2, v2, when2 = heapq.heappop(heap)
                if when2 != rnd:
                    neg2 = -float(sg.gains([v2])[0])
                near.append((neg2, v2, rnd))
            ties = [e[1] for e in near if -e[0] >= best - tol and e[1] < v]
            if ties:
                winner = min(ties)
                near = [e for e in near if e[1] != winner] + [(neg, v, rnd)]
                v = winner
            for e in near:
                heapq.heappush(heap, e)
            order.append(v)
            gains.append(sg.add(v))
            if revisit:
                heapq.heappush(heap, (-float(sg.gains([v])[0]), v, rnd + 1))
    else:
        remaining = list(pool)
        for _ in range(k):
            all_g = sg.gains(remaining)
            best = float(all_g.max())
            tol = TIE_TOL * max(1.0, abs(best))
            v = min(c for c, gc in zip(remaining, all_g, strict=True) if gc >= best - tol)
            order.append(v)
            gains.append(sg.add(v))
            if not revisit:
                remaining.remove(v)
    return GreedyResult(tuple(order), tuple(gains), sg.n_evaluations, sg.exact)
