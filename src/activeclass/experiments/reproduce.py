"""The whole paper in one command: ``activeclass reproduce all [--quick] --out DIR``.

Runs every experiment of Hollinger, Mitra and Sukhatme (ISER 2010) that the package
implements, each as a *stage*, and writes ``DIR/index.html``: one self-contained page (inline
CSS, no scripts, no external resources) with every figure, each experiment's headline numbers
next to the paper's claims, the software versions, seeds, the command line, timestamps, and a
status line per stage. ``DIR/index.json`` holds the same content.

Stages (see :data:`STAGES`)
---------------------------
``theory``
    The adaptivity-gap theorem (Section 4, Theorem 1): exact optimal adaptive and non-adaptive
    costs on :func:`activeclass.theory.binary_search_instance` for growing ``N``, against the
    theorem's ``log2 N`` and ``N - 1``. Writes ``DIR/theory/``.
``polyhedra``
    Section 5.1 (:func:`activeclass.experiments.polyhedra.experiment.run`), ``DIR/polyhedra/``.
``sonar``
    Section 5.2 (:func:`activeclass.experiments.sonar.experiment.run`), ``DIR/sonar/``.
``turntable``
    Beyond the paper: the real marine-debris sonar turntable benchmark
    (:func:`activeclass.experiments.multiview.benchmark.run_benchmark`), when the data is present
    (``--data``, else ``$ACTIVECLASS_SHARED_DATA/marine-debris-fls/turntable-cropped``, else
    ``<repo>/../shared/data/...``). Writes ``DIR/turntable/``.

Each stage imports its experiment lazily, so a missing or broken experiment is reported on the
page (status ``unavailable`` or ``failed``, with the reason) and the other stages still run. The
page is rewritten after every stage, so an interrupted run still leaves a readable page.
Running only some stages (``--stages sonar``) keeps the other stages' earlier records from
``DIR/index.json``, marked as from an earlier run.

Every stage gets the same ``--seed``; ``activeclass reproduce all --stages NAME`` with the same
options reruns one stage exactly.
"""

from __future__ import annotations

import argparse
import contextlib
import datetime as _dt
import html
import json
import math
import os
import platform
import shlex
import sys
import time
import traceback
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import IO, Any
from urllib.parse import quote

from activeclass.errors import Error, InvalidProblem

__all__ = [
    "PAPER_CLAIMS",
    "STAGES",
    "Reproduction",
    "Stage",
    "StageContext",
    "StageRecord",
    "StageSkipped",
    "StageUnavailable",
    "default_turntable_dir",
    "register",
    "render_html",
    "run_all",
]

#: The paper's claims, set beside this run's numbers on the page.
PAPER_CLAIMS: dict[str, str] = {
    "theory": "Theorem 1: on the binary-search instance the optimal adaptive policy costs "
    "log2 N views while the optimal non-adaptive policy needs N - 1.",
    "polyhedra_gain": "Information gain view selection gives as much as a 35% increase in "
    "correct feature correspondences over random views, with limited views (cube vs "
    "tetrahedron, 24 views).",
    "polyhedra_two": "With two classes, adaptive view selection does not provide much benefit "
    "over the non-adaptive technique (small adaptivity gap).",
    "polyhedra_five": "With five classes, the adaptive policy outperforms random and "
    "non-adaptive selection the majority of the time, particularly for the tetrahedron (not "
    "at all data points).",
    "sonar": "Choosing informative views reduces the number of views for 15 correct pixel "
    "identifications by nearly 80% versus random selection (38 views to 8).",
    "turntable": "Not in the paper: real forward-looking sonar frames of 17 debris objects on a "
    "turntable (Valdenegro-Toro et al., arXiv:2503.22880); the paper's general claim is that "
    "informative views beat random ones.",
}

#: Status of a stage: ran to completion, raised, data absent, experiment not installed, ...
STATUSES = ("ok", "failed", "skipped", "unavailable", "interrupted", "pending", "not run")

_INDEX_VERSION = 1
_THEORY_TABLE_N_QUICK = (2, 4, 8, 16)
_THEORY_TABLE_N_FULL = (2, 4, 8, 16, 32)
_GAP_INSTANCES_QUICK = 10
_GAP_INSTANCES_FULL = 30
# the fallback (no activeclass.theory.figures): optimal_policy alone
_QUICK_THEORY_N = (2, 4, 8, 16, 32)
_FULL_THEORY_N = (2, 4, 8, 16, 32)
# The fixed-ordering DP visits 2^(N-1) subsets; N = 16 takes ~10-25 s, so quick runs stop at 8.
_QUICK_ORDERING_MAX_N = 8
_FULL_ORDERING_MAX_N = 16


class StageSkipped(Exception):
    """Raised by a stage that has nothing to do here (e.g. its data is absent)."""


class StageUnavailable(Exception):
    """Raised by a stage whose experiment is not installed (yet)."""


@dataclass(frozen=True)
class StageContext:
    """What every stage receives.

    Attributes
    ----------
    out : Path
        The output root ``DIR``; a stage writes ``DIR/<stage name>/``.
    quick : bool
        Reduced repetitions.
    seed : int
        Root seed (the same for every stage).
    data_dir : Path or None
        The turntable images (``turntable-cropped/``), or ``None`` when absent.
    progress : bool
        Let experiments show their own progress bars.
    """

    out: Path
    quick: bool = False
    seed: int = 0
    data_dir: Path | None = None
    progress: bool = True


@dataclass(frozen=True)
class Stage:
    """One experiment of the reproduction.

    Attributes
    ----------
    name : str
        Also the output sub-directory and the ``--stages`` name.
    title : str
        One line, shown on the page.
    run : callable
        ``run(ctx: StageContext) -> str | None`` (an optional note for the page). Raises
        :class:`StageSkipped` or :class:`StageUnavailable` to report those statuses; any other
        exception marks the stage ``failed``.
    claims : callable, optional
        ``claims(summary: dict) -> list[dict]``: rows ``{claim, paper, ours}`` comparing a
        ``summary.json`` of this stage with the paper.
    """

    name: str
    title: str
    run: Callable[[StageContext], str | None]
    claims: Callable[[Mapping[str, Any]], list[dict[str, str]]] | None = None


