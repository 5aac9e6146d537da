"""Which assumption of the learned model do the test renders break? The measurements behind the
model's predicted curves set beside the measured ones (issue 23 item 7).

The planners plan on a model that assumes (a) the views of one object are conditionally
independent given its class, (b) the learned likelihoods are calibrated, and (c) training and
test renders come from one distribution. Each is measured here on the renders themselves:

* :func:`dependence`: :math:`I(O_m; O_{m'} \\mid H)` between the outcomes of one instance's
  views (:func:`activeclass.models.dependence.conditional_mutual_information`, Miller-Madow
  corrected), against a permutation null in which every view's renders are shuffled within
  their class (independent views with the same per-view laws);
* :func:`calibration`: the model's outcome probabilities against the test outcomes
  (reliability bins, expected calibration error, log loss);
* :func:`shift`: per (view, class) cell, a permutation test of the training against the test
  outcome counts (Pearson's statistic);
* :func:`adaptivity_gap`: ``ig-adaptive`` minus ``ig-nonadaptive`` accuracy after ``k`` views,
  per test object and over every class's test renders: predicted by the model, "test world"
  (the same planners with outcomes drawn independently per view from the *test* frequencies:
  equal to the measured gap when (a) holds), and measured on the test renders (paired s.e.).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from activeclass.experiments.polyhedra.correspondence import (
    CorrespondenceTable,
    ObservationFit,
    outcomes,
)

__all__ = [
    "CALIBRATION_EDGES",
    "GAP_POLICIES",
    "adaptivity_gap",
    "calibration",
    "dependence",
    "shift",
]

#: The pair whose accuracy difference is the adaptivity gap of the paper's Figure 4b.
GAP_POLICIES = ("ig-adaptive", "ig-nonadaptive")


def _instances(table: CorrespondenceTable) -> tuple[np.ndarray, np.ndarray]:
    """Outcomes ``(N * R, M)`` (render ``r`` of class ``h`` at every view is one instance) and
    each instance's class ``(N * R,)``."""
    obs = outcomes(table.counts, table.margin)  # (N, M, R)
    n, m, r = obs.shape
    return obs.transpose(0, 2, 1).reshape(n * r, m), np.repeat(np.arange(n), r)


def dependence(
    table: CorrespondenceTable, *, n_permutations: int, rng: np.random.Generator
) -> dict[str, Any]:
    """Conditional dependence between the views of one instance, given its class.

    Returns
    -------
    dict
        ``mean_pair_cmi_nats`` (over the M (M - 1) / 2 view pairs), ``max_pair_cmi_nats`` and
        its ``max_pair`` (views), the permutation null's ``null_mean``/``null_sd``, ``z`` and
        ``p_value`` (the fraction of the null at or above the statistic, with the statistic
        counted once), ``n_instances``.
    """
    from activeclass.models.dependence import conditional_mutual_information

    x, y = _instances(table)
    iu = np.triu_indices(x.shape[1], 1)

    def stat(codes: np.ndarray) -> tuple[float, np.ndarray]:
        cmi, _ = conditional_mutual_information(codes.astype(float), y, kinds="categorical")
        return float(cmi[iu].mean()), cmi

    observed, cmi = stat(x)
    null = []
    groups = [np.flatnonzero(y == h) for h in np.unique(y)]
    for _ in range(n_permutations):
        shuffled = x.copy()
        for rows in groups:  # each view's renders in a new order: independent views given h
            order = np.argsort(rng.random((rows.size, x.shape[1])), axis=0)
            shuffled[rows] = np.take_along_axis(x[rows], order, axis=0)
        null.append(stat(shuffled)[0])
    null_arr = np.asarray(null)
    k = int(np.argmax(cmi[iu]))
    sd = float(null_arr.std(ddof=1)) if null_arr.size > 1 else float("nan")
    return {
        "mean_pair_cmi_nats": observed,
        "max_pair_cmi_nats": float(cmi[iu][k]),
        "max_pair": [int(iu[0][k]), int(iu[1][k])],
        "null_mean": float(null_arr.mean()) if null_arr.size else None,
        "null_sd": sd,
        "z": float((observed - null_arr.mean()) / sd) if null_arr.size > 1 and sd > 0 else None,
        "p_value": float((1 + (null_arr >= observed).sum()) / (1 + null_arr.size)),
        "n_permutations": int(n_permutations),
        "n_instances": int(x.shape[0]),
    }


#: Edges of the reliability bins of :func:`calibration`.
CALIBRATION_EDGES = (0.0, 0.02, 0.05, 0.1, 0.2, 0.4, 0.6, 0.8, 0.9, 0.95, 0.98, 1.0)


