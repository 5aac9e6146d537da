"""Command-line entry points of the multi-view benchmark.

Wired into the top-level CLI as::

    activeclass benchmark multiview --manifest FILE --out DIR [--setting known|unknown|both]
        [--split sparse|interleaved|cross|manifest] [--train-spacing DEG] [--episodes E]
        [--replicates R] [--model auto|NAME] [--tau T] ...
    activeclass benchmark turntable --data DIR [--out DIR] [same options]

Both are presets of the one real-data experiment ``multiview``
(:class:`~activeclass.experiments.multiview.experiment.MultiviewExperiment`, run by
``activeclass reproduce multiview``): ``turntable`` reads the sonar turntable tree, ``multiview``
any manifest (COIL-20: ``dataset manifest COIL20.mat --format coil``). Manifests come from::

    activeclass dataset manifest DIR --format turntable|coil [--out FILE]

:func:`add_benchmark_parsers` and :func:`add_dataset_parsers` add the sub-commands to an
existing ``benchmark`` / ``dataset`` sub-parser group; :func:`main` runs them stand-alone
(``python -m activeclass.experiments.multiview.cli benchmark multiview ...``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from activeclass.errors import Error, InvalidProblem

__all__ = ["add_benchmark_parsers", "add_dataset_parsers", "build_parser", "main"]


def _common(p: argparse.ArgumentParser) -> None:
    from activeclass.experiments.multiview.candidates import CANDIDATES, DEFAULT_CANDIDATES
    from activeclass.experiments.multiview.policies import DEFAULT_POLICIES

    p.add_argument(
        "--setting",
        choices=["known", "unknown", "both"],
        default="known",
        help="known pose (absolute yaw views) or unknown pose (class x start yaw, views relative "
        "to the first look); 'both' writes OUT/known and OUT/unknown",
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
    p.add_argument(
        "--episodes", type=int, default=300, help="episodes per policy and replicate (300)"
    )
    p.add_argument(
        "--replicates",
        type=int,
        default=3,
        help="replicate splits with the training-yaw grid shifted by spacing/R (default 3)",
    )
    p.add_argument(
        "--model",
        default="auto",
        help="auto (best training-CV log-loss, default) or one of " + ", ".join(CANDIDATES),
    )
    p.add_argument(
        "--candidates",
        default=",".join(DEFAULT_CANDIDATES),
        help="comma-separated candidate models fitted and reported",
    )
    p.add_argument(
        "--tau",
        type=float,
        default=None,
        help="tempering exponent of soft models (default: fitted on training folds)",
    )
    p.add_argument(
        "--n-samples",
        type=int,
        default=None,
        help="Monte Carlo samples per (view, class) (default 16 known, 8 unknown pose)",
    )
    p.add_argument(
        "--policies", default=",".join(DEFAULT_POLICIES), help="comma-separated output names"
    )
    p.add_argument("--max-views", type=int, default=None)
    p.add_argument(
        "--lookahead-episodes",
        type=int,
        default=None,
        help="episode cap for lookahead-* per replicate (default 100)",
    )
    p.add_argument("--ec2-episodes", type=int, default=None, help="episode cap for ec2")
    p.add_argument(
        "--cross-train",
        default="object",
        help="training-sequence prefix of the cross split (default 'object')",
    )
    p.add_argument("--sweep-step", type=int, default=1, help="sweep rotation in view bins")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-figures", action="store_true")
    p.add_argument("--no-progress", action="store_true", help="no progress bars on stderr")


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

    def names(text: str) -> tuple[str, ...]:
        return tuple(p.strip() for p in text.split(",") if p.strip())

    return [
        BenchmarkConfig(
            manifest=manifest,
            out=str(Path(args.out) / s) if len(settings) > 1 else args.out,
            setting=s,
            split=args.split,
            train_spacing=args.train_spacing,
            episodes=args.episodes,
            replicates=args.replicates,
            model=args.model,
            candidates=names(args.candidates),
            tau=args.tau,
            n_samples=args.n_samples,
            policies=names(args.policies),
            max_views=args.max_views,
            lookahead_episodes=args.lookahead_episodes,
            ec2_episodes=args.ec2_episodes,
            seed=args.seed,
            cross_train=args.cross_train,
            sweep_step=args.sweep_step,
            figures=not args.no_figures,
            progress=not args.no_progress,
        )
        for s in settings
    ]


def _print_summary(summary: dict[str, Any], out: str) -> None:
    hl = summary["headline"]
    iv = summary["views_to_accuracy_intervals"]
    print(
        f"{summary['config']['setting']} pose, {summary['config']['split']} split, "
        f"{len(summary['replicates'])} replicate(s): models {', '.join(hl['chosen_models'])}; "
        f"single-view accuracy {hl['single_view_accuracy']:.3f}"
    )
    for p, a in hl["accuracy_at"].items():
        v = iv[p]
        print(
            f"  {p:22s} acc@1..4 "
            + " ".join("n/a" if a[k] is None else f"{a[k]:.3f}" for k in ("1", "2", "3", "4"))
            + f"  views to 90%/95%: {v['0.9']['views']}/{v['0.95']['views']}"
        )
    orc = hl["oracle_accuracy_at"]
    print("  hindsight oracle       acc@1..4 " + " ".join(f"{orc[k]:.3f}" for k in sorted(orc)))
    for p in summary["paired_differences"]:
        if p["policy"] in ("ig-adaptive", "ig-first-then-random") and 2 <= p["n_views"] <= 4:
            print(
                f"  {p['policy']} - random at {p['n_views']} views: {p['difference']:+.3f} "
                f"(s.e. {p['se']:.3f}, {p['n_clusters']} sequences)"
            )
    for p, why in summary["skipped_policies"].items():
        print(f"  skipped {p}: {why}")
    print(f"  wrote {out}/summary.json, report.md ({summary['timings']['total_s']:.0f} s)")


def _run_configs(configs: list[Any], manifest: Any = None) -> int:
    from activeclass.experiments.multiview.benchmark import run_benchmark

    for cfg in configs:
        summary = run_benchmark(cfg, manifest=manifest)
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
    from activeclass.experiments.multiview.datasets import scan_turntable

    root = _turntable_dir(args.data)
    manifest = scan_turntable(root)  # written to each output folder with the results
    configs = [
        dataclasses.replace(c, manifest=str(Path(c.out) / "manifest.csv"))
        for c in _configs(args, "")
    ]
    return _run_configs(configs, manifest)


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
