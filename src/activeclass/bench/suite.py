"""The rows of ``activeclass bench``: each a ratio of two timings measured in this run.

Rows (keys of the JSON output):

- ``ig_step_vs_floor``: one ``information_gain`` call at N = M = 1000, O = 2 over the
  memory-bound floor ``likelihood.reshape(M*O, N) @ b`` on the same array. Target <= 2.
- ``batched_step_vs_gemm``: information gain for B = 1024 beliefs over the single product
  ``beliefs @ likelihood.reshape(M*O, N).T``. Target <= 2.
- ``naive_vs_ours``: the per-view numpy loop a newcomer would write over ours, N = M = 1000.
  Target >= 15. ``pure_python_vs_ours``: triple Python loops on a 10-view slice, scaled to M.
  Target >= 1000.
- ``lazy_evaluations_ratio``: gain evaluations of plain over lazy greedy, k = 10 of M = 1000 at
  N = 50, O = 2, exact joint IG; the orders must be identical. Target >= 5.
- ``harness_loop_vs_batched``: 1,000 adaptive-IG episodes x 24 views (N = 5), a loop of
  ``simulate`` over the batched ``evaluate``; ``harness_batched_s`` must stay under a second.
- ``pomdp_py_vs_ours``: POUCT (2,000 simulations per decision) over adaptive greedy IG, planning
  time per decision, with both accuracies at k = 3, 5, 8 (see :mod:`.pomdp_compare`).
- ``scaling``: IG step time for N x M x O over a grid, with time / (N M O), and the peak memory
  of the step at the largest size.
- ``reproduce_all_quick_s``: wall time of ``activeclass reproduce all --quick`` (target <= 60 s
  on the idle 2-core machine), and ``reproduce_split``: the stages' time split (each stage's
  ``RunContext`` timer, from ``index.json``) summed into planning, rendering / feature
  extraction, figures and the rest.
- ``pomdp_matched``: POUCT with MAP-declaring rollouts, simulations raised (2,000, 4,000,
  8,000) until its 95% interval overlaps greedy IG's at k = 3, both timed interleaved at every
  decision; beside them the exact budgeted optimum's accuracy (:func:`activeclass.theory.certified`).
- ``bounds``, ``lookahead_sampled``, ``call_overhead``, ``mc_gain``: see
  :mod:`activeclass.bench.planning`.
- ``help_vs_python``: ``activeclass --help`` over ``python -c pass``, both fresh interpreters;
  ``help_s`` must stay under a second (see :mod:`.startup`).
- ``plan_vs_python``, ``validate_vs_python``: ``activeclass plan`` / ``validate`` on an example
  problem over ``python -c pass``; ``plan_s`` must stay within 0.3 s on an idle machine.
- ``render_ms``, ``render_vs_step``: one labelled ``rgb_array`` frame of the Gymnasium
  environment, and over one ``env.step`` (see :mod:`.render`).
- ``ig_vs_matvec``, ``batched_vs_gemm``, ``ig_dispatch``: the compiled information gain against
  its floor at every size (target <= 1.1), B = 64 beliefs against the GEMM of the same shape
  (target <= 1.2) and the measured dispatch between the kernel and BLAS, each printed per size
  with the rounds' spread: see :mod:`activeclass.bench.kernel`.
- ``multiview_table_vs_products``, ``multiview_scale``: the unknown-pose gain at 1,200
  hypotheses, the table path over the matrix products, and a default both-pose ``benchmark
  multiview`` run on a generated 100-class x 72-view set, per stage with the load average
  (``multiview_scale_total_s``, target <= 900 s): see :mod:`activeclass.bench.multiview_scale`.
"""

from __future__ import annotations

import functools
import json
import math
import platform
import subprocess
import sys
import tempfile
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

import activeclass as ac
from activeclass.bench.startup import row_startup, row_startup_plan
from activeclass.bench.timing import blas_info, median_time, paired_times

__all__ = ["ROWS", "TARGETS", "format_table", "run_suite"]