def calibration(fit: ObservationFit, test: CorrespondenceTable) -> dict[str, Any]:
    """The model's outcome probabilities against the test renders' outcomes.

    Every (test render, outcome) pair is one forecast: probability
    ``likelihood[m, o, h]``, event "the render's outcome is o". Reliability bins
    (:data:`CALIBRATION_EDGES`) hold the mean forecast and the observed frequency; the
    expected calibration error weighs their gaps by the bins' sizes. ``modal_*``: the mean
    forecast of each (view, class) cell's most likely outcome and how often the test renders
    show it (under-confidence when the first is below the second).
    """
    obs = outcomes(test.counts, test.margin)  # (N, M, R)
    lik = fit.likelihood  # (M, O, N)
    n, m, r = obs.shape
    p = lik.transpose(2, 0, 1)  # (N, M, O)
    hit = obs[..., None] == np.arange(lik.shape[1])  # (N, M, R, O)
    forecast = np.broadcast_to(p[:, :, None, :], hit.shape).ravel()
    event = hit.ravel().astype(float)
    edges = np.asarray(CALIBRATION_EDGES)
    which = np.clip(np.searchsorted(edges, forecast, side="right") - 1, 0, edges.size - 2)
    bins = []
    ece = 0.0
    for b in range(edges.size - 1):
        sel = which == b
        if not sel.any():
            continue
        mean_p, freq = float(forecast[sel].mean()), float(event[sel].mean())
        ece += sel.sum() / forecast.size * abs(mean_p - freq)
        bins.append(
            {
                "bin": [float(edges[b]), float(edges[b + 1])],
                "mean_forecast": mean_p,
                "frequency": freq,
                "n": int(sel.sum()),
            }
        )
    observed_p = np.take_along_axis(p, obs, axis=2)  # (N, M, R): probability of what was seen
    mode = p.argmax(axis=2)  # (N, M)
    return {
        "alpha": fit.alpha,
        "expected_calibration_error": float(ece),
        "test_log_loss_nats": float(-np.log(observed_p).mean()),
        "modal_forecast": float(p.max(axis=2).mean()),
        "modal_frequency": float((obs == mode[:, :, None]).mean()),
        "bins": bins,
        "n_test_renders": int(n * m * r),
    }


def _chi2(counts: np.ndarray) -> np.ndarray:
    """Pearson's statistic of 2 x K tables ``(..., 2, K)`` (columns with no counts add 0)."""
    total = counts.sum(axis=(-2, -1), keepdims=True)
    expected = counts.sum(axis=-1, keepdims=True) * counts.sum(axis=-2, keepdims=True) / total
    with np.errstate(divide="ignore", invalid="ignore"):
        terms = np.where(expected > 0, (counts - expected) ** 2 / expected, 0.0)
    return np.asarray(terms.sum(axis=(-2, -1)))


def shift(
    train: CorrespondenceTable,
    test: CorrespondenceTable,
    *,
    rng: np.random.Generator,
    level: float = 0.05,
    n_permutations: int = 199,
) -> dict[str, Any]:
    """Per (view, class) cell, a permutation test that training and test outcome counts share
    one law: Pearson's chi-square statistic of the 2 x K table against its distribution when
    the cell's renders are split between training and test at random (cells where every
    render shows the same outcome have nothing to test).

    Returns
    -------
    dict
        ``n_cells`` tested, ``n_below_level`` (p < ``level``), ``expected_below_level`` under
        no shift, and the cells below the level (``view``, ``class``, counts, ``p``), smallest
        p first.
    """
    a, b = outcomes(train.counts, train.margin), outcomes(test.counts, test.margin)
    n_out = len(train.classes) + 1
    n_a = a.shape[2]
    cells = []
    tested = 0
    for h, name in enumerate(train.classes):
        for m in range(a.shape[1]):
            pooled = np.concatenate([a[h, m], b[h, m]])
            if np.unique(pooled).size < 2:
                continue
            tested += 1
            onehot = (pooled[:, None] == np.arange(n_out)).astype(float)  # (R, K)
            obs = np.stack([onehot[:n_a].sum(axis=0), onehot[n_a:].sum(axis=0)])
            order = np.argsort(rng.random((n_permutations, pooled.size)), axis=1)
            perm = onehot[order]  # (P, R, K)
            null = _chi2(np.stack([perm[:, :n_a].sum(axis=1), perm[:, n_a:].sum(axis=1)], axis=1))
            p = float((1 + (null >= _chi2(obs) - 1e-12).sum()) / (1 + n_permutations))
            if p < level:
                cells.append(
                    {
                        "view": m,
                        "class": name,
                        "train": obs[0].astype(int).tolist(),
                        "test": obs[1].astype(int).tolist(),
                        "p": p,
                    }
                )
    cells.sort(key=lambda c: c["p"])
    return {
        "level": level,
        "n_permutations": int(n_permutations),
        "n_cells": tested,
        "n_below_level": len(cells),
        "expected_below_level": level * tested,
        "cells": cells,
        "outcomes": [*train.classes, "none"],
    }


