"""Scoring the fitted candidates and choosing one: calibration, the per-view and per-cell checks,
and the decision-focused choice.

Everything here reads a :class:`~activeclass.experiments.multiview.candidates.Candidate`'s
held-out log-likelihoods: ``cv_ll`` (training folds, the only numbers the choice uses) and
``test_ll`` (reported, never used to choose).

The default rule (:func:`choose_by_decisions`, ``--model auto``) chooses the model by what the
planner does with it: :func:`decision_score` replays ``random`` and ``ig-adaptive`` on the
candidate's held-out training instances (:func:`~.heldout.heldout_replay`: each training image
seen through the model of the other fold, midway between two training views as a test frame
is, at twice its angular gap) with known pose, or in the run's own setting with
``--select-pose run`` (with unknown pose: the unknown-pose planner from a random start of each
training sequence; on the shared sets it changed the choices but not the planner's test
results beyond noise, at about 20 times the cost at 1,200 hypotheses, so it is not the
default), and scores the candidate by the mean accuracy of
``ig-adaptive`` at 1..``k`` views. A candidate passes the **planner check** when, on those
held-out instances, ``ig-adaptive``'s accuracy averaged over 1..``k`` views is at least
``random``'s (the paired mean difference, one statistic rather than ``k`` noisy ones, is
>= 0; its s.e., clustered by training sequence, is reported) and its training-only per-view
information gain does not rank the held-out per-view accuracy backwards (Spearman >= 0, or
undefined when either is flat). A planner has to match random on data it was not fitted to
before it may choose views: "not significantly worse" is too weak a bar on a few dozen
held-out sequences (on COIL-20 a candidate behind random at every k passed it and lost 0.18
at one view on the test frames; that rule was changed after seeing that test result). The
choice is the best passing candidate; when none passes, the **fallback rule**: the candidate
with the best held-out ``random`` accuracy at 1..``k`` views, flagged ``planner_trusted =
False``: its views should then be chosen at random, not by its information gain, and the
report says so beside the ``ig-adaptive`` rows it still shows. :func:`choose` (``--model
logloss``) is the former rule, the lowest CV single-view log-loss.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.special import log_softmax, logsumexp

from activeclass.experiments.multiview import model as mvm
from activeclass.experiments.multiview.candidates import Candidate

__all__ = [
    "DECISION_VIEWS",
    "cell_confidence",
    "choose",
    "choose_by_decisions",
    "class_log_posterior",
    "decision_score",
    "score_candidate",
    "single_view_accuracy",
]


def class_log_posterior(ll: NDArray[np.float64], view: NDArray[np.intp], pose: str) -> NDArray[Any]:
    """Single-view class log-posterior (uniform prior), ``(n, C)``: at the image's own view with
    known pose, marginalized over the (uniform) unknown start view otherwise."""
    if pose == "known":
        return np.asarray(log_softmax(ll[np.arange(len(ll)), view], axis=1))
    return np.asarray(log_softmax(logsumexp(ll, axis=1), axis=1))


def score_candidate(
    cand: Candidate,
    pose: str,
    *,
    test_label: NDArray[np.intp],
    test_view: NDArray[np.intp],
) -> dict[str, Any]:
    """Calibration and the Spearman check of one candidate (CV: training only; test: reported).

    Returns a dict with ``cv_logloss``, ``cv_ece``, ``cv_accuracy``, ``cv_reliability`` (a
    10-bin reliability diagram; single view, ``pose``), the same on the test images, ``ig_from_prior_per_view`` (known pose, uniform prior),
    ``test_accuracy_per_view`` and ``spearman_ig_vs_test_accuracy``, and the same check per
    (class, view) cell, ``spearman_cells_vs_test_accuracy`` (:func:`cell_confidence` against
    the test accuracy of the cell), beside ``test_accuracy_sd_across_views`` (how much room the
    per-view check has: when views differ little on average, its correlation is noise).
    """
    out: dict[str, Any] = {"params": cand.params}
    for part, ll, view, lab in (
        ("cv", cand.cv_ll, cand.cv_view, cand.cv_label),
        ("test", cand.test_ll, test_view, test_label),
    ):
        lp = class_log_posterior(ll, view, pose)
        rel, _, acc = mvm._reliability_of_rows(np.exp(lp), lab)
        out[f"{part}_logloss"] = float(-np.mean(lp[np.arange(len(lab)), lab]))
        out[f"{part}_ece"] = rel.ece
        out[f"{part}_accuracy"] = acc
        out[f"{part}_reliability"] = {
            "confidence": rel.confidence.tolist(),
            "accuracy": rel.accuracy.tolist(),
            "count": rel.count.tolist(),
        }
    c_n = cand.test_ll.shape[2]
    ig = np.asarray(cand.model.information_gain(np.full(c_n, 1.0 / c_n)))
    lp_known = class_log_posterior(cand.test_ll, test_view, "known")
    right = np.argmax(lp_known, axis=1) == test_label
    m_n = cand.test_ll.shape[1]
    acc_v = np.array([right[test_view == m].mean() for m in range(m_n)])
    rho = _spearman(ig, acc_v)
    out["ig_from_prior_per_view"] = ig.tolist()
    out["test_accuracy_per_view"] = acc_v.tolist()
    out["spearman_ig_vs_test_accuracy"] = float(rho)
    # the same check per (class, view): does the model know where each class is recognized?
    conf = cell_confidence(cand).ravel()  # (M * C,) training only
    acc_cell = np.full((m_n, c_n), np.nan)
    for m in range(m_n):
        for c in range(c_n):
            sel = (test_view == m) & (test_label == c)
            if sel.any():
                acc_cell[m, c] = right[sel].mean()
    ok = np.isfinite(acc_cell.ravel())
    a = acc_cell.ravel()[ok]
    rho_c = _spearman(conf[ok], a)
    out["spearman_cells_vs_test_accuracy"] = float(rho_c)
    out["test_accuracy_sd_across_views"] = float(acc_v.std())
    return out


def _spearman(a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    """Spearman's rank correlation; NaN when either side is constant (fewer than two distinct
    values: a flat side ranks nothing)."""
    from scipy.stats import spearmanr

    if len(np.unique(a)) < 2 or len(np.unique(b)) < 2:
        return float("nan")
    return float(spearmanr(a, b).statistic)


def cell_confidence(cand: Candidate) -> NDArray[np.float64]:
    """``(M, C)``, training only: the expected single-view posterior of class ``c`` at view
    ``m`` under a uniform prior, over the model's outcomes of ``(c, m)`` (its held-out samples
    for the soft models, the table's outcome distribution for the hard ones)."""
    lik = cand.table
    if lik is None and hasattr(cand.model, "atom_table"):  # planning outcomes as a table
        lik = cand.model.atom_table().likelihood
    if lik is not None:  # (M, O, C)
        with np.errstate(invalid="ignore", divide="ignore"):
            post = np.nan_to_num(lik / lik.sum(axis=2, keepdims=True))
        return np.asarray((lik * post).sum(axis=1))
    table = cand.soft("known").mc_table  # (M, N', N, S): log p(o_{m,h,s} | h', m)
    post = np.exp(log_softmax(table, axis=1))
    h = np.arange(table.shape[1])
    return np.asarray(post[:, h, h, :].mean(axis=-1))