@dataclass(frozen=True)
class StageRecord:
    """What happened to one stage (one entry of ``index.json``'s ``stages``)."""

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


# -- time and paths --------------------------------------------------------------------------


def _now_utc() -> str:
    return _dt.datetime.now(_dt.UTC).replace(microsecond=0).isoformat()


def _shared_data_root() -> Path:
    env = os.environ.get("ACTIVECLASS_SHARED_DATA")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[3] / ".." / "shared" / "data"


def _turntable_in(path: Path) -> Path | None:
    for cand in (
        path / "marine-debris-fls" / "turntable-cropped",
        path / "turntable-cropped",
        path,
    ):
        if cand.is_dir() and next(cand.glob("*/*-frame-*.png"), None) is not None:
            return cand
    return None


def default_turntable_dir() -> Path | None:
    """The turntable images in the shared data folder, or ``None`` when absent.

    ``$ACTIVECLASS_SHARED_DATA/marine-debris-fls/turntable-cropped`` when the variable is set,
    else ``<repo>/../shared/data/marine-debris-fls/turntable-cropped``.
    """
    return _turntable_in(_shared_data_root())


# -- the stages ------------------------------------------------------------------------------


def _import(module: str) -> Any:
    """Import an experiment module; :class:`StageUnavailable` when it does not exist."""
    import importlib

    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        parts = module.split(".")
        if exc.name in {".".join(parts[: i + 1]) for i in range(len(parts))}:
            raise StageUnavailable(f"{module} is not installed yet") from exc
        raise


def _run_theory(ctx: StageContext) -> str | None:
    """Exact optimal adaptive vs non-adaptive costs on the Theorem 1 instance, with figures.

    Uses :mod:`activeclass.theory.figures` (the theorem table and figure, the random-instance
    gap study, EC2 vs IG) when it is installed, else computes the theorem's table and figure
    here from :func:`activeclass.theory.optimal.optimal_policy`.
    """
    _import("activeclass.theory.instances")
    optimal = _import("activeclass.theory.optimal")
    if not hasattr(optimal, "optimal_policy"):
        raise StageUnavailable("activeclass.theory.optimal has no optimal_policy yet")
    out = ctx.out / "theory"
    out.mkdir(parents=True, exist_ok=True)
    try:
        figures = _import("activeclass.theory.figures")
        checks = _import("activeclass.theory.checks")
    except StageUnavailable:
        return _theory_fallback(ctx, optimal, out)
    import numpy as np

    from activeclass.theory.instances import class_pose_instance

    sizes = _THEORY_TABLE_N_QUICK if ctx.quick else _THEORY_TABLE_N_FULL
    table = figures.theorem_table(sizes)
    table.to_csv(out / "theorem_costs.csv", index=False)
    figs = [figures.theorem_figure(table, out / "theorem_gap.png")]
    rows = [
        _theory_row(
            n=int(r["N"]),
            adaptive=r["adaptive"],
            fixed_set=r["fixed_set"],
            fixed_order=r.get("fixed_order"),
            extra={"ig_adaptive_cost": r.get("ig_adaptive"), "gbs_cost": r.get("gbs")},
        )
        for r in table.to_dict(orient="records")
    ]
    n_instances = _GAP_INSTANCES_QUICK if ctx.quick else _GAP_INSTANCES_FULL
    study = checks.gap_study(n_instances, rng=np.random.default_rng(ctx.seed))
    study.to_csv(out / "gap_study.csv", index=False)
    gap = checks.gap_summary(study)
    gap.to_csv(out / "gap_summary.csv")
    figs.append(figures.gap_figure(study, out / "gap_study.png"))
    ec2_path, ec2_curves = figures.ec2_figure(class_pose_instance(), out / "ec2_vs_ig.png")
    figs.append(ec2_path)
    headline = {
        **_theory_headline(rows),
        "random_instances": {str(k): row for k, row in gap.to_dict(orient="index").items()},
        "class_pose_expected_risk_by_views": ec2_curves,
    }
    _write_theory_summary(
        out, ctx, headline, figs, seed=ctx.seed,
        notes=[
            "Exact optima (activeclass.theory.optimal, tau = 0) on binary_search_instance(N): "
            "the adaptive policy tree, the best fixed set of views taken in full, and the best "
            "fixed ordering stopped once the target is met (a second non-adaptive variant); "
            "greedy IG and GBS evaluated exactly over every outcome path.",
            f"Random instances: {n_instances} per setting (activeclass.theory.checks.gap_study,"
            f" seed {ctx.seed}).",
        ],
    )  # fmt: skip
    return f"theory figures from activeclass.theory.figures; N = {', '.join(map(str, sizes))}"


def _theory_row(
    *, n: int, adaptive: Any, fixed_set: Any, fixed_order: Any, extra: Mapping[str, Any]
) -> dict[str, Any]:
    fo = None if fixed_order is None or fixed_order != fixed_order else float(fixed_order)
    return {
        "n_hypotheses": n,
        "log2_n": math.log2(n),
        "n_minus_1": n - 1,
        "adaptive_cost": float(adaptive),
        "fixed_set_cost": float(fixed_set),
        "fixed_order_cost": fo,  # None: beyond the ordering solver's limits (NaN upstream)
        "gap_fixed_set": float(fixed_set) / float(adaptive),
        **{k: (None if v is None or v != v else float(v)) for k, v in extra.items()},
    }


