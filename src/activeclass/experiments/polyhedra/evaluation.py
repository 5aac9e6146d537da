"""Evaluation of the polyhedra experiment: the learned problem replayed through ``ac.evaluate``
(the measured curves), and the same problem's own prediction of them (:func:`predict`)."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from activeclass.experiments.polyhedra.config import PolyhedraConfig
from activeclass.experiments.polyhedra.correspondence import (
    CorrespondenceTable,
    ObservationFit,
    outcomes,
)
from activeclass.experiments.predicted import measured_curves, predict_curves, tie_split_accuracy

__all__ = [
    "EXTRAS",
    "PREDICTED_METRICS",
    "ObjectEvaluation",
    "Prediction",
    "evaluate_object",
    "predict",
    "single_view_accuracy",
]


def _policies(fit: ObservationFit, true_class: int | None) -> list[Any]:
    """The core policies for one test object (the extras are added by the caller); without a
    true class, the ones that do not need it (no ``score-oracle``)."""
    import activeclass as ac
    from activeclass.experiments.polyhedra.policies import (
        CorrespondenceScore,
        OracleCorrespondenceScore,
    )

    oracle = (
        []
        if true_class is None
        else [OracleCorrespondenceScore(fit.expected_correct, fit.expected_false, true_class)]
    )
    return [
        ac.policies.make("random"),
        CorrespondenceScore(fit.expected_correct, fit.expected_false, adaptive=False),
        CorrespondenceScore(fit.expected_correct, fit.expected_false, adaptive=True),
        *oracle,
        ac.policies.make("ig-nonadaptive"),
        ac.policies.make("ig-adaptive"),
    ]


#: Extra policies, each run in its own guarded evaluation (skipped, with the reason, when the
#: registry lacks them or they refuse the instance).
EXTRAS: tuple[str, ...] = ("ec2", "lookahead-2")


def _curves_from(df: Any, experiment: str, test_object: str, metric: str) -> list[dict[str, Any]]:
    """Mean and sd of ``metric`` per (policy, number of views) from an evaluation table.

    Step 0 (the prior) is left out; an episode that stopped early (EC2 once every edge is cut)
    keeps its last value at later view counts.
    """
    from activeclass.report import curves_from_frame

    steps = range(1, int(df["step"].max()) + 1)
    return curves_from_frame(
        df, metric, experiment=experiment, test_object=test_object, steps=steps
    )


#: The measured metrics set beside the model's prediction (:func:`predict`).
PREDICTED_METRICS = ("accuracy", "correct_correspondences")


@dataclass(frozen=True)
class ObjectEvaluation:
    """One test object's replay (:func:`evaluate_object`).

    Attributes
    ----------
    curves : list of dict
        Rows of ``summary.json``'s ``curves`` (mean and sd per policy and number of views).
    measured : list of dict
        :func:`activeclass.experiments.predicted.measured_curves` records of
        :data:`PREDICTED_METRICS` (means with standard errors clustered by test instance).
    skipped : list of str
        The extra policies that were skipped, each with its reason.
    table : pandas.DataFrame
        The replay's table (with the tie-split ``accuracy`` column).
    seconds : float
        Wall time of the evaluation.
    """

    curves: list[dict[str, Any]] = field(repr=False)
    measured: list[dict[str, Any]] = field(repr=False)
    skipped: list[str]
    table: Any = field(repr=False)
    seconds: float


def evaluate_object(
    fit: ObservationFit,
    test: CorrespondenceTable,
    true_class: int,
    cfg: PolyhedraConfig,
    experiment: str,
    seed: int,
) -> ObjectEvaluation:
    """Replay one true class's test renders under every policy through :func:`activeclass.evaluate`."""
    import activeclass as ac

    problem = ac.Problem(fit.likelihood, hypotheses=list(fit.classes), views=cfg.views.names())
    h = true_class
    obs = outcomes(test.counts[h], test.margin[h]).T  # (R, M)
    correct = test.counts[h, :, :, h].T.astype(float)  # (R, M)
    kwargs: dict[str, Any] = {
        "max_views": problem.n_views,
        "n_episodes": obs.shape[0],
        "random_orderings": cfg.n_random * obs.shape[0],
        "rng": seed,
        "hypotheses": np.full(obs.shape[0], h),
        "observations": obs,
        "metrics": {"correct_correspondences": correct},
    }
    t0 = time.perf_counter()
    frames = [ac.evaluate(problem, _policies(fit, h), **kwargs)]
    skipped: list[str] = []
    for extra in EXTRAS if cfg.extras else ():
        # same seed: the extras face the same episodes (deterministic policies ignore u)
        try:
            frames.append(ac.evaluate(problem, [ac.policies.make(extra)], **kwargs))
        except ac.Error as exc:
            skipped.append(f"{extra}: {exc}")
    df = pd.concat(frames, ignore_index=True)
    elapsed = time.perf_counter() - t0
    name = fit.classes[h]
    rank = {p: i for i, p in enumerate(dict.fromkeys(df["policy"]))}  # keep the given order
    df = (
        df.assign(_rank=df["policy"].map(rank))
        .sort_values(["_rank", "episode", "step"], kind="stable")
        .drop(columns="_rank")
        .reset_index(drop=True)
    )
    df["accuracy_first_index"] = df["correct"].astype(float)
    df["accuracy"] = tie_split_accuracy(problem, df)
    # episodes whose outcomes so far carried no information: the posterior is still the prior
    # (so the decision is the prior's, ties going to the first hypothesis)
    prior_entropy = float(ac.entropy(problem.initial_belief()))
    df["belief_at_prior"] = (np.abs(df["entropy"] - prior_entropy) < 1e-9).astype(float)
    curves = []
    for metric in (
        "correct_correspondences",
        "accuracy",
        "accuracy_first_index",
        "belief_at_prior",
    ):
        curves += _curves_from(df, experiment, name, metric)
    steps = range(1, int(df["step"].max()) + 1)
    measured = [
        rec
        for metric in PREDICTED_METRICS
        for rec in measured_curves(df, metric, experiment=experiment, test_object=name, steps=steps)
    ]
    return ObjectEvaluation(curves, measured, skipped, df, elapsed)


