"""Speed of the core objectives against the matrix product they are built on.

Run as ``python -m activeclass.bench.core [--quick]``; ``activeclass
bench`` uses :func:`run` for its ``ig_step`` rows. Everything runs with one BLAS thread
(threadpoolctl), so the ratio compares like with like on a shared machine: on a busy 2-core box a
threaded matrix-vector product can be anywhere from 2x faster to 10x slower than a single-threaded
one, depending on the load from other processes.

Measured (target: ratio <= 2):

- ``information_gain`` for one belief at N = M = 1000, O = 2 vs ``L.reshape(M*O, N) @ b``;
- the batched path for B = 1024 beliefs vs ``beliefs @ L.reshape(M*O, N).T``;
- ``update`` (single and batched) and ``expected_loss_after`` (0/1 loss), for reference.

:func:`run` returns the medians in seconds (and the ratios) so an ``activeclass bench`` command
can reuse it.
"""

from __future__ import annotations

import argparse

import numpy as np
from threadpoolctl import threadpool_limits

import activeclass as ac
from activeclass.bench.timing import blas_info, median_time, paired_times

__all__ = ["main", "random_problem", "run"]


def random_problem(
    n_hypotheses: int, n_views: int, n_outcomes: int, *, rng: np.random.Generator
) -> ac.Problem:
    """A problem with Dirichlet(1) likelihood columns (every entry strictly positive)."""
    raw = rng.gamma(1.0, size=(n_views, n_outcomes, n_hypotheses)) + 1e-12
    return ac.Problem(raw / raw.sum(axis=1, keepdims=True))


def run(quick: bool = False) -> dict[str, float]:
    """Time the core at N = M = 1000, O = 2 with one BLAS thread.

    Parameters
    ----------
    quick : bool
        Fewer repeats (for a smoke run); the sizes stay the same.

    Returns
    -------
    dict
        Median seconds per call (keys ``*_s``) and the ratios ``ig_ratio`` (single belief) and
        ``ig_batch_ratio`` (B = 1024) of information gain to the bare matrix product.
    """
    n = m = 1000
    o = 2
    n_batch = 1024
    rng = np.random.default_rng(20100101)
    problem = random_problem(n, m, o, rng=rng)
    flat = problem.likelihood.reshape(m * o, n)
    belief = ac.Belief.from_probs(rng.dirichlet(np.ones(n)))
    b = belief.probs
    beliefs = ac.Belief.from_probs(rng.dirichlet(np.ones(n), size=n_batch))
    bs = beliefs.probs
    views = rng.integers(m, size=n_batch)
    outcomes = rng.integers(o, size=n_batch)
    reps_single = 30 if quick else 300
    reps_batch = 5 if quick else 25
    min_single = 0.0 if quick else 1.0

    out: dict[str, float] = {}
    with threadpool_limits(limits=1, user_api="blas"):
        out["ig_single_s"], out["matvec_s"] = paired_times(
            lambda: ac.information_gain(problem, belief),
            lambda: flat @ b,
            repeats=reps_single,
            min_time=min_single,
        )
        out["ig_ratio"] = out["ig_single_s"] / out["matvec_s"]
        out["ig_single_probs_s"] = median_time(
            lambda: ac.information_gain(problem, b), repeats=reps_single
        )
        out["ig_batch_s"], out["matmat_s"] = paired_times(
            lambda: ac.information_gain(problem, beliefs),
            lambda: bs @ flat.T,
            repeats=reps_batch,
        )
        out["ig_batch_ratio"] = out["ig_batch_s"] / out["matmat_s"]
        out["update_single_s"] = median_time(
            lambda: ac.update(problem, belief, 3, 1), repeats=reps_single
        )
        out["update_batch_s"] = median_time(
            lambda: ac.update(problem, beliefs, views, outcomes), repeats=reps_batch
        )
        out["expected_loss_after_single_s"] = median_time(
            lambda: ac.expected_loss_after(problem, belief), repeats=reps_batch
        )
    return out


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point of the IG-step benchmark; returns the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    args = parser.parse_args(argv)
    print(f"BLAS: {blas_info()} -> limited to 1 thread")
    r = run(quick=args.quick)
    ms = 1e3
    print("N = M = 1000, O = 2, float64, 1 BLAS thread, median of repeats")
    print(f"information_gain (1 belief)         {r['ig_single_s'] * ms:9.3f} ms")
    print(f"L.reshape(M*O, N) @ b               {r['matvec_s'] * ms:9.3f} ms")
    print(f"ratio                               {r['ig_ratio']:9.2f}   (target <= 2)")
    print(f"information_gain (probability array){r['ig_single_probs_s'] * ms:9.3f} ms")
    print(f"information_gain (B = 1024)         {r['ig_batch_s'] * ms:9.3f} ms")
    print(f"beliefs @ L.reshape(M*O, N).T       {r['matmat_s'] * ms:9.3f} ms")
    print(f"ratio                               {r['ig_batch_ratio']:9.2f}")
    print(f"update (1 belief)                   {r['update_single_s'] * ms:9.3f} ms")
    print(f"update (B = 1024)                   {r['update_batch_s'] * ms:9.3f} ms")
    print(f"expected_loss_after (1 belief, 0/1) {r['expected_loss_after_single_s'] * ms:9.3f} ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
