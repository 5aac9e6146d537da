"""End-to-end reproduction of Section 5.1: platonic solids seen in noisy depth maps.

Pipeline (every stage seeded from one ``seed`` through ``SeedSequence.spawn``):

1. render the five solids from every viewpoint (noise-free depth maps);
2. extract template features from the noise-free maps;
3. training set: ``n_train`` noisy renders per (class, view), matched against every class's
   template at that view -> expected correct/false correspondences and the observation model;
4. test set: ``n_test`` further noisy renders per (class, view); noisy render ``r`` of a test
   object at all views is *instance* ``r``, replayed through :func:`activeclass.evaluate`;
5. experiment 4a (cube vs tetrahedron) and 4b (all five solids), figures, ``summary.json`` and
   ``report.md``.

The seams (modules of :mod:`activeclass.experiments.polyhedra`): :mod:`~.polyhedra.config`
(settings), :mod:`~.polyhedra.stages` (stages 1-4, cached on disk), :mod:`~.polyhedra.evaluation`
(stage 5's replay), :mod:`~.polyhedra.headline` (numbers, notes, ``report.md``),
:mod:`~.polyhedra.figures`; this module runs them and is the :class:`PolyhedraExperiment` of
``activeclass reproduce polyhedra``, with the paper's claims it checks.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Iterator, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from activeclass.experiments import predicted as pv
from activeclass.experiments.polyhedra import checks, evaluation, figures, stages
from activeclass.experiments.polyhedra import headline as hl
from activeclass.experiments.polyhedra.config import TWO_CLASSES, PolyhedraConfig
from activeclass.experiments.polyhedra.correspondence import fit_observation_model
from activeclass.experiments.polyhedra.features import resolve_detector
from activeclass.experiments.protocol import (
    Claim,
    ClaimRow,
    Experiment,
    RunContext,
    StageTimer,
    get_in,
)
from activeclass.report import fmt, write_summary

__all__ = ["PolyhedraConfig", "PolyhedraExperiment", "Summary", "run"]


@dataclass(frozen=True)
class Summary:
    """What :func:`run` produced.

    Attributes
    ----------
    out_dir : Path
        ``<out>/polyhedra``.
    curves : list of dict
        ``{experiment, test_object, policy, metric, n_views, mean, sd}`` per line.
    headline : dict
        The numbers set beside the paper's.
    files : tuple of Path
        Every file written.
    wall_time_s : float
    """

    out_dir: Path
    curves: list[dict[str, Any]] = field(repr=False)
    headline: dict[str, Any] = field(repr=False)
    files: tuple[Path, ...] = ()
    wall_time_s: float = 0.0


def run(
    out_dir: str | Path,
    *,
    quick: bool = False,
    seed: int = 0,
    cache_dir: str | Path | None = None,
    use_cache: bool = True,
    progress: bool = True,
    config: PolyhedraConfig | None = None,
    timer: StageTimer | None = None,
) -> Summary:
    """Run experiments 4a and 4b end to end and write ``<out_dir>/polyhedra/``.

    Parameters
    ----------
    out_dir : path
        Output root; files go to ``out_dir/polyhedra``.
    quick : bool, default False
        Reduced repetitions (:meth:`PolyhedraConfig.quick`); ignored when ``config`` is given.
    seed : int, default 0
        Root of every random stream (noise, random orderings, example figure).
    cache_dir : path, optional
        Cache of renders, templates and correspondence tables; default ``out_dir/.cache``.
    use_cache : bool, default True
    progress : bool, default True
        tqdm progress bars on the long stages.
    config : PolyhedraConfig, optional
        Full control over every setting.
    timer : StageTimer, optional
        Where rendering and matching, planning and figures are timed (default a fresh one);
        its summary is written to ``summary.json`` as ``timings``.

    Returns
    -------
    Summary
        Also written as ``summary.json``; files: ``fig_4a_correspondences.png``,
        ``fig_4a_accuracy.png``, ``fig_4b_accuracy.png``, ``examples_features.png``,
        ``summary.json``, ``report.md``.
    """
    cfg = (
        config if config is not None else (PolyhedraConfig.quick() if quick else PolyhedraConfig())
    )
    root = Path(out_dir)
    cache = None if not use_cache else Path(cache_dir) if cache_dir else root / ".cache"
    return _run(
        root / "polyhedra",
        cfg,
        quick=quick,
        seed=seed,
        cache_dir=cache,
        progress=progress,
        timer=StageTimer() if timer is None else timer,
    )


def _run(
    out: Path,
    cfg: PolyhedraConfig,
    *,
    quick: bool,
    seed: int,
    cache_dir: Path | None,
    progress: bool,
    timer: StageTimer,
) -> Summary:
    t_start = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    cache = stages.Cache(cache_dir)
    detector = resolve_detector(cfg.detector)
    train_ss, test_ss, eval_ss, fig_ss = np.random.SeedSequence(seed).spawn(4)

    with timer.timed("rendering_and_features", "render_and_templates"):
        clean = stages.clean_depths(cfg, cache)
        templates = stages.templates(cfg, clean, detector, cache)
    table = stages.correspondence_table
    with timer.timed("rendering_and_features", "noisy_renders_and_matching"):
        train = table(
            cfg, "train", clean, templates, detector, cfg.n_train, train_ss, cache, progress
        )
        test = table(cfg, "test", clean, templates, detector, cfg.n_test, test_ss, cache, progress)
    with timer.timed("rendering_and_features", "observation_model"):
        fits = {
            "4a": fit_observation_model(train.subset(TWO_CLASSES), alpha=cfg.alpha),
            "4b": fit_observation_model(train, alpha=cfg.alpha),
        }
    tests = {"4a": test.subset(TWO_CLASSES), "4b": test}
    seeds = eval_ss.generate_state(2 * len(cfg.test_objects))
    curves: list[dict[str, Any]] = []
    measured: list[dict[str, Any]] = []
    skipped: list[str] = []  # "name: reason", once per name

    def skip(reasons: list[str]) -> None:
        seen = {x.split(":")[0] for x in skipped}
        skipped.extend(x for x in reasons if x.split(":")[0] not in seen)

    jobs = [
        (exp, obj) for exp in ("4a", "4b") for obj in cfg.test_objects if obj in fits[exp].classes
    ]
    with timer.timed("planning", "replay"):
        for ev in _replay(jobs, fits, tests, cfg, seeds, progress):
            curves += ev.curves
            measured += ev.measured
            skip(ev.skipped)
    predictions: dict[str, evaluation.Prediction] = {}
    with timer.timed("planning", "predicted_curves"):
        for exp in ("4a", "4b"):
            objs = [obj for e, obj in jobs if e == exp]
            predictions[exp] = evaluation.predict(fits[exp], cfg, exp, objs, seed)
            skip(predictions[exp].skipped)
    predicted = [r for p in predictions.values() for r in p.records]
    with timer.timed("planning", "model_checks"):
        model_checks = _model_checks(train, test, fits, tests, predictions, cfg, jobs, seed)

    with timer.timed("figures"):
        figs, examples = _write_figures(
            out, cfg, curves, predicted, measured, (clean, templates, detector), fig_ss
        )

    head = hl.headline(curves, cfg, detector)
    comparison = pv.compare(predicted, measured)
    head["predicted_vs_measured"] = hl.predicted_headline(comparison, model_checks)
    model = _model_record(cfg, fits, test, templates)
    wall = time.perf_counter() - t_start
    extra: dict[str, Any] = {
        "experiment": "polyhedra",
        "quick": bool(quick),
        "config": asdict(cfg),
        "detector": detector,
        "n_views": cfg.views.n_views,
        "model": model,
        "examples": examples,
        "skipped_policies": skipped,
        "timings": timer.summary(),
        "cached_stages": cache.hits,
        "wall_time_s": wall,
        "figures": [str(f.name) for f in figs],
        "notes": hl.notes(head, cfg, model, model_checks),
        "predicted_vs_measured": _predicted_record(cfg, predictions, comparison),
        "model_checks": model_checks,
    }
    summary = {"curves": curves, "headline": head, "seed": int(seed), **extra}
    write_summary(out / "summary.json", curves, head, seed=int(seed), **extra)
    this = PolyhedraExperiment()
    paper = {c.key: c.paper for c in this.claims_checked}
    (out / "report.md").write_text(hl.report_md(summary, paper, this.claims(summary)))
    files = (*figs, out / "summary.json", out / "report.md")
    return Summary(out_dir=out, curves=curves, headline=head, files=files, wall_time_s=wall)


def _replay(
    jobs: list[tuple[str, str]],
    fits: dict[str, Any],
    tests: dict[str, Any],
    cfg: PolyhedraConfig,
    seeds: Any,
    progress: bool,
) -> Iterator[Any]:
    """Each (experiment, test object)'s replay of the test renders, in ``jobs`` order."""
    from tqdm.auto import tqdm

    for i, (exp, obj) in enumerate(
        tqdm(jobs, desc="polyhedra planning", disable=not progress, leave=False)
    ):
        fit = fits[exp]
        yield evaluation.evaluate_object(
            fit, tests[exp], fit.classes.index(obj), cfg, exp, int(seeds[i])
        )


