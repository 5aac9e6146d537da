"""Equivalence-class edge cutting (``ec2``; Golovin, Krause and Ray, NIPS 2010) for noisy views.

Noise is made part of the hypothesis: an *element* is a full realization ``x`` (the outcome of
every view) with probability ``P(x) = sum_h pi(h) prod_m P(x_m | m, h)``; given ``x`` every view
is deterministic. The equivalence class of ``x`` is the Bayes decision given all of ``x``
(``argmin_d sum_h loss[d, h] P(h | x)``, from the problem's loss matrix), so that every edge
between elements of different classes can be cut. Elements ``x``, ``x'`` of different classes
are joined by an edge of weight ``P(x) P(x')``; observing outcome ``o`` at view ``m`` cuts every
edge with an endpoint whose ``x_m != o``. The objective "weight cut" is adaptive monotone and
adaptive submodular, and greedy selection of the view with the largest expected weight cut per
unit cost,

.. math:: \\Delta(m) = W(X) - \\sum_o P(o \\mid X)\\, W(X_o), \\qquad
          W(X) = \\tfrac12 \\Big[\\big(\\textstyle\\sum_d a_d\\big)^2 - \\sum_d a_d^2\\Big],

(``X`` the elements consistent with the observations so far, ``a_d`` their mass in class
``d``, ``X_o`` those also showing ``o`` at ``m``) has expected cost at most
``c(pi*) (2 ln(1 / p_min) + 1)`` where ``pi*`` is the cheapest policy that identifies the
all-views decision and ``p_min`` is the smallest *element* probability (GKR, Theorem 2). That
guarantee is relative to policies that reach the all-views decision, not to policies that stop at
a loss threshold, and ``p_min`` over realizations can be tiny, so the bound is loose.

Two modes:

* ``exact`` — enumerate every realization with positive probability (at most
  ``max_realizations``, e.g. 10 binary views = 1024).
* ``sampled`` — a Monte Carlo estimate for larger problems: at every step each episode draws
  ``n_samples`` realizations of the views *not yet taken* from its posterior (hypothesis from the
  belief, then outcomes), consistent with the history by construction; the class masses are the
  sample frequencies. The draws are seeded from the policy's ``seed`` and the episode's history
  (:func:`~activeclass.policies.history_seed`, never ``ctx.u``: the policy is deterministic), so
  batched, regrouped and one-at-a-time runs agree. (This is neither GKR's EffECXtive nor ECED (Chen et al., AISTATS
  2017); it estimates the same Delta as exact EC2.)

On the class partition
----------------------
A problem with classes (``Problem(..., classes=...)``) says what the decision is about, and
``partition="class"`` (the default for such problems) runs EC2 with the classes themselves as
the elements: an edge joins every two classes, with weight ``b(c) b(c')``, and observing ``o``
at ``m`` discounts the edges at class ``c`` by ``lambda_o(c) = P(o | c) / max_{c'} P(o | c')``,
with ``P(o | c) = sum_{h in c} b(h | c) P(o | m, h)`` the class's law under the belief (the
maximum over the classes the belief has not ruled out). With the discounted class masses
``a_c = b(c) lambda_o(c) = P(o, c | b) / max_{c'} P(o | c')`` the weight left is
``W(a) = [(sum_c a_c)^2 - sum_c a_c^2] / 2``, so

.. math:: \\Delta(m) = W(b_C) - \\mathbb{E}_{o \\mid b}\\, W(a(o))

costs ``O(N)`` per (view, outcome): exact over the outcomes of a table (``O(M O N)`` per
belief, as one information gain), and for any model that can sample outcomes a Monte Carlo
average over ``n_samples`` stratified draws per view (hypothesis from the belief, outcome
from the model), seeded as above. What fixes the discount: with one hypothesis per class and
noiseless views (``P in {0, 1}``) it is exactly GKR's EC2 (edges with an inconsistent end are
cut); a view whose outcome law is the same for every class cuts nothing, so neither a coin
flip (which GKR's noise expansion credits with cutting three quarters of the weight) nor a
view that only tells the poses of a class apart is worth anything; and the discount depends
on likelihood ratios only, so a score model's likelihood known up to a factor of the outcome
is enough. With noise, or with poses inside a class, the objective is not adaptive
submodular and no guarantee is claimed.
"""