def _theory_headline(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    return {
        "instances": list(rows),
        "matches_theorem": all(
            r["adaptive_cost"] == r["log2_n"] and r["fixed_set_cost"] == r["n_minus_1"]
            for r in rows
        ),
        "largest_gap": max(r["gap_fixed_set"] for r in rows),
    }


def _write_theory_summary(
    out: Path,
    ctx: StageContext,
    headline: Mapping[str, Any],
    figs: Sequence[Path],
    *,
    seed: int | None,
    notes: list[str],
) -> None:
    from activeclass.report import write_summary

    write_summary(
        out / "summary.json",
        [],
        headline,
        seed=seed,
        experiment="theory",
        quick=ctx.quick,
        figures=[Path(f).name for f in figs],
        paper={"adaptive_cost": "log2 N", "non_adaptive_cost": "N - 1"},
        notes=notes,
    )


def _theory_fallback(ctx: StageContext, optimal: Any, out: Path) -> str:
    """The theorem's table and figure from ``optimal_policy`` alone."""
    from activeclass.theory.instances import binary_search_instance

    sizes = _QUICK_THEORY_N if ctx.quick else _FULL_THEORY_N
    max_ordering = _QUICK_ORDERING_MAX_N if ctx.quick else _FULL_ORDERING_MAX_N
    rows = []
    for n in sizes:
        problem = binary_search_instance(n)
        ad = optimal.optimal_policy(problem, tau=0.0, adaptive=True)
        fx = optimal.optimal_policy(problem, tau=0.0, adaptive=False, ordering=n <= max_ordering)
        fo = None if fx.ordering is None else fx.ordering.expected_cost
        rows.append(
            _theory_row(
                n=n, adaptive=ad.expected_cost, fixed_set=fx.expected_cost, fixed_order=fo,
                extra={},
            )
        )  # fmt: skip
    figs = [_theory_figure(rows, out / "adaptivity_gap")]
    _write_theory_summary(
        out, ctx, _theory_headline(rows), figs, seed=None,
        notes=[
            "Exact optima (activeclass.theory.optimal.optimal_policy, tau = 0): the adaptive "
            "policy tree and the best fixed set of views taken in full; the fixed ordering "
            "(stopped once the target is met) is a second non-adaptive variant, computed up to "
            f"N = {max_ordering}. Deterministic: no seed."
        ],
    )  # fmt: skip
    return "activeclass.theory.figures is not installed: theorem table and figure only"


def _theory_figure(rows: Sequence[Mapping[str, Any]], path: Path) -> Path:
    """Expected cost vs ``N`` for the optimal policies and the theorem's curves."""
    from matplotlib.figure import Figure

    from activeclass.plot import policy_style, save

    n = [r["n_hypotheses"] for r in rows]
    fig = Figure(figsize=(6.4, 4.2), layout="constrained")
    ax = fig.add_subplot()
    ax.plot(n, [r["n_minus_1"] for r in rows], color="0.6", linestyle="--", label="N - 1")
    ax.plot(n, [r["log2_n"] for r in rows], color="0.6", linestyle=":", label="log2 N")
    ax.plot(
        n, [r["fixed_set_cost"] for r in rows], label="optimal non-adaptive (fixed set)",
        **{**policy_style("ig-nonadaptive"), "linestyle": "none"},
    )  # fmt: skip
    fo = [(r["n_hypotheses"], r["fixed_order_cost"]) for r in rows if r["fixed_order_cost"]]
    if fo:
        ax.plot(
            *zip(*fo, strict=True), label="optimal fixed ordering (stops early)",
            color="tab:green", marker="^", linestyle="none",
        )  # fmt: skip
    ax.plot(
        n, [r["adaptive_cost"] for r in rows], label="optimal adaptive",
        **{**policy_style("ig-adaptive"), "linestyle": "none"},
    )  # fmt: skip
    ax.set_xscale("log", base=2)
    ax.set_yscale("log", base=2)
    ax.set_xticks(n, [str(k) for k in n])
    ax.set_xlabel("number of hypotheses N")
    ax.set_ylabel("expected number of views to zero loss")
    ax.set_title("Adaptivity gap on the Theorem 1 instance")
    ax.grid(True, alpha=0.3)
    ax.legend(frameon=False)
    return save(fig, path)[0]


def _run_polyhedra(ctx: StageContext) -> str | None:
    experiment = _import("activeclass.experiments.polyhedra.experiment")
    summary = experiment.run(ctx.out, quick=ctx.quick, seed=ctx.seed, progress=ctx.progress)
    return f"{len(summary.files)} files in {summary.wall_time_s:.0f} s"


def _run_sonar(ctx: StageContext) -> str | None:
    experiment = _import("activeclass.experiments.sonar.experiment")
    experiment.run(ctx.out, quick=ctx.quick, seed=ctx.seed)
    return "simulated sonar (no real ship-hull logs are public)"


def _run_turntable(ctx: StageContext) -> str | None:
    if ctx.data_dir is None:
        raise StageSkipped(
            "turntable data not found (give --data, or set ACTIVECLASS_SHARED_DATA to the folder "
            "holding marine-debris-fls/turntable-cropped)"
        )
    benchmark = _import("activeclass.experiments.multiview.benchmark")
    datasets = _import("activeclass.experiments.multiview.datasets")
    out = ctx.out / "turntable"
    manifest = datasets.write_manifest(datasets.scan_turntable(ctx.data_dir), out / "manifest.csv")
    settings = ["known"] if ctx.quick else ["known", "unknown"]
    for setting in settings:
        cfg = benchmark.BenchmarkConfig(
            manifest=str(manifest),
            out=str(out / setting),
            setting=setting,
            episodes=150 if ctx.quick else 600,
            lookahead_episodes=(40 if ctx.quick else 300) if setting == "known" else 100,
            seed=ctx.seed,
        )
        benchmark.run_benchmark(cfg)
    return f"data: {ctx.data_dir}; pose settings: {', '.join(settings)}"


# -- the paper comparisons -------------------------------------------------------------------


def _get(d: Any, *keys: Any) -> Any:
    """``d[k0][k1]...`` or ``None`` when any key is missing."""
    for k in keys:
        if isinstance(d, Mapping) and k in d:
            d = d[k]
        elif isinstance(d, list) and isinstance(k, int) and -len(d) <= k < len(d):
            d = d[k]
        else:
            return None
    return d


def _fmt(x: Any, *, pct: bool = False, signed: bool = False) -> str:
    """A number for the page: 4 significant digits, ``n/a`` for missing."""
    if x is None:
        return "n/a"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, (int, float)):
        if isinstance(x, float) and not math.isfinite(x):
            return str(x)
        if pct:
            return f"{100 * x:+.0f}%" if signed else f"{100 * x:.0f}%"
        if isinstance(x, int) or float(x).is_integer():
            return f"{int(x):+d}" if signed else str(int(x))
        return f"{x:+.3g}" if signed else f"{x:.4g}"
    return str(x)


