"""The benchmark's statistics: pooled curves, paired differences, intervals, the oracle.

Every standard error is clustered by test sequence (:func:`activeclass.models.cluster_se`),
pooling replicates (one sequence is one cluster in every replicate); views to 90% / 95% carry
cluster-bootstrap intervals; :func:`hindsight_oracle` is the room any policy has with the
chosen model; :func:`bonferroni_z` the multiple-comparison bar.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray
from scipy.special import logsumexp

from activeclass.models.scorelik import cluster_se
from activeclass.report import views_to_reach

__all__ = [
    "PAIRED_K",
    "TARGETS",
    "bonferroni_z",
    "curves",
    "hindsight_oracle",
    "oracle_log_lik",
    "paired_differences",
    "stopping",
    "views_intervals",
]

#: Accuracy targets of the views-to-accuracy numbers.
TARGETS = (0.9, 0.95)
#: Numbers of views at which paired differences are reported.
PAIRED_K = (1, 2, 3, 4)


def hindsight_oracle(
    log_lik: NDArray[np.float64],
    hyp_class: NDArray[np.intp],
    true_class: NDArray[np.intp],
    *,
    k_max: int = 4,
    max_subsets: int = 5000,
) -> list[float]:
    """Accuracy of the best ``k`` views of each episode in hindsight, given the model.

    Parameters
    ----------
    log_lik : ndarray of shape (E, M, N)
        ``log p(outcome of episode e at view m | h)``.
    hyp_class : ndarray of int, shape (N,)
        Class of each hypothesis (the decision is the class of largest posterior mass under a
        uniform prior).
    true_class : ndarray of int, shape (E,)
    k_max : int, default 4
    max_subsets : int, default 5000
        ``k`` with more subsets than this are left out (the list stops there).

    Returns
    -------
    list of float
        Entry ``k - 1``: fraction of episodes for which some ``k``-subset of views gives the
        right decision.
    """
    e_n, m_n, n_h = log_lik.shape
    n_c = int(hyp_class.max()) + 1
    grouped = n_h % n_c == 0 and bool(
        np.array_equal(hyp_class, np.repeat(np.arange(n_c), n_h // n_c))
    )
    out: list[float] = []
    for k in range(1, min(k_max, m_n) + 1):
        if math.comb(m_n, k) > max_subsets:
            break
        hit = np.zeros(e_n, dtype=bool)
        todo = np.arange(e_n)  # episodes no subset has decided right yet
        for combo in itertools.combinations(range(m_n), k):
            if not len(todo):
                break
            # each episode's decision is its own (row-wise sums and log-sum-exps), so the
            # episodes a subset already got right need no other subset: the same answer,
            # at the cost of the episodes still open
            s = log_lik[todo[:, None], list(combo), :].sum(axis=1)  # (E', N)
            if grouped:  # hypotheses in class order, equally many per class
                per_class = logsumexp(s.reshape(len(todo), n_c, -1), axis=2)
            else:
                per_class = np.stack(
                    [logsumexp(s[:, hyp_class == c], axis=1) for c in range(n_c)], axis=1
                )
            right = np.argmax(per_class, axis=1) == true_class[todo]
            hit[todo[right]] = True
            todo = todo[~right]
        out.append(float(hit.mean()))
    return out


def paired_differences(
    df: pd.DataFrame, *, baseline: str = "random", steps: Sequence[int] = PAIRED_K
) -> list[dict[str, Any]]:
    """Accuracy of every policy minus ``baseline`` on the same episodes, per number of views.

    ``df`` has columns ``policy``, ``replicate``, ``episode``, ``step``, ``correct`` and
    ``sequence``; the standard error is clustered by test sequence
    (:func:`activeclass.models.cluster_se`), pooling replicates (one sequence is one cluster
    in every replicate).
    """
    out: list[dict[str, Any]] = []
    if baseline not in set(df["policy"]):
        return out
    key = ["replicate", "episode"]
    for k in steps:
        at = df[df["step"] == k]
        if at.empty:
            continue
        base = at[at["policy"] == baseline].set_index(key)
        for pol in dict.fromkeys(at["policy"]):
            if pol == baseline:
                continue
            mine = at[at["policy"] == pol].set_index(key)
            common = mine.index.intersection(base.index)
            d = mine.loc[common, "correct"].to_numpy(float) - base.loc[common, "correct"].to_numpy(
                float
            )
            seq = base.loc[common, "sequence"].to_numpy()
            se = cluster_se(d, seq)
            mean = float(d.mean()) if len(d) else float("nan")
            out.append(
                {
                    "policy": str(pol),
                    "baseline": baseline,
                    "n_views": int(k),
                    "accuracy": float(mine.loc[common, "correct"].mean()),
                    "accuracy_baseline": float(base.loc[common, "correct"].mean()),
                    "difference": mean,
                    "se": se,
                    "z": mean / se if se > 0 else None,
                    "n_episodes": len(common),
                    "n_clusters": len(set(seq)),
                }
            )
    return out


def curves(df: pd.DataFrame, experiment: str) -> list[dict[str, Any]]:
    """Mean per (policy, metric, step) with a standard error clustered by test sequence."""
    curves = []
    for pol, g in df.groupby("policy", sort=False):
        for metric, col in (("accuracy", "correct"), ("rotation_cost_deg", "cost")):
            steps = sorted(g["step"].unique())
            mean, se, n = [], [], []
            for k in steps:
                gk = g[g["step"] == k]
                x = gk[col].to_numpy(float)
                mean.append(round(float(x.mean()), 6))
                se.append(round(cluster_se(x, gk["sequence"].to_numpy()), 6))
                n.append(len(x))
            curves.append(
                {
                    "experiment": experiment,
                    "test_object": "all",
                    "policy": str(pol),
                    "metric": metric,
                    "n_views": [int(k) for k in steps],
                    "mean": mean,
                    "se": se,
                    "n_episodes": n,
                    "n_clusters": int(g["sequence"].nunique()),
                }
            )
    return curves


def views_intervals(
    df: pd.DataFrame, *, n_boot: int = 300, rng: np.random.Generator
) -> dict[str, dict[str, Any]]:
    """Views to 90% / 95% per policy with a 95% cluster-bootstrap interval (sequences resampled;
    ``None`` = never within the episode)."""
    out: dict[str, dict[str, Any]] = {}
    for pol, g in df.groupby("policy", sort=False):
        piv = g.pivot_table(index="sequence", columns="step", values="correct", aggfunc=["sum"])
        cnt = g[g["step"] == g["step"].min()].groupby("sequence").size()
        sums = piv.to_numpy(float)  # (G, K)
        counts = cnt.reindex(piv.index).to_numpy(float)
        steps = np.asarray(sorted(g["step"].unique()))
        w = rng.multinomial(len(counts), np.full(len(counts), 1 / len(counts)), size=n_boot)
        boot = (w @ sums) / (w @ counts)[:, None]  # (B, K)
        res: dict[str, Any] = {}
        for tgt in TARGETS:
            point = views_to_reach({"n_views": steps, "mean": sums.sum(0) / counts.sum()}, tgt)
            draws = [views_to_reach({"n_views": steps, "mean": b}, tgt) for b in boot]
            vals = np.array([np.inf if v is None else v for v in draws], dtype=float)
            with np.errstate(invalid="ignore"):  # inf - inf between two "never" draws: NaN
                lo, hi = np.percentile(vals, [2.5, 97.5])  # either way "never" below
            res[str(tgt)] = {
                "views": point,
                "interval": [
                    None if not np.isfinite(lo) else int(lo),
                    None if not np.isfinite(hi) else int(hi),
                ],
            }
        out[str(pol)] = res
    return out


def bonferroni_z(n_comparisons: int, alpha: float = 0.05) -> float:
    """The two-sided normal quantile a ``|z|`` must reach for family-wise level ``alpha`` over
    ``n_comparisons`` comparisons (Bonferroni)."""
    from scipy.stats import norm

    return float(norm.ppf(1 - alpha / (2 * max(n_comparisons, 1))))


def oracle_log_lik(
    test_ll: NDArray[np.float64],
    rows: NDArray[np.intp],
    hyp_known: NDArray[np.intp],
    n_classes: int,
    setting: str,
) -> tuple[NDArray[np.float64], NDArray[np.intp], NDArray[np.intp]]:
    """The arguments of :func:`hindsight_oracle` for the replayed instances.

    Parameters
    ----------
    test_ll : ndarray of shape (n_test, M, C)
        The chosen model's log-likelihood of every test image at every view.
    rows : ndarray of int, shape (I, M)
        The test image of each instance at each view.
    hyp_known : ndarray of int, shape (I,)
        The class of each instance.
    n_classes : int
    setting : {"known", "unknown"}

    Returns
    -------
    log_lik : ndarray of shape (E, M, N)
        Known pose: ``E = I`` episodes, ``N = C``. Unknown pose: one episode per (instance,
        start view), ``E = I * M``, hypotheses class x start, ``N = C * M``.
    hyp_class, true_class : ndarray of int
    """
    m = rows.shape[1]
    if setting == "known":
        return test_ll[rows, np.arange(m)[None, :], :], np.arange(n_classes), hyp_known
    # episode (i, s): rotation r shows view (s + r) % M; under (c, s') it is view (s' + r)
    ri = np.arange(m)
    seen = rows[:, (ri[:, None] + ri[None, :]) % m].reshape(-1, m)  # (I*M, M) test-image rows
    lt = test_ll[seen]  # (I*M, M_r, M_view, C)
    absv = (ri[None, :] + ri[:, None]) % m  # [r, s'] -> view
    ll = lt[:, ri[:, None], absv, :].transpose(0, 1, 3, 2).reshape(len(seen), m, -1)
    return ll, np.repeat(np.arange(n_classes), m), np.repeat(hyp_known, m)


def stopping(df: pd.DataFrame, threshold: float, *, baseline: str = "random") -> dict[str, Any]:
    """Confidence stopping: every episode stops at the first step ``k >= 1`` whose expected 0/1
    loss (``1 - max posterior``, the ``expected_loss`` column) is at most ``threshold``, or at
    the last step (the view cap).

    Exact from the fixed-budget episodes: a policy's choices do not depend on when it will
    stop, so the stopped episode is the prefix of the recorded one.

    Returns
    -------
    dict
        ``threshold``, ``cap`` (the last step) and ``policies``: one dict per policy with
        ``views`` (mean views used), ``views_se``, ``accuracy``, ``accuracy_se``,
        ``rotation_deg`` (mean rotation spent, the travel cost), ``rotation_deg_se``,
        ``reached`` (fraction stopped by the threshold, not the cap) and, against
        ``baseline`` on the same episodes, ``views_difference``, ``views_difference_se``,
        ``accuracy_difference``, ``accuracy_difference_se``, ``rotation_difference``,
        ``rotation_difference_se`` (s.e. clustered by test sequence; ``None`` for the
        baseline itself).
    """
    key = ["replicate", "episode"]
    cap = int(df["step"].max())
    d = df[df["step"] >= 1].sort_values([*key, "step"])
    rows: dict[str, pd.DataFrame] = {}
    for pol, g in d.groupby("policy", sort=False):
        done = g["expected_loss"].to_numpy(float) <= threshold
        g = g.assign(_done=done | (g["step"].to_numpy() == cap))
        first = g[g["_done"]].groupby(key, sort=False).head(1).set_index(key)
        rows[str(pol)] = first.assign(_reached=first["expected_loss"] <= threshold)
    base = rows.get(baseline)
    out = []
    for pol, r in rows.items():
        seq = r["sequence"].to_numpy()
        item: dict[str, Any] = {"policy": pol}
        for name, col in (("views", "step"), ("accuracy", "correct"), ("rotation_deg", "cost")):
            x = r[col].to_numpy(float)
            item[name] = float(x.mean())
            item[f"{name}_se"] = cluster_se(x, seq)
        item["reached"] = float(r["_reached"].mean())
        for name, col in (("views", "step"), ("accuracy", "correct"), ("rotation", "cost")):
            if base is None or pol == baseline:
                item[f"{name}_difference"] = item[f"{name}_difference_se"] = None
                continue
            common = r.index.intersection(base.index)
            diff = r.loc[common, col].to_numpy(float) - base.loc[common, col].to_numpy(float)
            item[f"{name}_difference"] = float(diff.mean())
            item[f"{name}_difference_se"] = cluster_se(diff, r.loc[common, "sequence"].to_numpy())
        out.append(item)
    return {"threshold": float(threshold), "cap": cap, "policies": out}