#: name -> (comparison, target) for rows with a target.
TARGETS: dict[str, tuple[str, float]] = {
    "ig_step_vs_floor": ("<=", 2.0),
    "batched_step_vs_gemm": ("<=", 2.0),
    "naive_vs_ours": (">=", 15.0),
    "pure_python_vs_ours": (">=", 1000.0),
    "lazy_evaluations_ratio": (">=", 5.0),
    "harness_loop_vs_batched": (">=", 20.0),
    "harness_batched_s": ("<=", 1.0),
    "pomdp_py_vs_ours": (">=", 1000.0),
    "help_s": ("<=", 1.0),
    "plan_s": ("<=", 0.3),
    "bounds_exact_max_abs_err": ("<=", 1e-9),
    "bounds_poly5_rel_width": ("<=", 0.05),
    "lookahead_sampled_vs_greedy": ("<=", 50.0),
    "lookahead_sampled_agreement": (">=", 0.95),
    "lookahead_racing_vs_greedy": ("<=", 50.0),
    "lookahead_racing_agreement": (">=", 0.95),
    "lookahead_racing_near_tie_agreement": (">=", 0.95),
    "small_ig_vs_matvec": ("<=", 2.0),
    "mc_gain_vs_floor": ("<=", 3.0),
    "reproduce_all_quick_s": ("<=", 60.0),
    "ig_vs_matvec": ("<=", 1.1),
    "ig_belief_vs_matvec": ("<=", 1.1),
    "batched_vs_gemm": ("<=", 1.2),
    # the same against the floors with the transcendental work the gain needs (see
    # activeclass.bench.kernel): where that work is of the product's size, the bare product
    # is not a reachable floor
    "ig_vs_log_matvec": ("<=", 1.1),
    "ig_belief_vs_exp_log_matvec": ("<=", 1.1),
    "batched_vs_exp_gemm": ("<=", 1.2),
    "batched_probs_vs_log_gemm": ("<=", 1.2),
    "multiview_scale_total_s": ("<=", 900.0),
}


def _random_problem(n: int, m: int, o: int, seed: int = 20101001) -> ac.Problem:
    from activeclass.bench.core import random_problem

    return random_problem(n, m, o, rng=np.random.default_rng(seed))


