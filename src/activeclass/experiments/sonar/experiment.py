"""The ship-hull experiment end to end: data -> pipeline -> the library's harness -> results.

Part 1 (the paper's Section 5.2): learn the threshold on the training frames, predict each
test frame's informativeness from its pose, and compare view orderings by the cumulative
number of correctly classified target pixels, through :func:`activeclass.evaluate` with
fixed, sorted and random policies and the pixels as a ``metrics=`` column.

Part 2 (beyond the paper): "is an explosive present?" over the test poses. A frame's
outcome is its number of above-threshold pixels, binned (``outcome_edges``). The
likelihood of each outcome at test view ``m`` is learned from training frames near the
pose of ``m`` (squared-exponential weights, the regressor's bandwidths) for "present", and
from a clean-hull pass for "absent". Views cost the distance travelled along the test
trajectory; the planners and the orderings stop at ``ExpectedLossBelow(tau)`` under an
asymmetric loss (a missed explosive costs ``miss_cost``, a false alarm ``false_alarm_cost``).

The seams (modules of :mod:`activeclass.experiments.sonar`): :mod:`~.sonar.config` (settings),
:mod:`~.sonar.data` and :mod:`~.sonar.simulator` (the passes), :mod:`~.sonar.pipeline`
(threshold, pose kernel, orderings), :mod:`~.sonar.problem` (the detection problem),
:mod:`~.sonar.evaluation` (parts 1 and 2 through the harness), :mod:`~.sonar.headline` (the
numbers), :mod:`~.sonar.figures`; this module runs them and is the :class:`SonarExperiment` of
``activeclass reproduce sonar``, with the paper's claim it checks.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from activeclass.errors import InvalidArgument
from activeclass.experiments.protocol import (
    Claim,
    ClaimRow,
    Experiment,
    RunContext,
    StageTimer,
    get_in,
)
from activeclass.experiments.sonar import headline as hl
from activeclass.experiments.sonar.config import (
    HEADLINE_TARGETS,
    ORDERING_POLICIES,
    SonarRun,
    SonarSettings,
)
from activeclass.experiments.sonar.data import SonarExperimentData, make_experiment_data
from activeclass.experiments.sonar.evaluation import (
    DetectionResult,
    OrderingResult,
    SonarPrediction,
    predict_sonar,
    run_detection,
    run_orderings,
)
from activeclass.experiments.sonar.pipeline import correct_target_pixels
from activeclass.experiments.sonar.problem import build_detection_problem, outcome_bins
from activeclass.report import fmt

__all__ = [
    "ORDERING_POLICIES",
    "DetectionResult",
    "OrderingResult",
    "SonarExperiment",
    "SonarRun",
    "SonarSettings",
    "build_detection_problem",
    "outcome_bins",
    "run",
    "run_detection",
    "run_orderings",
    "simulate_data",
]


def simulate_data(
    settings: SonarSettings,
    *,
    rng: np.random.Generator,
    detection: bool = True,
    progress: bool = False,
) -> SonarExperimentData:
    """Simulate all passes the run needs (``detection=False``: only train and test).

    Train and test are drawn first, so they do not depend on ``detection``; ``progress``
    draws a bar over the passes (stderr).
    """
    return make_experiment_data(
        progress=progress,
        rng=rng,
        config=settings.config,
        n_train=settings.n_train,
        n_test=settings.n_test,
        n_test_repeats=settings.n_test_repeats if detection else 0,
        n_clean_test=settings.n_clean_test if detection else 0,
        clean_train=detection,
    )


def _data_rng(seed: int) -> np.random.Generator:
    """The simulation stream of a run with root ``seed``."""
    return np.random.default_rng(np.random.SeedSequence(seed).spawn(2)[0])


def across_seeds(
    settings: SonarSettings,
    seeds: list[int],
    *,
    known: dict[int, OrderingResult] | None = None,
    timer: StageTimer | None = None,
) -> dict[str, Any]:
    """The ordering headline for several simulation seeds (train and test passes only).

    Seed ``s`` gives the same numbers as ``run(..., seed=s)``; ``known`` holds results
    already computed (by seed), which are reused; ``timer`` times the simulations and
    :func:`run_orderings`.

    Returns
    -------
    dict
        ``{"seeds": [...], "views_to_target": {target: {ordering: [views per seed]}},
        "reduction_vs_random": {target: [per seed]}, "total_correct_target_pixels": [...]}``
    """
    per: list[OrderingResult] = []
    for sd in seeds:
        if known is not None and sd in known:
            per.append(known[sd])
            continue
        timer = StageTimer() if timer is None else timer
        with timer.timed("rendering_and_features", "simulation"):
            data = simulate_data(settings, rng=_data_rng(sd), detection=False)
        res, _ = run_orderings(data, settings, seed=sd, timer=timer)
        per.append(res)
    vt: dict[str, dict[str, list[float | None]]] = {}
    red: dict[str, list[float | None]] = {}
    for tname in HEADLINE_TARGETS:
        names = list(per[0].views_to_target[tname])
        vt[tname] = {n: [r.views_to_target[tname].get(n) for r in per] for n in names}
        red[tname] = [hl.reduction(r.views_to_target[tname]) for r in per]
    return {
        "seeds": list(seeds),
        "views_to_target": vt,
        "reduction_vs_random": red,
        "total_correct_target_pixels": [int(r.correct.sum()) for r in per],
    }


# -- the runner -----------------------------------------------------------------------------


def _ordering_figures(
    out: Path, data: SonarExperimentData, res: OrderingResult, *, real: bool
) -> None:
    """``performance.png``, ``strip.png`` and (with training masks) ``examples.png``."""
    from activeclass.experiments.sonar import figures

    order_names = [c["policy"] for c in res.curves]
    figures.performance_figure(
        [
            next(c for c in res.curves if c["policy"] == p)
            for p in ORDERING_POLICIES
            if p in order_names
        ],
        out / "performance.png",
        targets=res.targets,
        title=f"Ship-hull inspection ({'real logs' if real else 'simulated sonar'}): "
        "target pixels vs views",
    )
    cfg = data.config
    figures.strip_figure(
        data.test.images, data.test.masks, res.predicted, res.correct, cfg, out / "strip.png"
    )
    if data.train.masks is None:
        return
    lab = data.train.masks.sum(axis=(1, 2))
    cor = correct_target_pixels(data.train.images, data.train.masks, res.threshold.threshold)
    seen = np.flatnonzero(lab > 0)
    picks: list[int] = []
    if seen.size:
        picks = [int(seen[np.argmax(cor[seen])]), int(seen[np.argmin(cor[seen])])]
        picks.append(int(seen[np.argmax(lab[seen])]))
    empty = np.flatnonzero(lab == 0)
    if empty.size:
        picks.append(int(empty[0]))
    picks = list(dict.fromkeys(picks))
    titles = [f"train frame {k}: {lab[k]} labelled, {cor[k]} correct" for k in picks]
    if picks:
        figures.examples_figure(
            data.train.images, data.train.masks, picks, titles, cfg, out / "examples.png"
        )


def run(
    out_dir: str | Path,
    *,
    quick: bool = False,
    seed: int = 0,
    data_dir: str | Path | None = None,
    settings: SonarSettings | None = None,
    repeats: int = 1,
    progress: bool = False,
    timer: StageTimer | None = None,
) -> dict[str, Any]:
    """Run the sonar experiment end to end and write ``<out_dir>/sonar/``.

    Writes ``performance.png``/``.svg`` (the paper's Figure 5 layout), ``strip.png`` (test
    frames by predicted informativeness, Figure 6), ``examples.png`` (simulated frames with
    masks), ``detection.png`` (when target-absent passes exist), ``orderings.csv``,
    ``detection.csv``, ``summary.json``, and the model's prediction beside the measurement
    (:func:`~activeclass.experiments.sonar.evaluation.predict_sonar`):
    ``predicted_vs_measured.png`` and ``detection_predicted_vs_measured.png``, with the records
    in ``summary.json``'s ``predicted_vs_measured`` and the headline's.

    Parameters
    ----------
    out_dir : str or Path
    quick : bool
        :meth:`SonarSettings.quick` instead of the full settings.
    seed : int
        Root seed of the simulation and the evaluation.
    data_dir : str or Path, optional
        A real-log directory (:mod:`activeclass.experiments.sonar.data`) instead of simulation.
    settings : SonarSettings, optional
        Overrides ``quick``.
    repeats : int
        With simulation, also rerun the ordering experiment for seeds ``seed + 1, ...,
        seed + repeats - 1`` (new hull texture, speckle and DVL noise) and add the spread of
        the headline to ``summary.json`` under ``across_seeds``.
    progress : bool, default False
        A progress bar over the simulated passes (stderr).
    timer : StageTimer, optional
        Where simulation, planning and figures are timed (default a fresh one); its summary
        is written to ``summary.json`` as ``timings``.

    Returns
    -------
    dict
        The ``headline`` written to ``summary.json``.
    """
    from activeclass.report import write_summary

    t0 = time.perf_counter()
    timer = StageTimer() if timer is None else timer
    settings = settings or (SonarSettings.quick() if quick else SonarSettings())
    out = Path(out_dir) / "sonar"
    out.mkdir(parents=True, exist_ok=True)
    with timer.timed("rendering_and_features", "simulation"):
        data = _load_data(data_dir, settings, seed=seed, progress=progress)
    t_data = time.perf_counter() - t0
    res, problem = run_orderings(data, settings, seed=seed, timer=timer)
    res.table.to_csv(out / "orderings.csv", index=False)
    with timer.timed("figures"):
        _ordering_figures(out, data, res, real=data_dir is not None)
    det = _detection(out, data, problem, res, settings, seed=seed, timer=timer)
    with timer.timed("rendering_and_features", "alternative_predictors"):
        alternatives = (
            hl.alternative_count(data, res, settings),
            hl.models_predictor(data, res, settings),
        )
    with timer.timed("planning", "predicted_curves"):
        pred = predict_sonar(data, res, problem, det, settings, seed=seed)
    with timer.timed("figures"):
        _predicted_figures(out, pred)
    headline = hl.headline(data, res, det, settings, alternatives)
    headline["predicted_vs_measured"] = pred.headline
    if repeats > 1 and data_dir is None:
        headline["across_seeds"] = across_seeds(
            settings, list(range(seed, seed + repeats)), known={seed: res}, timer=timer
        )
    headline["wall_time_s"] = hl.wall_time(
        data, t_data, time.perf_counter() - t0, simulated=data_dir is None
    )
    cfg = data.config
    write_summary(
        out / "summary.json",
        res.curves,
        headline,
        seed=seed,
        settings={
            "n_train": data.train.n_frames,
            "n_test": data.test.n_frames,
            "n_random": settings.n_random,
            "quick": quick,
            "sonar": None if cfg is None else asdict(cfg),
        },
        timings=timer.summary(),
        predicted_vs_measured={
            "settings": pred.settings,
            "comparison": pred.comparison,
        },
    )
    return headline


def _predicted_figures(out: Path, pred: SonarPrediction) -> None:
    """``predicted_vs_measured.png`` (part 1: correct target pixels per ordering) and, when
    part 2 ran, ``detection_predicted_vs_measured.png`` (accuracy against views taken)."""
    from activeclass.experiments.predicted import plot_predicted_vs_measured

    plot_predicted_vs_measured(
        pred.predicted,
        pred.measured,
        out / "predicted_vs_measured.png",
        metric="correct_target_pixels",
        ylabel="correct target pixels",
        title="Predicted by the pose-kernel model (dashed) and measured on the test pass (solid)",
    )
    if any(p["experiment"] == "sonar-detection" for p in pred.predicted):
        det = [p for p in pred.predicted if p["experiment"] == "sonar-detection"]
        plot_predicted_vs_measured(
            det,
            pred.measured,
            out / "detection_predicted_vs_measured.png",
            metric="accuracy",
            ylabel="accuracy (stopped episodes keep their decision)",
            title="Detection: predicted by the detection problem (dashed), measured (solid)",
            bounds=(-0.02, 1.02),
        )


def _load_data(
    data_dir: str | Path | None, settings: SonarSettings, *, seed: int, progress: bool
) -> SonarExperimentData:
    """The real logs in ``data_dir``, or the passes simulated from ``seed``."""
    from activeclass.experiments.sonar.data import read_log_dir

    if data_dir is not None:
        return read_log_dir(data_dir)
    return simulate_data(settings, rng=_data_rng(seed), progress=progress)


def _detection(
    out: Path,
    data: SonarExperimentData,
    problem: Any,
    res: OrderingResult,
    settings: SonarSettings,
    *,
    seed: int,
    timer: StageTimer,
) -> DetectionResult | None:
    """Part 2 with ``detection.csv`` and its figure, when there are target-absent passes."""
    from activeclass.experiments.sonar import figures

    if not data.clean_test:
        return None
    with timer.timed("planning", "detection"):
        det = run_detection(data, problem, res, settings, seed=seed)
    det.table.to_csv(out / "detection.csv", index=False)
    with timer.timed("figures"):
        figures.detection_figure(det.summary, out / "detection.png")
    return det


# -- the Experiment ---------------------------------------------------------------------------

#: The paper's Figure 5 numbers: views to 15 correct target pixels.
PAPER_VIEWS_TO_15_PIXELS = {"random": 38, "predicted-informativeness": 8}


class SonarExperiment(Experiment):
    """Section 5.2 as an :class:`~activeclass.experiments.protocol.Experiment`."""

    name: ClassVar[str] = "sonar"
    title: ClassVar[str] = "Ship-hull inspection with imaging sonar (Section 5.2)"
    config_type: ClassVar[type] = SonarRun
    claims_checked: ClassVar[tuple[Claim, ...]] = (
        Claim(
            "views-to-15-pixels",
            "Choosing informative views reduces the number of views for 15 correct pixel "
            "identifications by nearly 80% versus random selection (38 views to 8).",
        ),
    )

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument(
            "--n-random",
            type=int,
            default=None,
            help="random orderings (default 100, as the paper)",
        )
        parser.add_argument(
            "--repeats",
            type=int,
            default=None,
            help="also rerun the ordering experiment for seeds SEED+1..SEED+REPEATS-1 "
            "(simulation only) and report the spread",
        )
        parser.add_argument(
            "--data",
            dest="log_dir",
            default=None,
            metavar="DIR",
            help="real-log directory (train/, test/, poses.csv, frames, masks) instead of "
            "simulation",
        )

    def config_from_args(self, args: argparse.Namespace) -> SonarRun:
        cfg: SonarRun = self.default_config(quick=bool(getattr(args, "quick", False)))
        n_random = getattr(args, "n_random", None)
        if n_random is not None:
            if n_random < 1:
                raise InvalidArgument(f"--n-random must be >= 1, got {n_random}")
            cfg = replace(cfg, settings=replace(cfg.settings, n_random=n_random))
        if getattr(args, "repeats", None) is not None:
            cfg = replace(cfg, repeats=args.repeats)
        if getattr(args, "log_dir", None) is not None:
            cfg = replace(cfg, log_dir=args.log_dir)
        return cfg

    def run(self, ctx: RunContext, config: Any) -> dict[str, Any]:
        run(
            ctx.out.parent,
            quick=ctx.quick,
            seed=ctx.seed,
            data_dir=config.log_dir,
            settings=config.settings,
            repeats=config.repeats,
            progress=ctx.progress,
            timer=ctx.timer,
        )
        doc: dict[str, Any] = json.loads((ctx.out / "summary.json").read_text(encoding="utf-8"))
        return doc

    def describe(self, summary: Any) -> list[str]:
        head = summary.get("headline", {})
        lines = []
        for tname, row in (get_in(head, "views_to_target") or {}).items():
            target = get_in(head, "targets", tname)
            cells = ", ".join(f"{k}={fmt(v)}" for k, v in row.items())
            red = fmt(get_in(head, "reduction_vs_random", tname), pct=True)
            lines.append(f"views to {tname} ({fmt(target)} px): {cells}; reduction vs random {red}")
        pvm = get_in(head, "predicted_vs_measured", "views_to_target", "15_pixels") or {}
        if pvm:
            cells = ", ".join(
                f"{k} {fmt(v.get('predicted'))}/{fmt(v.get('measured'))}" for k, v in pvm.items()
            )
            lines.append(f"views to 15_pixels, predicted by the model/measured: {cells}")
        for pol, per in (get_in(head, "predicted_vs_measured", "detection") or {}).items():
            cells = "; ".join(
                f"{obj} error {fmt(v['error_rate']['predicted'], digits=2)}/"
                f"{fmt(v['error_rate']['measured'], digits=2)}, views "
                f"{fmt(v['mean_views']['predicted'], digits=1)}/"
                f"{fmt(v['mean_views']['measured'], digits=1)}"
                for obj, v in per.items()
            )
            lines.append(f"detection {pol}, predicted/measured: {cells}")
        acr = get_in(head, "across_seeds")
        if acr:
            lines.append(f"across seeds {acr['seeds']}:")
            for tname, row in acr["views_to_target"].items():
                lines.append(
                    f"  {tname}: predicted-informativeness {row.get('predicted-informativeness')}"
                    f", random {row.get('random')}"
                )
        return lines

    def claims(self, summary: Any) -> list[ClaimRow]:
        head = summary.get("headline", {})
        rows = []
        paper_red = (
            1
            - PAPER_VIEWS_TO_15_PIXELS["predicted-informativeness"]
            / (PAPER_VIEWS_TO_15_PIXELS["random"])
        )
        for key, label in (("15_pixels", "15 correct target pixels"),
                           ("25_percent", "25% of the correct target pixels"),
                           ("50_percent", "50% of the correct target pixels")):  # fmt: skip
            vt = get_in(head, "views_to_target", key)
            if vt is None:
                continue
            red = get_in(head, "reduction_vs_random", key)
            if key == "15_pixels":
                paper = (
                    f"random {PAPER_VIEWS_TO_15_PIXELS['random']}, informative "
                    f"{PAPER_VIEWS_TO_15_PIXELS['predicted-informativeness']} "
                    f"({fmt(-paper_red, pct=True, signed=True)})"
                )
                if not isinstance(red, (int, float)):
                    verdict = "not reproduced"
                else:
                    verdict = (
                        "reproduced" if red >= 0.7 else "partly" if red > 0 else "not reproduced"
                    )
            else:
                paper, verdict = "not reported", "not comparable"
            neg = -red if isinstance(red, (int, float)) else red
            ours = (
                f"random {fmt(vt.get('random'))}, informative "
                f"{fmt(vt.get('predicted-informativeness'))} "
                f"({fmt(neg, pct=True, signed=True)})"
            )
            rows.append(
                ClaimRow(
                    claim="views-to-15-pixels",
                    what=f"views to {label}",
                    paper=paper,
                    ours=ours,
                    verdict=verdict,
                )
            )
        return rows
