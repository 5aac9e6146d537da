"""Harness speed (issue 3): batched evaluate vs a loop of simulate over the same episodes.

Run: ``python benchmarks/bench_harness.py [--quick]``. Prints wall times and the ratio, all
measured in this one run with one BLAS thread.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from threadpoolctl import threadpool_limits

import activeclass as ac


def run(quick: bool = False) -> dict[str, float]:
    rng = np.random.default_rng(0)
    n, m = 5, 24
    lik = rng.dirichlet(np.ones(2), size=(m, n)).transpose(0, 2, 1)
    problem = ac.Problem(lik)
    n_eps = 200 if quick else 1000
    with threadpool_limits(1):
        ac.evaluate(problem, "ig-adaptive", n_views=m, n_episodes=20, seed=0)  # warm up
        best_fast = np.inf
        for _ in range(3):
            t0 = time.perf_counter()
            fast = ac.evaluate(problem, "ig-adaptive", n_views=m, n_episodes=n_eps, seed=0)
            best_fast = min(best_fast, time.perf_counter() - t0)
        t0 = time.perf_counter()
        slow = ac.evaluate(
            problem, "ig-adaptive", n_views=m, n_episodes=n_eps, seed=0, batched=False
        )
        t_slow = time.perf_counter() - t0
    if not fast.equals(slow):
        raise AssertionError("batched and looped tables differ")
    return {
        "episodes": float(n_eps),
        "views": float(m),
        "evaluate_batched_s": best_fast,
        "evaluate_loop_simulate_s": t_slow,
        "loop_vs_batched": t_slow / best_fast,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    res = run(args.quick)
    print(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
