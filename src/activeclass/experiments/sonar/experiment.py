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
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pandas as pd

import activeclass as ac
from activeclass.errors import InvalidArgument, InvalidProblem
from activeclass.experiments.protocol import (
    Claim,
    ClaimRow,
    Experiment,
    RunContext,
    StageTimer,
    get_in,
)
from activeclass.experiments.sonar.data import (
    SonarDataset,
    SonarExperimentData,
    estimate_target_position,
    make_experiment_data,
)
from activeclass.experiments.sonar.pipeline import (
    PoseKernelRegressor,
    ThresholdResult,
    correct_target_pixels,
    learn_threshold,
    pose_sq_distances,
    view_angles,
    views_to_reach,
)
from activeclass.experiments.sonar.simulator import SonarConfig
from activeclass.report import curves_from_frame, fmt
from activeclass.report import views_to_reach as report_views_to_reach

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

#: The orderings compared, by name (see :data:`~activeclass.experiments.sonar.pipeline.ORDERING_NAMES`).
ORDERING_POLICIES = ("predicted-informativeness", "random", "initial", "min-distance", "max-angle")
HEADLINE_TARGETS = {"15_pixels": 15.0, "25_percent": 0.25, "50_percent": 0.5}
"""Fixed before any result was seen: 15 pixels (the paper's figure) and 25% / 50% of all
correctly classified target pixels in the test set."""


@dataclass(frozen=True)
class SonarSettings:
    """Sizes and constants of one run.

    Parameters
    ----------
    config : SonarConfig
    n_train, n_test : int
        Frames in the training and test passes (paper: 100 and 75).
    n_random : int
        Random orderings (paper: 100).
    count : {"labelled", "correct"}
        What the kernel regressor averages: the training frames' labelled target pixels
        (the paper) or their correctly classified target pixels.
    n_test_repeats, n_clean_test : int
        Extra target-present passes and target-absent passes over the test poses
        (detection instances: ``1 + n_test_repeats`` present, ``n_clean_test`` absent).
    outcome_edges : tuple of int
        Bin edges of the above-threshold pixel count that forms a frame's outcome:
        outcome ``k`` is ``edges[k-1] <= count < edges[k]``.
    prior_present : float
        Prior probability that the explosive is present.
    miss_cost, false_alarm_cost : float
        Loss of declaring "clear" when present, and "explosive" when absent.
    loss_threshold : float
        ``tau`` of the ``ExpectedLossBelow`` stopping rule.
    path_horizon : float
        Travel horizon (m) of the receding-horizon path planner.
    laplace : float
        Pseudo-count added to every outcome bin of the target-absent histogram.
    max_visibility : float
        Cap on the predicted probability that the target is in view at a test pose.
    """

    config: SonarConfig = field(default_factory=SonarConfig)
    n_train: int = 100
    n_test: int = 75
    n_random: int = 100
    count: str = "labelled"
    n_test_repeats: int = 5
    n_clean_test: int = 6
    outcome_edges: tuple[int, ...] = (1, 3, 10, 30)
    prior_present: float = 0.5
    miss_cost: float = 20.0
    false_alarm_cost: float = 1.0
    loss_threshold: float = 0.05
    path_horizon: float = 3.0
    laplace: float = 0.5
    max_visibility: float = 0.95

    def __post_init__(self) -> None:
        if self.count not in ("labelled", "correct"):
            raise InvalidArgument(f"count must be 'labelled' or 'correct', got {self.count!r}")
        if list(self.outcome_edges) != sorted(set(self.outcome_edges)) or not self.outcome_edges:
            raise InvalidProblem(
                f"outcome_edges must be strictly increasing, got {self.outcome_edges!r}"
            )
        if not 0 < self.prior_present < 1:
            raise InvalidProblem(f"prior_present must be in (0, 1), got {self.prior_present!r}")

    @classmethod
    def quick(cls) -> SonarSettings:
        """Paper-sized passes, fewer detection instances (well under 2 minutes)."""
        return cls(n_test_repeats=1, n_clean_test=2)

    @classmethod
    def tiny(cls) -> SonarSettings:
        """A coarse sonar and short passes, for tests (seconds)."""
        cfg = SonarConfig(n_beams=48, n_range_bins=256, n_elevation_rays=512, n_azimuth_rays=1)
        return cls(config=cfg, n_train=40, n_test=30, n_random=10, n_test_repeats=1, n_clean_test=1)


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
        red[tname] = [_reduction(r.views_to_target[tname]) for r in per]
    return {
        "seeds": list(seeds),
        "views_to_target": vt,
        "reduction_vs_random": red,
        "total_correct_target_pixels": [int(r.correct.sum()) for r in per],
    }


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