def choose(scores: dict[str, dict[str, Any]], candidates: Sequence[str]) -> str:
    """The candidate with the lowest held-out (training CV) single-view log-loss."""
    return min(candidates, key=lambda k: scores[k]["cv_logloss"])


#: Views of the decision-focused score (accuracy at 1..k, the paired check at every k).
DECISION_VIEWS = 4
#: Episodes of each candidate's held-out replay (per policy).
DECISION_EPISODES = 200


def decision_score(
    cand: Candidate,
    classes: tuple[str, ...],
    view_deg: NDArray[np.float64],
    *,
    seed: int,
    setting: str = "known",
    n_episodes: int = DECISION_EPISODES,
    k: int = DECISION_VIEWS,
) -> dict[str, Any]:
    """The planner on the candidate's held-out training instances in the pose ``setting``
    (``known`` or ``unknown``; training only).

    Returns a dict with ``accuracy`` (policy -> accuracy at 1..k), ``difference``, ``se``,
    ``z`` (``ig-adaptive`` minus ``random`` at 1..k, s.e. clustered by training sequence),
    ``difference_mean_1_to_k``, ``se_mean_1_to_k``, ``z_mean_1_to_k`` (the same for the
    accuracy averaged over 1..k views: the check's statistic),
    ``views_to_95`` (policy -> views, ``None``: not within ``M`` views), ``spearman_ig_vs_
    heldout_accuracy`` (training-only per-view IG from the uniform prior against held-out
    single-view accuracy per view), ``score`` (mean ``ig-adaptive`` accuracy at 1..k),
    ``passes`` (the planner check, see the module docstring), ``n_instances`` and
    ``n_sequences_left_out``; or ``{"error": reason}`` when the replay cannot run.
    """
    from activeclass.errors import Error
    from activeclass.experiments.multiview import stats
    from activeclass.experiments.multiview.heldout import heldout_replay
    from activeclass.models import cluster_se
    from activeclass.report import views_to_reach

    m_n = len(view_deg)
    k = min(k, m_n)
    try:
        df, inst = heldout_replay(
            cand, classes, view_deg, setting=setting, n_episodes=n_episodes, n_views=m_n,
            seed=seed,
        )  # fmt: skip
    except Error as exc:
        return {"error": f"{type(exc).__name__}: {exc}"}
    acc: dict[str, list[float]] = {}
    v95: dict[str, int | None] = {}
    for c in stats.curves(df, "heldout"):
        if c["metric"] == "accuracy":
            acc[c["policy"]] = [float(x) for x in c["mean"][:k]]
            v95[c["policy"]] = views_to_reach(c, 0.95)
    paired = [
        p
        for p in stats.paired_differences(df, steps=range(1, k + 1))
        if p["policy"] == "ig-adaptive"
    ]
    z = [p["z"] for p in paired]
    ig = np.asarray(cand.model.information_gain(np.full(len(classes), 1.0 / len(classes))))
    lp = class_log_posterior(cand.cv_ll, cand.cv_view, "known")
    right = np.argmax(lp, axis=1) == cand.cv_label
    acc_v = np.array([right[cand.cv_view == m].mean() for m in range(m_n)])
    rho = _spearman(ig, acc_v)
    # the check: the mean accuracy over 1..k views, paired per episode, clustered by sequence
    mean_k = df[df["step"] <= k].groupby(["policy", "episode"])["correct"].mean().unstack(0)
    seq = df[df["step"] == 1].groupby("episode")["sequence"].first().reindex(mean_k.index)
    d = (mean_k["ig-adaptive"] - mean_k["random"]).to_numpy(float)
    se_area = cluster_se(d, seq.to_numpy())
    z_area = float(d.mean()) / se_area if se_area > 0 else None
    matches_random = bool(d.mean() >= -1e-12)  # the check: ig-adaptive at least matches random
    return {
        "difference_mean_1_to_k": float(d.mean()),
        "se_mean_1_to_k": float(se_area),
        "z_mean_1_to_k": z_area,
        "accuracy": acc,
        "difference": [p["difference"] for p in paired],
        "se": [p["se"] for p in paired],
        "z": z,
        "views_to_95": v95,
        "spearman_ig_vs_heldout_accuracy": float(rho),
        "score": float(np.mean(acc["ig-adaptive"])),
        "random_score": float(np.mean(acc["random"])),
        "passes": bool(matches_random and not rho < 0),
        "n_instances": len(inst.rows),
        "n_sequences_left_out": inst.n_left_out,
    }


