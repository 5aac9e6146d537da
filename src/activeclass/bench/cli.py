"""``activeclass bench [--quick] [--json FILE] [--rows a,b]``: the performance suite."""

from __future__ import annotations

import argparse
from typing import Any

__all__ = ["register"]


#: The rows of :data:`activeclass.bench.suite.ROWS`, spelled out so ``--help`` imports no
#: numpy (a test keeps the two equal).
ROW_NAMES = (
    "ig_step", "naive", "lazy", "harness", "scaling", "pomdp", "pomdp_matched", "bounds",
    "lookahead_sampled", "call_overhead", "mc_gain", "sweep", "reproduce", "startup",
    "startup_plan", "render", "ig_vs_matvec", "batched_vs_gemm", "ig_dispatch",
    "multiview_scale",
)  # fmt: skip


def _check_output(option: str, path: str) -> None:
    """Refuse an output file that cannot be written, before minutes of benchmarks run."""
    import os
    from pathlib import Path

    from activeclass.errors import InvalidArgument

    p = Path(path)
    if p.is_dir():
        raise InvalidArgument(f"{option} {path!r}: is a directory, expected a file name")
    folder = p.parent if str(p.parent) else Path(".")
    if not folder.is_dir():
        raise InvalidArgument(f"{option} {path!r}: no folder {str(folder)!r} to write into")
    if not os.access(folder, os.W_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise InvalidArgument(f"{option} {path!r}: not writable")


def _run(args: argparse.Namespace) -> int:
    from activeclass.bench.suite import main

    if args.json:
        _check_output("--json", args.json)  # first: the suite takes minutes
    rows = [r.strip() for r in args.rows.split(",")] if args.rows else None
    main(quick=args.quick, json_path=args.json, rows=rows)
    return 0


def register(subparsers: Any) -> None:
    """Add the ``bench`` command to the ``activeclass`` parser's ``subparsers``."""
    p = subparsers.add_parser(
        "bench",
        help="run the performance suite (ratios measured in one run, one BLAS thread)",
        description=(
            "Print a table of speed ratios, each measured side by side in this run with one "
            "BLAS thread, and optionally write them as JSON."
        ),
    )
    p.add_argument(
        "--quick", action="store_true", help="fewer repeats and smaller grids (smoke run)"
    )
    p.add_argument("--json", metavar="FILE", help="write every figure to this JSON file")
    p.add_argument(
        "--rows",
        metavar="A,B",
        help="only these rows: " + ", ".join(ROW_NAMES),
    )
    p.set_defaults(func=_run)
