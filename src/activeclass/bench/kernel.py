"""Bench rows for the compiled information gain: the public call against its floor at every size,
batched beliefs against the GEMM of the same shape, and the measured dispatch between the
kernel and BLAS.

Rows (keys of the JSON output; every ratio is two timings taken in alternating rounds in this
run, one BLAS thread, with the rounds' lowest and highest ratio beside the median):

- ``ig_vs_matvec``: one public :func:`activeclass.information_gain` call over the bare
  ``L.reshape(M*O, N) @ b`` on the same table, at every (N, M, O) of :data:`IG_SIZES`. For a
  probability array (the matvec's own input; target <= 1.1 at every size: the key is the
  worst size) and for a :class:`~activeclass.Belief` (``ig_belief_vs_matvec``), whose
  probabilities are an exp over N first; the Belief call is also shown against
  ``L @ exp(log b)``, the floor for a belief held in log space.
- ``batched_vs_gemm``: the public call for B = 64 beliefs (a Belief batch; a probability array
  beside it) over ``beliefs @ L.reshape(M*O, N).T`` at :data:`BATCH_SIZES` (N = 1,000-10,000;
  target <= 1.2 at every size), with the numpy path (the reference) beside it.

  Beside each, the floor with the transcendental work the gain cannot skip: for a probability
  array ``log(L @ b)`` (the M*O logarithms of the outcome entropies; a batch: the B x N
  logarithms of ``H(b)`` and the GEMM), for a Belief the exp over its log-probabilities and
  the product. Where that work is of the product's size (small N against M*O, or small M*O
  against B x N) the bare product is not a reachable floor.
- ``ig_dispatch``: the kernel alone against the BLAS path (the kernel's ``prepare``, numpy's
  matrix product, the kernel's ``gains``) for one belief at :data:`IG_SIZES` and for batches of
  2-64 beliefs at :data:`DISPATCH_SIZES`; for each, the side
  ``activeclass.objectives._kernel_takes_batch`` picks and its regret (the chosen side's
  time over the faster side's). ``ig_dispatch_worst_regret`` is the largest.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

import activeclass as ac
from activeclass.bench.timing import PairedRatio, paired_ratio, repeats_for

__all__ = [
    "BATCH_SIZES",
    "DISPATCH_SIZES",
    "IG_SIZES",
    "format_rows",
    "row_batched_vs_gemm",
    "row_ig_dispatch",
    "row_ig_vs_matvec",
]

#: (N, M, O) of ``ig_vs_matvec``: the issue's sizes from N = 5 to 10^5 (M = 24-1,000, O = 2-8)
IG_SIZES: list[tuple[int, int, int]] = [
    (5, 24, 2),
    (20, 100, 8),
    (100, 24, 2),
    (100, 100, 4),
    (1000, 24, 2),
    (1000, 1000, 2),
    (4000, 1000, 4),
    (10000, 100, 4),
    (100000, 24, 2),
]
#: (N, M, O) of ``batched_vs_gemm`` (B = 64)
BATCH_SIZES: list[tuple[int, int, int]] = [
    (1000, 100, 4),
    (3000, 100, 4),
    (10000, 100, 4),
    (1000, 24, 2),
    (10000, 24, 2),
    (1000, 1000, 2),
]
#: (N, M, O) of the batch half of ``ig_dispatch``, at B = 2-64
DISPATCH_SIZES: list[tuple[int, int, int]] = [
    (5, 24, 2),
    (100, 24, 2),
    (100, 100, 4),
    (1000, 24, 2),
    (1000, 100, 4),
]
_QUICK_IG = [(5, 24, 2), (100, 100, 4), (1000, 24, 2)]
_QUICK_BATCH = [(1000, 100, 4)]
_QUICK_DISPATCH = [(5, 24, 2), (100, 100, 4)]
_BATCHES = (2, 4, 8, 16, 32, 64)
_QUICK_BATCHES = (4, 32)

IG_TARGET = 1.1
BATCH_TARGET = 1.2


def _problem(n: int, m: int, o: int) -> ac.Problem:
    from activeclass.bench.core import random_problem

    return random_problem(n, m, o, rng=np.random.default_rng([n, m, o]))


#: Seconds per side and round of a full run (a quick run takes a fifth, in 3 rounds, not 7)
_ROUND_SECONDS = 0.08


def _ratio(
    first: Callable[[], Any], second: Callable[[], Any], quick: bool, share: float = 1.0
) -> PairedRatio:
    """Alternating rounds of about ``share * _ROUND_SECONDS`` per side and round."""
    seconds = share * _ROUND_SECONDS
    reps = repeats_for(second, seconds / 5 if quick else seconds)
    return paired_ratio(first, second, repeats=reps, rounds=3 if quick else 7)


def _fields(prefix: str, r: PairedRatio) -> dict[str, float]:
    return {
        f"{prefix}": r.ratio,
        f"{prefix}_low": r.low,
        f"{prefix}_high": r.high,
    }


def _kernel_missing() -> str | None:
    from activeclass.observation import _kernels

    if _kernels is None:
        return "activeclass._kernels is not built (or ACTIVECLASS_NO_KERNEL is set)"
    return None


def _ig_size(n: int, m: int, o: int, quick: bool) -> dict[str, Any]:
    from activeclass.objectives import _numpy_information_gain

    problem = _problem(n, m, o)
    flat = np.ascontiguousarray(problem.likelihood.reshape(m * o, n))
    belief = ac.Belief.from_probs(np.random.default_rng(n).dirichlet(np.ones(n)))
    probs, log_probs = belief.probs, belief.log_probs
    for b in (probs, belief):  # the row times what it checked
        np.testing.assert_allclose(
            ac.information_gain(problem, b),
            _numpy_information_gain(problem, b),
            rtol=1e-13,
            atol=1e-14,
        )
    pr = _ratio(lambda: ac.information_gain(problem, probs), lambda: flat @ probs, quick)
    be = _ratio(lambda: ac.information_gain(problem, belief), lambda: flat @ probs, quick)
    bx = _ratio(
        lambda: ac.information_gain(problem, belief), lambda: flat @ np.exp(log_probs), quick
    )
    # the matvec and the M*O logarithms of the outcome entropies the gain cannot skip (and a
    # belief held in log space its exp first)
    pl = _ratio(lambda: ac.information_gain(problem, probs), lambda: np.log(flat @ probs), quick)
    bl = _ratio(
        lambda: ac.information_gain(problem, belief),
        lambda: np.log(flat @ np.exp(log_probs)),
        quick,
    )
    return {
        "N": n,
        "M": m,
        "O": o,
        "matvec_s": pr.second_s,
        "ig_probs_s": pr.first_s,
        **_fields("probs_vs_matvec", pr),
        **_fields("belief_vs_matvec", be),
        **_fields("belief_vs_exp_matvec", bx),
        **_fields("probs_vs_log_matvec", pl),
        **_fields("belief_vs_exp_log_matvec", bl),
        "met": pr.ratio <= IG_TARGET,
        "belief_met": be.ratio <= IG_TARGET,
    }


def row_ig_vs_matvec(quick: bool) -> dict[str, Any]:
    """Rows ``ig_vs_matvec*``: the public call over the matvec on the same table, per size."""
    rows = [_ig_size(n, m, o, quick) for n, m, o in (_QUICK_IG if quick else IG_SIZES)]
    return {
        "ig_kernel": _kernel_missing() is None,
        "ig_vs_matvec": max(r["probs_vs_matvec"] for r in rows),
        "ig_belief_vs_matvec": max(r["belief_vs_matvec"] for r in rows),
        # against the floors with the logarithms (and the belief's exp) the gain needs
        "ig_vs_log_matvec": max(r["probs_vs_log_matvec"] for r in rows),
        "ig_belief_vs_exp_log_matvec": max(r["belief_vs_exp_log_matvec"] for r in rows),
        "ig_vs_matvec_rows": rows,
    }


def _batch_size(n: int, m: int, o: int, n_batch: int, quick: bool) -> dict[str, Any]:
    from activeclass.objectives import _numpy_information_gain

    problem = _problem(n, m, o)
    flat = np.ascontiguousarray(problem.likelihood.reshape(m * o, n))
    beliefs = ac.Belief.from_probs(np.random.default_rng(n + m).dirichlet(np.ones(n), size=n_batch))
    probs = beliefs.probs
    for b in (probs, beliefs):
        np.testing.assert_allclose(
            ac.information_gain(problem, b),
            _numpy_information_gain(problem, b),
            rtol=1e-13,
            atol=1e-14,
        )

    def gemm() -> np.ndarray:
        return probs @ flat.T

    log_probs = beliefs.log_probs

    def exp_gemm() -> np.ndarray:  # a belief held in log space needs its exp over B x N
        return np.exp(log_probs) @ flat.T

    def log_gemm() -> np.ndarray:  # a probability array needs its logs for H(b)
        np.log(probs)
        return probs @ flat.T

    be = _ratio(lambda: ac.information_gain(problem, beliefs), gemm, quick, 2.0)
    pr = _ratio(lambda: ac.information_gain(problem, probs), gemm, quick, 2.0)
    npth = _ratio(lambda: _numpy_information_gain(problem, beliefs), gemm, quick, 2.0)
    bx = _ratio(lambda: ac.information_gain(problem, beliefs), exp_gemm, quick, 2.0)
    pl = _ratio(lambda: ac.information_gain(problem, probs), log_gemm, quick, 2.0)
    return {
        "B": n_batch,
        "N": n,
        "M": m,
        "O": o,
        "gemm_s": be.second_s,
        "ig_belief_s": be.first_s,
        **_fields("belief_vs_gemm", be),
        **_fields("probs_vs_gemm", pr),
        **_fields("numpy_path_vs_gemm", npth),
        **_fields("belief_vs_exp_gemm", bx),
        **_fields("probs_vs_log_gemm", pl),
        "met": be.ratio <= BATCH_TARGET,
    }


def row_batched_vs_gemm(quick: bool) -> dict[str, Any]:
    """Rows ``batched_vs_gemm*``: B = 64 beliefs over the GEMM of the same shape, per size."""
    rows = [_batch_size(n, m, o, 64, quick) for n, m, o in (_QUICK_BATCH if quick else BATCH_SIZES)]
    return {
        "batched_vs_gemm": max(r["belief_vs_gemm"] for r in rows),
        "batched_probs_vs_gemm": max(r["probs_vs_gemm"] for r in rows),
        "batched_vs_exp_gemm": max(r["belief_vs_exp_gemm"] for r in rows),
        "batched_probs_vs_log_gemm": max(r["probs_vs_log_gemm"] for r in rows),
        "batched_vs_gemm_rows": rows,
    }


def _kernel_args(problem: ac.Problem) -> tuple[np.ndarray, int, int]:
    args = problem._ig_kernel
    if args is None:
        raise AssertionError("the kernel is built but the problem does not take it")
    return args


def _dispatch_single(n: int, m: int, o: int, quick: bool) -> dict[str, Any]:
    from activeclass.belief import BELIEF_TOL
    from activeclass.observation import _kernels

    block, n_outcomes, n_views = _kernel_args(_problem(n, m, o))
    lp = ac.Belief.from_probs(np.random.default_rng(n).dirichlet(np.ones(n))).log_probs
    out = np.empty(n_views)

    def kernel() -> Any:
        return _kernels.information_gain(block, lp, out, n_outcomes, 1, BELIEF_TOL)

    def blas() -> Any:
        probs, h = np.empty(lp.shape), np.empty(1)
        _kernels.prepare(lp, probs, h, 1, BELIEF_TOL)
        return _kernels.gains(block @ probs, h, out, n_outcomes)

    return {"N": n, "M": m, "O": o, **_fields("kernel_vs_blas", _ratio(kernel, blas, quick))}


def _dispatch_batches(n: int, m: int, o: int, quick: bool) -> list[dict[str, Any]]:
    from activeclass.belief import BELIEF_TOL
    from activeclass.objectives import _gemm_information_gain, _kernel_takes_batch
    from activeclass.observation import _kernels

    block, n_outcomes, n_views = _kernel_args(_problem(n, m, o))
    rng = np.random.default_rng(n * m)
    rows = []
    for b in _QUICK_BATCHES if quick else _BATCHES:
        lp = ac.Belief.from_probs(rng.dirichlet(np.ones(n), size=b)).log_probs
        out = np.empty((b, n_views))

        def kernel(lp: np.ndarray = lp, out: np.ndarray = out) -> Any:
            return _kernels.information_gain(block, lp, out, n_outcomes, 1, BELIEF_TOL)

        def gemm(lp: np.ndarray = lp, out: np.ndarray = out) -> Any:
            return _gemm_information_gain(block, n_outcomes, lp, 1, out)

        r = _ratio(kernel, gemm, quick, 0.6)
        takes = _kernel_takes_batch(b, block.size)
        chosen = r.first_s if takes else r.second_s
        rows.append(
            {
                "N": n,
                "M": m,
                "O": o,
                "B": b,
                "block_entries": int(block.size),
                **_fields("kernel_vs_gemm", r),
                "rule": "kernel" if takes else "gemm",
                "regret": chosen / min(r.first_s, r.second_s),
            }
        )
    return rows


def row_ig_dispatch(quick: bool) -> dict[str, Any]:
    """Rows ``ig_dispatch*``: the kernel alone against the BLAS path, and the rule's regret."""
    missing = _kernel_missing()
    if missing is not None:
        return {"ig_dispatch_worst_regret": None, "ig_dispatch_skipped": missing}
    single = [_dispatch_single(n, m, o, quick) for n, m, o in (_QUICK_IG if quick else IG_SIZES)]
    batches = [
        row
        for n, m, o in (_QUICK_DISPATCH if quick else DISPATCH_SIZES)
        for row in _dispatch_batches(n, m, o, quick)
    ]
    return {
        "ig_dispatch_single_worst_kernel_vs_blas": max(r["kernel_vs_blas"] for r in single),
        "ig_dispatch_worst_regret": max(r["regret"] for r in batches),
        "ig_dispatch_single_rows": single,
        "ig_dispatch_batch_rows": batches,
    }


