"""Bench rows for planning beyond greedy: certified bounds on the paper's problems, sampled
lookahead, Monte Carlo information gain against its floor, and the fixed per-call cost.

Rows (keys of the JSON output; every ratio is two timings taken side by side in this run):

- ``bounds``: certified intervals (:func:`activeclass.theory.certified`) on the minimum expected
  Bayes risk within ``k`` views for the polyhedra problems as learned (2 and 5 classes, the
  experiment's cached training stage, kept in ``$ACTIVECLASS_BENCH_CACHE`` or
  ``~/.cache/activeclass/bench``; needs OpenCV), with greedy IG's exact value, the paper's
  non-adaptive IG and the best fixed set (the adaptivity gap as an interval); and the maximum
  distance between the bounds and :func:`~activeclass.theory.optimal_policy` over random
  instances the exact solver handles. ``bounds_poly5_rel_width``: interval width over the upper
  bound on the 5-class problem at ``k = 4`` after 60 s of search (quick: 10 s). Target <= 0.05.
- ``lookahead_sampled``: :class:`~activeclass.policies.lookahead.SampledLookahead` (depth 2, IG
  objective) at N = 100, M = 12, O = 100 over one greedy IG decision (target <= 50), and its
  agreement with exact ``lookahead-2`` on random beliefs of problems where exact runs (>= 0.95).
- ``call_overhead``: one public ``information_gain`` call at N = 5, M = 24, O = 2 over a bare
  numpy matrix-vector product on the same block (target <= 2); the compiled kernel when it is
  built, with the numpy path's ratio beside it, and both at N = 100 and 1,000.
- ``mc_gain``: :class:`~activeclass.models.MonteCarloGain` per decision at N = 1,200, M = 72,
  256 samples per view (continuous Gaussian features) over its floor, the product of the stored
  block with the belief (target <= 3).
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

import numpy as np

import activeclass as ac
from activeclass.bench.timing import median_time, paired_times

__all__ = [
    "polyhedra_problems",
    "reference_information_gain",
    "row_bounds",
    "row_call_overhead",
    "row_lookahead_sampled",
    "row_mc_gain",
]


def polyhedra_problems(cache_dir: str | Path, *, quick: bool = False) -> dict[str, ac.Problem]:
    """The polyhedra experiment's learned problems ``{"poly2": ..., "poly5": ...}``.

    The training stage (renders and correspondences) is read from, or written to, the
    experiment's cache in ``cache_dir``; ``quick`` uses the experiment's quick config.
    """
    from activeclass.experiments.polyhedra import stages
    from activeclass.experiments.polyhedra.config import TWO_CLASSES, PolyhedraConfig
    from activeclass.experiments.polyhedra.correspondence import fit_observation_model
    from activeclass.experiments.polyhedra.features import resolve_detector

    cfg = PolyhedraConfig.quick() if quick else PolyhedraConfig()
    cache = stages.Cache(Path(cache_dir))
    detector = resolve_detector(cfg.detector)
    train_ss = np.random.SeedSequence(0).spawn(4)[0]  # the run's training stream at seed 0
    clean = stages.clean_depths(cfg, cache)
    templates = stages.templates(cfg, clean, detector, cache)
    train = stages.correspondence_table(
        cfg, "train", clean, templates, detector, cfg.n_train, train_ss, cache, False
    )
    out = {}
    for key, table in (("poly2", train.subset(TWO_CLASSES)), ("poly5", train)):
        fit = fit_observation_model(table, alpha=cfg.alpha)
        out[key] = ac.Problem(fit.likelihood, hypotheses=list(fit.classes))
    return out


def _exact_agreement(rng: np.random.Generator) -> float:
    """Largest |bound - exact| over random instances the exact solver handles."""
    from activeclass.theory import (
        binary_search_instance,
        optimal_policy,
        random_noiseless_instance,
        random_noisy_instance,
    )
    from activeclass.theory.certified import bounds

    worst = 0.0
    cases: list[tuple[ac.Problem, dict[str, Any]]] = [(binary_search_instance(16), {})]
    for _ in range(5):
        cases.append((random_noiseless_instance(8, 10, rng=rng, costs="random"), {}))
        cases.append((random_noisy_instance(3, 7, rng=rng), {"budget": 3.0}))
    for p, kw in cases:
        ex = optimal_policy(p, **kw)
        val = ex.expected_loss if "budget" in kw else ex.expected_cost
        r = bounds(p, seconds=30, **kw)
        worst = max(worst, abs(r.lower - val), abs(r.upper - val))
    return worst


def row_bounds(quick: bool, cache_dir: str | Path | None = None) -> dict[str, Any]:
    """Rows ``bounds_*``: bounds against the exact solver on random instances, then certified intervals on the polyhedra learned problems (training stage from ``cache_dir``)."""
    from activeclass.theory.certified import bounds

    out: dict[str, Any] = {"bounds_exact_max_abs_err": _exact_agreement(np.random.default_rng(18))}
    if cache_dir is None:
        cache_dir = os.environ.get("ACTIVECLASS_BENCH_CACHE") or (
            Path.home() / ".cache" / "activeclass" / "bench"
        )
    cache = Path(cache_dir)
    try:
        problems = polyhedra_problems(cache, quick=quick)
    except ImportError as exc:
        out["bounds_poly5_rel_width"] = None
        out["bounds_skipped"] = f"polyhedra needs OpenCV: {exc}"
        return out
    secs = 10.0 if quick else 60.0
    rows = []
    seeds = ("ig-adaptive", "ig-nonadaptive", "lookahead-2", "ec2")
    for key, problem in problems.items():
        for k in (1, 2, 3, 4):
            r = bounds(problem, budget=k, seconds=secs, seeds=seeds)
            fx = bounds(problem, budget=k, seconds=secs, adaptive=False)
            rows.append(
                {
                    "problem": key,
                    "k": k,
                    "lower": r.lower,
                    "upper": r.upper,
                    "rel_width": r.relative_width,
                    "seconds": r.seconds,
                    "greedy_ig": r.seeds.get("ig-adaptive"),
                    "nonadaptive_ig": r.seeds.get("ig-nonadaptive"),
                    "fixed_lower": fx.lower,
                    "fixed_upper": fx.upper,
                    "gap_interval": [fx.lower - r.upper, fx.upper - r.lower],
                }
            )
            if key == "poly5" and k == 4:
                out["bounds_poly5_rel_width"] = r.relative_width
                out["bounds_poly5_seconds"] = r.seconds
    out["bounds_rows"] = rows
    return out


def _ctx(avail: np.ndarray) -> Any:
    from activeclass.policies.base import StepContext

    b = avail.shape[0]
    return StepContext(
        available=avail,
        current=np.full(b, -1),
        step=0,
        taken=~avail,
        cost=np.zeros(b),
        u=np.zeros(b),
        views=np.zeros((b, 0), dtype=np.intp),
        outcomes=np.zeros((b, 0), dtype=np.intp),
    )


def row_lookahead_sampled(quick: bool) -> dict[str, Any]:
    """Rows ``lookahead_sampled_*``: sampled lookahead-2 time over one greedy step at N = 100, M = 12, O = 100, and its agreement with exact lookahead-2."""
    from activeclass.bench.core import random_problem
    from activeclass.policies.lookahead import SampledLookahead

    rng = np.random.default_rng(100)
    big = random_problem(100, 12, 100, rng=rng)
    b = ac.Belief.from_probs(rng.dirichlet(np.ones(100))[None])
    ctx = _ctx(np.ones((1, 12), dtype=bool))
    greedy = ac.policies.make("ig-adaptive")
    out: dict[str, Any] = {}
    reps = 3 if quick else 9
    for c in (8, 16):
        pol = SampledLookahead(2, c, "ig")

        def plan(pol: SampledLookahead = pol) -> Any:
            return pol.select_batch(big, b, ctx)

        t_s, t_g = paired_times(
            plan,
            lambda: greedy.select_batch(big, b, ctx),
            repeats=reps,
            rounds=min(reps, 3),
        )
        out[f"lookahead_sampled_s{c}_s"] = t_s
        out[f"lookahead_sampled_s{c}_vs_greedy"] = t_s / t_g
    out["greedy_step_s"] = t_g
    out["lookahead_sampled_vs_greedy"] = out["lookahead_sampled_s16_vs_greedy"]
    # the adaptive (racing) variant at the same size, timed against the same greedy step
    racing = SampledLookahead(2, 16, "ig", max_samples=_RACING_CAP)
    t_r, t_g2 = paired_times(
        lambda: racing.select_batch(big, b, ctx),
        lambda: greedy.select_batch(big, b, ctx),
        repeats=reps,
        rounds=min(reps, 3),
    )
    out["lookahead_racing_s"] = t_r
    out["lookahead_racing_vs_greedy"] = t_r / t_g2
    out.update(_agreement(quick))
    return out


#: Largest number of first-level draws of the racing policy in the bench rows.
_RACING_CAP = 128
#: Relative regret (of the exact values' spread) below which a choice counts as a near-tie.
_TIE_SHARE = 0.05


def _agreement(quick: bool) -> dict[str, Any]:
    """Agreement of sampled lookahead-2 with exact lookahead-2 (N = 10, M = 12, O = 100).

    More outcomes than draws, so the first level is really sampled; random Dirichlet beliefs.
    Per policy: plain agreement (the same argmax), agreement up to near-ties (the sampled
    choice's exact Q within ``_TIE_SHARE`` of the spread of the 12 exact values from the best),
    the mean exact regret relative to that spread, and plain agreement on the separable beliefs
    (exact best-minus-second gap at least ``_TIE_SHARE`` of the spread).
    """
    from activeclass.bench.core import random_problem
    from activeclass.policies.lookahead import Lookahead, SampledLookahead

    pols = {
        "s16": SampledLookahead(2, 16, "ig"),
        "s64": SampledLookahead(2, 64, "ig"),
        "racing_max64": SampledLookahead(2, 16, "ig", max_samples=64),
        "racing": SampledLookahead(2, 16, "ig", max_samples=_RACING_CAP),
    }
    stats: dict[str, dict[str, list[float]]] = {k: {} for k in pols}
    separable_share = []
    for seed in range(2 if quick else 4):
        r = np.random.default_rng(seed)
        p = random_problem(10, 12, 100, rng=r)
        probs = r.dirichlet(np.ones(10), size=50)
        bel = ac.Belief.from_probs(probs)
        avail = np.ones((probs.shape[0], 12), dtype=bool)
        c2 = _ctx(avail)
        exact = Lookahead(2, "ig")
        q = exact._q(p, probs, avail, 2)
        chosen_exact = exact.select_batch(p, bel, c2)
        best = q.max(axis=1)
        spread = best - q.min(axis=1)
        top2 = np.sort(q, axis=1)[:, -2:]
        separable = top2[:, 1] - top2[:, 0] >= _TIE_SHARE * spread
        separable_share.append(float(separable.mean()))
        rows = np.arange(probs.shape[0])
        for key, pol in pols.items():
            ours = pol.select_batch(p, bel, c2)
            regret = (best - q[rows, ours]) / np.where(spread > 0, spread, 1.0)
            st = stats[key]
            st.setdefault("agreement", []).append(float((ours == chosen_exact).mean()))
            st.setdefault("near_tie_agreement", []).append(float((regret <= _TIE_SHARE).mean()))
            st.setdefault("rel_regret", []).append(float(regret.mean()))
            st.setdefault("separable_agreement", []).append(
                float((ours == chosen_exact)[separable].mean()) if separable.any() else 1.0
            )
    out: dict[str, Any] = {"lookahead_separable_share": float(np.mean(separable_share))}
    for key, st in stats.items():
        for measure, vals in st.items():
            out[f"lookahead_{key}_{measure}"] = float(np.mean(vals))
    # the names the issue and the README use: plain agreement of 16 draws, kept as it is
    out["lookahead_sampled_s16_agreement"] = out["lookahead_s16_agreement"]
    out["lookahead_sampled_s64_agreement"] = out["lookahead_s64_agreement"]
    out["lookahead_sampled_agreement"] = out["lookahead_s16_agreement"]
    return out


def reference_information_gain(problem: ac.Problem, probs: np.ndarray) -> np.ndarray:
    """``information_gain`` as it was before its per-call overhead was cut (the row's "before").

    Same block and operations, with the left-out probability started from zeros by
    ``np.repeat``, three separate ``-x log x`` calls and ``np.clip``: the library's values must
    equal these bit for bit (tests/bench/test_planning.py).
    """
    from activeclass.observation import neg_xlogx

    model = problem.tabular()
    m, o, _ = model.likelihood.shape
    k = m * (o - 1)
    r = probs @ model._ig_block.T
    kept = r[..., :k]
    terms = neg_xlogx(kept)
    p_left = np.repeat(r[..., -1:], m, axis=-1)
    h_o = np.zeros_like(p_left)
    for j in range(o - 1):
        p_left -= kept[..., j :: o - 1]
        h_o += terms[..., j :: o - 1]
    h_o += neg_xlogx(p_left)
    h_o -= r[..., k : k + m]
    h = neg_xlogx(probs).sum(axis=-1)
    return np.clip(h_o, 0.0, h[..., None] if probs.ndim == 2 else h)


def row_call_overhead(quick: bool) -> dict[str, Any]:
    """Row ``small_ig_vs_matvec``: one public ``information_gain`` call at N = 5, M = 24, O = 2 over a bare matrix-vector product on the same block.

    The public call is what users get: the compiled kernel when it is built (``small_ig_kernel``
    says whether it was), else the numpy path. ``small_ig_numpy_vs_matvec`` times the numpy path
    on the same belief beside the same matvec. ``ig_*_n100`` and ``ig_*_n1000`` repeat both at
    N = 100 and N = 1,000 (M = 24, O = 2) to show where the kernel stands at larger sizes.
    """
    from activeclass.bench.core import random_problem
    from activeclass.objectives import _numpy_information_gain
    from activeclass.observation import _kernels

    p = random_problem(5, 24, 2, rng=np.random.default_rng(5))
    flat = np.ascontiguousarray(p.likelihood.reshape(48, 5))
    probs = np.random.default_rng(6).dirichlet(np.ones(5))
    belief = ac.Belief.from_probs(probs)
    reps = 200 if quick else 2000
    t_ig, t_mv = paired_times(
        lambda: ac.information_gain(p, belief), lambda: flat @ probs, repeats=reps
    )
    t_np, t_mv_np = paired_times(
        lambda: _numpy_information_gain(p, belief), lambda: flat @ probs, repeats=reps
    )
    t_probs = median_time(lambda: ac.information_gain(p, probs), repeats=reps)
    # before/after the overhead cut, interleaved in this run (the "before" also converts the
    # Belief, as the public call does)
    t_new, t_old = paired_times(
        lambda: ac.information_gain(p, belief),
        lambda: reference_information_gain(p, belief.probs),
        repeats=reps,
    )
    cond = p.tabular().conditional_entropy  # (M, N), what the library precomputes too

    def bare() -> np.ndarray:  # the fewest numpy calls that compute IG: the dispatch floor
        q = (flat @ probs).reshape(24, 2)
        return -(q * np.log(q)).sum(axis=1) - cond @ probs

    np.testing.assert_allclose(bare(), ac.information_gain(p, probs), atol=1e-12)
    t_bare = median_time(bare, repeats=reps)
    out: dict[str, Any] = {
        "small_ig_kernel": _kernels is not None and p._ig_kernel is not None,
        "small_bare_numpy_ig_s": t_bare,
        "small_bare_numpy_ig_vs_matvec": t_bare / t_mv,
        "small_ig_call_s": t_ig,
        "small_ig_probs_call_s": t_probs,
        "small_matvec_s": t_mv,
        "small_ig_vs_matvec": t_ig / t_mv,
        "small_ig_vs_bare_numpy": t_ig / t_bare,
        "small_ig_numpy_call_s": t_np,
        "small_ig_numpy_vs_matvec": t_np / t_mv_np,
        "small_ig_before_s": t_old,
        "small_ig_after_s": t_new,
        "small_ig_before_vs_after": t_old / t_new,
    }
    for n in (100, 1000):
        out.update(_sized_call_ratios(n, max(50, reps // 4) if n == 1000 else reps))
    return out


def _sized_call_ratios(n: int, reps: int) -> dict[str, float]:
    """The public call at N = ``n``, M = 24, O = 2 over its matvec and under the numpy path."""
    from activeclass.bench.core import random_problem
    from activeclass.objectives import _numpy_information_gain

    q = random_problem(n, 24, 2, rng=np.random.default_rng(n))
    flat = np.ascontiguousarray(q.likelihood.reshape(48, n))
    belief = ac.Belief.from_probs(np.random.default_rng(n + 1).dirichlet(np.ones(n)))
    probs = belief.probs
    t_ig, t_mv = paired_times(
        lambda: ac.information_gain(q, belief), lambda: flat @ probs, repeats=reps
    )
    t_np, t_ig2 = paired_times(
        lambda: _numpy_information_gain(q, belief),
        lambda: ac.information_gain(q, belief),
        repeats=reps,
    )
    return {
        f"ig_call_s_n{n}": t_ig,
        f"ig_vs_matvec_n{n}": t_ig / t_mv,
        f"ig_numpy_vs_public_n{n}": t_np / t_ig2,
    }


def row_mc_gain(quick: bool) -> dict[str, Any]:
    """Rows ``mc_gain_*``: Monte Carlo information gain per decision (N = 1,200, M = 72, 256 draws) over the matrix product on its stored block."""
    from activeclass.models import FeatureModel, Gaussian, MonteCarloGain

    n, m, s = 1200, 72, 256
    rng = np.random.default_rng(72)
    k = 8
    feats = [Gaussian(mean=rng.normal(size=n) * 2, std=np.full(n, 1.0)) for _ in range(k)]
    vis = (rng.random((m, k)) < 0.4).astype(float)
    vis[np.arange(m), rng.integers(k, size=m)] = 1.0
    model = FeatureModel(feats, visibility=vis)
    t0 = time.perf_counter()
    gain = MonteCarloGain(model, s, rng=np.random.default_rng(0))
    build = time.perf_counter() - t0
    b = rng.dirichlet(np.ones(n))
    block = gain.block
    reps = 5 if quick else 21
    t_mc, t_floor = paired_times(lambda: gain(b), lambda: block @ b, repeats=reps)
    bb = rng.dirichlet(np.ones(n), size=64)
    t_mc_b, t_gemm = paired_times(lambda: gain(bb), lambda: block @ bb.T, repeats=max(3, reps // 3))
    return {
        "mc_gain_build_s": build,
        "mc_gain_decision_s": t_mc,
        "mc_gain_floor_s": t_floor,
        "mc_gain_vs_floor": t_mc / t_floor,
        "mc_gain_batch64_vs_gemm": t_mc_b / t_gemm,
    }
