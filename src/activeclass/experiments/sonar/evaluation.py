"""The sonar experiment through :func:`activeclass.evaluate`: the paper's orderings (part 1)
and the planners on the detection problem (part 2)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

import activeclass as ac
from activeclass.errors import InvalidProblem
from activeclass.experiments.protocol import StageTimer
from activeclass.experiments.sonar.config import HEADLINE_TARGETS, SonarSettings
from activeclass.experiments.sonar.data import SonarDataset, SonarExperimentData
from activeclass.experiments.sonar.pipeline import (
    PoseKernelRegressor,
    ThresholdResult,
    correct_target_pixels,
    learn_threshold,
    view_angles,
    views_to_reach,
)
from activeclass.experiments.sonar.problem import (
    build_detection_problem,
    outcome_bins,
    target_position,
    train_counts,
)
from activeclass.report import curves_from_frame
from activeclass.report import views_to_reach as report_views_to_reach

__all__ = [
    "NOT_PREDICTED",
    "DetectionResult",
    "OrderingResult",
    "SonarPrediction",
    "detection_policies",
    "detection_stop",
    "ordering_policies",
    "predict_sonar",
    "run_detection",
    "run_orderings",
]


# -- part 1: orderings --------------------------------------------------------------------


@dataclass(frozen=True, eq=False)  # holds arrays: compare by identity
class OrderingResult:
    """Outcome of the paper's ordering experiment.

    Attributes
    ----------
    threshold : ThresholdResult
    regressor : PoseKernelRegressor
    predicted : ndarray of shape (M,)
        Predicted informativeness of each test frame.
    correct : ndarray of shape (M,)
        Correctly classified target pixels of each test frame.
    labelled : ndarray of shape (M,)
        Labelled target pixels of each test frame.
    target_position : ndarray of shape (3,) or None
    curves : list of dict
        :func:`activeclass.report.curves_from_frame` curves of the cumulative correct target
        pixels against the number of views (0..M), one per ordering.
    views_to_target : dict
        Target name -> ordering -> views for the mean curve to reach it (None if never).
    targets : dict
        Target name -> pixel count.
    random_views_sd : dict
        Target name -> standard deviation over random orderings of the views each needed.
    table : pandas.DataFrame
        The harness's table.
    """

    threshold: ThresholdResult
    regressor: PoseKernelRegressor
    predicted: np.ndarray
    correct: np.ndarray
    labelled: np.ndarray
    target_position: np.ndarray | None
    curves: list[dict[str, Any]]
    views_to_target: dict[str, dict[str, float | None]]
    targets: dict[str, float]
    random_views_sd: dict[str, float | None]
    table: pd.DataFrame = field(repr=False)


def ordering_policies(
    predicted: np.ndarray, poses: np.ndarray, target: np.ndarray | None
) -> list[ac.policies.Policy]:
    """The orderings compared (:data:`~.config.ORDERING_POLICIES`): by predicted
    informativeness, random, as recorded and, with a target position, by distance and angle."""
    P = ac.policies
    pols: list[ac.policies.Policy] = [
        P.SortedBy(predicted, descending=True, name="predicted-informativeness"),
        P.Random(),
        P.FixedOrder(name="initial"),
    ]
    if target is not None:
        dist = np.linalg.norm(poses[:, :3] - target, axis=1)
        pols.append(P.SortedBy(dist, descending=False, name="min-distance"))
        pols.append(P.SortedBy(view_angles(poses, target), descending=True, name="max-angle"))
    return pols


def run_orderings(
    data: SonarExperimentData,
    settings: SonarSettings,
    *,
    seed: int,
    timer: StageTimer | None = None,
) -> tuple[OrderingResult, ac.Problem]:
    """Part 1: threshold, prediction and the orderings through :func:`activeclass.evaluate`.

    ``timer`` (optional) charges the threshold, the pose regression and the detection
    problem's likelihoods to ``rendering_and_features`` and the orderings to ``planning``.
    """
    if data.train.masks is None or data.test.masks is None:
        raise InvalidProblem("the ordering experiment needs masks on train and test frames")
    timer = StageTimer() if timer is None else timer
    with timer.timed("rendering_and_features", "threshold_and_pose_kernel"):
        thr = learn_threshold(data.train.images, data.train.masks)
        values = train_counts(data.train, thr.threshold, settings.count)
        reg = PoseKernelRegressor.fit(data.train.poses, values)
        predicted = reg.predict(data.test.poses)
        correct = correct_target_pixels(data.test.images, data.test.masks, thr.threshold)
        labelled = data.test.masks.sum(axis=(1, 2))
        target = target_position(data)
        problem = build_detection_problem(data, thr.threshold, reg, settings)
        m = data.test.n_frames
        obs = outcome_bins(data.test.images, thr.threshold, settings.outcome_edges)[None, :]
    with timer.timed("planning", "orderings"):
        df = ac.evaluate(
            problem,
            ordering_policies(predicted, data.test.poses, target),
            max_views=m,
            rng=seed,
            hypotheses=[1],
            observations=obs,
            metrics={"correct_pixels": correct[None, :].astype(float)},
            random_orderings=settings.n_random,
        )
    curve_list = curves_from_frame(
        df,
        "correct_pixels",
        experiment="sonar",
        test_object=data.source,
        label="correct_target_pixels",
    )
    total = float(correct.sum())
    targets = {k: (v if k == "15_pixels" else v * total) for k, v in HEADLINE_TARGETS.items()}
    vt: dict[str, dict[str, float | None]] = {}
    rsd: dict[str, float | None] = {}
    rand = df[(df["policy"] == "random") & (df["step"] >= 1)].pivot(
        index="episode", columns="step", values="correct_pixels"
    )
    for tname, tval in targets.items():
        row: dict[str, float | None] = {}
        for c in curve_list:
            v = report_views_to_reach(c, tval) if tval > 0 else None
            row[c["policy"]] = None if v is None else float(v)
        vt[tname] = row
        per = views_to_reach(rand.to_numpy(dtype=float), tval) if tval > 0 else np.array([np.nan])
        rsd[tname] = float(np.nanstd(per)) if np.isfinite(per).any() else None
    res = OrderingResult(
        threshold=thr,
        regressor=reg,
        predicted=predicted,
        correct=correct,
        labelled=labelled,
        target_position=target,
        curves=curve_list,
        views_to_target=vt,
        targets=targets,
        random_views_sd=rsd,
        table=df,
    )
    return res, problem


# -- part 2: detection --------------------------------------------------------------------


@dataclass(frozen=True, eq=False)  # holds arrays: compare by identity
class DetectionResult:
    """Outcome of the detection problem per policy.

    Attributes
    ----------
    summary : pandas.DataFrame
        One row per policy: mean views, mean travel cost (m), error rate, miss rate, false
        alarm rate, mean realized loss, over all instances (and random episodes).
    n_present, n_absent : int
        Test instances of each class.
    table : pandas.DataFrame
    """

    summary: pd.DataFrame
    n_present: int
    n_absent: int
    table: pd.DataFrame = field(repr=False)


def detection_policies(
    ordering: OrderingResult, poses: np.ndarray, settings: SonarSettings
) -> list[ac.policies.Policy]:
    """Part 2's policies: the orderings, then the planners."""
    P = ac.policies
    return [
        *ordering_policies(ordering.predicted, poses, ordering.target_position),
        P.GreedyInformationGain(adaptive=True),
        P.GreedyExpectedLoss(),
        P.CostAware(),
        P.PathRecedingHorizon(settings.path_horizon),
    ]