def adaptivity_gap(
    problem: Any,
    test: CorrespondenceTable,
    objects: Sequence[str],
    *,
    policies: Mapping[str, Any] | None = None,
    n_views: int = 4,
    seed: int = 0,
    worlds: Mapping[str, np.ndarray] | None = None,
) -> dict[str, Any]:
    """:data:`GAP_POLICIES` accuracy difference (ties split) after ``1..n_views`` views.

    Per test object in ``objects`` and over every class's test renders (``"all classes"``,
    the uniform mixture the certified bounds are computed for): ``predicted`` (the model, exact),
    ``test_world`` (the same planners, outcomes independent per view with the test renders'
    frequencies, exact) and ``measured`` (the test renders replayed, with the paired s.e. over
    instances).

    Parameters
    ----------
    problem : Problem
        The learned problem (hypotheses in the order of ``test.classes``).
    test : CorrespondenceTable
    objects : sequence of str
        Test objects reported on their own.
    policies : mapping of name -> Policy, optional
        Instances of :data:`GAP_POLICIES` already reset on ``problem`` (their plans are reused).
    n_views : int, default 4
    seed : int, default 0
        The replay's seed.
    worlds : mapping of name -> ndarray of shape (M, O, N), optional
        Further outcome tables the same planners are evaluated in exactly, each reported
        under its name (e.g. a model fitted with other smoothing: the planners unchanged,
        the prediction made with a better-calibrated law).
    """
    import activeclass as ac
    from activeclass.evaluation import reset_rng
    from activeclass.experiments.predicted import tie_split_accuracy
    from activeclass.theory.tree import evaluate_by_step

    classes = list(problem.hypotheses)
    pols = {name: (policies or {}).get(name) or ac.policies.make(name) for name in GAP_POLICIES}
    test_conf = np.stack(
        [
            np.stack([np.bincount(o, minlength=len(classes) + 1) for o in per_view])
            for per_view in outcomes(test.counts, test.margin)
        ]
    )  # (N, M, O)
    world = (test_conf / test_conf.sum(axis=2, keepdims=True)).transpose(1, 2, 0)
    k = int(min(n_views, problem.n_views))
    tables: dict[str, np.ndarray | None] = {"predicted": None, "test_world": world}
    tables.update(worlds or {})
    by_world: dict[str, dict[str, np.ndarray]] = {key: {} for key in tables}
    for name, pol in pols.items():
        for key, w in tables.items():
            by_world[key][name] = evaluate_by_step(
                problem, pol, max_views=k, ties="split", world=w, rng=reset_rng(seed, name)
            ).correct
    obs, truth = _instances(test)
    df = ac.evaluate(
        problem, list(pols.values()), max_views=k, hypotheses=truth, observations=obs, rng=seed
    )
    df["accuracy"] = tie_split_accuracy(problem, df)
    wide = {
        name: g.pivot(index="episode", columns="step", values="accuracy").to_numpy()
        for name, g in df.groupby("policy", sort=False)
    }
    a, b = GAP_POLICIES
    diff = wide[a] - wide[b]  # (instances, k + 1): paired
    groups = {obj: [classes.index(obj)] for obj in objects}
    groups["all classes"] = list(range(len(classes)))
    out: dict[str, Any] = {"policies": list(GAP_POLICIES), "n_views": list(range(1, k + 1))}
    for obj, hs in groups.items():
        d = diff[np.isin(truth, hs)]
        se = d.std(axis=0, ddof=1) / np.sqrt(d.shape[0]) if d.shape[0] > 1 else 0.0 * d[0]
        out[obj] = {
            **{
                key: (v[a][1:, hs] - v[b][1:, hs]).mean(axis=1).tolist()
                for key, v in by_world.items()
            },
            "measured": d.mean(axis=0)[1:].tolist(),
            "measured_se": np.asarray(se)[1:].tolist(),
            "n_instances": int(d.shape[0]),
        }
    return out
