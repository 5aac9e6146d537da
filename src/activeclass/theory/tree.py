"""Policy trees: printing them, running them in the harness, and evaluating any deterministic
policy exactly by expanding its tree over every outcome.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from activeclass.belief import Belief
from activeclass.errors import InvalidArgument, InvalidProblem, LimitExceeded
from activeclass.policies.base import Policy, StepContext
from activeclass.problem import Problem
from activeclass.theory._target import Target

__all__ = [
    "ExactEvaluation",
    "FixedSequencePolicy",
    "OptimalTreePolicy",
    "PolicyNode",
    "StepValues",
    "evaluate_by_step",
    "evaluate_exactly",
]


@dataclass(frozen=True)
class PolicyNode:
    """One node of a policy tree.

    Attributes
    ----------
    view : int
        The view taken here, ``-1`` at a leaf (stop and decide).
    probability : float
        Probability of reaching this node.
    risk : float
        Posterior Bayes risk at this node.
    decision : int
        Bayes decision at this node.
    children : tuple of (outcome, PolicyNode)
        One child per outcome of ``view`` with positive probability.
    """

    view: int
    probability: float
    risk: float
    decision: int
    children: tuple[tuple[int, PolicyNode], ...] = ()

    @property
    def is_leaf(self) -> bool:
        """Whether this node decides instead of taking a view."""
        return self.view < 0

    def n_nodes(self) -> int:
        """Number of nodes in the subtree."""
        return 1 + sum(c.n_nodes() for _, c in self.children)

    def depth(self) -> int:
        """Longest number of views on a path of the subtree."""
        return 0 if not self.children else 1 + max(c.depth() for _, c in self.children)

    def format(self, problem: Problem | None = None, *, max_lines: int = 200) -> str:
        """An indented text rendering, one node per line (at most ``max_lines`` lines)."""
        lines: list[str] = []

        def vname(v: int) -> str:
            return problem.views[v] if problem is not None else f"v{v}"

        def dname(d: int) -> str:
            return problem.decisions[d] if problem is not None else f"d{d}"

        def walk(node: PolicyNode, prefix: str, label: str) -> None:
            if len(lines) >= max_lines:
                return
            if node.is_leaf:
                what = f"decide {dname(node.decision)} (risk {node.risk:.4g})"
            else:
                what = f"take {vname(node.view)}"
            lines.append(f"{prefix}{label}{what}  [p={node.probability:.4g}]")
            for o, child in node.children:
                walk(child, prefix + "  ", f"{o} -> ")

        walk(self, "", "")
        if len(lines) >= max_lines:
            lines.append(f"... ({self.n_nodes()} nodes in all)")
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.format()

    def paths(self) -> dict[tuple[int, ...], int]:
        """Map from the outcome sequence leading to each node to the view taken there."""
        out: dict[tuple[int, ...], int] = {}
        stack: list[tuple[tuple[int, ...], PolicyNode]] = [((), self)]
        while stack:
            key, node = stack.pop()
            out[key] = node.view
            for o, child in node.children:
                stack.append(((*key, int(o)), child))
        return out


class OptimalTreePolicy(Policy):
    """Runs a :class:`PolicyNode` tree in the harness (``ac.evaluate`` / ``ac.simulate``).

    At each step the episode's outcomes so far locate its node; the node's view is returned, or
    ``-1`` (stop) at a leaf or off the tree. Lookups are grouped by outcome code, so a batch
    costs one dictionary lookup per distinct node, not per episode.
    """

    may_stop = True  # a leaf stops while views remain

    def __init__(self, tree: PolicyNode, *, name: str = "optimal") -> None:
        self.tree = tree
        self.name = name
        by_depth: dict[int, dict[tuple[int, ...], int]] = {}
        for key, view in tree.paths().items():
            by_depth.setdefault(len(key), {})[key] = view
        self._by_depth = by_depth

    def select_batch(self, problem: Problem, belief: Belief, ctx: StepContext) -> NDArray[np.intp]:
        table = self._by_depth.get(ctx.step, {})
        out = np.full(ctx.n_batch, -1, dtype=np.intp)
        if not table:
            return out
        outs = np.asarray(ctx.outcomes, dtype=np.int64).reshape(ctx.n_batch, ctx.step)
        uniq, inv = np.unique(outs, axis=0, return_inverse=True)
        inv = np.asarray(inv).reshape(-1)
        views = np.array([table.get(tuple(int(x) for x in row), -1) for row in uniq], dtype=np.intp)
        out[:] = views[inv] if uniq.shape[0] else -1
        ok = out >= 0
        if ok.any():
            # a leaf or an unavailable view (should not happen on the tree's own paths) stops
            avail = ctx.available[np.flatnonzero(ok), out[ok]]
            out[np.flatnonzero(ok)[~avail]] = -1
        return out


class FixedSequencePolicy(Policy):
    """Takes ``views`` in order; with ``tau`` given, stops as soon as the target is met.

    ``tau=None`` is the fixed-set policy (every view of the set is taken); a number is the
    fixed-ordering variant that stops once the posterior risk is at most ``tau`` (or, noiseless
    and ``tau = 0``, once the version space cannot shrink).
    """

    may_stop = True  # the set may leave views out, and tau stops early

    def __init__(
        self, views: tuple[int, ...], *, tau: float | None = None, name: str = "fixed-set"
    ) -> None:
        self.views = np.asarray(views, dtype=np.intp)
        self.tau = tau
        self.name = name
        self._target: Target | None = None

    def reset(self, problem: Problem, *, rng: np.random.Generator) -> None:
        self._target = None if self.tau is None else Target(problem, self.tau)

    def select_batch(self, problem: Problem, belief: Belief, ctx: StepContext) -> NDArray[np.intp]:
        out = np.full(ctx.n_batch, -1, dtype=np.intp)
        if ctx.step < self.views.size:
            out[:] = self.views[ctx.step]
            out[~ctx.available[np.arange(ctx.n_batch), out]] = -1
        if self.tau is not None:
            if self._target is None:
                self._target = Target(problem, self.tau)
            out[self._target.met_batch(belief.probs)] = -1
        return out


@dataclass(frozen=True)
class ExactEvaluation:
    """Expected cost and loss of a deterministic policy, computed over every outcome path.

    Attributes
    ----------
    expected_cost, expected_loss : float
    target_probability : float
        Probability that the path ends with the target met (1 for a policy that always meets
        it; relevant when the policy stops on its own).
    tree : PolicyNode
    """

    expected_cost: float
    expected_loss: float
    target_probability: float
    tree: PolicyNode


def evaluate_exactly(
    problem: Problem,
    policy: Policy | str,
    *,
    tau: float | None = 0.0,
    budget: float | None = None,
    max_nodes: int = 200_000,
    rng: np.random.Generator | None = None,
) -> ExactEvaluation:
    """Expand a deterministic policy over every outcome and sum cost and loss exactly.

    The tree is expanded one depth at a time, each depth as one batched ``select_batch`` call.
    A path stops when the target is met (``tau``; see :class:`activeclass.theory.optimal`'s
    target), when the policy returns ``-1``, or when no view is available (under ``budget``:
    none affordable). With ``tau=None`` only the policy, the views and the budget stop a path.

    Parameters
    ----------
    problem : Problem
    policy : Policy or registry name
        Must not depend on ``ctx.u`` (a stochastic policy has no single tree).
    tau : float or None, default 0.0
    budget : float, optional
        Travel budget; views that do not fit are unavailable.
    max_nodes : int
        Refuse (``LimitExceeded``) trees with more nodes.
    rng : numpy.random.Generator, optional
        Passed to ``policy.reset``; default a fixed seed.
    """
    from activeclass.policies import make

    pol = make(policy)
    if pol.stochastic:
        raise InvalidProblem(f"policy {pol.name!r} is stochastic; exact evaluation needs a tree")
    target = None if tau is None else Target(problem, tau)
    pol.reset(problem, rng=np.random.default_rng(0) if rng is None else rng)
    fr = _Frontier.root(problem)
    levels: list[dict[str, NDArray]] = []
    total = 0
    exp_cost = exp_loss = met_p = 0.0
    for step in range(problem.n_views + 1):
        total += fr.b.shape[0]
        if total > max_nodes:
            raise LimitExceeded(
                f"max_nodes = {max_nodes}: the policy tree has more nodes; evaluate by sampling "
                "(ac.evaluate) instead"
            )
        risks = fr.b @ problem.loss.T
        risk = risks.min(axis=1)
        met = np.zeros(risk.size, dtype=bool) if target is None else target.met_batch(fr.b)
        avail = fr.available(problem, budget)
        chosen = _choices(pol, problem, fr, avail, ~met & avail.any(axis=1), step, budget)
        leaf = chosen < 0
        exp_loss += float((fr.prob[leaf] * risk[leaf]).sum())
        met_p += float((fr.prob[leaf & met]).sum())
        exp_cost += float((fr.prob[leaf] * fr.cost[leaf]).sum())
        levels.append(
            dict(
                parent=fr.parent,
                outcome=fr.outcome_in,
                view=chosen,
                prob=fr.prob,
                risk=risk,
                dec=risks.argmin(axis=1),
            )
        )
        kids = np.flatnonzero(~leaf)
        if kids.size == 0:
            break
        fr = fr.children(problem, kids, chosen[kids])
    return ExactEvaluation(exp_cost, exp_loss, met_p, _build_tree(levels))


@dataclass(frozen=True)
class StepValues:
    """Exact values of a deterministic policy after each number of views, given each true
    hypothesis.

    Row ``k`` is the state after ``k`` views (row 0: the prior); a path the policy stopped
    earlier keeps its last decision, cost and metric, as the harness's curves carry a stopped
    episode forward (:func:`activeclass.report.curves_from_frame`).

    Attributes
    ----------
    n_taken : int ndarray of shape (K + 1,)
        ``0 .. K``, where ``K`` is the requested number of views or, when the tree was cut at
        ``max_nodes`` (``truncate=True``), the last depth expanded in full.
    correct : ndarray of shape (K + 1, N)
        ``P(decision is a best one for h | h)``: accuracy given the true hypothesis.
    loss : ndarray of shape (K + 1, N)
        Expected realized loss of the decision given ``h``.
    views, cost : ndarray of shape (K + 1, N)
        Expected views taken and travel cost given ``h``.
    metrics : dict of name -> ndarray of shape (K + 1, N)
        Expected cumulative per-view metric given ``h`` (as :func:`activeclass.evaluate`'s
        ``metrics=``, a value per (true hypothesis, view) summed over the views taken).
    n_nodes : int
        Nodes expanded.
    complete : bool
        Whether every requested depth was expanded (``False`` only with ``truncate=True``).
    """

    n_taken: NDArray[np.intp]
    correct: NDArray[np.float64]
    loss: NDArray[np.float64]
    views: NDArray[np.float64]
    cost: NDArray[np.float64]
    metrics: dict[str, NDArray[np.float64]] = field(default_factory=dict)
    n_nodes: int = 0
    complete: bool = True


def _decision_credit(
    problem: Problem, b: NDArray[np.float64], ties: str
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Per node ``(S, N)``: the credit of its decision for each true hypothesis (1 when it is
    a best decision; with ``ties="split"`` and the 0/1 loss, ``[h in T] / |T|`` over the tied
    posterior maxima ``T``) and the decision's loss ``loss[d, h]``."""
    loss = problem.loss
    dec = (b @ loss.T).argmin(axis=1)  # the harness's Bayes decision, ties to the lowest index
    if ties == "split":
        top = b.max(axis=1, keepdims=True)
        tied = b >= top * (1.0 - 1e-9)  # the log-space tie of 1e-9 the experiments use
        credit = tied / tied.sum(axis=1, keepdims=True)
    else:  # a best decision for h (the 0/1 loss: d == h, or h's class on a grouped problem)
        credit = (loss[dec] <= loss.min(axis=0)[None, :] + 1e-12).astype(np.float64)
    return credit, loss[dec]