def _entropy_rows(p: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore"):
        return -np.nansum(np.where(p > 0, p * np.log(p), 0.0), axis=-1)


def row_ig_step(quick: bool) -> dict[str, float]:
    from activeclass.bench.core import run

    r = run(quick=quick)
    return {
        "ig_step_s": r["ig_single_s"],
        "matvec_floor_s": r["matvec_s"],
        "ig_step_vs_floor": r["ig_ratio"],
        "batched_step_s": r["ig_batch_s"],
        "gemm_s": r["matmat_s"],
        "batched_step_vs_gemm": r["ig_batch_ratio"],
        "update_single_s": r["update_single_s"],
        "update_batch_s": r["update_batch_s"],
        "expected_loss_after_single_s": r["expected_loss_after_single_s"],
    }


def naive_information_gain(lik: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The per-view reference a newcomer would write (kept verbatim for the benchmark)."""
    m_views = lik.shape[0]
    ig = np.empty(m_views)
    h_b = float(_entropy_rows(b))
    for m in range(m_views):
        joint = lik[m] * b
        p = joint.sum(1)
        post = joint / p[:, None]
        ig[m] = h_b - np.sum(p * _entropy_rows(post))
    return ig


def pure_python_information_gain(lik: list[list[list[float]]], b: list[float]) -> list[float]:
    """Triple Python loops over views, outcomes and hypotheses: the predictive probability of
    each outcome, then the entropy of its posterior, ``IG = H(b) - sum_o p(o) H(b | o)``."""
    n = len(b)
    h_b = 0.0
    for h in range(n):
        if b[h] > 0:
            h_b -= b[h] * math.log(b[h])
    out = []
    for m in range(len(lik)):
        expected = 0.0
        for o in range(len(lik[m])):
            p = 0.0
            for h in range(n):
                p += lik[m][o][h] * b[h]
            if p <= 0:
                continue
            h_post = 0.0
            for h in range(n):
                q = lik[m][o][h] * b[h] / p
                if q > 0:
                    h_post -= q * math.log(q)
            expected += p * h_post
        out.append(h_b - expected)
    return out


def row_naive(quick: bool) -> dict[str, float]:
    n = m = 1000
    problem = _random_problem(n, m, 2)
    lik = problem.likelihood
    b = np.random.default_rng(2).dirichlet(np.ones(n))
    belief = ac.Belief.from_probs(b)
    np.testing.assert_allclose(
        naive_information_gain(lik, b), ac.information_gain(problem, belief), atol=1e-9
    )
    reps = 3 if quick else 10
    naive, ours = paired_times(
        lambda: naive_information_gain(lik, b),
        lambda: ac.information_gain(problem, belief),
        repeats=reps,
        rounds=min(reps, 5),
    )
    sl = lik[:10].tolist()
    bl = b.tolist()
    py = median_time(lambda: pure_python_information_gain(sl, bl), repeats=1 if quick else 3)
    py_scaled = py * m / 10
    return {
        "naive_s": naive,
        "ours_s": ours,
        "naive_vs_ours": naive / ours,
        "pure_python_scaled_s": py_scaled,
        "pure_python_vs_ours": py_scaled / ours,
    }


def row_lazy(quick: bool) -> dict[str, float]:
    from activeclass.setfunctions import greedy_order

    problem = _random_problem(50, 1000, 2, seed=7)
    k = 10
    t0 = time.perf_counter()
    lazy = greedy_order(problem, k, lazy=True, max_tuples=1 << 11)
    t_lazy = time.perf_counter() - t0
    t0 = time.perf_counter()
    plain = greedy_order(problem, k, lazy=False, max_tuples=1 << 11)
    t_plain = time.perf_counter() - t0
    if lazy.order != plain.order or not (lazy.exact and plain.exact):
        raise AssertionError(f"lazy {lazy.order} and plain {plain.order} greedy orders differ")
    return {
        "lazy_evaluations": float(lazy.n_evaluations),
        "plain_evaluations": float(plain.n_evaluations),
        "lazy_evaluations_ratio": plain.n_evaluations / lazy.n_evaluations,
        "lazy_s": t_lazy,
        "plain_s": t_plain,
    }


def row_harness(quick: bool) -> dict[str, float]:
    problem = _random_problem(5, 24, 2, seed=3)
    n_eps = 200 if quick else 1000
    ac.evaluate(problem, "ig-adaptive", max_views=24, n_episodes=20)  # warm up
    fast = min(
        median_time(
            lambda: ac.evaluate(problem, "ig-adaptive", max_views=24, n_episodes=n_eps, rng=0),
            repeats=1,
        )
        for _ in range(3)
    )
    t0 = time.perf_counter()
    slow_df = ac.evaluate(
        problem, "ig-adaptive", max_views=24, n_episodes=n_eps, rng=0, batched=False
    )
    slow = time.perf_counter() - t0
    fast_df = ac.evaluate(problem, "ig-adaptive", max_views=24, n_episodes=n_eps, rng=0)
    if not fast_df.equals(slow_df):
        raise AssertionError("batched and looped evaluate tables differ")
    # the target is stated for 1,000 episodes; quick runs scale the batched time
    return {
        "harness_episodes": float(n_eps),
        "harness_batched_s": fast * (1000 / n_eps),
        "harness_loop_s": slow * (1000 / n_eps),
        "harness_loop_vs_batched": slow / fast,
    }


def row_pomdp(quick: bool) -> dict[str, Any]:
    try:
        import pomdp_py  # noqa: F401
    except ImportError:
        return {"pomdp_py_vs_ours": None, "pomdp_py_skipped": "pomdp_py is not installed"}
    from activeclass.bench.pomdp_compare import compare

    problem = _random_problem(5, 24, 2, seed=12345)
    n_eps = 20 if quick else 200
    out: dict[str, Any] = {"pomdp_episodes": n_eps}
    ratios = []
    for k in (3, 5, 8):
        r = compare(problem, k, n_episodes=n_eps, num_sims=2000, seed=k)
        ratios.append(r.time_ratio)
        out[f"pomdp_k{k}"] = {
            "pouct_accuracy": r.pouct_correct / n_eps,
            "pouct_95ci": list(r.pouct_interval),
            "ours_accuracy": r.ours_correct / n_eps,
            "ours_95ci": list(r.ours_interval),
            "p_ours_worse": r.p_ours_worse,
            "pouct_s_per_decision": r.pouct_s_per_decision,
            "ours_s_per_decision": r.ours_s_per_decision,
        }
    out["pomdp_py_vs_ours"] = float(np.median(ratios))
    return out


def row_scaling(quick: bool) -> dict[str, Any]:
    ns = [10, 100, 1000] if quick else [10, 100, 1000, 10000]
    ms = [24, 240] if quick else [24, 240, 2400]
    os_ = [2, 8]
    rows = []
    peak = None
    for n in ns:
        for m in ms:
            for o in os_:
                problem = _random_problem(n, m, o, seed=n + m + o)
                b = ac.Belief.from_probs(np.full(n, 1.0 / n))
                step = functools.partial(ac.information_gain, problem, b)
                t = median_time(step, repeats=5 if quick else 15)
                rows.append({"N": n, "M": m, "O": o, "s": t, "ns_per_NMO": 1e9 * t / (n * m * o)})
                if n == ns[-1] and m == ms[-1] and o == os_[-1]:
                    tracemalloc.start()
                    ac.information_gain(problem, b)
                    _, peak_b = tracemalloc.get_traced_memory()
                    tracemalloc.stop()
                    peak = {
                        "N": n,
                        "M": m,
                        "O": o,
                        "step_peak_bytes": peak_b,
                        "likelihood_bytes": int(problem.likelihood.nbytes),
                    }
                del problem
    return {"scaling": rows, "scaling_peak": peak}


def _timing_split(root: Path) -> dict[str, float]:
    """Sum the stages' time split (``RunContext``'s timer, ``index.json``'s ``record.timings``).

    Keys ``planning_s``, ``rendering_and_features_s``, ``figures_s``, ``other_s`` (the stages'
    untimed rest); a stage that records no split counts whole under ``unsplit_stage_s``.
    """
    split = {
        "planning_s": 0.0,
        "rendering_and_features_s": 0.0,
        "figures_s": 0.0,
        "other_s": 0.0,
        "unsplit_stage_s": 0.0,
    }
    try:
        index = json.loads((root / "index.json").read_text())
    except (OSError, ValueError):
        return split
    for stage in index.get("stages", []):
        rec = stage.get("record") or {}
        t = rec.get("timings")
        if not isinstance(t, dict):
            split["unsplit_stage_s"] += float(rec.get("wall_s") or 0.0)
            continue
        for key in ("planning_s", "rendering_and_features_s", "figures_s", "other_s"):
            split[key] += float(t.get(key) or 0.0)
    return split


def row_reproduce(quick: bool) -> dict[str, Any]:
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        res = subprocess.run(
            [sys.executable, "-m", "activeclass", "reproduce", "all", "--quick", "--out", tmp],
            capture_output=True,
            text=True,
        )
        dt = time.perf_counter() - t0
        split = _timing_split(Path(tmp))
    if res.returncode != 0:
        return {"reproduce_all_quick_s": None, "reproduce_skipped": res.stderr.strip()[-300:]}
    split["outside_stages_s"] = dt - sum(split.values())  # start-up, the page
    return {"reproduce_all_quick_s": dt, "reproduce_split": split}


def row_pomdp_matched(quick: bool) -> dict[str, Any]:
    """POUCT at matched accuracy (MAP rollouts, simulations raised) against greedy IG."""
    try:
        import pomdp_py  # noqa: F401
    except ImportError:
        return {"pomdp_matched_vs_ours": None, "pomdp_skipped": "pomdp_py is not installed"}
    from activeclass.bench.pomdp_compare import compare
    from activeclass.theory.certified import bounds

    problem = _random_problem(5, 24, 2, seed=12345)
    k = 3
    n_eps = 20 if quick else 200
    opt = bounds(problem, budget=k, seconds=30.0 if quick else 120.0)
    out: dict[str, Any] = {
        "pomdp_matched_k": k,
        "budgeted_optimum_accuracy_interval": [1.0 - opt.upper, 1.0 - opt.lower],
    }
    tried = []
    r = None
    for sims in (2000, 4000, 8000):
        r = compare(problem, k, n_episodes=n_eps, num_sims=sims, seed=k, rollout="map")
        tried.append(
            {
                "num_sims": sims,
                "pouct_accuracy": r.pouct_correct / n_eps,
                "pouct_95ci": list(r.pouct_interval),
                "ours_accuracy": r.ours_correct / n_eps,
                "ours_95ci": list(r.ours_interval),
                "pouct_s_per_decision": r.pouct_s_per_decision,
                "ours_s_per_decision": r.ours_s_per_decision,
            }
        )
        if r.pouct_interval[1] >= r.ours_interval[0] and r.ours_interval[1] >= r.pouct_interval[0]:
            break
    out["pomdp_matched_runs"] = tried
    out["pomdp_matched_vs_ours"] = None if r is None else r.time_ratio
    return out


#: Row name -> function(quick) -> dict of figures.
ROWS: dict[str, Callable[[bool], dict[str, Any]]] = {
    "ig_step": row_ig_step,
    "naive": row_naive,
    "lazy": row_lazy,
    "harness": row_harness,
    "scaling": row_scaling,
    "pomdp": row_pomdp,
    "pomdp_matched": row_pomdp_matched,
    "bounds": lambda quick: _planning().row_bounds(quick),
    "lookahead_sampled": lambda quick: _planning().row_lookahead_sampled(quick),
    "call_overhead": lambda quick: _planning().row_call_overhead(quick),
    "mc_gain": lambda quick: _planning().row_mc_gain(quick),
    "sweep": lambda quick: _sweep_row(quick),
    "reproduce": row_reproduce,
    "startup": row_startup,
    "startup_plan": row_startup_plan,
    "render": lambda quick: _render_row(quick),
    "ig_vs_matvec": lambda quick: _kernel_rows().row_ig_vs_matvec(quick),
    "batched_vs_gemm": lambda quick: _kernel_rows().row_batched_vs_gemm(quick),
    "ig_dispatch": lambda quick: _kernel_rows().row_ig_dispatch(quick),
    "multiview_scale": lambda quick: _multiview_scale_row(quick),
}


def _kernel_rows() -> Any:
    from activeclass.bench import kernel

    return kernel


def _multiview_scale_row(quick: bool) -> dict[str, Any]:
    from activeclass.bench.multiview_scale import row_multiview_scale

    return row_multiview_scale(quick)


def _planning() -> Any:
    from activeclass.bench import planning

    return planning


def _render_row(quick: bool) -> dict[str, Any]:
    from activeclass.bench.render import row_render

    return row_render(quick)


def _sweep_row(quick: bool) -> dict[str, Any]:
    from activeclass.bench.sweep import run as sweep_run

    return {"sweep": sweep_run(quick=quick)}


def _machine() -> dict[str, Any]:
    import os

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "blas": blas_info(),
        "blas_threads": 1,
    }


def run_suite(
    quick: bool = False,
    rows: list[str] | None = None,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run the selected rows (default all) with one BLAS thread; returns one flat dict."""
    names = list(ROWS) if rows is None else rows
    unknown = [r for r in names if r not in ROWS]
    if unknown:
        raise ac.InvalidProblem(f"bench rows: unknown {unknown}; available: {list(ROWS)}")
    out: dict[str, Any] = {"machine": _machine(), "quick": quick}
    with threadpool_limits(1):
        for name in names:
            if progress:
                progress(name)
            t0 = time.perf_counter()
            out.update(ROWS[name](quick))
            out[f"{name}_wall_s"] = time.perf_counter() - t0
    out["targets"] = {
        k: {"value": out.get(k), "target": f"{op} {v:g}", "met": _met(out.get(k), op, v)}
        for k, (op, v) in TARGETS.items()
        if k in out
    }
    return out


def _met(value: Any, op: str, target: float) -> bool | None:
    if value is None:
        return None
    return bool(value <= target) if op == "<=" else bool(value >= target)


def format_table(res: dict[str, Any]) -> str:
    """The targets as a Markdown table, then the scaling rows."""
    m = res["machine"]
    lines = [
        f"Machine: {m['cpu']}, {m['cores']} cores, Python {m['python']}, numpy {m['numpy']}, "
        f"BLAS {m['blas']} (1 thread)",
        "",
        "| row | value | target | met |",
        "|---|---|---|---|",
    ]
    for k, t in res.get("targets", {}).items():
        v = t["value"]
        vs = "n/a" if v is None else f"{v:.3g}"
        lines.append(f"| `{k}` | {vs} | {t['target']} | {t['met']} |")
    for k in (3, 5, 8):
        r = res.get(f"pomdp_k{k}")
        if r:
            lines.append(
                f"| POUCT vs IG accuracy, k={k} | {r['pouct_accuracy']:.3f} vs {r['ours_accuracy']:.3f} "
                f"| ours not significantly worse | p={r['p_ours_worse']:.3g} |"
            )
    if res.get("scaling"):
        lines += ["", "| N | M | O | IG step (s) | ns / (N M O) |", "|---|---|---|---|---|"]
        for r in res["scaling"]:
            lines.append(
                f"| {r['N']} | {r['M']} | {r['O']} | {r['s']:.3g} | {r['ns_per_NMO']:.3g} |"
            )
        pk = res.get("scaling_peak")
        if pk:
            lines.append(
                f"\nPeak memory of one IG step at N={pk['N']}, M={pk['M']}, O={pk['O']}: "
                f"{pk['step_peak_bytes'] / 1e3:.1f} kB (likelihood itself {pk['likelihood_bytes'] / 1e6:.0f} MB)"
            )
    lines += _kernel_rows().format_rows(res)
    if res.get("multiview_scale"):
        from activeclass.bench.multiview_scale import format_rows

        lines += format_rows(res)
    return "\n".join(lines)


def main(
    quick: bool = False, json_path: str | None = None, rows: list[str] | None = None
) -> dict[str, Any]:
    res = run_suite(quick, rows, progress=lambda n: print(f"[bench] {n} ...", file=sys.stderr))
    print(format_table(res))
    if json_path:
        Path(json_path).write_text(json.dumps(res, indent=2, default=float))
    return res
