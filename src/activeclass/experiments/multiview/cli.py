"""Command-line entry points of the multi-view benchmark.

Wired into the top-level CLI as::

    activeclass benchmark multiview --manifest FILE --out DIR [--setting known|unknown|both]
        [--split sparse|interleaved|cross|manifest] [--train-spacing DEG] [--episodes E] ...
    activeclass benchmark turntable --data DIR [--out DIR] [same options]
    activeclass dataset manifest DIR --format turntable|coil [--out FILE]

:func:`add_benchmark_parsers` and :func:`add_dataset_parsers` add the sub-commands to an
existing ``benchmark`` / ``dataset`` sub-parser group; :func:`main` runs them stand-alone
(``python -m activeclass.experiments.multiview.cli benchmark multiview ...``).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from activeclass.errors import Error, InvalidProblem

__all__ = ["add_benchmark_parsers", "add_dataset_parsers", "build_parser", "main"]


def _common(p: argparse.ArgumentParser) -> None:
    from activeclass.experiments.multiview.policies import DEFAULT_POLICIES

    p.add_argument(
        "--setting",
        choices=["known", "unknown", "both"],
        default="known",
        help="known pose (absolute yaw views) or unknown pose (class x start yaw); "
        "'both' writes OUT/known and OUT/unknown",
    )
    p.add_argument(
        "--split", choices=["sparse", "interleaved", "cross", "manifest"], default="sparse"
    )
    p.add_argument(
        "--train-spacing",
        type=float,
        default=30.0,
        metavar="DEG",
        help="degrees between training viewpoints (default 30)",
    )
    p.add_argument("--episodes", type=int, default=600, help="episodes per policy (default 600)")
    p.add_argument("--descriptor", default="auto", help="pixels, hog or auto (default)")
    p.add_argument(
        "--model", default="auto", help="confusion, kernel, kernel-iso or auto (default)"
    )
    p.add_argument(
        "--policies", default=",".join(DEFAULT_POLICIES), help="comma-separated output names"
    )
    p.add_argument("--max-views", type=int, default=None)
    p.add_argument(
        "--lookahead-episodes",
        type=int,
        default=None,
        help="episode cap for lookahead-* (default 300 known, 24 unknown pose, where its "
        "tree holds (M*O)^2*N floats per belief)",
    )
    p.add_argument(
        "--ec2-episodes",
        type=int,
        default=None,
        help="episode cap for ec2 (default: none with known pose, 200 with unknown pose)",
    )
    p.add_argument(
        "--cross-train",
        default="object",
        help="training-sequence prefix of the cross split (default 'object')",
    )
    p.add_argument("--sweep-step", type=int, default=1, help="sweep rotation in view bins")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-figures", action="store_true")


def add_benchmark_parsers(sub: Any) -> None:
    """Add ``multiview`` and ``turntable`` to a ``benchmark`` sub-parser group."""
    mv = sub.add_parser("multiview", help="active classification on a multi-view image manifest")
    mv.add_argument("--manifest", required=True, help="manifest CSV (path,label,view_deg,...)")
    mv.add_argument("--out", required=True, help="output directory")
    _common(mv)
    mv.set_defaults(func=_run_multiview)
    tt = sub.add_parser("turntable", help="the marine-debris sonar turntable benchmark")
    tt.add_argument(
        "--data",
        required=True,
        help="the shared data folder, marine-debris-fls/ or turntable-cropped/",
    )
    tt.add_argument("--out", default="results/turntable", help="output directory")
    _common(tt)
    tt.set_defaults(func=_run_turntable)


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


def _configs(args: argparse.Namespace, manifest: str) -> list[Any]:
    from activeclass.experiments.multiview.benchmark import BenchmarkConfig

    settings = ["known", "unknown"] if args.setting == "both" else [args.setting]
    policies = tuple(p.strip() for p in args.policies.split(",") if p.strip())
    out = []
    for s in settings:
        out.append(
            BenchmarkConfig(
                manifest=manifest,
                out=str(Path(args.out) / s) if len(settings) > 1 else args.out,
                setting=s,
                split=args.split,
                train_spacing=args.train_spacing,
                episodes=args.episodes,
                descriptor=args.descriptor,
                model=args.model,
                policies=policies,
                max_views=args.max_views,
                lookahead_episodes=args.lookahead_episodes,
                ec2_episodes=args.ec2_episodes,
                seed=args.seed,
                cross_train=args.cross_train,
                sweep_step=args.sweep_step,
                figures=not args.no_figures,
            )
        )
    return out


def _print_summary(summary: dict[str, Any], out: str) -> None:
    hl = summary["headline"]
    print(
        f"{summary['config']['setting']} pose, {summary['config']['split']} split: "
        f"single-view accuracy {hl['single_view_accuracy']:.3f}; descriptor "
        f"{summary['descriptor']['chosen']}, model {summary['observation_model']['chosen']}"
    )
    for p, a in hl["accuracy_at"].items():
        v = hl["views_to_accuracy"][p]
        print(
            f"  {p:15s} acc@1 {a['1']:.3f}  acc@3 {a['3']:.3f}  acc@5 "
            f"{a['5'] if a['5'] is None else round(a['5'], 3)}  views to 90%/95%: "
            f"{v['0.9']}/{v['0.95']}"
        )
    print(f"  wrote {out}/summary.json, report.md ({summary['timings_s']['total']:.0f} s)")


def _run_configs(configs: list[Any]) -> int:
    from activeclass.experiments.multiview.benchmark import run_benchmark

    for cfg in configs:
        summary = run_benchmark(cfg)
        _print_summary(summary, cfg.out)
    return 0


def _run_multiview(args: argparse.Namespace) -> int:
    return _run_configs(_configs(args, args.manifest))


def _turntable_dir(data: str) -> Path:
    d = Path(data)
    for cand in (d / "marine-debris-fls" / "turntable-cropped", d / "turntable-cropped", d):
        if cand.is_dir() and any(p.is_dir() for p in cand.iterdir()):
            if cand == d and not any(d.glob("*/*-frame-*.png")):
                continue
            return cand
    raise InvalidProblem(f"--data: no turntable images ('<class>/<seq>-frame-NNN.png') in {data!r}")


def _run_turntable(args: argparse.Namespace) -> int:
    from activeclass.experiments.multiview.datasets import scan_turntable, write_manifest

    root = _turntable_dir(args.data)
    out = Path(args.out)
    manifest = write_manifest(scan_turntable(root), out / "manifest.csv")
    return _run_configs(_configs(args, str(manifest)))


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