def outcome_bins(images: np.ndarray, threshold: float, edges: tuple[int, ...]) -> np.ndarray:
    """Per frame, the bin of its above-threshold pixel count, shape (n_frames,), int."""
    n = (np.asarray(images) > threshold).sum(axis=(1, 2))
    return np.searchsorted(np.asarray(edges), n, side="right").astype(np.intp)


def _train_counts(train: SonarDataset, threshold: float, count: str) -> np.ndarray:
    """Per training frame, its ``count`` (``"labelled"`` or ``"correct"``) target pixels (float)."""
    if train.masks is None:
        raise InvalidProblem("train.masks: needed to count the target pixels, got None")
    if count == "labelled":
        return train.masks.sum(axis=(1, 2)).astype(float)
    return correct_target_pixels(train.images, train.masks, threshold).astype(float)


def _target_position(data: SonarExperimentData) -> np.ndarray | None:
    if data.target_position is not None:
        return np.asarray(data.target_position, dtype=float)
    if data.config is None or data.train.masks is None or not data.train.masks.any():
        return None
    return estimate_target_position(data.train, data.config)


def _arc_length(poses: np.ndarray) -> np.ndarray:
    return np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(poses[:, :3], axis=0), axis=1))]


def build_detection_problem(
    data: SonarExperimentData,
    threshold: float,
    regressor: PoseKernelRegressor,
    settings: SonarSettings,
) -> ac.Problem:
    """The "explosive present?" problem over the test views.

    ``likelihood[m, o, 0]`` (absent) is the histogram of outcomes over the clean-hull
    training pass (or, without one, over the training frames whose mask is empty), plus
    ``laplace`` per bin, the same for every view. ``likelihood[m, o, 1]`` (present) is
    ``q_m P(o | in view) + (1 - q_m) P(o | absent)``: ``q_m`` is the squared-exponential
    kernel average (the regressor's bandwidths) of "the mask is not empty" over the training
    frames around test pose ``m`` (capped at ``max_visibility``) and ``P(o | in view)`` the
    histogram of the training frames that see the target. Travel costs are distances along
    the test trajectory; the first view costs its distance from the pass's start.
    """
    edges = settings.outcome_edges
    n_out = len(edges) + 1
    test_poses = data.test.poses
    m = test_poses.shape[0]

    train_out = outcome_bins(data.train.images, threshold, edges)
    if data.clean_train is not None:
        clean_out = outcome_bins(data.clean_train.images, threshold, edges)
    else:
        if data.train.masks is None:
            raise InvalidProblem("detection needs train masks or a clean-train pass")
        empty = ~data.train.masks.any(axis=(1, 2))
        if not empty.any():
            raise InvalidProblem("detection needs a clean-train pass or target-free train frames")
        clean_out = train_out[empty]
    # Absent: false detections on bare plating do not depend on the pose; pool the frames.
    hist = np.bincount(clean_out, minlength=n_out) + settings.laplace
    absent_p = hist / hist.sum()
    absent = np.tile(absent_p, (m, 1))
    # Present: a mixture. With probability q_m the target is in view at test pose m (the
    # kernel average of "mask not empty" over the training frames, the regressor's
    # bandwidths), and the outcome follows the pooled histogram of the training frames that
    # see it; otherwise the frame is like a clean-hull frame. The mixture keeps every
    # likelihood ratio on the right side of 1: more detections are never evidence of absence,
    # and a view the training data says nothing about tells little.
    if data.train.masks is None:
        raise InvalidProblem("detection needs train masks (which frames see the target)")
    visible = data.train.masks.any(axis=(1, 2))
    if not visible.any():
        raise InvalidProblem("detection needs training frames that see the target; none do")
    hv = np.bincount(train_out[visible], minlength=n_out) + settings.laplace
    visible_p = hv / hv.sum()
    sq = pose_sq_distances(
        test_poses, data.train.poses, regressor.position_scale, regressor.heading_scale
    )
    logw = -0.5 * sq
    w = np.exp(logw - logw.max(axis=1, keepdims=True))
    q = np.clip((w @ visible) / w.sum(axis=1), 0.0, settings.max_visibility)
    present = q[:, None] * visible_p + (1 - q[:, None]) * absent_p
    likelihood = np.stack([absent, present], axis=-1)  # (M, O, 2)
    s = _arc_length(test_poses)
    costs = np.abs(s[:, None] - s[None, :])
    loss = np.array([[0.0, settings.miss_cost], [settings.false_alarm_cost, 0.0]])
    return ac.Problem(
        likelihood,
        prior=[1 - settings.prior_present, settings.prior_present],
        costs=costs,
        start_costs=s,
        loss=loss,
        hypotheses=["absent", "present"],
        decisions=["clear", "explosive"],
        views=[f"frame-{int(f)}" for f in data.test.frame_ids],
    )


