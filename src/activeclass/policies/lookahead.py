"""Exact finite-horizon expectimax over the next views (the paper's eq. for pi* over Pi(1:T)).

``Lookahead(depth)`` maximizes, over every adaptive policy of ``depth`` views, the expected
truncated objective at the end: minus the Bayes risk (``objective="loss"``, the paper's truncated
expected loss) or minus the posterior entropy (``objective="ig"``, i.e. the expected information
gain of the ``depth`` views). It then takes the first view of the best tree and re-plans after
observing (receding horizon).

Cost: the tree has ``(M * O) ** depth`` leaves before pruning, each costing ``O(N)``; branches
whose outcome has probability zero, and views already taken, are pruned. Memory is that of the
deepest level, a few times ``(M * O) ** depth * N`` floats (ties at full depth are broken by
the shallower depths, which costs at most as much again); rows of a batch are planned in chunks
that keep it under about 2^22 floats, and a single belief whose tree is larger than
:data:`MAX_LEAF_FLOATS` (2^24, about 0.5 GB of live temporaries) is refused with
:class:`~activeclass.LimitExceeded`. The cost is per step: the tree is re-planned after every
view. A travel :class:`~activeclass.stopping.Budget` restricts the first view only; deeper levels
ignore it. ``depth=1`` is exactly the corresponding greedy policy.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from activeclass._validation import check_int
from activeclass.belief import Belief
from activeclass.errors import InvalidProblem, LimitExceeded
from activeclass.objectives import bayes_risks
from activeclass.observation import neg_xlogx as entr
from activeclass.policies.base import TIE_TOL, Policy, StepContext, argmax_available
from activeclass.problem import Problem

__all__ = ["MAX_LEAF_FLOATS", "Lookahead"]

#: Largest tree (leaves x hypotheses) planned for one belief.
MAX_LEAF_FLOATS = 1 << 24
_CHUNK_LEAF_FLOATS = 1 << 22


class Lookahead(Policy):
    """Expectimax over the next ``depth`` views (``lookahead-<depth>``).

    Parameters
    ----------
    depth : int
        Number of views planned ahead (>= 1).
    objective : {"loss", "ig"}, default "loss"
        Leaf value: minus the Bayes risk, or minus the entropy of the posterior.
    """

    def __init__(self, depth: int = 2, objective: str = "loss", *, name: str | None = None) -> None:
        check_int("depth", depth, minimum=1)
        if objective not in ("loss", "ig"):
            raise InvalidProblem(f"objective = {objective!r}: expected 'loss' or 'ig'")
        self.depth = int(depth)
        self.objective = objective
        self.name = name or f"lookahead-{self.depth}"

    def _leaf(self, problem: Problem, post: NDArray[np.float64]) -> NDArray[np.float64]:
        if self.objective == "loss":
            return (
                -bayes_risks(problem, post.reshape(-1, post.shape[-1]))
                .min(axis=-1)
                .reshape(post.shape[:-1])
            )
        return -entr(post).sum(axis=-1)

    def _q(
        self, problem: Problem, post: NDArray[np.float64], avail: NDArray[np.bool_], depth: int
    ) -> NDArray[np.float64]:
        """Q-values ``(K, M)`` of each available first view, ``-inf`` elsewhere."""
        lik = problem.tabular().likelihood
        k = post.shape[0]
        m, o = lik.shape[0], lik.shape[1]
        joint = post[:, None, None, :] * lik[None]  # (K, M, O, N)
        pred = joint.sum(axis=-1)  # (K, M, O)
        live = (pred > 0) & avail[:, :, None]
        safe = np.where(pred > 0, pred, 1.0)[..., None]
        if depth == 1:
            val = self._leaf(problem, joint / safe)  # (K, M, O)
        else:
            kk, mm, oo = np.nonzero(live)
            children = joint[kk, mm, oo] / pred[kk, mm, oo][:, None]
            child_avail = avail[kk].copy()
            if not problem.allow_revisit:
                child_avail[np.arange(kk.size), mm] = False
            cv = np.empty(kk.size)
            has = child_avail.any(axis=1)
            if has.any():
                cv[has] = self._q(problem, children[has], child_avail[has], depth - 1).max(axis=1)
            cv[~has] = self._leaf(problem, children[~has])
            val = np.zeros((k, m, o))
            val[kk, mm, oo] = cv
        q = np.where(live, pred * val, 0.0).sum(axis=-1)
        return np.where(avail, q, -np.inf)

    def select_batch(self, problem: Problem, belief: Belief, ctx: StepContext) -> NDArray[np.intp]:
        m, o, n = problem.tabular().likelihood.shape
        leaves = float(m * o) ** self.depth * n
        if leaves > MAX_LEAF_FLOATS:
            raise LimitExceeded(
                f"{self.name}: a tree of (M*O)^depth * N = ({m}*{o})^{self.depth} * {n} = "
                f"{leaves:.3g} floats exceeds the limit of {MAX_LEAF_FLOATS:.3g}; lower the depth"
            )
        probs = belief.probs
        out = np.empty(ctx.n_batch, dtype=np.intp)
        chunk = max(1, int(_CHUNK_LEAF_FLOATS // leaves))
        for s in range(0, ctx.n_batch, chunk):
            sl = slice(s, s + chunk)
            avail = ctx.available[sl]
            cand = avail.copy()
            # Ties at the full depth are broken by shorter horizons: otherwise a decisive view
            # that any depth-d tree can take "later" would be deferred at every re-plan. Only
            # the first view is narrowed; every subtree keeps the full set of available views.
            for d in range(self.depth, 0, -1):
                q = self._q(problem, probs[sl], avail, d)
                best = np.where(cand, q, -np.inf).max(axis=1, keepdims=True)
                tol = TIE_TOL * np.maximum(1.0, np.abs(np.where(np.isfinite(best), best, 0.0)))
                cand &= q >= best - tol
            out[sl] = argmax_available(np.zeros(cand.shape), cand)
        return out