def evaluate_by_step(
    problem: Problem,
    policy: Policy | str,
    *,
    max_views: int,
    world: NDArray[np.float64] | None = None,
    metrics: Mapping[str, NDArray[np.float64]] | None = None,
    ties: str = "first",
    max_nodes: int = 200_000,
    truncate: bool = False,
    rng: np.random.Generator | None = None,
) -> StepValues:
    """Accuracy, loss, views, cost and metrics of a deterministic policy after ``0..n_views``
    views, given each true hypothesis, by expanding its tree over every outcome.

    The policy plans on ``problem`` (its beliefs are the problem's posteriors); the outcomes
    follow ``world`` (default the problem's own likelihood: the model's prediction). With a
    ``world`` measured elsewhere (e.g. outcome frequencies of test data), the values are what
    the policy gets when the views are conditionally independent with those frequencies. Value
    at depth ``k``: :math:`\\sum_{\\text{nodes}} P_{world}(\\text{path} \\mid h)\\,
    v(\\text{node}, h)`, over the nodes at depth ``k`` and the leaves above it.

    Parameters
    ----------
    problem : Problem
        A tabular problem.
    policy : Policy or registry name
        Must not depend on ``ctx.u``; a view it returns as ``-1`` stops the path.
    max_views : int
        Deepest number of views.
    world : ndarray of shape (M, O, N), optional
        Outcome probabilities of the world; an outcome it gives positive probability must have
        positive probability under the problem too (else the belief could not be updated).
    metrics : mapping of name -> ndarray of shape (N, M), optional
        Per-(true hypothesis, view) values, summed over the views a path takes.
    ties : {"first", "split"}
        ``"first"``: the harness's ``correct`` (the decision, ties to the lowest index);
        ``"split"`` (0/1 loss): a tie among ``t`` classes counts ``1/t`` for each.
    max_nodes : int
        Largest tree expanded.
    truncate : bool, default False
        When the next depth would pass ``max_nodes``: ``False`` raises ``LimitExceeded``,
        ``True`` returns the depths expanded so far (``complete=False``).
    rng : numpy.random.Generator, optional
        Passed to ``policy.reset``; default a fixed seed.

    Examples
    --------
    One view that reports the truth with probability 0.9 (accuracy 0.9 after it, 0.5 before):

    >>> import activeclass as ac
    >>> p = ac.Problem([[[0.9, 0.1], [0.1, 0.9]]])
    >>> evaluate_by_step(p, "ig-adaptive", max_views=1).correct.round(3).tolist()
    [[1.0, 0.0], [0.9, 0.9]]
    """
    from activeclass.policies import make

    if not problem.is_tabular:
        raise InvalidProblem("problem: exact evaluation needs a tabular likelihood")
    if problem.allow_revisit:
        raise InvalidProblem("problem: exact evaluation by step needs allow_revisit=False")
    lik = problem.likelihood
    n = problem.n_hypotheses
    w, met, max_views = _step_inputs(problem, max_views, world, metrics, ties)
    pol = make(policy)
    if pol.stochastic:
        raise InvalidProblem(f"policy {pol.name!r} is stochastic; exact evaluation needs a tree")
    pol.reset(problem, rng=np.random.default_rng(0) if rng is None else rng)

    fr = _Frontier.root(problem)
    p_w = np.ones((1, n))  # P_world(path | h) per node
    cum = {k: np.zeros((1, n)) for k in met}  # cumulative metric per node and true h
    rows: dict[str, list[NDArray[np.float64]]] = {
        k: [] for k in ("correct", "loss", "views", "cost", *[f"m:{x}" for x in met])
    }
    done = {k: np.zeros(n) for k in rows}  # totals of the paths that stopped above
    total = 0
    complete = True
    for step in range(max_views + 1):
        credit, dec_loss = _decision_credit(problem, fr.b, ties)
        here = {
            "correct": credit,
            "loss": dec_loss,
            "views": np.full(credit.shape, float(step)),
            "cost": np.broadcast_to(fr.cost[:, None], credit.shape),
            **{f"m:{x}": cum[x] for x in met},
        }
        for k, v in here.items():
            rows[k].append(done[k] + (p_w * v).sum(axis=0))
        if step == max_views:
            break
        avail = fr.available(problem, None)
        chosen = _choices(pol, problem, fr, avail, np.asarray(avail.any(axis=1)), step, None)
        leaf = chosen < 0
        for k, v in here.items():
            done[k] = done[k] + (p_w[leaf] * v[leaf]).sum(axis=0)
        kids = np.flatnonzero(~leaf)
        if kids.size == 0:  # every path stopped: later depths repeat the totals
            for _ in range(step + 1, max_views + 1):
                for k in rows:
                    rows[k].append(done[k].copy())
            break
        v = chosen[kids]
        po = (fr.b[kids, None, :] * lik[v]).sum(-1)  # (K, O), as _Frontier.children
        ki, oi = np.nonzero(po > 0)
        if total + fr.b.shape[0] + ki.size > max_nodes:
            if not truncate:
                raise LimitExceeded(
                    f"max_nodes = {max_nodes}: the policy tree is larger by depth {step + 1}; "
                    "evaluate by sampling (ac.evaluate) instead"
                )
            complete = False
            break
        total += fr.b.shape[0]
        p_w = p_w[kids][ki] * w[v[ki], oi]
        cum = {x: cum[x][kids][ki] + met[x][:, v[ki]].T for x in met}
        fr = fr.children(problem, kids, v)
    depth = len(rows["correct"])
    out = {k: np.asarray(r) for k, r in rows.items()}
    return StepValues(
        n_taken=np.arange(depth, dtype=np.intp),
        correct=out["correct"],
        loss=out["loss"],
        views=out["views"],
        cost=out["cost"],
        metrics={x: out[f"m:{x}"] for x in met},
        n_nodes=total + fr.b.shape[0],
        complete=complete,
    )