def detection_stop(problem: ac.Problem, settings: SonarSettings) -> ac.stopping.StopRule:
    """Part 2's stop rule: expected loss at most ``loss_threshold``, or every view taken."""
    return ac.stopping.ExpectedLossBelow(settings.loss_threshold) | ac.stopping.MaxViews(
        problem.n_views
    )


def run_detection(
    data: SonarExperimentData,
    problem: ac.Problem,
    ordering: OrderingResult,
    settings: SonarSettings,
    *,
    seed: int,
) -> DetectionResult:
    """Part 2: planners and orderings on "explosive present?" with travel costs."""
    thr = ordering.threshold.threshold
    present: list[SonarDataset] = [data.test, *data.test_repeats]
    absent: list[SonarDataset] = list(data.clean_test)
    if not absent:
        raise InvalidProblem("the detection experiment needs clean-test passes (target absent)")
    obs = np.stack([outcome_bins(d.images, thr, settings.outcome_edges) for d in present + absent])
    hyp = np.r_[np.ones(len(present), int), np.zeros(len(absent), int)]
    pols = detection_policies(ordering, data.test.poses, settings)
    stop = detection_stop(problem, settings)
    df = ac.evaluate(
        problem,
        pols,
        stop=stop,
        rng=seed,
        hypotheses=hyp,
        observations=obs,
        random_orderings=max(settings.n_random, len(hyp)),
    )
    last = df.sort_values("step", kind="stable").groupby(["policy", "episode"], sort=False).tail(1)
    rows: list[dict[str, Any]] = []
    for name in [p.name for p in pols]:
        g = last[last["policy"] == name]
        pres = g["hypothesis"] == 1
        rows.append(
            {
                "policy": name,
                "episodes": len(g),
                "mean_views": float(g["step"].mean()),
                "mean_travel_m": float(g["cost"].mean()),
                "error_rate": float(1.0 - g["correct"].mean()),
                "miss_rate": float((g.loc[pres, "decision"] == 0).mean()) if pres.any() else None,
                "false_alarm_rate": float((g.loc[~pres, "decision"] == 1).mean())
                if (~pres).any()
                else None,
                "mean_loss": float(g["loss"].mean()),
            }
        )
    return DetectionResult(
        summary=pd.DataFrame(rows), n_present=len(present), n_absent=len(absent), table=df
    )