def _model_record(
    cfg: PolyhedraConfig, fits: dict[str, Any], test: Any, templates: Any
) -> dict[str, Any]:
    """``summary.json``'s ``model``: the learned expected counts and single-view accuracies."""
    return {
        "views": cfg.views.names(),
        "expected_correct_5": fits["4b"].expected_correct.tolist(),
        "expected_false_5": fits["4b"].expected_false.tolist(),
        "expected_correct_2": fits["4a"].expected_correct.tolist(),
        "expected_false_2": fits["4a"].expected_false.tolist(),
        "single_view_accuracy_2": evaluation.single_view_accuracy(fits["4a"]),
        "single_view_accuracy_5": evaluation.single_view_accuracy(fits["4b"]),
        "mean_keypoints_noisy": float(test.n_keypoints.mean()),
        "mean_keypoints_template": float(np.mean([len(f) for per in templates for f in per])),
    }


def _predicted_record(
    cfg: PolyhedraConfig, predictions: dict[str, Any], comparison: Any
) -> dict[str, Any]:
    """``summary.json``'s ``predicted_vs_measured``: the prediction's settings and the rows."""
    return {
        "settings": {
            "n_views": cfg.predict_views or cfg.views.n_views,
            "max_nodes": cfg.predict_nodes,
            "n_episodes_simulated": cfg.predict_episodes,
            "ties": "split",
            "seconds": {exp: p.seconds for exp, p in predictions.items()},
        },
        "comparison": comparison,
    }