def _claims_theory(summary: Mapping[str, Any]) -> list[dict[str, str]]:
    rows = []
    for r in _get(summary, "headline", "instances") or []:
        n = _get(r, "n_hypotheses")
        ad, fs, fo = (_get(r, k) for k in ("adaptive_cost", "fixed_set_cost", "fixed_order_cost"))
        if not isinstance(n, int) or n < 1:
            continue
        log2n, n1 = math.log2(n), n - 1
        verdict = "matches" if ad == log2n and fs == n1 else "differs"
        ours = f"adaptive {_fmt(ad)}, non-adaptive (fixed set) {_fmt(fs)}"
        if fo is not None:
            ours += f"; fixed ordering {_fmt(fo)}"
        if _get(r, "ig_adaptive_cost") is not None:
            ours += f"; greedy IG {_fmt(_get(r, 'ig_adaptive_cost'))}"
        rows.append(
            {
                "claim": f"expected views to zero loss, N = {n}",
                "paper": f"adaptive log2 N = {_fmt(log2n)}, non-adaptive N - 1 = {n1}",
                "ours": f"{ours} ({verdict})",
            }
        )
    return rows


_POLYHEDRA_POLICY_NOTES = {
    "score-nonadaptive": " (the paper's objective: expected correct minus false correspondences)",
    "score-oracle": " (knows the true class: a bound, not a planner)",
}


def _claims_polyhedra(summary: Mapping[str, Any]) -> list[dict[str, str]]:
    head = summary.get("headline", {})
    rows = []
    gains = _get(head, "gain_over_random_correct_correspondences") or {}
    for pol, g in gains.items():
        p = _get(g, "pooled")
        if p is None:
            continue
        rows.append(
            {
                "claim": f"correct feature correspondences vs random, {pol}"
                f"{_POLYHEDRA_POLICY_NOTES.get(pol, '')} (cube vs tetrahedron, pooled)",
                "paper": "up to +35% with limited views (information gain)",
                "ours": f"best {_fmt(_get(p, 'best_relative_gain'), pct=True, signed=True)} at "
                f"{_fmt(_get(p, 'at_n_views'))} views; "
                f"{_fmt(_get(p, 'relative_gain_at_3'), pct=True, signed=True)} at 3 views, "
                f"{_fmt(_get(p, 'relative_gain_at_6'), pct=True, signed=True)} at 6",
            }
        )
    if not rows:
        rows.append(
            {
                "claim": "correct feature correspondences vs random",
                "paper": "up to +35% with limited views",
                "ours": "not in the summary",
            }
        )
    for exp, claim, paper in (
        ("4a", "ig-adaptive vs ig-nonadaptive, two classes (accuracy)", "little benefit"),
        (
            "4b",
            "ig-adaptive vs ig-nonadaptive, five classes (accuracy)",
            "adaptive ahead most of the time, especially for the tetrahedron",
        ),
    ):
        ahead = _get(head, f"adaptive_ahead_{exp}") or {}
        cells = [
            f"{obj}: adaptive ahead at {_fmt(_get(a, 'fraction_adaptive_gt_nonadaptive'), pct=True)}"
            f" and behind at {_fmt(_get(a, 'fraction_adaptive_lt_nonadaptive'), pct=True)} of the "
            f"view counts, mean accuracy gap {_gap(_get(a, 'mean_gap_adaptive_minus_nonadaptive'))}"
            for obj, a in ahead.items()
        ]
        rows.append(
            {"claim": claim, "paper": paper, "ours": "; ".join(cells) or "not in the summary"}
        )
    det = _get(head, "detector")
    if det is not None:
        rows.append({"claim": "feature detector", "paper": "SURF (OpenCV)", "ours": str(det)})
    return rows


def _gap(x: Any) -> str:
    return f"{x:+.3f}" if isinstance(x, (int, float)) and not isinstance(x, bool) else _fmt(x)


def _claims_sonar(summary: Mapping[str, Any]) -> list[dict[str, str]]:
    head = summary.get("headline", {})
    rows = []
    for key, label in (("15_pixels", "15 correct target pixels"),
                       ("25_percent", "25% of the correct target pixels"),
                       ("50_percent", "50% of the correct target pixels")):  # fmt: skip
        vt = _get(head, "views_to_target", key)
        if vt is None:
            continue
        paper = "random 38, informative 8 (-79%)" if key == "15_pixels" else "not reported"
        ours = (
            f"random {_fmt(_get(vt, 'random'))}, informative "
            f"{_fmt(_get(vt, 'predicted-informativeness'))} "
            f"({_fmt(_neg(_get(head, 'reduction_vs_random', key)), pct=True, signed=True)})"
        )
        rows.append({"claim": f"views to {label}", "paper": paper, "ours": ours})
    if not rows:
        rows.append({"claim": "views to 15 correct pixels", "paper": "38 -> 8",
                     "ours": "not in the summary"})  # fmt: skip
    return rows


def _reached(views: Any) -> str:
    return "90% not reached" if views is None else f"90% reached after {_fmt(views)} views"


def _neg(x: Any) -> Any:
    return -x if isinstance(x, (int, float)) and not isinstance(x, bool) else x


def _claims_turntable(summary: Mapping[str, Any]) -> list[dict[str, str]]:
    head = summary.get("headline", {})
    acc = _get(head, "accuracy_at") or {}
    vta = _get(head, "views_to_accuracy") or {}
    setting = _get(summary, "config", "setting") or "?"
    rows = [
        {
            "claim": f"accuracy, {pol} ({setting} pose)",
            "paper": "not in the paper",
            "ours": f"{_fmt(_get(a, '1'))} / {_fmt(_get(a, '3'))} / {_fmt(_get(a, '5'))} after "
            f"1 / 3 / 5 views; {_reached(_get(vta, pol, '0.9'))}",
        }
        for pol, a in acc.items()
    ]
    sv = _get(head, "single_view_accuracy")
    if sv is not None:
        rows.insert(
            0, {"claim": "single-view classifier accuracy", "paper": "not in the paper",
                "ours": _fmt(sv)},
        )  # fmt: skip
    return rows