def _step_inputs(
    problem: Problem,
    max_views: Any,
    world: Any,
    metrics: Mapping[str, Any] | None,
    ties: str,
) -> tuple[NDArray[np.float64], dict[str, NDArray[np.float64]], int]:
    """:func:`evaluate_by_step`'s checked options: the outcome table the world draws from,
    the metrics ``(N, M)`` and the depth (at most the problem's views)."""
    if isinstance(max_views, bool) or not isinstance(max_views, (int, np.integer)) or max_views < 0:
        raise InvalidArgument(f"max_views = {max_views!r}: expected an integer >= 0")
    if ties not in ("first", "split"):
        raise InvalidProblem(f"ties = {ties!r}: expected 'first' or 'split'")
    if ties == "split" and (not problem.has_default_loss or problem.has_classes):
        raise InvalidProblem(
            "ties = 'split' needs the 0/1 loss on ungrouped hypotheses (decisions are the "
            "hypotheses)"
        )
    lik = problem.likelihood
    n = problem.n_hypotheses
    w = lik if world is None else np.asarray(world, dtype=np.float64)
    if w.shape != lik.shape:
        raise InvalidProblem(f"world: expected shape {lik.shape}, got {w.shape}")
    if not np.isfinite(w).all() or (w < 0).any():
        raise InvalidProblem("world: probabilities must be finite and >= 0")
    if ((w > 0) & (lik <= 0)).any():
        m, o, h = (int(x[0]) for x in np.nonzero((w > 0) & (lik <= 0)))
        raise InvalidProblem(
            f"world[{m}, {o}, {h}] > 0 where the problem's likelihood is 0: the belief could "
            "not be updated on that outcome"
        )
    met = {}
    for name, arr in (metrics or {}).items():
        a = np.asarray(arr, dtype=np.float64)
        if a.shape != (n, problem.n_views):
            raise InvalidProblem(
                f"metrics[{name!r}]: expected shape ({n}, {problem.n_views}), got {a.shape}"
            )
        met[name] = a
    max_views = int(min(max_views, problem.n_views))
    return w, met, max_views


