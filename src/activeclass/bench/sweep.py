"""Sweep throughput: trials per second in-process, on 1 and 2 local workers and on a 2-worker
Dask LocalCluster, against calling the trial function directly.

Run as ``activeclass bench --rows sweep [--quick]`` or, with its own options, ``python -m
activeclass.bench.sweep [--trials 200] [--episodes 20] [--quick]``.

Every backend runs the same sweep (random 8-class, 8-view problems, greedy information gain,
4 views per episode, one seed per trial) into a fresh store. Reported per backend:

* ``trials/s``: trials finished per second of wall time, from the first submission to the last
  stored row (backend start-up excluded; it is printed separately);
* ``overhead/trial``: ``workers x wall / n - direct / n``, the worker time per trial beyond the
  trial itself (payload transfer, result encoding and transfer, one SQLite transaction). For a
  parallel backend this also holds any idle time, so it is an upper bound.
* ``cpu/trial``: CPU time of the driver and every worker process (psutil) during the run, per
  trial, which is what the work costs whatever else the machine is doing; wall-clock figures on
  a loaded machine mostly measure waiting for a time slice (Dask has more hops per trial:
  client, scheduler, worker event loop, worker thread).

The backend is started (and its workers import the package) before the clock starts.

``direct`` calls ``activeclass.sweep.trial.execute`` (problem + evaluate, no encoding, no
store) in a loop; ``run_trial`` adds the result encoding.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path
from typing import Any

import activeclass.sweep.run as sweep_run
from activeclass.sweep import parse_sweep, run_sweep
from activeclass.sweep.trial import execute, run_trial

__all__ = ["run", "sweep_spec"]


def sweep_spec(n_trials: int, episodes: int) -> dict[str, Any]:
    """The benchmark sweep: ``n_trials`` seeds of ig-adaptive on one random problem, ``episodes`` each."""
    return {
        "name": "bench",
        "problems": [{"generator": "random", "params": {"n_hypotheses": 8, "n_views": 8}}],
        "policies": ["ig-adaptive"],
        "stop": {"max_views": 4},
        "episodes": episodes,
        "seeds": {"start": 0, "count": n_trials},
    }


def _cpu_seconds() -> float:
    """CPU time (user + system) of this process and all its live descendants."""
    try:
        import psutil
    except ImportError:
        return float("nan")
    me = psutil.Process()
    total = 0.0
    for p in [me, *me.children(recursive=True)]:
        try:
            t = p.cpu_times()
        except psutil.Error:
            continue
        total += t.user + t.system
    return total


def run(n_trials: int = 200, episodes: int = 20, *, quick: bool = False) -> list[dict[str, Any]]:
    """Time every backend on one sweep (``quick``: 40 trials); returns one dict per backend."""
    if quick:
        n_trials = min(n_trials, 40)
    sw = parse_sweep(sweep_spec(n_trials, episodes))
    payloads = [t.payload() for t in sw.trials]
    execute(payloads[0])  # warm imports and caches
    out: list[dict[str, Any]] = []

    c0, t0 = _cpu_seconds(), time.perf_counter()
    for p in payloads:
        execute(p)
    direct = time.perf_counter() - t0
    out.append({"backend": "direct execute()", "workers": 1, "wall": direct, "startup": 0.0,
                "cpu": _cpu_seconds() - c0})  # fmt: skip
    c0, t0 = _cpu_seconds(), time.perf_counter()
    for p in payloads:
        run_trial(p)
    out.append({"backend": "direct run_trial()", "workers": 1, "startup": 0.0,
                "wall": time.perf_counter() - t0, "cpu": _cpu_seconds() - c0})  # fmt: skip

    configs: list[tuple[str, dict[str, Any], int]] = [
        ("in-process (K=1)", {"workers": 1}, 1),
        ("pool K=2", {"workers": 2}, 2),
    ]
    try:
        import distributed  # noqa: F401

        configs.append(("dask LocalCluster 2 workers", {"dask": "local", "workers": 2}, 2))
    except ImportError:
        out.append({"backend": "dask LocalCluster (skipped: dask.distributed not installed)",
                    "workers": 0, "wall": float("nan"), "startup": 0.0, "cpu": float("nan")})  # fmt: skip
    with tempfile.TemporaryDirectory() as d:
        for i, (name, kw, k) in enumerate(configs):
            store = Path(d) / f"s{i}.sqlite"
            t0 = time.perf_counter()
            # start the backend first, so its start-up is neither timed nor in the CPU count
            backend = sweep_run._backend(kw.get("workers"), None, kw.get("dask"))
            startup = time.perf_counter() - t0
            factory, sweep_run._backend = sweep_run._backend, lambda *a, b=backend: b
            close, backend.close = backend.close, lambda: None  # type: ignore[method-assign]
            try:
                c0 = _cpu_seconds()
                rep = run_sweep(sw, store, progress=False, **kw)
                cpu = _cpu_seconds() - c0
            finally:
                sweep_run._backend = factory
                close()
            if rep.done != n_trials:
                raise RuntimeError(f"{name}: {rep.done} of {n_trials} trials done")
            out.append({"backend": name, "workers": k, "wall": rep.seconds, "startup": startup,
                        "cpu": cpu})  # fmt: skip
    out = [r for r in out if r["workers"]] + [r for r in out if not r["workers"]]
    for r in out:
        if not r["workers"]:
            continue
        r["rate"] = n_trials / r["wall"]
        r["overhead_ms"] = 1e3 * (r["workers"] * r["wall"] - direct) / n_trials
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=200)
    ap.add_argument("--episodes", type=int, default=20)
    ap.add_argument("--quick", action="store_true", help="40 trials")
    args = ap.parse_args()
    n = 40 if args.quick else args.trials
    print(f"sweep: {n} trials x {args.episodes} episodes (8 classes, 8 views, ig-adaptive, "
          f"4 views); {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}")  # fmt: skip
    rows = run(n, args.episodes)
    print(f"{'backend':30s} {'trials/s':>9s} {'ms/trial':>9s} {'overhead/trial':>15s} "
          f"{'cpu/trial':>10s} {'start-up':>9s}")  # fmt: skip
    for r in rows:
        if not r["workers"]:
            print(r["backend"])
            continue
        print(f"{r['backend']:30s} {r['rate']:9.1f} {1e3 * r['wall'] / n:9.2f} "
              f"{r['overhead_ms']:12.2f} ms {1e3 * r['cpu'] / n:7.2f} ms {r['startup']:8.2f}s")  # fmt: skip
    print(f"load average after: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
