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
    "DetectionResult",
    "OrderingResult",
    "ordering_policies",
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
    P = ac.policies
    pols = ordering_policies(ordering.predicted, data.test.poses, ordering.target_position)
    pols += [
        P.GreedyInformationGain(adaptive=True),
        P.GreedyExpectedLoss(),
        P.CostAware(),
        P.PathRecedingHorizon(settings.path_horizon),
    ]
    stop = ac.stopping.ExpectedLossBelow(settings.loss_threshold) | ac.stopping.MaxViews(
        problem.n_views
    )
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