def choose_by_decisions(
    decisions: dict[str, dict[str, Any]], scores: dict[str, dict[str, Any]]
) -> tuple[str, str, bool]:
    """``(name, why, planner_trusted)``: the best passing candidate by held-out ``ig-adaptive``
    accuracy (ties: lower CV log-loss), else the fallback rule (module docstring). Candidates
    whose held-out replay failed are left out; when every one failed, the CV log-loss rule."""
    ok = {n: d for n, d in decisions.items() if "error" not in d}
    if not ok:
        name = choose(scores, list(decisions))
        return name, "no held-out replay could run: lowest CV log-loss", True
    passing = [n for n, d in ok.items() if d["passes"]]
    if passing:
        name = max(passing, key=lambda n: (ok[n]["score"], -scores[n]["cv_logloss"]))
        d = ok[name]
        return (
            name,
            f"best held-out ig-adaptive accuracy at 1..{len(d['z'])} views "
            f"({d['score']:.3f}) among the {len(passing)} of {len(ok)} candidates passing "
            "the planner check",
            True,
        )
    name = max(ok, key=lambda n: (ok[n]["random_score"], -scores[n]["cv_logloss"]))
    return (
        name,
        f"no candidate passes the planner check: best held-out random accuracy "
        f"({ok[name]['random_score']:.3f}); its information gain should not choose views",
        False,
    )


def single_view_accuracy(
    cand: Candidate, test_label: NDArray[np.intp], test_view: NDArray[np.intp]
) -> float:
    """Single-view test accuracy of the candidate's own classifier (known pose, MAP); test
    images of classes without training images (label -1) are left out."""
    ok = test_label >= 0
    lp = class_log_posterior(cand.test_ll[ok], test_view[ok], "known")
    return float(np.mean(np.argmax(lp, axis=1) == test_label[ok]))