def _write_figures(
    out: Path,
    cfg: PolyhedraConfig,
    curves: list[dict[str, Any]],
    predicted: list[dict[str, Any]],
    measured: list[dict[str, Any]],
    renders: tuple[Any, Any, str],
    fig_ss: np.random.SeedSequence,
) -> tuple[list[Path], Any]:
    """Figures 4a/4b, the example features and predicted vs measured; returns their paths
    and the examples' description for ``summary.json``."""
    clean, templates, detector = renders
    figs = [
        figures.plot_curves(
            curves,
            "4a",
            "correct_correspondences",
            "Cube vs tetrahedron: correct feature correspondences (mean ± 1 sd)",
            out / "fig_4a_correspondences.png",
        ),
        figures.plot_curves(
            curves,
            "4a",
            "accuracy",
            "Cube vs tetrahedron: accuracy (mean ± 1 sd)",
            out / "fig_4a_accuracy.png",
        ),
        figures.plot_curves(
            curves,
            "4b",
            "accuracy",
            "Five platonic solids: accuracy (mean ± 1 sd)",
            out / "fig_4b_accuracy.png",
        ),
    ]
    ex_path, examples = figures.plot_examples(
        cfg,
        clean,
        templates,
        detector,
        np.random.default_rng(fig_ss),
        out / "examples_features.png",
    )
    figs.append(ex_path)
    figs.append(
        pv.plot_predicted_vs_measured(
            predicted,
            measured,
            out / "fig_predicted_vs_measured.png",
            title="Predicted by the learned model (dashed) and measured on the test renders "
            "(solid): accuracy, ties split",
            ylabel="accuracy",
            policies=[p for p in _PREDICTED_FIGURE if any(r["policy"] == p for r in predicted)],
            max_views=cfg.predict_views or cfg.views.n_views,
            bounds=(-0.02, 1.02),
        )
    )
    return figs, examples


def _alpha_arg(text: str) -> float | str:
    """``--alpha``: ``cv`` or a positive number."""
    if text == "cv":
        return text
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number > 0 or 'cv', got {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"expected a number > 0 or 'cv', got {text!r}")
    return value


#: The policies of the predicted-vs-measured figure (the rest are in ``summary.json``).
_PREDICTED_FIGURE = ("random", "score-adaptive", "ig-nonadaptive", "ig-adaptive", "lookahead-2")


