"""``activeclass reproduce``: run registered experiments, one stage each, and write the page.

The runner knows no experiment's insides. It lists them with
:func:`activeclass.experiments.protocol.registry` (the built-in ones, then those installed
through the ``activeclass.experiments`` entry-point group), and for each one

* generates a parser ``activeclass reproduce NAME`` (the common options below plus the
  experiment's :meth:`~activeclass.experiments.protocol.Experiment.add_arguments`), and
* runs it as a *stage* of ``activeclass reproduce all``: ``DIR/<name>/`` gets its
  ``summary.json`` and figures, and ``DIR/index.html`` / ``DIR/index.json``
  (:mod:`activeclass.experiments.page`) are rewritten after every stage, so an interrupted run
  still leaves a readable page.

A stage that raises is recorded as ``failed`` with its traceback and the others still run;
:class:`~activeclass.experiments.protocol.ExperimentSkipped` records ``skipped`` (data absent);
an experiment whose module does not import is ``unavailable``. Each stage's record keeps the split
of its wall time that the experiment recorded through ``ctx.timed``
(:class:`~activeclass.experiments.protocol.StageTimer`), printed after the stage and, at the end,
as one table over the stages (:func:`activeclass.experiments.page.timing_table`). ``--stages NAME,...`` runs some
stages and carries the others' records over from ``DIR/index.json``. Every stage gets the same
``--seed``, so ``reproduce all --stages NAME`` with the same options reruns one stage exactly.

The real data sets are found once, by :func:`shared_data_root` (``--data`` overrides it); each
experiment looks for its own data set below that folder.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import os
import platform
import shlex
import sys
import time
import traceback
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import IO, Any

from activeclass.errors import Error, InvalidArgument
from activeclass.experiments import page
from activeclass.experiments.protocol import (
    Experiment,
    ExperimentSkipped,
    RunContext,
    StageTimer,
    output_dir,
    registry,
)

__all__ = [
    "Reproduction",
    "StageRecord",
    "main",
    "register",
    "resolve_data_dir",
    "run_all",
    "run_one",
    "shared_data_root",
]

#: Status of a stage.
STATUSES = ("ok", "failed", "skipped", "unavailable", "interrupted", "pending", "not run")


@dataclass(frozen=True)
class StageRecord:
    """What happened to one stage (one entry of ``index.json``'s ``stages``).

    ``timings`` is :meth:`~activeclass.experiments.protocol.StageTimer.summary` over the
    stage's wall time, or ``None`` when the stage timed nothing.
    """

    name: str
    title: str
    status: str
    reason: str = ""
    note: str = ""
    traceback: str = ""
    started_utc: str | None = None
    finished_utc: str | None = None
    wall_s: float | None = None
    started_epoch: float | None = None
    quick: bool | None = None
    seed: int | None = None
    command: str = ""
    carried_over: bool = False
    timings: dict[str, Any] | None = None


@dataclass(frozen=True)
class Reproduction:
    """The result of :func:`run_all`."""

    out_dir: Path
    index_html: Path
    index_json: Path
    records: tuple[StageRecord, ...] = field(default=())

    @property
    def ok(self) -> bool:
        """No stage failed or was interrupted (skipped / unavailable stages are fine)."""
        return not any(r.status in ("failed", "interrupted") for r in self.records)


def _now_utc() -> str:
    return _dt.datetime.now(_dt.UTC).replace(microsecond=0).isoformat()


def shared_data_root() -> Path | None:
    """The folder of the real data sets, or ``None`` when it does not exist.

    ``$ACTIVECLASS_SHARED_DATA`` when set, else ``<repo>/../shared/data``.
    """
    env = os.environ.get("ACTIVECLASS_SHARED_DATA")
    root = Path(env) if env else Path(__file__).resolve().parents[3] / ".." / "shared" / "data"
    return root.resolve() if root.is_dir() else None


def resolve_data_dir(data_dir: str | Path | None, what: str = "--data") -> Path | None:
    """``data_dir`` resolved (:func:`shared_data_root` when ``None``); ``InvalidArgument``
    naming ``what`` when it is not a directory."""
    if data_dir is None:
        return shared_data_root()
    path = Path(data_dir)
    if not path.is_dir():
        raise InvalidArgument(f"{what} = {str(data_dir)!r}: not a directory")
    return path.resolve()


def _title(name: str, exp: Experiment | Exception) -> str:
    return exp.title if isinstance(exp, Experiment) else name


# -- running ---------------------------------------------------------------------------------


def _run_stage(
    name: str, exp: Experiment | Exception, ctx: RunContext, config: Any, command: str
) -> StageRecord:
    started, t0 = _now_utc(), time.time()
    status, reason, tb = "ok", "", ""
    try:
        if isinstance(exp, Exception):
            status, reason = "unavailable", f"{type(exp).__name__}: {exp}"
        else:
            ctx.out.mkdir(parents=True, exist_ok=True)
            exp.run(ctx, config if config is not None else exp.default_config(quick=ctx.quick))
    except ExperimentSkipped as exc:
        status, reason = "skipped", str(exc)
    except KeyboardInterrupt:
        status, reason = "interrupted", "interrupted by the user"
    except Exception as exc:  # a failed stage must not stop the others
        status = "failed"
        reason = f"{type(exc).__name__}: {exc}".strip()
        tb = traceback.format_exc()
    wall = time.time() - t0
    return StageRecord(
        name=name,
        title=_title(name, exp),
        status=status,
        reason=reason,
        traceback=tb,
        started_utc=started,
        finished_utc=_now_utc(),
        wall_s=round(wall, 2),
        started_epoch=t0,
        quick=ctx.quick,
        seed=ctx.seed,
        command=command,
        timings=ctx.timer.summary(wall) if ctx.timer.recorded else None,
    )


def _pending(name: str, title: str, status: str = "pending", reason: str = "") -> StageRecord:
    return StageRecord(name=name, title=title, status=status, reason=reason)


def _earlier_records(path: Path) -> dict[str, StageRecord]:
    """Stage records of an earlier run's ``index.json`` (empty when unreadable)."""
    import json

    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        fields = set(StageRecord.__dataclass_fields__)
        return {
            r["record"]["name"]: StageRecord(
                **{k: v for k, v in r["record"].items() if k in fields}
            )
            for r in doc.get("stages", [])
            if r.get("record", {}).get("status") not in (None, "pending", "not run")
        }
    except (OSError, ValueError, TypeError, KeyError, AttributeError):
        return {}


def run_all(
    out_dir: str | Path,
    *,
    quick: bool = False,
    seed: int = 0,
    data_dir: str | Path | None = None,
    experiments: Mapping[str, Experiment | Exception] | None = None,
    only: Sequence[str] | None = None,
    progress: bool = True,
    cache: bool = True,
    command: Sequence[str] | str | None = None,
    log: IO[str] | None = None,
) -> Reproduction:
    """Run every experiment as a stage and write ``out_dir/index.html`` and ``index.json``.

    Parameters
    ----------
    out_dir : str or Path
        ``DIR``; experiment ``NAME`` writes ``DIR/NAME/``.
    quick : bool, default False
        Each experiment's quick config (minutes instead of hours).
    seed : int, default 0
        The root seed of every stage.
    data_dir : str or Path, optional
        The real data sets' folder (default :func:`shared_data_root`).
    experiments : mapping of str to Experiment, optional
        Default :func:`activeclass.experiments.protocol.registry` (an entry may be the
        exception that made it unavailable).
    only : sequence of str, optional
        Run only these stages; the others keep their records from an earlier ``index.json``
        in ``out_dir`` (if any).
    progress : bool, default True
        Let experiments draw progress bars (the one line per stage on ``log`` is always
        written).
    cache : bool, default True
        Let experiments cache intermediate results in ``DIR/.cache``.
    command : sequence of str or str, optional
        The command line shown on the page (default: this process's).
    log : text stream, optional
        Where the per-stage lines go (default standard error).

    Returns
    -------
    Reproduction

    Raises
    ------
    InvalidArgument
        ``data_dir`` is not a directory, ``seed`` is not a non-negative integer or ``only``
        names an unknown stage.
    """
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InvalidArgument(f"seed = {seed!r}: expected a non-negative integer")
    out = Path(out_dir)
    data = resolve_data_dir(data_dir, "data_dir")
    exps = dict(registry() if experiments is None else experiments)
    selected = _selected(exps, only)
    if command is None:
        command = ["activeclass", *sys.argv[1:]] if sys.argv and sys.argv[0] else []
    cmd = command if isinstance(command, str) else shlex.join(str(c) for c in command)
    out.mkdir(parents=True, exist_ok=True)
    earlier = _earlier_records(out / "index.json") if only is not None else {}
    run_info: dict[str, Any] = {
        "command": cmd,
        "quick": quick,
        "seed": seed,
        "data_dir": None if data is None else str(data),
        "out_dir": str(out.resolve()),
        "started_utc": _now_utc(),
        "finished_utc": None,
        "wall_s": None,
        "host": {"platform": platform.platform(), "cpus": os.cpu_count()},
    }
    records = _initial_records(exps, selected, earlier)
    t0 = time.time()
    stream = log if log is not None else sys.stderr

    def say(text: str) -> None:
        print(text, file=stream, flush=True)

    def write() -> tuple[Path, Path]:
        return page.write_index(out, exps, list(records.values()), run_info)

    interrupted = False
    for i, name in enumerate(selected, 1):
        exp = exps[name]
        if interrupted:
            records[name] = _pending(
                name, _title(name, exp), "interrupted", "not run: interrupted earlier"
            )
            continue
        say(f"[{i}/{len(selected)}] {name}: {_title(name, exp)} ...")
        ctx = RunContext(
            out=out / name,
            seed=seed,
            quick=quick,
            data_dir=data,
            progress=progress,
            cache_dir=out / ".cache" if cache else None,
        )
        rec = _run_stage(name, exp, ctx, None, cmd)
        records[name] = rec
        detail = f": {rec.reason}" if rec.reason else ""
        split = f" ({page.timing_split(rec.timings)})" if rec.timings else ""
        say(f"[{i}/{len(selected)}] {name}: {rec.status} in {rec.wall_s:.1f} s{split}{detail}")
        interrupted = rec.status == "interrupted"
        run_info["wall_s"] = round(time.time() - t0, 2)
        write()
    run_info["finished_utc"] = _now_utc()
    run_info["wall_s"] = round(time.time() - t0, 2)
    html_path, json_path = write()
    for line in page.timing_table(list(records.values()), run_info["wall_s"]):
        say(line)
    say(f"wrote {html_path} ({run_info['wall_s']:.0f} s)")
    result = Reproduction(out, html_path, json_path, tuple(records.values()))
    if interrupted:
        raise KeyboardInterrupt
    return result


def _selected(exps: Mapping[str, Any], only: Sequence[str] | None) -> list[str]:
    """The stages to run, in registry order (``only``'s names checked)."""
    if only is not None:
        for i, name in enumerate(only):
            if name not in exps:
                raise InvalidArgument(
                    f"stages[{i}] = {name!r}: unknown stage (stages: {', '.join(exps)})"
                )
    return [n for n in exps if only is None or n in set(only)]


def _initial_records(
    exps: Mapping[str, Any], selected: list[str], earlier: Mapping[str, StageRecord]
) -> dict[str, StageRecord]:
    """Every stage's record before the run: pending, carried over from ``earlier``, or not
    run (not selected)."""
    records: dict[str, StageRecord] = {}
    for name, exp in exps.items():
        if name in selected:
            records[name] = _pending(name, _title(name, exp))
        elif name in earlier:
            records[name] = replace(earlier[name], carried_over=True)
        else:
            records[name] = _pending(
                name, _title(name, exp), "not run", "not selected with --stages"
            )
    return records


def run_one(
    exp: Experiment, args: argparse.Namespace, *, timer: StageTimer | None = None
) -> Mapping[str, Any]:
    """Run one experiment from parsed ``reproduce NAME`` arguments (errors propagate).

    ``timer`` (default a fresh one) is the context's
    :class:`~activeclass.experiments.protocol.StageTimer`: read it afterwards for the split.
    """
    root = Path(args.out)
    data = resolve_data_dir(getattr(args, "data", None)) if exp.data_help else None
    cache_dir = None if args.no_cache else Path(args.cache) if args.cache else root / ".cache"
    ctx = RunContext(
        out=output_dir(root, exp),
        seed=args.seed,
        quick=args.quick,
        data_dir=data,
        progress=not args.no_progress,
        cache_dir=cache_dir,
        timer=StageTimer() if timer is None else timer,
    )
    return exp.run(ctx, exp.config_from_args(args))


# -- command line ----------------------------------------------------------------------------

HELP_ALL = "the whole paper: every experiment, then one page DIR/index.html"


def _add_common(p: argparse.ArgumentParser, *, out_required: bool) -> None:
    if out_required:
        p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    else:
        p.add_argument(
            "--out", default="results", metavar="DIR", help="output root (default results)"
        )
    p.add_argument("--quick", action="store_true", help="the quick settings (reduced repetitions)")
    p.add_argument("--seed", type=int, default=0, help="root seed (default 0)")
    p.add_argument("--no-progress", action="store_true", help="hide progress bars")


def add_experiment_parser(subparsers: Any, exp: Experiment) -> argparse.ArgumentParser:
    """The generated ``reproduce NAME`` parser of ``exp``."""
    p = subparsers.add_parser(exp.name, help=exp.title, description=exp.title)
    _add_common(p, out_required=False)
    p.add_argument(
        "--cache", default=None, metavar="DIR", help="cache directory (default OUT/.cache)"
    )
    p.add_argument("--no-cache", action="store_true", help="recompute every cached stage")
    if exp.data_help:
        p.add_argument("--data", default=None, metavar="DIR", help=exp.data_help)
    exp.add_arguments(p)
    p.set_defaults(func=_one_from_args(exp))
    return p


def _one_from_args(exp: Experiment) -> Any:
    def run(args: argparse.Namespace) -> int:
        timer = StageTimer()
        summary = run_one(exp, args, timer=timer)
        wall = timer.elapsed()
        for line in exp.describe(summary):
            print(f"  {line}")
        split = page.timing_split(timer.summary(wall)) if timer.recorded else "split not recorded"
        print(f"{exp.name}: {wall:.1f} s ({split})")
        print(f"{exp.name}: wrote {Path(args.out) / exp.name}")
        return 0

    return run


def _unavailable(name: str, exc: Exception) -> Any:
    def run(args: argparse.Namespace) -> int:
        raise Error(f"experiment {name!r} is unavailable: {type(exc).__name__}: {exc}")

    run.accepts_extra_args = True  # type: ignore[attr-defined]
    return run


def register(
    subparsers: Any, experiments: Mapping[str, Experiment | Exception] | None = None
) -> None:
    """Add ``all`` and one generated parser per registered experiment to ``reproduce``."""
    exps = dict(registry() if experiments is None else experiments)
    p = subparsers.add_parser("all", help=HELP_ALL, description=HELP_ALL)
    _add_common(p, out_required=True)
    p.add_argument(
        "--data",
        default=None,
        metavar="DIR",
        help="the real data sets' folder (default $ACTIVECLASS_SHARED_DATA, else "
        "<repo>/../shared/data); each experiment looks for its data set below it",
    )
    p.add_argument(
        "--stages",
        default=None,
        metavar="NAMES",
        help=f"comma-separated subset of {','.join(exps)} (the others keep their earlier "
        "records in DIR/index.json)",
    )
    p.add_argument("--no-cache", action="store_true", help="recompute every cached stage")
    p.set_defaults(func=lambda args: _all_from_args(args, exps))
    for name, exp in exps.items():
        if isinstance(exp, Experiment):
            add_experiment_parser(subparsers, exp)
        else:
            q = subparsers.add_parser(name, help=f"(unavailable: {exp})", add_help=False)
            q.set_defaults(func=_unavailable(name, exp))


def _all_from_args(
    args: argparse.Namespace, experiments: Mapping[str, Experiment | Exception]
) -> int:
    only = None
    if args.stages is not None:
        only = [s.strip() for s in args.stages.split(",") if s.strip()]
        if not only:
            raise InvalidArgument(f"--stages {args.stages!r}: give at least one stage name")
    if args.data is not None and not Path(args.data).is_dir():
        raise InvalidArgument(f"--data {args.data!r}: not a directory")
    result = run_all(
        args.out,
        quick=args.quick,
        seed=args.seed,
        data_dir=args.data,
        experiments=experiments,
        only=only,
        progress=not args.no_progress,
        cache=not args.no_cache,
        command=getattr(args, "command_line", None),
    )
    for rec in result.records:
        if rec.status not in ("ok", "not run") and not rec.carried_over:
            detail = f": {rec.reason}" if rec.reason else ""
            print(f"{rec.name}: {rec.status}{detail}", file=sys.stderr)
    print(result.index_html)
    return 0 if result.ok else 1


def main(argv: Sequence[str] | None = None, *, name: str | None = None) -> int:
    """Standalone entry point through the same generated parsers.

    ``python -m activeclass.experiments.runner all --quick --out DIR``, or, with ``name``,
    one experiment (``python -m activeclass.experiments.polyhedra --quick``).
    """
    parser = argparse.ArgumentParser(prog="activeclass reproduce")
    register(parser.add_subparsers(dest="subcommand", required=True))
    words = list(sys.argv[1:] if argv is None else argv)
    try:
        args = parser.parse_args([name, *words] if name else words)
    except SystemExit as exc:
        return int(exc.code or 0) if isinstance(exc.code, int) else 2
    try:
        return int(args.func(args))
    except Error as exc:
        print(f"activeclass: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("activeclass: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
