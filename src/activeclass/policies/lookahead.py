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
from activeclass.errors import InvalidArgument, LimitExceeded
from activeclass.objectives import (
    TARGETS,
    bayes_risks,
    class_entropy,
    raw_class_information_gain,
    target_is_class,
)
from activeclass.observation import neg_xlogx as entr
from activeclass.policies.base import TIE_TOL, Policy, StepContext, argmax_available
from activeclass.problem import Problem

__all__ = ["MAX_LEAF_FLOATS", "Lookahead", "SampledLookahead"]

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
        Leaf value: minus the Bayes risk, or minus the entropy of the posterior (of the class
        posterior on a problem with classes, unless ``target="hypothesis"``).
    target : {"class", "hypothesis"} or None, default None
        What ``objective="ig"`` is about (:data:`activeclass.objectives.TARGETS`); None: the
        class when the problem has classes.
    """

    def __init__(
        self,
        depth: int = 2,
        objective: str = "loss",
        *,
        target: str | None = None,
        name: str | None = None,
    ) -> None:
        check_int("depth", depth, minimum=1)
        if objective not in ("loss", "ig"):
            raise InvalidArgument(f"objective = {objective!r}: expected 'loss' or 'ig'")
        _check_target(target)
        self.depth = int(depth)
        self.objective = objective
        self.target = target
        self.name = name or f"lookahead-{self.depth}"

    def _leaf(self, problem: Problem, post: NDArray[np.float64]) -> NDArray[np.float64]:
        if self.objective == "loss":
            return (
                -bayes_risks(problem, post.reshape(-1, post.shape[-1]))
                .min(axis=-1)
                .reshape(post.shape[:-1])
            )
        return -_entropy(problem, post, self.target)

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

    def supports(self, problem: Problem) -> str | None:
        """Needs enumerable outcomes (:meth:`~activeclass.Problem.tabular`) and a tree within
        :data:`MAX_LEAF_FLOATS` per belief."""
        reason = problem.tabular_reason()
        if reason is not None:
            return f"{self.name} enumerates every outcome: {reason}"
        return self._tree_too_big(problem)

    def _tree_too_big(self, problem: Problem) -> str | None:
        m, o, n = problem.tabular().likelihood.shape
        leaves = float(m * o) ** self.depth * n
        if leaves > MAX_LEAF_FLOATS:
            return (
                f"{self.name}: a tree of (M*O)^depth * N = ({m}*{o})^{self.depth} * {n} = "
                f"{leaves:.3g} floats exceeds the limit of {MAX_LEAF_FLOATS:.3g}; use the "
                f"sampled variant 'lookahead-{self.depth}-s16' (16 outcome draws per view, "
                f"`SampledLookahead`) or lower the depth"
            )
        return None

    def select_batch(self, problem: Problem, belief: Belief, ctx: StepContext) -> NDArray[np.intp]:
        m, o, n = problem.tabular().likelihood.shape
        leaves = float(m * o) ** self.depth * n
        too_big = self._tree_too_big(problem)
        if too_big is not None:
            raise LimitExceeded(too_big)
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


def _check_target(target: str | None) -> None:
    if target is not None and target not in TARGETS:
        raise InvalidArgument(
            f"target = {target!r}: expected one of {list(TARGETS)} or None (the class when the "
            "problem has classes)"
        )


def _entropy(
    problem: Problem, post: NDArray[np.float64], target: str | None
) -> NDArray[np.float64]:
    """Entropy of posteriors ``(..., N)`` about the target: the class's, or every hypothesis'."""
    if target_is_class(problem, target):
        return class_entropy(problem, post)
    out: NDArray[np.float64] = entr(post).sum(axis=-1)
    return out


def _merged_outcomes(lik: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
    """Merge, per view, outcomes whose likelihood rows are proportional (they leave the same
    posterior from every belief): returns ``(merged (M, O', N), counts (M,))`` where rows past
    ``counts[m]`` are zero. The merged row is the sum of its members."""
    m = lik.shape[0]
    scale = lik.max(axis=2, keepdims=True)
    shape = np.where(scale > 0, lik / np.where(scale > 0, scale, 1.0), 0.0)
    key = np.round(shape, 12)
    out = np.zeros_like(lik)
    counts = np.zeros(m, dtype=np.intp)
    for j in range(m):
        live = np.flatnonzero(scale[j, :, 0] > 0)
        _, first, inv = np.unique(key[j, live], axis=0, return_index=True, return_inverse=True)
        inv = np.asarray(inv).reshape(-1)
        order = np.argsort(first)  # keep the first member's position order
        rank = np.empty_like(order)
        rank[order] = np.arange(order.size)
        np.add.at(out[j], rank[inv], lik[j, live])
        counts[j] = order.size
    width = int(counts.max()) if m else 0
    return out[:, : max(width, 1)], counts


class SampledLookahead(Policy):
    """Lookahead with sampled outcomes (sparse sampling) and outcome aggregation.

    The Q-value of a first view is its exact one-view value (the model's batched objective,
    ``expected_loss_after`` or ``information_gain``) plus the average, over ``n_samples``
    outcomes drawn from the predictive law, of what the best later views add from there (a
    control variate: only the difference is sampled, an unbiased estimate with far less noise
    than sampling the whole value); the last level is computed exactly, so ``depth=2`` samples
    only the first view's outcome. The draws are common random numbers:
    the same stratified uniforms ``(c + 0.5) / C`` (inverse CDF of each view's predictive law)
    for every view, row and step, so views are compared on matched samples and the policy is a
    deterministic function of the belief (batched equals row by row, and exact evaluation
    applies). Identical draws of a view are merged into one child with their multiplicity
    (aggregation), which changes the work, never the value; a view with no more outcomes than
    ``n_samples`` is enumerated exactly instead (as cheap, and without sampling error).

    With ``n_samples=None`` every outcome is enumerated with its probability (the exact
    expectimax of :class:`Lookahead`), after merging outcomes whose likelihood rows are
    proportional (they leave identical posteriors). Non-tabular models (continuous outcomes)
    draw the hypothesis by the same stratified uniforms and the outcome with ``model.sample``
    from a generator seeded by ``(seed, step)``, one row at a time.

    Parameters
    ----------
    depth : int, default 2
    n_samples : int or None, default 32
        Outcome samples per (belief, view) at every sampled level; ``None``: enumerate.
    objective : {"loss", "ig"}, default "loss"
        As in :class:`Lookahead`.
    aggregate : bool, default True
        Merge identical draws (and, enumerated, proportional outcomes).
    seed : int, default 0
        Seed of the continuous-outcome draws.
    target : {"class", "hypothesis"} or None, default None
        As in :class:`Lookahead`.
    max_samples : int or None, default None
        Adaptive sampling (racing, tabular models, first level): after the first
        ``n_samples`` draws, the views whose interval ``Q +- z * se`` overlaps the leader's are
        drawn again with twice as many stratified samples, until they separate, reach
        ``max_samples`` draws, or have no more outcomes than draws (then they are enumerated and
        exact). A view out of the race stays out and keeps its last estimate. Deterministic given the belief
        (stratified draws, no generator), so batched equals row by row. ``None``: one round.
    z : float, default 3.0
        Width of the racing intervals in standard errors (the per-draw spread of the sampled
        term over the square root of the number of draws).

    Registry names: ``lookahead-<depth>-s<samples>`` and, adaptive,
    ``lookahead-<depth>-s<samples>-max<max_samples>`` (``objective`` and the rest as keywords).
    """

    def __init__(
        self,
        depth: int = 2,
        n_samples: int | None = 32,
        objective: str = "loss",
        *,
        aggregate: bool = True,
        seed: int = 0,
        max_samples: int | None = None,
        z: float = 3.0,
        target: str | None = None,
        name: str | None = None,
    ) -> None:
        check_int("depth", depth, minimum=1)
        _check_target(target)
        self.target = target
        if n_samples is not None:
            check_int("n_samples", n_samples, minimum=1)
        if max_samples is not None:
            if n_samples is None:
                raise InvalidArgument("max_samples: adaptive sampling needs n_samples, got None")
            check_int("max_samples", max_samples, minimum=int(n_samples))
        if not (isinstance(z, (int, float)) and np.isfinite(z) and z >= 0):
            raise InvalidArgument(f"z = {z!r}: expected a finite number >= 0")
        if objective not in ("loss", "ig"):
            raise InvalidArgument(f"objective = {objective!r}: expected 'loss' or 'ig'")
        self.depth = int(depth)
        self.n_samples = None if n_samples is None else int(n_samples)
        self.objective = objective
        self.aggregate = bool(aggregate)
        self.seed = int(seed)
        self.max_samples = None if max_samples is None else int(max_samples)
        self.z = float(z)
        tag = "exact" if n_samples is None else f"s{n_samples}"
        if max_samples is not None:
            tag += f"-max{max_samples}"
        self.name = name or f"lookahead-{self.depth}-{tag}"
        self._merged: tuple[int, NDArray[np.float64], NDArray[np.intp]] | None = None

    # -- values --------------------------------------------------------------------------
    def _leaf(self, problem: Problem, post: NDArray[np.float64]) -> NDArray[np.float64]:
        if self.objective == "loss":
            return -bayes_risks(problem, post).min(axis=-1)
        return -_entropy(problem, post, self.target)

    def _last(
        self, problem: Problem, post: NDArray[np.float64], avail: NDArray[np.bool_]
    ) -> NDArray[np.float64]:
        """Exact one-step values ``(K, M)`` from the model's batched objective."""
        from activeclass.objectives import expected_loss_after

        if self.objective == "loss":
            val = -expected_loss_after(problem, post)
        elif target_is_class(problem, self.target):
            # -E[H(class posterior)] = I(C; O_m | b) - H(b_C); unclipped through the model
            ig = raw_class_information_gain(problem, post)
            val = ig - class_entropy(problem, post)[:, None]
        else:
            # -E[H(posterior)] = I(H; O_m | b) - H(b); unclipped through the model
            val = problem.model.information_gain(post) - entr(post).sum(axis=-1)[:, None]
        return np.where(avail, val, -np.inf)

    def _tabular(self, problem: Problem) -> NDArray[np.float64]:
        lik = problem.tabular().likelihood
        if self.n_samples is not None or not self.aggregate:
            return lik
        if self._merged is None or self._merged[0] != id(lik):
            merged, counts = _merged_outcomes(lik)
            self._merged = (id(lik), merged, counts)
        return self._merged[1]

    def _children(
        self,
        problem: Problem,
        post: NDArray[np.float64],
        avail: NDArray[np.bool_],
        n_samples: int | None = None,
    ) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.float64], NDArray[np.float64]]:
        """Children ``(k, j, weight, posterior)`` of every (row, view) where ``avail``."""
        lik = self._tabular(problem)
        k_rows = post.shape[0]
        m, o, n = lik.shape
        pred = (post @ lik.reshape(m * o, n).T).reshape(k_rows, m, o)  # (K, M, O)
        c_draws = self.n_samples if n_samples is None else n_samples
        if c_draws is None or c_draws >= o:
            # no more outcomes than draws: enumerating them is exact and no more work
            kk, jj, oo = np.nonzero((pred > 0) & avail[:, :, None])
            weight = pred[kk, jj, oo]
        else:
            c = c_draws
            u = (np.arange(c) + 0.5) / c  # stratified, common to every view and row
            cdf = np.cumsum(pred, axis=-1)
            cdf /= np.where(cdf[..., -1:] > 0, cdf[..., -1:], 1.0)
            draw = (cdf[..., None, :] <= u[:, None]).sum(axis=-1)  # (K, M, C)
            draw = np.minimum(draw, o - 1)
            if self.aggregate:
                counts = np.zeros((k_rows, m, o))
                ki, ji, _ = np.indices(draw.shape)
                np.add.at(counts, (ki, ji, draw), 1.0)
                kk, jj, oo = np.nonzero((counts > 0) & avail[:, :, None])
                weight = counts[kk, jj, oo] / c
            else:
                ki, ji, _ = np.indices(draw.shape)
                keep = avail[ki, ji]
                kk, jj, oo = ki[keep], ji[keep], draw[keep]
                weight = np.full(kk.size, 1.0 / c)
        joint = post[kk] * lik[jj, oo]
        child = joint / joint.sum(axis=1, keepdims=True)
        return kk, jj, weight, child

    def _children_model(
        self,
        problem: Problem,
        post: NDArray[np.float64],
        avail: NDArray[np.bool_],
        rng: np.random.Generator,
    ) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.float64], NDArray[np.float64]]:
        """Sampled children for any observation model (continuous outcomes)."""
        c = self.n_samples or 1
        n = post.shape[1]
        u = (np.arange(c) + 0.5) / c
        cdf = np.cumsum(post, axis=1)
        cdf /= cdf[:, -1:]
        hyp = np.minimum((cdf[:, None, :] <= u[None, :, None]).sum(axis=-1), n - 1)  # (K, C)
        kk, jj = np.nonzero(avail)
        views = np.repeat(jj, c)
        hyps = hyp[kk].reshape(-1)
        # one outcome per (hypothesis draw, view) pair: the same hypothesis draws for every view
        outcomes = problem.model.sample(views, hyps, rng=rng)
        loglik = problem.model.log_likelihood(views, outcomes)  # (K*J*C, N)
        with np.errstate(divide="ignore"):
            logp = np.log(post)[np.repeat(kk, c)] + loglik
        logp -= logp.max(axis=1, keepdims=True)
        child = np.exp(logp)
        child /= child.sum(axis=1, keepdims=True)
        return np.repeat(kk, c), views, np.full(views.size, 1.0 / c), child

    def _q(
        self,
        problem: Problem,
        post: NDArray[np.float64],
        avail: NDArray[np.bool_],
        depth: int,
        rng: np.random.Generator | None,
        *,
        first: NDArray[np.bool_] | None = None,
        n_samples: int | None = None,
        se: NDArray[np.float64] | None = None,
    ) -> NDArray[np.float64]:
        """Q-values ``(K, M)``; ``first`` restricts the first views valued (tabular only),
        ``n_samples`` overrides the first level's draws, and ``se`` (K, M), if given, receives
        the standard error of the sampled term (0 where enumerated)."""
        if depth == 1:
            return self._last(problem, post, avail)
        if rng is None:
            kk, jj, weight, child = self._children(
                problem, post, avail if first is None else first, n_samples
            )
        else:
            kk, jj, weight, child = self._children_model(problem, post, avail, rng)
        child_avail = avail[kk].copy()
        if not problem.allow_revisit:
            child_avail[np.arange(kk.size), jj] = False
        # Control variate: the expected leaf value after the first view is known exactly
        # (one batched objective call), so only what the later views add is sampled.
        base = self._last(problem, post, avail)
        extra = np.zeros(kk.size)
        has = child_avail.any(axis=1)
        if has.any():
            sub = child[has]
            best = self._q(problem, sub, child_avail[has], depth - 1, rng).max(axis=1)
            extra[has] = best - self._leaf(problem, sub)
        q = np.where(avail, base, 0.0)
        np.add.at(q, (kk, jj), weight * extra)
        if se is not None:
            # spread of the sampled term per (row, view), over sqrt(draws); enumerated: exact
            mean = np.zeros(q.shape)
            np.add.at(mean, (kk, jj), weight * extra)
            var = np.zeros(q.shape)
            np.add.at(var, (kk, jj), weight * (extra - mean[kk, jj]) ** 2)
            c = self.n_samples if n_samples is None else n_samples
            o = problem.tabular().likelihood.shape[1] if rng is None else np.inf
            se[...] = 0.0 if c is None or c >= o else np.sqrt(np.maximum(var, 0.0) / c)
        return np.where(avail, q, -np.inf)

    def _q_racing(
        self, problem: Problem, post: NDArray[np.float64], avail: NDArray[np.bool_]
    ) -> NDArray[np.float64]:
        """Top-level Q-values with adaptive draws (successive elimination), ``(K, M)``."""
        o = problem.tabular().likelihood.shape[1]
        c = int(self.n_samples or 1)
        cap = int(self.max_samples or c)
        race = avail.copy()
        q = np.full(avail.shape, -np.inf)
        se = np.zeros(avail.shape)
        while True:
            se_c = np.zeros(avail.shape)
            q_c = self._q(problem, post, avail, self.depth, None, first=race, n_samples=c, se=se_c)
            q[race] = q_c[race]
            se[race] = se_c[race]
            if c >= cap or c >= o:
                return np.where(avail, q, -np.inf)
            lead = q.argmax(axis=1)
            rows = np.arange(post.shape[0])
            low = np.reshape(q[rows, lead] - self.z * se[rows, lead], (-1, 1))
            overlap = avail & (q + self.z * se >= low)
            overlap[rows, lead] = False
            contested = overlap.any(axis=1)
            overlap[rows, lead] = contested  # the leader races while anyone overlaps it
            # successive elimination: a view out of the race stays out; exact values (se = 0,
            # enumerated) need no more draws
            race &= overlap & (se > 0)
            if not race.any():
                return np.where(avail, q, -np.inf)
            c = min(2 * c, cap)

    def select_batch(self, problem: Problem, belief: Belief, ctx: StepContext) -> NDArray[np.intp]:
        probs = belief.probs
        out = np.empty(ctx.n_batch, dtype=np.intp)
        tabular = problem.is_tabular
        if tabular:
            m, o, n = problem.tabular().likelihood.shape
            draws = self.n_samples if self.max_samples is None else self.max_samples
            per_row = m * (o if draws is None else min(o, draws))
            per_row = per_row ** (self.depth - 1) * m * o * n
            chunk = max(1, int(_CHUNK_LEAF_FLOATS // max(per_row, 1)))
        else:
            chunk = 1
        for s in range(0, ctx.n_batch, chunk):
            sl = slice(s, s + chunk)
            avail = ctx.available[sl]
            cand = avail.copy()
            for d in range(self.depth, 0, -1):
                rng = None if tabular else np.random.default_rng([self.seed, ctx.step, d])
                if tabular and d == self.depth > 1 and self.max_samples is not None:
                    q = self._q_racing(problem, probs[sl], avail)
                else:
                    q = self._q(problem, probs[sl], avail, d, rng)
                best = np.where(cand, q, -np.inf).max(axis=1, keepdims=True)
                tol = TIE_TOL * np.maximum(1.0, np.abs(np.where(np.isfinite(best), best, 0.0)))
                cand &= q >= best - tol
            out[sl] = argmax_available(np.zeros(cand.shape), cand)
        return out