from __future__ import annotations

import inspect
from itertools import product
from typing import Any

import numpy as np
from numpy.typing import NDArray

from activeclass._classes import class_layout, class_sums
from activeclass._validation import check_int
from activeclass.belief import Belief
from activeclass.errors import InvalidArgument, InvalidProblem, LimitExceeded
from activeclass.policies.base import Policy, StepContext, argmax_available, history_seed
from activeclass.problem import Problem

__all__ = ["EC2", "PARTITIONS", "edge_weight"]

#: What an edge joins (``partition=``): ``"decision"``, realizations with different all-views
#: Bayes decisions (GKR's noisy EC2, tabular models); ``"class"``, hypotheses of different
#: classes of a grouped problem (any model that can sample outcomes); ``"auto"``, the class
#: partition when the problem has classes, else the decision partition.
PARTITIONS = ("auto", "decision", "class")

# Chunk the (B, R, D) class-mass temporaries to about this many floats.
_CHUNK = 1 << 22


def _takes_columns(fn: Any) -> bool:
    """Whether a model's ``sample_log_likelihood`` reads a subset of hypotheses
    (``columns=``; the built-in score models do, a user's hook need not)."""
    try:
        return "columns" in inspect.signature(fn).parameters
    except (TypeError, ValueError):
        return False