#: The stages of ``reproduce all``, in order.
STAGES: tuple[Stage, ...] = (
    Stage("theory", "Adaptivity gap (Section 4, Theorem 1)", _run_theory, _claims_theory),
    Stage("polyhedra", "Platonic solids in depth maps (Section 5.1)", _run_polyhedra,
          _claims_polyhedra),
    Stage("sonar", "Ship-hull inspection with imaging sonar (Section 5.2)", _run_sonar,
          _claims_sonar),
    Stage("turntable", "Real sonar turntable benchmark (beyond the paper)", _run_turntable,
          _claims_turntable),
)  # fmt: skip


# -- running ---------------------------------------------------------------------------------


def _run_stage(stage: Stage, ctx: StageContext, command: str) -> StageRecord:
    started, t0 = _now_utc(), time.time()
    status, reason, note, tb = "ok", "", "", ""
    try:
        note = stage.run(ctx) or ""
    except StageSkipped as exc:
        status, reason = "skipped", str(exc)
    except StageUnavailable as exc:
        status, reason = "unavailable", str(exc)
    except KeyboardInterrupt:
        status, reason = "interrupted", "interrupted by the user"
    except Exception as exc:  # a failed stage must not stop the others
        status = "failed"
        reason = f"{type(exc).__name__}: {exc}".strip()
        tb = traceback.format_exc()
    return StageRecord(
        name=stage.name,
        title=stage.title,
        status=status,
        reason=reason,
        note=note,
        traceback=tb,
        started_utc=started,
        finished_utc=_now_utc(),
        wall_s=round(time.time() - t0, 2),
        started_epoch=t0,
        quick=ctx.quick,
        seed=ctx.seed,
        command=command,
    )


def _pending(stage: Stage, status: str = "pending", reason: str = "") -> StageRecord:
    return StageRecord(name=stage.name, title=stage.title, status=status, reason=reason)


def _select(stages: Sequence[Stage], only: Sequence[str] | None) -> list[Stage]:
    if only is None:
        return list(stages)
    names = [s.name for s in stages]
    for i, name in enumerate(only):
        if name not in names:
            raise InvalidProblem(
                f"stages[{i}] = {name!r}: unknown stage (stages: {', '.join(names)})"
            )
    return [s for s in stages if s.name in set(only)]