def _model_checks(
    train: Any,
    test: Any,
    fits: dict[str, Any],
    tests: dict[str, Any],
    predictions: dict[str, evaluation.Prediction],
    cfg: PolyhedraConfig,
    jobs: list[tuple[str, str]],
    seed: int,
) -> dict[str, Any]:
    """:mod:`~activeclass.experiments.polyhedra.checks` on this run's renders: the views'
    dependence given the class (test and training renders), the five-class model's
    calibration on the test renders, the training-vs-test shift per cell, and the adaptivity
    gap predicted, in the test world and measured."""
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 23, 7]))
    cv_fits = {
        "4a": fit_observation_model(train.subset(TWO_CLASSES), alpha="cv"),
        "4b": fit_observation_model(train, alpha="cv"),
    }
    out: dict[str, Any] = {
        "alpha": {exp: fit.alpha for exp, fit in fits.items()},
        "dependence": {
            "test": checks.dependence(test, n_permutations=cfg.check_permutations, rng=rng),
            "train": checks.dependence(train, n_permutations=cfg.check_permutations, rng=rng),
        },
        "calibration": checks.calibration(fits["4b"], test),
        # the same model with the smoothing chosen on the training renders, for comparison
        "calibration_cv_alpha": checks.calibration(cv_fits["4b"], test),
        "shift": checks.shift(train, test, rng=rng),
        "adaptivity_gap": {},
    }
    for exp in ("4a", "4b"):
        objs = [obj for e, obj in jobs if e == exp]
        pred = predictions[exp]
        out["adaptivity_gap"][exp] = checks.adaptivity_gap(
            pred.problem,
            tests[exp],
            objs,
            policies=pred.policies,
            seed=seed,
            worlds={"predicted_alpha_cv": cv_fits[exp].likelihood},
        )
    return out


# --------------------------------------------------------------------------- the paper's claims

_POLICY_NOTES = {
    "score-nonadaptive": " (the paper's objective: expected correct minus false correspondences)",
    "score-oracle": " (knows the true class: a bound, not a planner)",
}


