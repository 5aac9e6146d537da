"""Evaluation of the polyhedra experiment: the learned problem replayed through ``ac.evaluate``."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pandas as pd

from activeclass.experiments.polyhedra.config import PolyhedraConfig
from activeclass.experiments.polyhedra.correspondence import (
    CorrespondenceTable,
    ObservationFit,
    outcomes,
)

__all__ = ["EXTRAS", "evaluate_object", "single_view_accuracy"]


def _policies(fit: ObservationFit, true_class: int) -> list[Any]:
    """The core policies for one test object (the extras are added by the caller)."""
    import activeclass as ac
    from activeclass.experiments.polyhedra.policies import (
        CorrespondenceScore,
        OracleCorrespondenceScore,
    )

    return [
        ac.policies.make("random"),
        CorrespondenceScore(fit.expected_correct, fit.expected_false, adaptive=False),
        CorrespondenceScore(fit.expected_correct, fit.expected_false, adaptive=True),
        OracleCorrespondenceScore(fit.expected_correct, fit.expected_false, true_class),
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


def evaluate_object(
    fit: ObservationFit,
    test: CorrespondenceTable,
    true_class: int,
    cfg: PolyhedraConfig,
    experiment: str,
    seed: int,
) -> tuple[list[dict[str, Any]], list[str], float]:
    """Replay one true class's test renders under every policy through :func:`activeclass.evaluate`.

    Returns the curves (rows of ``summary.json``), the extra policies that were skipped (each
    with its reason), and the wall time of the evaluation in seconds.
    """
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
    df["accuracy"] = _tie_split_accuracy(df, np.log(fit.likelihood), h)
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
    return curves, skipped, elapsed


def _tie_split_accuracy(df: Any, log_lik: np.ndarray, true_class: int) -> np.ndarray:
    """Accuracy of the Bayes decision with ties split evenly: ``[h in T] / |T|`` per row.

    ``T`` is the set of hypotheses whose posterior is within 1e-9 (log) of the largest. The
    harness's decision breaks ties by the lowest index, which would favour whichever class is
    listed first whenever the views taken so far carried no information. The posterior is
    recomputed from the recorded (view, outcome) pairs under a uniform prior.

    Parameters
    ----------
    df : DataFrame
        Rows sorted by (policy, episode, step); episodes may stop early (e.g. EC2 once every
        edge is cut).
    log_lik : ndarray of shape (M, O, N)
    true_class : int
    """
    step = df["step"].to_numpy()
    views = df["view"].to_numpy().astype(np.intp)
    outs = df["outcome"].to_numpy().astype(np.intp)
    contrib = np.where((step > 0)[:, None], log_lik[np.maximum(views, 0), np.maximum(outs, 0)], 0.0)
    # rows are grouped by episode (each starting at step 0): cumulative sums within groups
    total = np.cumsum(contrib, axis=0)
    start = np.flatnonzero(step == 0)
    group = np.cumsum(step == 0) - 1
    before = np.vstack([np.zeros((1, log_lik.shape[2])), total[start[1:] - 1]])
    log_post = total - before[group]  # (R, N), up to a constant
    tied = log_post >= log_post.max(axis=1, keepdims=True) - 1e-9
    return tied[:, true_class] / tied.sum(axis=1)


def single_view_accuracy(fit: ObservationFit) -> dict[str, float]:
    """Accuracy of the learned model's best-matching class from one view, per view and overall."""
    n = len(fit.classes)
    conf = fit.confusion_counts  # (M, N+1, N)
    diag = conf[:, np.arange(n), np.arange(n)] / conf.sum(axis=1)
    return {c: float(diag[:, i].mean()) for i, c in enumerate(fit.classes)}
