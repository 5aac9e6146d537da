"""Scoring and choosing candidates."""

from __future__ import annotations

import numpy as np
import pytest

from activeclass.experiments.multiview.candidates import Candidate
from activeclass.experiments.multiview.selection import cell_confidence, choose


def test_cell_confidence_of_a_table_is_the_expected_posterior_of_the_truth() -> None:
    lik = np.array([[[0.8, 0.3], [0.2, 0.7]], [[0.5, 0.5], [0.5, 0.5]]])  # (M, O, C)
    cand = Candidate("t", 1.0, *(np.zeros(1),) * 7, table=lik, params={})  # type: ignore[arg-type]
    got = cell_confidence(cand)
    # view 0, class 0: 0.8 * 0.8/1.1 + 0.2 * 0.2/0.9; uninformative view 1: 1/2
    want00 = 0.8 * 0.8 / 1.1 + 0.2 * 0.2 / 0.9
    np.testing.assert_allclose(got, [[want00, 0.3 * 0.3 / 1.1 + 0.7 * 0.7 / 0.9], [0.5, 0.5]])


def test_choose_takes_the_lowest_training_cv_log_loss_among_the_fitted() -> None:
    scores = {"a": {"cv_logloss": 0.7}, "b": {"cv_logloss": 0.4}, "c": {"cv_logloss": 0.1}}
    assert choose(scores, ["a", "b"]) == "b"
    assert choose(scores, list(scores)) == "c"


def test_decisions_choose_the_best_passing_model_and_fall_back_when_none_passes() -> None:
    from activeclass.experiments.multiview.selection import choose_by_decisions

    def d(score: float, rand: float, passes: bool) -> dict:
        return {"score": score, "random_score": rand, "passes": passes, "z": [0.0] * 4}

    cv = {n: {"cv_logloss": v} for n, v in (("a", 0.1), ("b", 0.5), ("c", 0.9), ("e", 0.0))}
    dec = {"a": d(0.9, 0.95, False), "b": d(0.8, 0.7, True), "c": d(0.85, 0.6, True),
           "e": {"error": "InvalidProblem: no rows"}}  # fmt: skip
    name, why, trusted = choose_by_decisions(dec, cv)
    assert (name, trusted) == ("c", True) and "2 of 3 candidates passing" in why
    dec["b"]["passes"] = dec["c"]["passes"] = False
    name, why, trusted = choose_by_decisions(dec, cv)
    assert (name, trusted) == ("a", False) and "no candidate passes" in why
    name, why, trusted = choose_by_decisions({"e": dec["e"]}, cv)  # every replay failed
    assert name == "e" and "CV log-loss" in why


def test_decision_score_on_a_fitted_candidate(tiny_candidate) -> None:  # type: ignore[no-untyped-def]
    from activeclass.experiments.multiview.selection import decision_score

    cand, classes, view_deg = tiny_candidate
    s = decision_score(cand, classes, view_deg, seed=0, n_episodes=12)
    again = decision_score(cand, classes, view_deg, seed=0, n_episodes=12)
    assert s == again  # the plan comes from the seed alone
    assert s["n_instances"] >= 1 and len(s["accuracy"]["ig-adaptive"]) == 4
    assert s["score"] == pytest.approx(np.mean(s["accuracy"]["ig-adaptive"]), abs=1e-9)
    # the check's statistic is the paired mean over 1..4 views
    diff = np.mean(s["accuracy"]["ig-adaptive"]) - np.mean(s["accuracy"]["random"])
    assert s["difference_mean_1_to_k"] == pytest.approx(diff, abs=1e-5)  # curves: 6 digits


def test_the_heldout_replay_runs_in_either_pose_setting(tiny_candidate) -> None:  # type: ignore[no-untyped-def]
    from activeclass.errors import InvalidProblem
    from activeclass.experiments.multiview.heldout import heldout_replay

    cand, classes, view_deg = tiny_candidate
    m = len(view_deg)
    df, inst = heldout_replay(
        cand, classes, view_deg, setting="unknown", n_episodes=12, n_views=m, seed=0
    )
    # unknown pose: hypotheses are class x start view, and every episode's truth is its
    # sequence's class at the start the plan drew
    first = df[df["step"] == 1]
    cls = inst.label[first["instance"].to_numpy()]
    assert (first["hypothesis"].to_numpy() == cls * m + first["start_view"].to_numpy()).all()
    assert first["start_view"].nunique() > 1
    known, _ = heldout_replay(cand, classes, view_deg, n_episodes=12, n_views=m, seed=0)
    assert known["hypothesis"].max() < len(classes) <= df["hypothesis"].max()
    from activeclass.experiments.multiview.selection import decision_score

    s = decision_score(cand, classes, view_deg, seed=0, setting="unknown", n_episodes=12)
    assert s["n_instances"] == len(inst.rows) and len(s["accuracy"]["random"]) == 4
    with pytest.raises(InvalidProblem, match="setting: expected 'known' or 'unknown'"):
        heldout_replay(cand, classes, view_deg, setting="both", n_episodes=4, n_views=m, seed=0)
