"""Command line of the sonar experiment: ``activeclass reproduce sonar``.

``activeclass reproduce sonar [--quick] [--data DIR] [--seed N] --out DIR`` writes
``DIR/sonar/``. The top-level CLI loads :func:`register` as a plug-in; this module also runs
standalone: ``python -m activeclass.experiments.sonar.cli --quick --out results``.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Any

__all__ = ["HELP", "add_arguments", "main", "register", "run_from_args"]

#: One-line help of the command.
HELP = "Section 5.2: ship-hull inspection with a simulated (or real) imaging sonar"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the sonar options to ``parser``."""
    parser.add_argument("--out", default="results", help="output root (writes OUT/sonar/)")
    parser.add_argument("--quick", action="store_true", help="fewer detection passes (< 2 min)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--n-random", type=int, default=None, help="random orderings (default 100, as the paper)"
    )
    parser.add_argument(
        "--repeats",
        type=int,
        default=1,
        help="also rerun the ordering experiment for seeds SEED+1..SEED+REPEATS-1 "
        "(simulation only) and report the spread",
    )
    parser.add_argument(
        "--data",
        default=None,
        metavar="DIR",
        help="real-log directory (train/, test/, poses.csv, frames, masks) instead of simulation",
    )


def run_from_args(args: argparse.Namespace) -> int:
    """Run from parsed arguments; print the headline and where the outputs are."""
    from dataclasses import replace
    from pathlib import Path

    from activeclass.errors import InvalidProblem
    from activeclass.experiments.sonar.experiment import SonarSettings, run

    settings = SonarSettings.quick() if args.quick else SonarSettings()
    if args.n_random is not None:
        if args.n_random < 1:
            raise InvalidProblem(f"--n-random must be >= 1, got {args.n_random}")
        settings = replace(settings, n_random=args.n_random)
    if args.repeats < 1:
        raise InvalidProblem(f"--repeats must be >= 1, got {args.repeats}")
    head = run(
        args.out,
        quick=args.quick,
        seed=args.seed,
        data_dir=args.data,
        settings=settings,
        repeats=args.repeats,
    )
    vt = head["views_to_target"]
    print(f"wrote {Path(args.out) / 'sonar'}")
    for tname, row in vt.items():
        target = head["targets"][tname]
        cells = ", ".join(f"{k}={v if v is None else int(v)}" for k, v in row.items())
        red = head["reduction_vs_random"][tname]
        red_s = "n/a" if red is None else f"{100 * red:.0f}%"
        print(f"views to {tname} ({target:.0f} px): {cells}; reduction vs random {red_s}")
    if "across_seeds" in head:
        acr = head["across_seeds"]
        print(f"across seeds {acr['seeds']}:")
        for tname, row in acr["views_to_target"].items():
            pi = row.get("predicted-informativeness")
            rnd = row.get("random")
            print(f"  {tname}: predicted-informativeness {pi}, random {rnd}")
    return 0


def register(subparsers: Any) -> None:
    """Add ``sonar`` to the ``reproduce`` group."""
    p = subparsers.add_parser("sonar", help=HELP, description=HELP)
    add_arguments(p)
    p.set_defaults(func=run_from_args)


def main(argv: Sequence[str] | None = None) -> int:
    """Standalone entry point; returns the exit code (2 on a user error)."""
    from activeclass.cli import standalone_main

    return standalone_main("activeclass reproduce sonar", HELP, add_arguments, run_from_args, argv)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
