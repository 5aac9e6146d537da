"""Speed of the core objectives against the matrix product they are built on (issue 2).

Run: ``python benchmarks/bench_core.py [--quick]``. The code lives in
:mod:`activeclass.bench.core`, shared with ``activeclass bench``.
"""

from activeclass.bench.core import main

if __name__ == "__main__":
    raise SystemExit(main())