def edge_weight(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """Total weight of edges between classes with masses ``a[..., d]``."""
    s = a.sum(axis=-1)
    return 0.5 * (s * s - (a * a).sum(axis=-1))


def _expected_weight_left(
    q: NDArray[np.float64], bc: NDArray[np.float64], *, weighted: bool = True
) -> NDArray[np.float64]:
    """``sum_o P(o) W(a(o))`` over the outcome axis ``-2`` of ``q[..., o, c] = P(o, c | b)``
    (any positive factor per outcome), with ``a_c = q_c / max_{c': b(c') > 0} (q_c' / b(c'))``;
    ``weighted=False``: ``W(a(o))`` per outcome (outcomes drawn from ``P(o | b)``)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(bc > 0, q / bc, 0.0)  # P(o | c) up to the outcome's factor
        mx = ratio.max(axis=-1, keepdims=True)
        a = np.where(mx > 0, q / mx, 0.0)  # b(c) lambda_o(c)
    w = edge_weight(a)  # (..., O)
    if not weighted:
        return w[..., 0]
    return (q.sum(axis=-1) * w).sum(axis=-1)


class EC2(Policy):
    """Greedy equivalence-class edge cutting per unit cost (``ec2``).

    Parameters
    ----------
    mode : {"auto", "exact", "sampled"}, default "auto"
        ``auto`` is exact when the realizations number at most ``max_realizations`` (decision
        partition) or when the model is a table (class partition).
    max_realizations : int, default 65536
    n_samples : int, optional
        Realizations drawn per episode and step in ``sampled`` mode (default 512); on the class
        partition, outcome draws per episode, view and step (default 64).
    partition : {"auto", "decision", "class"}, default "auto"
        See :data:`PARTITIONS` and the module docstring.
    stop_when_done : bool, default True
        Return ``-1`` once no edge is left (every consistent realization has the same
        decision: the all-views decision is known). In ``sampled`` mode "no edge" means none
        among the samples.
    seed : int, default 0
        Seed of the ``sampled`` draws, combined with the episode's history.
    name : str, default "ec2"
    """

    def __init__(
        self,
        *,
        mode: str = "auto",
        max_realizations: int = 1 << 16,
        n_samples: int | None = None,
        stop_when_done: bool = True,
        seed: int = 0,
        partition: str = "auto",
        name: str = "ec2",
    ) -> None:
        if mode not in ("auto", "exact", "sampled"):
            raise InvalidArgument(f"mode = {mode!r}: expected 'auto', 'exact' or 'sampled'")
        if partition not in PARTITIONS:
            raise InvalidArgument(f"partition = {partition!r}: expected one of {list(PARTITIONS)}")
        if max_realizations < 1 or (n_samples is not None and n_samples < 1):
            raise InvalidArgument(
                f"max_realizations = {max_realizations}, n_samples = {n_samples}: must be positive"
            )
        self.mode = mode
        self.partition = partition
        self.max_realizations = int(max_realizations)
        self.n_samples = None if n_samples is None else int(n_samples)
        self.by_class = False
        self.stop_when_done = bool(stop_when_done)
        self.seed = check_int("seed", seed)
        self.may_stop = self.stop_when_done
        self.name = name
        self._problem: Problem | None = None
        self.exact = False

    # -- setup -------------------------------------------------------------------------------
    def _by_class(self, problem: Problem) -> bool:
        return self.partition == "class" or (self.partition == "auto" and problem.has_classes)

    def supports(self, problem: Problem) -> str | None:
        """The decision partition needs an explicit likelihood table
        (:attr:`~activeclass.Problem.is_tabular`: the realizations are integer outcome
        vectors); the class partition runs on any model (sampled through it unless it is, or
        compiles to, a table), except ``mode="exact"``, which needs the table."""
        if self._by_class(problem):
            if self.mode != "exact":
                return None
            reason = problem.tabular_reason()
            if reason is None:
                return None
            return (
                f"{self.name} with mode='exact' needs a table on the class partition ({reason}); "
                "use mode='sampled'"
            )
        if problem.is_tabular:
            return None
        return (
            f"{self.name} needs a tabular model (integer outcomes it can enumerate into "
            f"realizations); this problem's model is a {type(problem.model).__name__}"
        )

    def reset(self, problem: Problem, *, rng: np.random.Generator) -> None:
        self.by_class = self._by_class(problem)
        if self.by_class:
            self._reset_class(problem)
            return
        lik = problem.likelihood  # raises for non-tabular models (supports says so first)
        m, o, _ = lik.shape
        outs = [np.flatnonzero((lik[j] > 0).any(axis=1)) for j in range(m)]
        count = 1
        for x in outs:
            count *= int(x.size)
            if count > self.max_realizations:
                break
        if self.mode == "exact" and count > self.max_realizations:
            raise InvalidProblem(
                f"mode='exact': the problem has more than max_realizations = "
                f"{self.max_realizations} realizations; use mode='sampled'"
            )
        self.exact = self.mode == "exact" or (
            self.mode == "auto" and count <= self.max_realizations
        )
        self._problem = problem
        with np.errstate(divide="ignore"):
            log_l = np.log(lik)  # (M, O, N)
        if not self.exact:
            self._k = 512 if self.n_samples is None else self.n_samples
            self._log_l = log_l
            cdf_l = np.cumsum(lik, axis=1)  # (M, O, N)
            self._cdf_l = cdf_l / cdf_l[:, -1:, :]
            return
        x = np.array(list(product(*outs)), dtype=np.intp)  # (R, M)
        with np.errstate(divide="ignore"):
            joint = np.log(problem.prior)[None, :] + log_l[np.arange(m)[None, :], x].sum(axis=1)
        top = joint.max(axis=1, keepdims=True)
        keep = np.isfinite(top[:, 0])
        joint, x, top = joint[keep], x[keep], top[keep]
        pj = np.exp(joint - top)
        w = pj.sum(axis=1) * np.exp(top[:, 0])  # P(x)
        post = pj / pj.sum(axis=1, keepdims=True)
        dec = (post @ problem.loss.T).argmin(axis=1)
        self._x = x
        self._w = w / w.sum()
        self._dec_onehot = (dec[:, None] == np.arange(problem.n_decisions)[None, :]).astype(float)
        onehot = x[:, :, None] == np.arange(o)[None, None, :]
        self._x_onehot = onehot.reshape(x.shape[0], -1).astype(np.float64)  # (R, M*O)

    # -- the greedy score ----------------------------------------------------------------------
    def class_masses(
        self, problem: Problem, belief: Belief, ctx: StepContext
    ) -> NDArray[np.float64]:
        """``a[b, m, o, d]``: mass of consistent realizations showing ``o`` at ``m`` in class
        ``d``, normalized to total 1 per episode; shape ``(B, M, O, D)``."""
        if self._problem is not problem:
            self.reset(problem, rng=np.random.default_rng(0))
        m, o = problem.n_views, problem.n_outcomes
        d = problem.n_decisions
        bsz = ctx.n_batch
        if self.exact:
            x = self._x
            cons = np.ones((bsz, x.shape[0]), dtype=bool)
            if ctx.step:
                vt = np.asarray(ctx.views, dtype=np.intp)  # (B, t)
                ot = np.asarray(ctx.outcomes, dtype=np.intp)
                cons = (x.T[vt] == ot[:, :, None]).all(axis=1)  # (B, R)
            cw = cons * self._w[None, :]
            cw /= np.maximum(cw.sum(axis=1, keepdims=True), 1e-300)
            out = np.empty((bsz, m * o, d))
            step = max(1, _CHUNK // max(1, x.shape[0] * d))
            for s in range(0, bsz, step):
                sl = slice(s, s + step)
                cd = cw[sl, :, None] * self._dec_onehot[None]  # (b, R, D)
                out[sl] = np.einsum("rk,brd->bkd", self._x_onehot, cd)
            return out.reshape(bsz, m, o, d)
        return self._sampled_masses(problem, belief, ctx)

    def _sampled_masses(
        self, problem: Problem, belief: Belief, ctx: StepContext
    ) -> NDArray[np.float64]:
        lik = problem.likelihood
        m, o, n = lik.shape
        d = problem.n_decisions
        k = self._k
        probs = belief.probs
        out = np.zeros((ctx.n_batch, m, o, d))
        log_l, cdf_l = self._log_l, self._cdf_l  # (M, O, N) each, from reset
        for b in range(ctx.n_batch):
            rng = np.random.default_rng(history_seed(self.seed, ctx, b))
            p = probs[b]
            cdf = np.cumsum(p)
            h = np.minimum(np.searchsorted(cdf, rng.random(k) * cdf[-1], side="right"), n - 1)
            u = rng.random((k, m))
            x = (cdf_l[:, :, h].transpose(2, 0, 1) <= u[:, :, None]).sum(axis=2)  # (K, M)
            x = np.minimum(x, o - 1)
            taken = np.asarray(ctx.views[b], dtype=np.intp)
            free = np.ones(m, dtype=bool)
            free[taken] = False
            if ctx.step:
                x[:, taken] = np.asarray(ctx.outcomes[b], dtype=np.intp)[None, :]
            with np.errstate(divide="ignore"):
                lp = np.log(p)[None, :] + log_l[np.flatnonzero(free)[None, :], x[:, free]].sum(1)
            lp -= lp.max(axis=1, keepdims=True)
            post = np.exp(lp)
            post /= post.sum(axis=1, keepdims=True)
            dec = (post @ problem.loss.T).argmin(axis=1)
            xo = x[:, :, None] == np.arange(o)[None, None, :]  # (K, M, O)
            dd = dec[:, None] == np.arange(d)[None, :]  # (K, D)
            out[b] = np.einsum("kmo,kd->mod", xo.astype(float), dd.astype(float)) / k
        return out

    # -- the class partition -------------------------------------------------------------
    def _reset_class(self, problem: Problem) -> None:
        self._problem = problem
        if self.mode == "sampled":
            table = None
        else:
            try:
                table = problem.tabular()
            except (InvalidProblem, LimitExceeded):
                if self.mode == "exact":
                    raise InvalidProblem(
                        f"mode='exact': the class partition is exact over the outcomes of a "
                        f"table, and a {type(problem.model).__name__} has none; use "
                        "mode='sampled'"
                    ) from None
                table = None
        self.exact = table is not None
        self._table = table
        self._k = 64 if self.n_samples is None else self.n_samples
        classes = problem.classes
        self._classes = np.arange(problem.n_hypotheses) if classes is None else classes
        self._layout = class_layout(self._classes)

    def _class_gains(
        self, problem: Problem, belief: Belief, ctx: StepContext
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``Delta`` of every view and the weight left on the class partition, ``(B, M)``,
        ``(B,)``."""
        probs = belief.probs
        bc = class_sums(probs, self._layout)  # (B, C)
        w_now = edge_weight(bc)  # (B,)
        if self._table is not None:
            w_after = self._exact_class_after(probs, bc)
        else:
            w_after = self._sampled_class_after(problem, probs, bc, ctx)
        return np.maximum(w_now[:, None] - w_after, 0.0), w_now

    def _exact_class_after(
        self, probs: NDArray[np.float64], bc: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """``E_o W(a(o))`` exactly over a table's outcomes, ``(B, M)``."""
        table = self._table
        assert table is not None
        m, o = table.n_views, table.n_outcomes
        out = np.empty((len(probs), m))
        step = max(1, _CHUNK // max(1, m * o * self._layout.n_classes))
        for s in range(0, len(probs), step):
            q = table.class_predictive(probs[s : s + step], self._classes)  # (b, M, O, C)
            out[s : s + step] = _expected_weight_left(q, bc[s : s + step, None, None, :])
        return out

    def _sampled_class_after(
        self,
        problem: Problem,
        probs: NDArray[np.float64],
        bc: NDArray[np.float64],
        ctx: StepContext,
    ) -> NDArray[np.float64]:
        """``E_o W(a(o))`` by stratified draws from the model, ``(B, M)``."""
        model = problem.model
        m, n, k = problem.n_views, problem.n_hypotheses, self._k
        views = np.repeat(np.arange(m), k)
        u = (np.arange(k) + 0.5) / k
        fused = getattr(model, "sample_log_likelihood", None)
        by_columns = fused is not None and _takes_columns(fused)
        out = np.empty((len(probs), m))
        for b in range(len(probs)):
            rng = np.random.default_rng(history_seed(self.seed, ctx, b))
            p = probs[b]
            cdf = np.cumsum(p)
            # stratified hypotheses, shifted by one uniform so draws differ between histories
            shift = rng.random()
            h = np.minimum(np.searchsorted(cdf, ((u + shift) % 1.0) * cdf[-1], side="right"), n - 1)
            hyps = np.tile(h, m)
            if fused is not None and by_columns and 2 * np.count_nonzero(p) < n:
                # a sharp belief: read the likelihood only where it holds mass (the other
                # columns' terms are exact zeros), the same draws and the same sums
                sup = np.flatnonzero(p > 0)
                ls = np.asarray(fused(views, hyps, rng=rng, columns=sup))  # (M*K, K')
                top = ls.max(axis=1, keepdims=True)
                ex = np.zeros((len(ls), n))
                ex[:, sup] = np.exp(np.minimum(ls - top, 0.0)) * p[None, sup]
                joint = class_sums(ex, self._layout)
            else:
                if fused is not None:
                    ll = np.asarray(fused(views, hyps, rng=rng))  # (M*K, N)
                else:
                    outcomes = model.sample(views, hyps, rng=rng)
                    ll = np.asarray(model.log_likelihood(views, outcomes))
                with np.errstate(invalid="ignore"):
                    top = np.where(p[None, :] > 0, ll, -np.inf).max(axis=1, keepdims=True)
                # P(o, c | b) up to a factor of the draw (it cancels in the discount)
                joint = class_sums(np.exp(np.minimum(ll - top, 0.0)) * p[None, :], self._layout)
            w = _expected_weight_left(joint[:, None, :], bc[b][None, None, :], weighted=False)
            out[b] = w.reshape(m, k).mean(axis=1)
        return out

    def gains(
        self, problem: Problem, belief: Belief, ctx: StepContext
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Expected edge weight cut by each view, ``(B, M)``, and the weight left, ``(B,)``."""
        if self._problem is not problem:
            self.reset(problem, rng=np.random.default_rng(0))
        if self.by_class:
            return self._class_gains(problem, belief, ctx)
        a = self.class_masses(problem, belief, ctx)  # (B, M, O, D)
        total = a.sum(axis=2)  # (B, M, D): the same class masses for every m
        w_now = edge_weight(total[:, 0])  # (B,)
        po = a.sum(axis=3)  # (B, M, O)
        mass = np.maximum(po.sum(axis=2, keepdims=True), 1e-300)
        w_after = ((po / mass) * edge_weight(a)).sum(axis=2)  # (B, M)
        return np.maximum(w_now[:, None] - w_after, 0.0), w_now

    def select_batch(self, problem: Problem, belief: Belief, ctx: StepContext) -> NDArray[np.intp]:
        gain, w_now = self.gains(problem, belief, ctx)
        cur = ctx.current
        costs = problem.step_costs_from(cur)
        positive = gain > 1e-12 * np.maximum(w_now, 1e-300)[:, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            score = np.where(costs > 0, gain / costs, np.where(positive, 1e300 * gain, 0.0))
        avail = ctx.available & (positive | (not self.stop_when_done))
        out = argmax_available(score, avail)
        if self.stop_when_done:
            out[w_now <= 1e-15] = -1
        return out