@dataclass(frozen=True)
class _Frontier:
    """The ``S`` nodes at one depth of a policy tree being expanded, as arrays."""

    b: NDArray[np.float64]  # (S, N) posteriors
    prob: NDArray[np.float64]  # (S,) probability of reaching the node
    taken: NDArray[np.bool_]  # (S, M)
    current: NDArray[np.intp]  # (S,) the view the path is at, -1 at the root
    cost: NDArray[np.float64]  # (S,) travel cost so far
    hist_v: NDArray[np.intp]  # (S, depth) views taken
    hist_o: NDArray[np.intp]  # (S, depth) outcomes seen
    parent: NDArray[np.intp]  # (S,) node index one depth up, -1 at the root
    outcome_in: NDArray[np.intp]  # (S,) the outcome that led here, -1 at the root

    @classmethod
    def root(cls, problem: Problem) -> _Frontier:
        m = problem.n_views
        return cls(
            b=problem.prior[None, :].copy(),
            prob=np.ones(1),
            taken=np.zeros((1, m), dtype=bool),
            current=np.full(1, -1, dtype=np.intp),
            cost=np.zeros(1),
            hist_v=np.zeros((1, 0), dtype=np.intp),
            hist_o=np.zeros((1, 0), dtype=np.intp),
            parent=np.full(1, -1, dtype=np.intp),
            outcome_in=np.full(1, -1, dtype=np.intp),
        )

    def available(self, problem: Problem, budget: float | None) -> NDArray[np.bool_]:
        """Views not taken yet (and, under ``budget``, affordable): (S, M)."""
        avail = ~self.taken
        if budget is not None:
            step_c = problem.step_costs_from(self.current)
            avail &= step_c <= (budget - self.cost)[:, None] + 1e-9
        return avail

    def children(self, problem: Problem, kids: NDArray[np.intp], v: NDArray[np.intp]) -> _Frontier:
        """The next depth: every outcome of positive probability of view ``v[k]`` at node
        ``kids[k]``."""
        joint = self.b[kids, None, :] * problem.likelihood[v]  # (K, O, N)
        po = joint.sum(-1)  # (K, O)
        ki, oi = np.nonzero(po > 0)
        node = kids[ki]
        taken = self.taken[node].copy()
        taken[np.arange(node.size), v[ki]] = True
        return _Frontier(
            b=joint[ki, oi] / po[ki, oi][:, None],
            prob=self.prob[node] * po[ki, oi],
            taken=taken,
            current=v[ki].astype(np.intp),
            cost=self.cost[node] + problem.step_cost(self.current[node], v[ki]),
            hist_v=np.concatenate([self.hist_v[node], v[ki][:, None]], axis=1),
            hist_o=np.concatenate([self.hist_o[node], oi[:, None].astype(np.intp)], axis=1),
            parent=node.astype(np.intp),
            outcome_in=oi.astype(np.intp),
        )