# -- the model's prediction beside the measurement (issue 23 item 7) ----------------------


@dataclass(frozen=True)
class SonarPrediction:
    """The learned model's prediction of both parts, beside what the test passes measured.

    Attributes
    ----------
    predicted, measured : list of dict
        :func:`activeclass.experiments.predicted.predict_curves` and
        :func:`~activeclass.experiments.predicted.measured_curves` records: part 1
        (``experiment="sonar-orderings"``) the cumulative correct target pixels per ordering,
        predicted from the pose-kernel regressor's per-frame prediction (the planners'
        informativeness model) and the detection problem's outcome law; part 2
        (``experiment="sonar-detection"``, test objects ``present``/``absent``) accuracy and
        views taken under the detection stop rule, predicted by simulating the planners on
        the detection problem's own outcomes.
    comparison : list of dict
        :func:`~activeclass.experiments.predicted.compare` of the two.
    headline : dict
        Views to each target per ordering, and per detection policy the error rate and mean
        views after stopping, predicted and measured.
    settings : dict
        Episodes simulated per part.
    """

    predicted: list[dict[str, Any]] = field(repr=False)
    measured: list[dict[str, Any]] = field(repr=False)
    comparison: list[dict[str, Any]] = field(repr=False)
    headline: dict[str, Any]
    settings: dict[str, Any]


#: Detection policies whose prediction is not simulated, with the reason (measured on the
#: tiny settings: 19 of the 20 s the prediction took, against 0.6 s for the whole replay).
NOT_PREDICTED = {"path-rh": "its per-episode path search makes the simulation ~30x the replay"}