class PolyhedraExperiment(Experiment):
    """Section 5.1 as an :class:`~activeclass.experiments.protocol.Experiment`."""

    name: ClassVar[str] = "polyhedra"
    title: ClassVar[str] = "Platonic solids in depth maps (Section 5.1)"
    config_type: ClassVar[type] = PolyhedraConfig
    claims_checked: ClassVar[tuple[Claim, ...]] = (
        Claim(
            "correspondence-gain",
            "Information gain view selection gives as much as a 35% increase in correct feature "
            "correspondences over random views, with limited views (cube vs tetrahedron, 24 "
            "views).",
        ),
        Claim(
            "two-class-adaptivity",
            "With two classes, adaptive view selection does not provide much benefit over the "
            "non-adaptive technique (small adaptivity gap).",
        ),
        Claim(
            "five-class-adaptivity",
            "With five classes, the adaptive policy outperforms random and non-adaptive "
            "selection the majority of the time, particularly for the tetrahedron (not at all "
            "data points).",
        ),
        Claim("detector", "Features are SURF (OpenCV)."),
    )

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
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
            "--n-test", type=int, default=None, help="noisy test renders (instances) per object"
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
        parser.add_argument(
            "--alpha",
            type=_alpha_arg,
            default=None,
            metavar="ALPHA",
            help="smoothing of the learned confusion model: a number > 0 (default 1.0), or cv "
            "(chosen by leave-one-render-out log-likelihood on the training renders)",
        )
        parser.add_argument(
            "--no-extras",
            dest="extras",
            action="store_const",
            const=False,
            default=None,
            help="skip ec2 and lookahead-2",
        )

    def run(self, ctx: RunContext, config: Any) -> Mapping[str, Any]:
        _run(
            ctx.out,
            config,
            quick=ctx.quick,
            seed=ctx.seed,
            cache_dir=ctx.cache_dir,
            progress=ctx.progress,
            timer=ctx.timer,
        )
        doc: dict[str, Any] = json.loads((ctx.out / "summary.json").read_text(encoding="utf-8"))
        return doc

    def describe(self, summary: Mapping[str, Any]) -> list[str]:
        head = summary.get("headline", {})
        lines = [f"detector: {get_in(head, 'detector')}"]
        for pol, g in (get_in(head, "gain_over_random_correct_correspondences") or {}).items():
            p = g["pooled"]
            lines.append(
                f"4a {pol}: best gain over random in correct correspondences "
                f"{fmt(p['best_relative_gain'], pct=True, signed=True, digits=1)} at "
                f"{p['at_n_views']} views"
            )
        for exp, per_obj in (get_in(head, "accuracy") or {}).items():
            for obj, per_pol in per_obj.items():
                cells = ", ".join(
                    f"{pol} {fmt(a.get('3_views'), digits=2)}/{fmt(a.get('6_views'), digits=2)}"
                    for pol, a in per_pol.items()
                )
                lines.append(f"{exp} {obj} accuracy at 3/6 views: {cells}")
        tie = get_in(head, "predicted_vs_measured", "five_class_tie") or {}
        if "all classes" in tie:
            v = tie["all classes"]
            lines.append(
                f"4b ig-adaptive - ig-nonadaptive accuracy at {tie['n_views']} views, every "
                f"class: predicted {fmt(v['predicted'], digits=3, signed=True)}, test world "
                f"{fmt(v['test_world'], digits=3, signed=True)}, measured "
                f"{fmt(v['measured'], digits=3, signed=True)} (s.e. "
                f"{fmt(v['measured_se'], digits=3)})"
            )
        return lines

    def claims(self, summary: Mapping[str, Any]) -> list[ClaimRow]:
        head = summary.get("headline", {})
        rows: list[ClaimRow] = []
        gain = self.claim("correspondence-gain")
        for pol, g in (get_in(head, "gain_over_random_correct_correspondences") or {}).items():
            p = get_in(g, "pooled")
            if p is None:
                continue
            best = get_in(p, "best_relative_gain")
            if pol == "score-nonadaptive" and isinstance(best, (int, float)):
                verdict = (
                    "reproduced" if best >= 0.35 else "partly" if best > 0 else "not reproduced"
                )
            else:
                verdict = "not comparable"
            rows.append(
                ClaimRow(
                    claim=gain.key,
                    what=f"correct feature correspondences vs random, {pol}"
                    f"{_POLICY_NOTES.get(pol, '')} (cube vs tetrahedron, pooled)",
                    paper="up to +35% with limited views (information gain)",
                    ours=f"best {fmt(best, pct=True, signed=True)} at "
                    f"{fmt(get_in(p, 'at_n_views'))} views; "
                    f"{fmt(get_in(p, 'relative_gain_at_3'), pct=True, signed=True)} at 3 views, "
                    f"{fmt(get_in(p, 'relative_gain_at_6'), pct=True, signed=True)} at 6",
                    verdict=verdict,
                )
            )
        for exp, key, what, paper in (
            ("4a", "two-class-adaptivity", "ig-adaptive vs ig-nonadaptive, two classes "
             "(accuracy)", "little benefit"),
            ("4b", "five-class-adaptivity", "ig-adaptive vs ig-nonadaptive, five classes "
             "(accuracy)", "adaptive ahead most of the time, especially for the tetrahedron"),
        ):  # fmt: skip
            ahead = get_in(head, f"adaptive_ahead_{exp}") or {}
            cells = [
                f"{obj}: adaptive ahead at "
                f"{fmt(get_in(a, 'fraction_adaptive_gt_nonadaptive'), pct=True)} and behind at "
                f"{fmt(get_in(a, 'fraction_adaptive_lt_nonadaptive'), pct=True)} of the view "
                "counts, mean accuracy gap "
                f"{fmt(get_in(a, 'mean_gap_adaptive_minus_nonadaptive'), signed=True, digits=3)}"
                for obj, a in ahead.items()
            ]
            if not ahead:
                continue
            if exp == "4a":
                gap = max(abs(a["mean_gap_adaptive_minus_nonadaptive"]) for a in ahead.values())
                verdict = "reproduced" if gap < 0.02 else "not reproduced"
            else:
                wins = [a["fraction_adaptive_gt_nonadaptive"] > 0.5 for a in ahead.values()]
                verdict = "reproduced" if all(wins) else "partly" if any(wins) else "not reproduced"
            rows.append(
                ClaimRow(
                    claim=key,
                    what=what,
                    paper=paper,
                    ours="; ".join(cells),
                    verdict=verdict,
                )
            )
        det = get_in(head, "detector")
        if det is not None:
            rows.append(
                ClaimRow(
                    claim="detector",
                    what="feature detector",
                    paper="SURF (OpenCV)",
                    ours=str(det),
                    verdict="reproduced" if det == "surf" else "not comparable",
                )
            )
        return rows