@dataclass(frozen=True)
class Prediction:
    """The learned model's prediction of one experiment's curves (:func:`predict`).

    Attributes
    ----------
    records : list of dict
        :func:`activeclass.experiments.predicted.predict_curves` records, per test object in
        the replay's policy order.
    skipped : list of str
        Extra policies not predicted, each with its reason.
    problem : Problem
        The learned problem the policies planned on.
    policies : dict of name -> Policy
        The policies that ran (the test-object-free ones), reusable on ``problem``.
    seconds : dict of name -> float
        Wall time of each policy's prediction.
    """

    records: list[dict[str, Any]] = field(repr=False)
    skipped: list[str]
    problem: Any = field(repr=False)
    policies: dict[str, Any] = field(repr=False)
    seconds: dict[str, float] = field(default_factory=dict)


def predict(
    fit: ObservationFit, cfg: PolyhedraConfig, experiment: str, objects: Sequence[str], seed: int
) -> Prediction:
    """The learned model's own prediction of every replayed policy's curves, per test object.

    The policies of :func:`evaluate_object` plan on the same problem, and the outcomes are the
    model's (:func:`activeclass.experiments.predicted.predict_curves`): accuracy with ties
    split, and the correct correspondences the model expects (its ``expected_correct``).
    Exact through the depth whose tree fits in ``cfg.predict_nodes``, simulated beyond.
    """
    import activeclass as ac

    problem = ac.Problem(fit.likelihood, hypotheses=list(fit.classes), views=cfg.views.names())
    n_views = cfg.predict_views or problem.n_views
    kw: dict[str, Any] = {
        "experiment": experiment,
        "max_views": n_views,
        "metrics": {"correct_correspondences": fit.expected_correct.T},
        "ties": "split",
        "max_nodes": cfg.predict_nodes,
        "n_episodes": cfg.predict_episodes,
        "rng": seed,
    }
    index = {obj: fit.classes.index(obj) for obj in objects}
    shared = _policies(fit, None)
    skipped: list[str] = []
    for extra in EXTRAS if cfg.extras and cfg.predict_extras else ():
        try:
            shared.append(ac.policies.make(extra))
        except ac.Error as exc:
            skipped.append(f"{extra}: {exc}")
    records = []
    ran = {}
    seconds: dict[str, float] = {}
    for pol in shared:  # one tree per policy serves every test object
        t0 = time.perf_counter()
        try:
            records += predict_curves(problem, [pol], test_objects=index, **kw)
            ran[pol.name] = pol
        except ac.Error as exc:
            skipped.append(f"{pol.name}: {exc}")
        seconds[pol.name] = time.perf_counter() - t0
    t0 = time.perf_counter()
    for obj, h in index.items():  # the oracle is told the test object
        oracle = [p for p in _policies(fit, h) if p.name == "score-oracle"]
        records += predict_curves(problem, oracle, test_objects={obj: h}, **kw)
    seconds["score-oracle"] = time.perf_counter() - t0
    order = [p.name for p in _policies(fit, 0)] + list(EXTRAS)
    rank = {name: i for i, name in enumerate(order)}
    records.sort(key=lambda r: (list(index).index(r["test_object"]), rank.get(r["policy"], 99)))
    return Prediction(records, skipped, problem, ran, seconds)


def single_view_accuracy(fit: ObservationFit) -> dict[str, float]:
    """Accuracy of the learned model's best-matching class from one view, per view and overall."""
    n = len(fit.classes)
    conf = fit.confusion_counts  # (M, N+1, N)
    diag = conf[:, np.arange(n), np.arange(n)] / conf.sum(axis=1)
    return {c: float(diag[:, i].mean()) for i, c in enumerate(fit.classes)}