def _choices(
    pol: Policy,
    problem: Problem,
    fr: _Frontier,
    avail: NDArray[np.bool_],
    go: NDArray[np.bool_],
    step: int,
    budget: float | None,
) -> NDArray[np.intp]:
    """The policy's view at every node that may continue (``go``), one batched call; -1
    elsewhere. A view that is not available is a broken policy."""
    chosen = np.full(go.size, -1, dtype=np.intp)
    idx = np.flatnonzero(go)
    if not idx.size:
        return chosen
    ctx = StepContext(
        available=avail[idx],
        current=fr.current[idx],
        step=step,
        taken=fr.taken[idx],
        cost=fr.cost[idx],
        u=np.zeros(idx.size),
        views=fr.hist_v[idx],
        outcomes=fr.hist_o[idx],
        budget=None if budget is None else (budget - fr.cost[idx]),
    )
    with np.errstate(divide="ignore"):
        bel = Belief.from_normalized(np.log(fr.b[idx]))
    ch = np.asarray(pol.select_batch(problem, bel, ctx), dtype=np.intp)
    bad = (ch >= 0) & ~avail[idx, np.maximum(ch, 0)]
    if bad.any():
        raise InvalidProblem(
            f"policy {pol.name!r} chose unavailable view {int(ch[bad][0])} at depth {step}"
        )
    chosen[idx] = ch
    return chosen


def _build_tree(levels: list[dict[str, NDArray]]) -> PolicyNode:
    below: list[PolicyNode] = []
    for depth in range(len(levels) - 1, -1, -1):
        lv = levels[depth]
        kids: dict[int, list[tuple[int, PolicyNode]]] = {}
        if depth + 1 < len(levels):
            nxt = levels[depth + 1]
            for i, node in enumerate(below):
                kids.setdefault(int(nxt["parent"][i]), []).append((int(nxt["outcome"][i]), node))
        nodes = []
        for i in range(lv["view"].size):
            nodes.append(
                PolicyNode(
                    view=int(lv["view"][i]),
                    probability=float(lv["prob"][i]),
                    risk=float(lv["risk"][i]),
                    decision=int(lv["dec"][i]),
                    children=tuple(sorted(kids.get(i, []))),
                )
            )
        below = nodes
    return below[0]
