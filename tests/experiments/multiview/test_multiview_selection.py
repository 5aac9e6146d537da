"""Scoring and choosing candidates."""

from __future__ import annotations

import numpy as np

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