def _spread(row: dict[str, Any], key: str) -> str:
    return f"{row[key]:.2f} [{row[key + '_low']:.2f}, {row[key + '_high']:.2f}]"


def format_rows(res: dict[str, Any]) -> list[str]:
    """Markdown tables of these rows' per-size figures (those present in ``res``)."""
    lines: list[str] = []
    if res.get("ig_vs_matvec_rows"):
        lines += [
            "",
            f"information_gain over L.reshape(M*O, N) @ b (median [lowest, highest round]; "
            f"target <= {IG_TARGET:g}):",
            "",
            "| N | M | O | matvec (s) | probability array | met | Belief | met "
            "| Belief over exp + matvec | probability array over log(matvec) "
            "| Belief over log(exp + matvec) |",
            "|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for r in res["ig_vs_matvec_rows"]:
            lines.append(
                f"| {r['N']} | {r['M']} | {r['O']} | {r['matvec_s']:.3g} "
                f"| {_spread(r, 'probs_vs_matvec')} | {r['met']} "
                f"| {_spread(r, 'belief_vs_matvec')} | {r['belief_met']} "
                f"| {_spread(r, 'belief_vs_exp_matvec')} "
                f"| {_spread(r, 'probs_vs_log_matvec')} "
                f"| {_spread(r, 'belief_vs_exp_log_matvec')} |"
            )
    if res.get("batched_vs_gemm_rows"):
        lines += [
            "",
            f"information_gain for B beliefs over beliefs @ L.reshape(M*O, N).T "
            f"(target <= {BATCH_TARGET:g}):",
            "",
            "| B | N | M | O | GEMM (s) | Belief batch | met | probability array | numpy path "
            "| Belief over exp + GEMM | probability array over log + GEMM |",
            "|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for r in res["batched_vs_gemm_rows"]:
            lines.append(
                f"| {r['B']} | {r['N']} | {r['M']} | {r['O']} | {r['gemm_s']:.3g} "
                f"| {_spread(r, 'belief_vs_gemm')} | {r['met']} "
                f"| {_spread(r, 'probs_vs_gemm')} | {_spread(r, 'numpy_path_vs_gemm')} "
                f"| {_spread(r, 'belief_vs_exp_gemm')} | {_spread(r, 'probs_vs_log_gemm')} |"
            )
    if res.get("ig_dispatch_single_rows"):
        lines += [
            "",
            "Dispatch, one belief: the kernel alone over prepare + BLAS matvec + gains:",
            "",
            "| N | M | O | kernel / BLAS path |",
            "|---|---|---|---|",
        ]
        for r in res["ig_dispatch_single_rows"]:
            lines.append(f"| {r['N']} | {r['M']} | {r['O']} | {_spread(r, 'kernel_vs_blas')} |")
    if res.get("ig_dispatch_batch_rows"):
        lines += [
            "",
            "Dispatch, B beliefs: the kernel row by row over prepare + BLAS GEMM + gains, the "
            "side the rule picks and its regret (chosen time / faster time):",
            "",
            "| N | M | O | B | kernel / GEMM path | rule | regret |",
            "|---|---|---|---|---|---|---|",
        ]
        for r in res["ig_dispatch_batch_rows"]:
            lines.append(
                f"| {r['N']} | {r['M']} | {r['O']} | {r['B']} "
                f"| {_spread(r, 'kernel_vs_gemm')} | {r['rule']} | {r['regret']:.2f} |"
            )
    return lines