def predict_sonar(
    data: SonarExperimentData,
    ordering: OrderingResult,
    problem: ac.Problem,
    detection: DetectionResult | None,
    settings: SonarSettings,
    *,
    seed: int,
    detection_episodes: int = 25,
) -> SonarPrediction:
    """The model's predicted curves of part 1 (and of part 2 when it ran) beside the measured ones.

    Part 1's prediction is of correct target pixels: the orderings' own pose-kernel
    prediction, which by default (``settings.count == "labelled"``) is of labelled pixels and
    is then scaled by the fraction of the training frames' labelled pixels classified
    correctly.

    Part 1's measured standard error is over the random orderings of the one test pass (the
    fixed orderings have none): there is one test instance, so no error over test data can be
    estimated. Part 2's is clustered by test pass.
    """
    from activeclass.experiments.predicted import compare, measured_curves, predict_curves

    m = problem.n_views
    pols = ordering_policies(ordering.predicted, data.test.poses, ordering.target_position)
    # the orderings rank frames by ``settings.count``; the measured metric is *correct* target
    # pixels, so a labelled-pixel prediction is scaled by the training frames' fraction of
    # labelled pixels classified correctly (training data only). A pose-kernel regression of
    # the correct pixels themselves over-smooths their few non-zero frames (quick settings,
    # seed 0: 7 px predicted over the test pass, where it has 275 and this scaling gives 196).
    per_frame = np.asarray(ordering.predicted, dtype=float)
    if settings.count != "correct":
        correct = train_counts(data.train, ordering.threshold.threshold, "correct").sum()
        labelled = train_counts(data.train, ordering.threshold.threshold, "labelled").sum()
        per_frame = per_frame * (correct / labelled if labelled > 0 else 0.0)
    metric = np.stack([np.zeros(m), per_frame])  # (N, M)
    predicted = predict_curves(
        problem,
        pols,
        experiment="sonar-orderings",
        max_views=m,
        test_objects={"present": 1},
        metrics={"correct_target_pixels": metric},
        quantities=(),
        max_nodes=1,  # the pixel metric does not depend on outcomes: simulate every depth
        n_episodes=settings.n_random,
        rng=seed,
    )
    table = ordering.table.drop(columns=["instance"], errors="ignore")  # se over orderings
    measured = measured_curves(
        table.rename(columns={"correct_pixels": "correct_target_pixels"}),
        "correct_target_pixels",
        experiment="sonar-orderings",
        test_object="present",
    )
    head: dict[str, Any] = {"views_to_target": {}}
    for tname, tval in ordering.targets.items():
        row = {}
        for p in predicted:
            meas = next(c for c in measured if c["policy"] == p["policy"])
            row[p["policy"]] = {
                "predicted": report_views_to_reach(p, tval) if tval > 0 else None,
                "measured": report_views_to_reach(meas, tval) if tval > 0 else None,
            }
        head["views_to_target"][tname] = row
    n_det = 0
    if detection is not None:
        det_pred, det_meas, head["detection"] = _predict_detection(
            data, ordering, problem, detection, settings, seed, detection_episodes
        )
        n_det = detection_episodes
        predicted += det_pred
        measured += det_meas
    return SonarPrediction(
        predicted=predicted,
        measured=measured,
        comparison=compare(predicted, measured),
        headline=head,
        settings={
            "orderings_episodes_simulated": settings.n_random,
            "detection_episodes_simulated_per_class": n_det,
            "not_predicted": [f"{k}: {v}" for k, v in NOT_PREDICTED.items()],
        },
    )


def _predict_detection(
    data: SonarExperimentData,
    ordering: OrderingResult,
    problem: ac.Problem,
    detection: DetectionResult,
    settings: SonarSettings,
    seed: int,
    detection_episodes: int,
) -> tuple[list[dict[str, Any]], list[dict[str, Any]], dict[str, Any]]:
    """Part 2: the detection policies' predicted error rate and views under the stop rule,
    the measured curves, and the headline per policy and class."""
    from activeclass.experiments.predicted import measured_curves, predict_curves

    m = problem.n_views
    df = detection.table
    names = list(dict.fromkeys(df["policy"]))
    det_pols = [
        p
        for p in detection_policies(ordering, data.test.poses, settings)
        if p.name in names and p.name not in NOT_PREDICTED
    ]
    det_pred = predict_curves(
        problem,
        det_pols,
        experiment="sonar-detection",
        max_views=m,
        test_objects={"present": 1, "absent": 0},
        quantities=("accuracy", "views"),
        stop=detection_stop(problem, settings),
        n_episodes=detection_episodes,
        rng=seed,
    )
    det_meas = []
    for obj, h in (("present", 1), ("absent", 0)):
        sub = df[df["hypothesis"] == h].assign(accuracy=lambda d: d["correct"].astype(float))
        sub = sub.assign(views=sub["step"].astype(float))
        for col in ("accuracy", "views"):
            det_meas += measured_curves(
                sub, col, experiment="sonar-detection", test_object=obj, steps=range(m + 1)
            )
    det_head: dict[str, Any] = {}
    for p in det_pred:
        meas = next(
            c
            for c in det_meas
            if (c["test_object"], c["policy"], c["metric"])
            == (p["test_object"], p["policy"], p["metric"].removeprefix("predicted_"))
        )
        q = p["metric"].removeprefix("predicted_")
        key = "error_rate" if q == "accuracy" else "mean_views"
        val = (lambda x: 1.0 - x) if q == "accuracy" else (lambda x: x)
        det_head.setdefault(p["policy"], {}).setdefault(p["test_object"], {})[key] = {
            "predicted": val(p["mean"][-1]),
            "predicted_se": p["se"][-1],
            "measured": val(meas["mean"][-1]),
            "measured_se": meas["se"][-1],
        }
    return det_pred, det_meas, det_head