def _earlier_records(path: Path) -> dict[str, StageRecord]:
    """Stage records of an earlier run's ``index.json`` (empty when unreadable)."""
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
    stages: Sequence[Stage] | None = None,
    only: Sequence[str] | None = None,
    progress: bool = True,
    command: Sequence[str] | str | None = None,
    log: IO[str] | None = None,
) -> Reproduction:
    """Run the stages and write ``out_dir/index.html`` and ``out_dir/index.json``.

    Parameters
    ----------
    out_dir : str or Path
        ``DIR``; every stage writes its own sub-directory.
    quick : bool, default False
        Reduced repetitions in every stage (minutes instead of hours).
    seed : int, default 0
        The root seed of every stage.
    data_dir : str or Path, optional
        The turntable images: ``turntable-cropped/``, ``marine-debris-fls/`` or the shared data
        folder holding it. Default: :func:`default_turntable_dir`.
    stages : sequence of Stage, optional
        Default :data:`STAGES`.
    only : sequence of str, optional
        Run only these stages; the others keep their records from an earlier ``index.json``
        in ``out_dir`` (if any).
    progress : bool, default True
        Show the experiments' own progress bars (the one line per stage on ``log`` is always
        written).
    command : sequence of str or str, optional
        The command line shown on the page (default: this process's).
    log : text stream, optional
        Where progress lines go (default standard error).

    Returns
    -------
    Reproduction

    Raises
    ------
    InvalidProblem
        ``data_dir`` has no turntable images, ``seed`` is not an integer or ``only`` names an
        unknown stage.
    """
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InvalidProblem(f"seed = {seed!r}: expected a non-negative integer")
    out = Path(out_dir)
    found = _turntable_in(Path(data_dir)) if data_dir is not None else default_turntable_dir()
    if data_dir is not None and found is None:
        raise InvalidProblem(
            f"data_dir = {str(data_dir)!r}: no turntable images "
            "('<class>/<sequence>-frame-NNN.png') there or in turntable-cropped/ below it"
        )
    data = None if found is None else found.resolve()
    stage_list = list(STAGES if stages is None else stages)
    selected = _select(stage_list, only)
    if command is None:
        command = ["activeclass", *sys.argv[1:]] if sys.argv and sys.argv[0] else []
    cmd = command if isinstance(command, str) else shlex.join(str(c) for c in command)
    out.mkdir(parents=True, exist_ok=True)
    earlier = _earlier_records(out / "index.json") if only is not None else {}
    ctx = StageContext(out=out, quick=quick, seed=seed, data_dir=data, progress=progress)
    run_info = {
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
    records: dict[str, StageRecord] = {}
    for s in stage_list:
        if s in selected:
            records[s.name] = _pending(s)
        elif s.name in earlier:
            records[s.name] = replace(earlier[s.name], carried_over=True)
        else:
            records[s.name] = _pending(s, "not run", "not selected with --stages")
    t0 = time.time()
    stream = log if log is not None else sys.stderr

    def say(text: str) -> None:
        print(text, file=stream, flush=True)

    def write() -> tuple[Path, Path]:
        return _write_index(out, stage_list, list(records.values()), run_info)

    interrupted = False
    for i, stage in enumerate(selected, 1):
        if interrupted:
            records[stage.name] = _pending(stage, "interrupted", "not run: interrupted earlier")
            continue
        say(f"[{i}/{len(selected)}] {stage.name}: {stage.title} ...")
        rec = _run_stage(stage, ctx, cmd)
        records[stage.name] = rec
        detail = f": {rec.reason}" if rec.reason else ""
        say(f"[{i}/{len(selected)}] {stage.name}: {rec.status} in {rec.wall_s:.1f} s{detail}")
        interrupted = rec.status == "interrupted"
        run_info["wall_s"] = round(time.time() - t0, 2)
        write()
    run_info["finished_utc"] = _now_utc()
    run_info["wall_s"] = round(time.time() - t0, 2)
    html_path, json_path = write()
    say(f"wrote {html_path} ({run_info['wall_s']:.0f} s)")
    result = Reproduction(out, html_path, json_path, tuple(records.values()))
    if interrupted:
        raise KeyboardInterrupt
    return result


# -- collecting the outputs ------------------------------------------------------------------


def _versions() -> dict[str, str]:
    from activeclass.report import versions

    v = versions()
    with contextlib.suppress(Exception):  # report.versions lists pip names; add cv2's own
        import cv2

        if not any(k.startswith("opencv") for k in v):
            v["opencv"] = str(cv2.__version__)
    return v


def _files(root: Path, pattern: str) -> Iterator[Path]:
    """Files under ``root`` (sorted), skipping hidden directories such as ``.cache``."""
    for p in sorted(root.rglob(pattern)):
        if p.is_file() and not any(part.startswith(".") for part in p.relative_to(root).parts):
            yield p


def _rel(path: Path, out: Path) -> str:
    return path.relative_to(out).as_posix()


def _read_summary(path: Path) -> tuple[dict[str, Any] | None, str]:
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        return None, f"unreadable: {exc}"
    if not isinstance(doc, dict):
        return None, "not a JSON object"
    return doc, ""


def _stage_parts(stage: Stage, rec: StageRecord, out: Path) -> list[dict[str, Any]]:
    """One part per directory under ``out/<stage>`` with a ``summary.json`` or figures."""
    root = out / stage.name
    if rec.status != "ok" or not root.is_dir():
        return []
    dirs: dict[Path, dict[str, Any]] = {}

    def part(d: Path) -> dict[str, Any]:
        if d not in dirs:
            dirs[d] = {"dir": _rel(d, out), "summary": None, "figures": [], "links": [],
                       "headline": None, "claims": [], "notes": [], "problems": []}  # fmt: skip
        return dirs[d]

    since = (rec.started_epoch or 0.0) - 1.0
    for s in _files(root, "summary.json"):
        p = part(s.parent)
        p["summary"] = _rel(s, out)
        doc, why = _read_summary(s)
        if doc is None:
            p["problems"].append(f"summary.json {why}")
            continue
        if s.stat().st_mtime < since:
            p["problems"].append("summary.json is from an earlier run (not rewritten this time)")
        p["headline"] = doc.get("headline")
        notes = doc.get("notes")
        if isinstance(notes, list):
            p["notes"] = [str(n) for n in notes]
        p["_figure_order"] = [str(f) for f in doc.get("figures", []) if isinstance(f, str)]
        if stage.claims is not None:
            try:
                p["claims"] = stage.claims(doc)
            except Exception as exc:  # a summary of an unexpected shape must not break the page
                p["problems"].append(f"paper comparison failed: {type(exc).__name__}: {exc}")
    for f in _files(root, "*.png"):
        part(f.parent)["figures"].append(
            {"src": _rel(f, out), "name": f.name, "stale": f.stat().st_mtime < since}
        )
    for pattern in ("report.md", "*.csv", "*.csv.gz", "*.parquet", "summary.json"):
        for f in _files(root, pattern):
            if f.parent in dirs:
                dirs[f.parent]["links"].append({"href": _rel(f, out), "name": f.name})
    for p in dirs.values():
        order = p.pop("_figure_order", [])
        rank = {Path(n).name: i for i, n in enumerate(order)}
        p["figures"].sort(key=lambda f: (rank.get(f["name"], len(rank)), f["name"]))
    return [dirs[d] for d in sorted(dirs, key=lambda d: (d != root, str(d)))]


def _collect(
    out: Path, stages: Sequence[Stage], records: Sequence[StageRecord], run_info: Mapping[str, Any]
) -> dict[str, Any]:
    by_name = {s.name: s for s in stages}
    entries = []
    for rec in records:
        stage = by_name[rec.name]
        entries.append(
            {
                "name": rec.name,
                "title": rec.title,
                "record": asdict(rec),
                "rerun": _rerun_command(rec, run_info),
                "parts": _stage_parts(stage, rec, out),
            }
        )
    return {
        "index_version": _INDEX_VERSION,
        "title": "activeclass: reproduction of Hollinger, Mitra and Sukhatme, "
        '"Active Classification: Theory and Application to Underwater Inspection" (ISER 2010)',
        "run": dict(run_info),
        "versions": _versions(),
        "paper_claims": PAPER_CLAIMS,
        "stages": entries,
    }


def _rerun_command(rec: StageRecord, run_info: Mapping[str, Any]) -> str:
    quick = rec.quick if rec.quick is not None else run_info.get("quick")
    seed = rec.seed if rec.seed is not None else run_info.get("seed")
    words = ["activeclass", "reproduce", "all", "--stages", rec.name]
    if quick:
        words.append("--quick")
    words += ["--seed", str(seed), "--out", str(run_info.get("out_dir", "DIR"))]
    if rec.name == "turntable" and run_info.get("data_dir"):
        words += ["--data", str(run_info["data_dir"])]
    return shlex.join(words)


def _write_index(
    out: Path, stages: Sequence[Stage], records: Sequence[StageRecord], run_info: Mapping[str, Any]
) -> tuple[Path, Path]:
    from activeclass.report import to_jsonable

    # the page is rendered from the JSON document itself (NaN already null), so they agree
    doc = to_jsonable(_collect(out, stages, records, run_info))
    json_path, html_path = out / "index.json", out / "index.html"
    for path, text in (
        (json_path, json.dumps(doc, indent=1, allow_nan=False) + "\n"),
        (html_path, render_html(doc)),
    ):
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    return html_path, json_path


# -- the page --------------------------------------------------------------------------------

_CSS = """
body { font: 15px/1.45 system-ui, -apple-system, "Segoe UI", Helvetica, Arial, sans-serif;
  margin: 0 auto; max-width: 1180px; padding: 16px 24px 48px; color: #1b1f24; }
h1 { font-size: 1.5em; margin: 0.4em 0 0.2em; }
h2 { font-size: 1.25em; margin: 1.6em 0 0.4em; border-bottom: 1px solid #d0d7de;
  padding-bottom: 0.2em; }
h3 { font-size: 1.05em; margin: 1.1em 0 0.3em; }
table { border-collapse: collapse; margin: 0.4em 0 0.8em; }
th, td { border: 1px solid #d0d7de; padding: 3px 8px; text-align: left; vertical-align: top; }
th { background: #f6f8fa; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
code, pre { font: 13px/1.4 ui-monospace, "DejaVu Sans Mono", Menlo, Consolas, monospace; }
pre { background: #f6f8fa; padding: 8px; overflow-x: auto; white-space: pre-wrap; }
.status { display: inline-block; min-width: 6.5em; padding: 0 6px; border-radius: 4px;
  font-weight: 600; text-align: center; }
.ok { background: #dafbe1; color: #116329; }
.failed, .interrupted { background: #ffebe9; color: #a40e26; }
.skipped, .pending, .not-run { background: #eaeef2; color: #424a53; }
.unavailable { background: #fff8c5; color: #7d4e00; }
.figs { display: flex; flex-wrap: wrap; gap: 12px; }
figure { margin: 0; flex: 0 1 540px; border: 1px solid #d0d7de; padding: 6px; }
figure img { max-width: 100%; height: auto; display: block; }
figcaption { font-size: 0.85em; color: #57606a; }
.muted { color: #57606a; }
.claims td { max-width: 420px; }
details { margin: 0.4em 0; }
"""


def _e(x: Any) -> str:
    return html.escape(str(x), quote=True)


def _href(rel: str) -> str:
    return _e(quote(rel, safe="/"))


def _cell(x: Any) -> str:
    if isinstance(x, list) and all(not isinstance(v, (dict, list)) for v in x):
        shown = ", ".join(_fmt(v) for v in x[:12])
        return _e(f"[{shown}{', ...' if len(x) > 12 else ''}]")
    return _e(_fmt(x))


def _flatten(obj: Any, prefix: str = "") -> Iterator[tuple[str, Any]]:
    """``(dotted key, leaf)`` pairs of a nested headline; short lists of scalars are leaves."""
    if isinstance(obj, Mapping):
        if not obj:
            yield prefix, "{}"
        for k, v in obj.items():
            yield from _flatten(v, f"{prefix}.{k}" if prefix else str(k))
    elif isinstance(obj, list) and any(isinstance(v, (Mapping, list)) for v in obj):
        for i, v in enumerate(obj):
            yield from _flatten(v, f"{prefix}[{i}]")
    else:
        yield prefix, obj


_MAX_HEADLINE_ROWS = 400


def _headline_html(headline: Any) -> str:
    rows = list(_flatten(headline))
    body = "".join(
        f'<tr><td><code>{_e(k)}</code></td><td class="num">{_cell(v)}</td></tr>'
        for k, v in rows[:_MAX_HEADLINE_ROWS]
    )
    more = (
        f'<p class="muted">{len(rows) - _MAX_HEADLINE_ROWS} more rows in summary.json</p>'
        if len(rows) > _MAX_HEADLINE_ROWS
        else ""
    )
    return (
        f"<details><summary>All headline numbers ({len(rows)})</summary>"
        f"<table><tr><th>key</th><th>value</th></tr>{body}</table>{more}</details>"
    )


def _status_html(status: str) -> str:
    css = status.replace(" ", "-")
    return f'<span class="status {_e(css)}">{_e(status)}</span>'


def _part_html(p: Mapping[str, Any]) -> str:
    out = [f"<h3><code>{_e(p['dir'])}/</code></h3>"]
    for prob in p.get("problems", []):
        out.append(f'<p class="unavailable">{_e(prob)}</p>')
    if p.get("claims"):
        rows = "".join(
            f"<tr><td>{_e(r.get('claim', ''))}</td><td>{_e(r.get('paper', ''))}</td>"
            f"<td>{_e(r.get('ours', ''))}</td></tr>"
            for r in p["claims"]
        )
        out.append(
            '<table class="claims"><tr><th>claim</th><th>paper</th><th>this run</th></tr>'
            f"{rows}</table>"
        )
    elif p.get("summary") is None:
        out.append('<p class="muted">no summary.json in this folder</p>')
    if p.get("figures"):
        figs = "".join(
            f'<figure><img src="{_href(f["src"])}" alt="{_e(f["name"])}">'
            f"<figcaption>{_e(f['src'])}"
            f"{' (from an earlier run)' if f.get('stale') else ''}</figcaption></figure>"
            for f in p["figures"]
        )
        out.append(f'<div class="figs">{figs}</div>')
    if p.get("headline") is not None:
        out.append(_headline_html(p["headline"]))
    if p.get("notes"):
        items = "".join(f"<li>{_e(n)}</li>" for n in p["notes"])
        out.append(
            f"<details><summary>Notes ({len(p['notes'])})</summary><ul>{items}</ul></details>"
        )
    if p.get("links"):
        links = " · ".join(f'<a href="{_href(a["href"])}">{_e(a["name"])}</a>' for a in p["links"])
        out.append(f"<p>Files: {links}</p>")
    return "\n".join(out)


def _stage_html(entry: Mapping[str, Any], claim: str) -> str:
    rec = entry["record"]
    out = [
        f'<h2 id="{_e(entry["name"])}">{_e(entry["title"])}</h2>',
        f"<p>{_status_html(rec['status'])} {_e(_stage_line(rec))}</p>",
    ]
    if claim:
        out.append(f"<p><b>Paper:</b> {_e(claim)}</p>")
    if rec.get("traceback"):
        out.append(
            f"<details><summary>Traceback</summary><pre>{_e(rec['traceback'])}</pre></details>"
        )
    out.extend(_part_html(p) for p in entry.get("parts", []))
    if rec["status"] == "ok" and not entry.get("parts"):
        out.append('<p class="muted">the stage wrote no summary.json and no figures</p>')
    out.append(f'<p class="muted">Rerun this stage: <code>{_e(entry["rerun"])}</code></p>')
    return "\n".join(out)


def _stage_line(rec: Mapping[str, Any]) -> str:
    bits = []
    if rec.get("wall_s") is not None:
        bits.append(f"{rec['wall_s']:.1f} s")
    if rec.get("started_utc"):
        bits.append(f"started {rec['started_utc']}")
    if rec.get("carried_over"):
        bits.append("from an earlier run")
    if rec.get("seed") is not None:
        bits.append(f"seed {rec['seed']}" + (", quick" if rec.get("quick") else ""))
    text = ", ".join(bits)
    for extra in (rec.get("reason"), rec.get("note")):
        if extra:
            text += f" — {extra}"
    return text


_CLAIM_KEYS = {
    "theory": ("theory",),
    "polyhedra": ("polyhedra_gain", "polyhedra_two", "polyhedra_five"),
    "sonar": ("sonar",),
    "turntable": ("turntable",),
}


def render_html(doc: Mapping[str, Any]) -> str:
    """The page of an ``index.json`` document (every data string HTML-escaped).

    Parameters
    ----------
    doc : mapping
        As written to ``index.json``.

    Returns
    -------
    str
        A complete HTML5 document.
    """
    run = doc.get("run", {})
    stages = doc.get("stages", [])
    claims = doc.get("paper_claims", {})
    status_rows = "".join(
        f'<tr><td><a href="#{_e(s["name"])}">{_e(s["name"])}</a></td>'
        f"<td>{_status_html(s['record']['status'])}</td>"
        f'<td class="num">{_e(_fmt(s["record"].get("wall_s")))}</td>'
        f"<td>{_e(s['record'].get('reason') or s['record'].get('note') or '')}</td></tr>"
        for s in stages
    )
    info = [
        ("command", f"<code>{_e(run.get('command', ''))}</code>"),
        ("quick", _e(_fmt(run.get("quick")))),
        ("seed", _e(run.get("seed"))),
        ("started (UTC)", _e(run.get("started_utc") or "")),
        ("finished (UTC)", _e(run.get("finished_utc") or "still running")),
        ("wall time", _e(f"{run['wall_s']:.1f} s" if run.get("wall_s") is not None else "")),
        ("turntable data", _e(run.get("data_dir") or "not found")),
        ("output", f"<code>{_e(run.get('out_dir', ''))}</code>"),
        ("host", _e(", ".join(f"{k} {v}" for k, v in run.get("host", {}).items()))),
    ]
    info_rows = "".join(f"<tr><th>{k}</th><td>{v}</td></tr>" for k, v in info)
    version_rows = "".join(
        f"<tr><td>{_e(k)}</td><td>{_e(v)}</td></tr>" for k, v in doc.get("versions", {}).items()
    )
    glance = "".join(
        f'<tr><td><a href="#{_e(s["name"])}">{_e(s["name"])}</a></td>'
        f"<td>{_e(r.get('claim', ''))}</td><td>{_e(r.get('paper', ''))}</td>"
        f"<td>{_e(r.get('ours', ''))}</td></tr>"
        for s in stages
        for p in s.get("parts", [])
        for r in p.get("claims", [])
    )
    glance_html = (
        '<table class="claims"><tr><th>stage</th><th>claim</th><th>paper</th>'
        f"<th>this run</th></tr>{glance}</table>"
        if glance
        else '<p class="muted">no stage has produced numbers yet</p>'
    )
    body = "\n".join(
        _stage_html(s, " ".join(claims.get(k, "") for k in _CLAIM_KEYS.get(s["name"], ())))
        for s in stages
    )
    title = doc.get("title", "activeclass reproduction")
    return f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>{_e(title)}</title>
<style>{_CSS}</style>
</head>
<body>
<h1>{_e(title)}</h1>
<p class="muted">Written by <code>activeclass reproduce all</code>. Each stage's numbers
come from its <code>summary.json</code>; the paper's claims are quoted beside them.</p>
<h2 id="status">Stages</h2>
<table><tr><th>stage</th><th>status</th><th>wall time (s)</th><th>details</th></tr>
{status_rows}</table>
<h2 id="glance">The paper's claims and this run</h2>
{glance_html}
<h2 id="run">Run</h2>
<table>{info_rows}</table>
<h2 id="versions">Software versions</h2>
<table><tr><th>package</th><th>version</th></tr>{version_rows}</table>
{body}
</body>
</html>
"""


# -- command line ----------------------------------------------------------------------------

HELP = "the whole paper: every experiment, then one page DIR/index.html"


def register(subparsers: Any) -> None:
    """Add ``all`` to the ``reproduce`` command group."""
    p = subparsers.add_parser("all", help=HELP, description=HELP)
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--quick", action="store_true", help="reduced repetitions in every stage")
    p.add_argument("--seed", type=int, default=0, help="root seed of every stage (default 0)")
    p.add_argument(
        "--data",
        default=None,
        metavar="DIR",
        help="turntable images (turntable-cropped/ or a folder holding it; default: the "
        "shared data folder, $ACTIVECLASS_SHARED_DATA)",
    )
    p.add_argument(
        "--stages",
        default=None,
        metavar="NAMES",
        help=f"comma-separated subset of {','.join(s.name for s in STAGES)} (the others keep "
        "their earlier records in DIR/index.json)",
    )
    p.add_argument("--no-progress", action="store_true", help="hide the experiments' progress bars")
    p.set_defaults(func=_run_from_args)


def _run_from_args(args: argparse.Namespace) -> int:
    only = None
    if args.stages is not None:
        only = [s.strip() for s in args.stages.split(",") if s.strip()]
        if not only:
            raise InvalidProblem(f"--stages {args.stages!r}: give at least one stage name")
    if args.data is not None and _turntable_in(Path(args.data)) is None:
        raise InvalidProblem(
            f"--data {args.data!r}: no turntable images ('<class>/<sequence>-frame-NNN.png') "
            "there or in turntable-cropped/ below it"
        )
    result = run_all(
        args.out,
        quick=args.quick,
        seed=args.seed,
        data_dir=args.data,
        only=only,
        progress=not args.no_progress,
        command=getattr(args, "command_line", None),
    )
    for rec in result.records:
        if rec.status not in ("ok", "not run") and not rec.carried_over:
            detail = f": {rec.reason}" if rec.reason else ""
            print(f"{rec.name}: {rec.status}{detail}", file=sys.stderr)
    print(result.index_html)
    return 0 if result.ok else 1


def main(argv: Sequence[str] | None = None) -> int:
    """Standalone entry point (``python -m activeclass.experiments.reproduce --quick --out DIR``)."""
    parser = argparse.ArgumentParser(prog="activeclass reproduce")
    register(parser.add_subparsers(dest="subcommand", required=True))
    words = list(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(["all", *words])
    args.command_line = ["python", "-m", "activeclass.experiments.reproduce", *words]
    try:
        return args.func(args)
    except Error as exc:
        print(f"activeclass: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("activeclass: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
