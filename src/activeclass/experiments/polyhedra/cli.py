"""Command line of the polyhedra experiment: ``activeclass reproduce polyhedra``.

The top-level CLI wires it with::

    from activeclass.experiments.polyhedra import cli as polyhedra_cli
    p = reproduce_subparsers.add_parser("polyhedra", help=polyhedra_cli.HELP)
    polyhedra_cli.add_arguments(p)
    p.set_defaults(func=polyhedra_cli.run_from_args)

It also runs standalone: ``python -m activeclass.experiments.polyhedra.cli --quick --out results``.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

__all__ = ["HELP", "add_arguments", "main", "run_from_args"]

#: One-line help of the command.
HELP = "Section 5.1: platonic solids in noisy depth maps (experiments 4a and 4b)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the polyhedra options to ``parser``."""
    parser.add_argument("--out", default="results", help="output root (writes OUT/polyhedra/)")
    parser.add_argument("--quick", action="store_true", help="reduced repetitions (< 2 min)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--cache", default=None, help="cache directory (default OUT/.cache)")
    parser.add_argument("--no-cache", action="store_true", help="recompute every stage")
    parser.add_argument("--no-progress", action="store_true", help="hide progress bars")
    parser.add_argument(
        "--detector",
        choices=["auto", "surf", "sift", "orb"],
        default=None,
        help="feature detector (default auto: SURF if available, else SIFT)",
    )
    parser.add_argument("--resolution", type=int, default=None, help="image size in pixels")
    parser.add_argument(
        "--n-train", type=int, default=None, help="noisy training renders per (class, view)"
    )
    parser.add_argument(
        "--n-test", type=int, default=None, help="noisy test renders (instances) per test object"
    )
    parser.add_argument(
        "--n-random", type=int, default=None, help="random orderings per test instance"
    )
    parser.add_argument(
        "--max-offset-px",
        type=float,
        default=None,
        help="optional spatial gate on correspondences, pixels (default off)",
    )
    parser.add_argument("--no-extras", action="store_true", help="skip ec2 and lookahead-2")


def run_from_args(args: argparse.Namespace) -> int:
    """Run the experiment from parsed arguments; print where the outputs are."""
    from activeclass.experiments.polyhedra.experiment import PolyhedraConfig, _replace_config, run

    base = PolyhedraConfig.quick() if args.quick else PolyhedraConfig()
    cfg = _replace_config(
        base,
        detector=args.detector,
        resolution=args.resolution,
        n_train=args.n_train,
        n_test=args.n_test,
        n_random=args.n_random,
        max_offset_px=args.max_offset_px,
        extras=False if args.no_extras else None,
    )
    summary = run(
        args.out,
        quick=args.quick,
        seed=args.seed,
        cache_dir=args.cache,
        use_cache=not args.no_cache,
        progress=not args.no_progress,
        config=cfg,
    )
    head = summary.headline
    print(
        f"polyhedra: wrote {len(summary.files)} files to {summary.out_dir} "
        f"in {summary.wall_time_s:.1f} s (detector: {head['detector']})"
    )
    for pol, g in head["gain_over_random_correct_correspondences"].items():
        p = g["pooled"]
        print(
            f"  4a {pol}: best gain over random in correct correspondences "
            f"{100 * p['best_relative_gain']:+.1f}% at {p['at_n_views']} views"
        )
    for exp, per_obj in head["accuracy"].items():
        for obj, per_pol in per_obj.items():
            cells = ", ".join(
                f"{pol} {a.get('3_views', float('nan')):.2f}/{a.get('6_views', float('nan')):.2f}"
                for pol, a in per_pol.items()
            )
            print(f"  {exp} {obj} accuracy at 3/6 views: {cells}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Standalone entry point; returns the exit code (2 on a user error)."""
    from activeclass.cli import standalone_main

    return standalone_main(
        "activeclass reproduce polyhedra", HELP, add_arguments, run_from_args, argv
    )


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