def _ordering_policies(
    predicted: np.ndarray, poses: np.ndarray, target: np.ndarray | None
) -> list[ac.policies.Policy]:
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
        values = _train_counts(data.train, thr.threshold, settings.count)
        reg = PoseKernelRegressor.fit(data.train.poses, values)
        predicted = reg.predict(data.test.poses)
        correct = correct_target_pixels(data.test.images, data.test.masks, thr.threshold)
        labelled = data.test.masks.sum(axis=(1, 2))
        target = _target_position(data)
        problem = build_detection_problem(data, thr.threshold, reg, settings)
        m = data.test.n_frames
        obs = outcome_bins(data.test.images, thr.threshold, settings.outcome_edges)[None, :]
    with timer.timed("planning", "orderings"):
        df = ac.evaluate(
            problem,
            _ordering_policies(predicted, data.test.poses, target),
            n_views=m,
            seed=seed,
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
    pols = _ordering_policies(ordering.predicted, data.test.poses, ordering.target_position)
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
        seed=seed,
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


def with_count(settings: SonarSettings, count: str) -> SonarSettings:
    """``settings`` with another ``count``."""
    return replace(settings, count=count)


# -- the runner -----------------------------------------------------------------------------


def _views_for(pred: np.ndarray, res: OrderingResult) -> dict[str, Any]:
    """Views to each headline target when the test frames are sorted by ``pred``."""
    cum = np.cumsum(res.correct[np.argsort(-np.asarray(pred), kind="stable")])
    out: dict[str, Any] = {}
    for tname, tval in res.targets.items():
        v = views_to_reach(cum, tval)[0] if tval > 0 else np.nan
        out[tname] = None if np.isnan(v) else float(v)
    out["spearman_predicted_vs_correct"] = _spearman(pred, res.correct)
    return out


def _alternative_count(
    data: SonarExperimentData, res: OrderingResult, settings: SonarSettings
) -> dict[str, Any]:
    """The predicted ordering when the regressor averages the other count (labelled vs
    correctly classified target pixels of the training frames)."""
    other = "correct" if settings.count == "labelled" else "labelled"
    if data.train.masks is None:
        return {}
    vals = _train_counts(data.train, res.threshold.threshold, other)
    reg = PoseKernelRegressor.fit(data.train.poses, vals)
    return {"count": other, **_views_for(reg.predict(data.test.poses), res)}


def _models_predictor(
    data: SonarExperimentData, res: OrderingResult, settings: SonarSettings
) -> dict[str, Any]:
    """The predicted ordering with :class:`activeclass.models.kernel.NadarayaWatson` (the
    feature-model package's estimator: one bandwidth over standardized pose dimensions, heading
    circular) in place of :class:`PoseKernelRegressor`; empty without training masks."""
    from activeclass.models.kernel import NadarayaWatson

    if data.train.masks is None:
        return {}
    vals = _train_counts(data.train, res.threshold.threshold, settings.count)
    nw = NadarayaWatson(circular=[3]).fit(data.train.poses, vals)
    pred = np.asarray(nw.predict(data.test.poses))
    return {
        "predictor": "activeclass.models.kernel.NadarayaWatson(circular=[3])",
        "bandwidth": float(nw.bandwidth_),
        **_views_for(pred, res),
    }


def _ranks(x: np.ndarray) -> np.ndarray:
    """Ranks with ties averaged (as scipy.stats.rankdata), without importing scipy.stats."""
    x = np.asarray(x, dtype=float)
    order = np.argsort(x, kind="stable")
    ranks = np.empty(x.size)
    ranks[order] = np.arange(1, x.size + 1)
    _, inv, counts = np.unique(x, return_inverse=True, return_counts=True)
    sums = np.bincount(inv, weights=ranks)
    return sums[inv] / counts[inv]


def _spearman(a: np.ndarray, b: np.ndarray) -> float | None:
    """Spearman rank correlation; None when either side is constant."""
    if np.ptp(a) == 0 or np.ptp(b) == 0:
        return None
    return float(np.corrcoef(_ranks(a), _ranks(b))[0, 1])


def _reduction(vt: dict[str, float | None]) -> float | None:
    r, p = vt.get("random"), vt.get("predicted-informativeness")
    if r is None or p is None or r == 0:
        return None
    return 1.0 - p / r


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
    ``detection.csv`` and ``summary.json``.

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
    import time

    from activeclass.experiments.sonar import figures
    from activeclass.experiments.sonar.data import read_log_dir
    from activeclass.report import write_summary

    t0 = time.perf_counter()
    timer = StageTimer() if timer is None else timer
    settings = settings or (SonarSettings.quick() if quick else SonarSettings())
    out = Path(out_dir) / "sonar"
    out.mkdir(parents=True, exist_ok=True)
    with timer.timed("rendering_and_features", "simulation"):
        if data_dir is not None:
            data = read_log_dir(data_dir)
        else:
            data = simulate_data(settings, rng=_data_rng(seed), progress=progress)
    t_data = time.perf_counter() - t0
    res, problem = run_orderings(data, settings, seed=seed, timer=timer)
    res.table.to_csv(out / "orderings.csv", index=False)

    with timer.timed("figures"):
        _ordering_figures(out, data, res, real=data_dir is not None)

    det: DetectionResult | None = None
    if data.clean_test:
        with timer.timed("planning", "detection"):
            det = run_detection(data, problem, res, settings, seed=seed)
        det.table.to_csv(out / "detection.csv", index=False)
        with timer.timed("figures"):
            figures.detection_figure(det.summary, out / "detection.png")

    with timer.timed("rendering_and_features", "alternative_predictors"):
        alternative_count = _alternative_count(data, res, settings)
        alternative_predictor = _models_predictor(data, res, settings)
    vt = res.views_to_target
    headline: dict[str, Any] = {
        "views_to_target": vt,
        "targets": res.targets,
        "reduction_vs_random": {k: _reduction(v) for k, v in vt.items()},
        "random_views_sd": res.random_views_sd,
        "total_correct_target_pixels": int(res.correct.sum()),
        "test_frames": int(data.test.n_frames),
        "test_frames_with_target": int((res.labelled > 0).sum()),
        "test_frames_with_correct_pixels": int((res.correct > 0).sum()),
        "threshold": res.threshold.threshold,
        "threshold_train_pixel_accuracy": res.threshold.accuracy,
        "kernel": {
            "count": settings.count,
            "position_scale_m": res.regressor.position_scale,
            "heading_scale_deg": float(np.rad2deg(res.regressor.heading_scale)),
            "loo_rmse": float(np.sqrt(res.regressor.cv_error)),
        },
        "spearman_predicted_vs_correct": _spearman(res.predicted, res.correct),
        "alternative_count": alternative_count,
        "alternative_predictor": alternative_predictor,
        "source": data.source,
    }
    if det is not None:
        headline["detection"] = {
            "n_present": det.n_present,
            "n_absent": det.n_absent,
            "loss": {"miss": settings.miss_cost, "false_alarm": settings.false_alarm_cost},
            "stop": f"ExpectedLossBelow({settings.loss_threshold}) | MaxViews(M)",
            "policies": det.summary.to_dict(orient="records"),
        }
    if repeats > 1 and data_dir is None:
        headline["across_seeds"] = across_seeds(
            settings, list(range(seed, seed + repeats)), known={seed: res}, timer=timer
        )
    cfg = data.config
    n_frames = (
        data.train.n_frames + data.test.n_frames + len(data.test_repeats) * data.test.n_frames
    )
    n_frames += sum(d.n_frames for d in data.clean_test)
    n_frames += 0 if data.clean_train is None else data.clean_train.n_frames
    headline["wall_time_s"] = {
        "data": t_data,
        "total": time.perf_counter() - t0,
        "per_simulated_frame": t_data / n_frames if data_dir is None else None,
    }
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
    )
    return headline


# -- the Experiment ---------------------------------------------------------------------------

#: The paper's Figure 5 numbers: views to 15 correct target pixels.
PAPER_VIEWS_TO_15_PIXELS = {"random": 38, "predicted-informativeness": 8}


@dataclass(frozen=True)
class SonarRun:
    """Settings of ``activeclass reproduce sonar``.

    Attributes
    ----------
    settings : SonarSettings
    repeats : int
        Also rerun the ordering experiment for seeds ``seed + 1 ... seed + repeats - 1``
        (simulation only) and report the spread.
    log_dir : str or None
        A real-log directory (:mod:`activeclass.experiments.sonar.data`) instead of simulation.
    """

    settings: SonarSettings = field(default_factory=SonarSettings)
    repeats: int = 1
    log_dir: str | None = None

    @classmethod
    def quick(cls) -> SonarRun:
        """:meth:`SonarSettings.quick`."""
        return cls(settings=SonarSettings.quick())

    def __post_init__(self) -> None:
        if isinstance(self.repeats, bool) or not isinstance(self.repeats, int) or self.repeats < 1:
            raise InvalidArgument(f"--repeats must be >= 1, got {self.repeats!r}")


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
