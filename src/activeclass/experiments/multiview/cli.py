"""Command-line entry points of the multi-view benchmark.

Wired into the top-level CLI as::

    activeclass benchmark multiview --manifest FILE --out DIR [--setting known|unknown|both]
        [--split sparse|interleaved|cross|manifest] [--train-spacing DEG] [--episodes E]
        [--replicates R] [--model auto|NAME] [--temper T] ...
    activeclass benchmark turntable [--data DIR] [--out DIR] [the same options]

Both are presets of the one real-data experiment ``multiview``
(:class:`~activeclass.experiments.multiview.experiment.MultiviewExperiment`, run by
``activeclass reproduce multiview``): the same options from the same
:func:`~activeclass.experiments.multiview.config.add_arguments`, the same config with other
defaults (:data:`~activeclass.experiments.multiview.config.PRESETS`: ``turntable`` runs the
turntable data set found under ``--data``, ``multiview`` the ``--manifest``; both known pose),
written to ``--out`` itself rather than ``OUT/multiview/<data set>/<setting>``. Manifests come
from::

    activeclass dataset manifest DIR --format turntable|coil [--out FILE]

:func:`add_benchmark_parsers` and :func:`add_dataset_parsers` add the sub-commands to an
existing ``benchmark`` / ``dataset`` sub-parser group; :func:`main` runs them stand-alone
(``python -m activeclass.experiments.multiview.cli benchmark multiview ...``).
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from activeclass.errors import Error

if TYPE_CHECKING:
    from activeclass.experiments.multiview.config import MultiviewConfig

__all__ = [
    "add_benchmark_parsers",
    "add_dataset_parsers",
    "build_parser",
    "main",
    "preset_config",
]


def add_benchmark_parsers(sub: Any) -> None:
    """Add the presets (``multiview``, ``turntable``) to a ``benchmark`` sub-parser group."""
    from activeclass.experiments.multiview.config import PRESETS, add_arguments, preset_defaults

    for name, preset in PRESETS.items():
        p = sub.add_parser(name, help=preset.help, description=preset.help)
        out = preset.out
        if out is None:
            p.add_argument("--out", required=True, metavar="DIR", help="output directory")
        else:
            p.add_argument("--out", default=out, metavar="DIR", help=f"output (default {out})")
        p.add_argument(
            "--data",
            default=None,
            metavar="DIR",
            help="the shared data folder holding the data sets (marine-debris-fls/ or "
            "turntable-cropped/ itself for the turntable; default $ACTIVECLASS_SHARED_DATA, "
            "else <repo>/../shared/data)",
        )
        p.add_argument("--quick", action="store_true", help="the quick settings")
        p.add_argument("--seed", type=int, default=0, help="root seed (default 0)")
        p.add_argument("--no-progress", action="store_true", help="no progress bars on stderr")
        add_arguments(p, preset_defaults(name))
        p.set_defaults(func=functools.partial(_run_preset, name))


def add_dataset_parsers(sub: Any) -> None:
    """Add ``manifest`` to a ``dataset`` sub-parser group."""
    mf = sub.add_parser("manifest", help="write the manifest CSV of an image folder")
    mf.add_argument("dir", help="image folder (or a COIL-20 .mat file with --format coil)")
    mf.add_argument("--format", choices=["turntable", "coil"], required=True)
    mf.add_argument("--out", default=None, help="output CSV (default: standard output)")
    mf.set_defaults(func=_run_manifest)


def build_parser() -> argparse.ArgumentParser:
    """A stand-alone parser with the ``benchmark`` and ``dataset`` groups."""
    parser = argparse.ArgumentParser(prog="activeclass")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    bench = sub.add_parser("benchmark", help="benchmarks").add_subparsers(dest="benchmark")
    add_benchmark_parsers(bench)
    data = sub.add_parser("dataset", help="datasets").add_subparsers(dest="dataset")
    add_dataset_parsers(data)
    return parser


def preset_config(name: str, args: argparse.Namespace) -> MultiviewConfig:
    """The config of ``benchmark NAME`` for parsed arguments (what ``_run_preset`` runs)."""
    from activeclass.experiments.multiview.config import config_from_args

    return config_from_args(args, name)


def _run_preset(name: str, args: argparse.Namespace) -> int:
    from activeclass.experiments.multiview.benchmark import run_benchmark
    from activeclass.experiments.multiview.report import summary_lines
    from activeclass.experiments.multiview.runs import plan_runs
    from activeclass.experiments.runner import resolve_data_dir

    cfg = preset_config(name, args)
    runs, _ = plan_runs(
        cfg,
        data_dir=resolve_data_dir(args.data),
        out=Path(args.out),
        seed=args.seed,
        progress=not args.no_progress,
        nested=False,
    )
    for run in runs:
        for line in summary_lines(run_benchmark(run), str(run.out)):
            print(line)
    return 0


def _run_manifest(args: argparse.Namespace) -> int:
    from activeclass.experiments.multiview.datasets import scan_coil, scan_turntable, write_manifest

    man = scan_turntable(args.dir) if args.format == "turntable" else scan_coil(args.dir)
    if args.out is None:
        man.table.to_csv(sys.stdout, index=False)
    else:
        write_manifest(man, args.out)
        counts = man.table.groupby("label").size()
        print(
            json.dumps(
                {
                    "manifest": args.out,
                    "images": len(man),
                    "classes": len(counts),
                    "sequences": len(man.sequences),
                }
            )
        )
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Stand-alone entry point; exit code 2 with a one-line message on bad input."""
    parser = build_parser()
    args = parser.parse_args(argv)
    func = getattr(args, "func", None)
    if func is None:
        parser.print_help()
        return 2
    try:
        return int(func(args))
    except Error as exc:
        print(f"activeclass: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
