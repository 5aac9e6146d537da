"""The sonar orderings through the library's harness equal the direct orderings, and the
target position is estimated when none is recorded."""

from __future__ import annotations

import numpy as np
import pytest

from activeclass.experiments.sonar.config import ORDERING_POLICIES, SonarSettings
from activeclass.experiments.sonar.evaluation import run_orderings
from activeclass.experiments.sonar.pipeline import cumulative_curves, orderings


def _direct_orderings(data, res, settings):  # type: ignore[no-untyped-def]
    """The orderings computed directly (no harness), as the harness's seed-0 random ones."""
    return orderings(
        res.predicted,
        data.test.poses,
        res.target_position,
        rng=np.random.default_rng(0),
        n_random=settings.n_random,
    )


def test_harness_curves_equal_direct_orderings(tiny_data) -> None:  # type: ignore[no-untyped-def]
    settings = SonarSettings.tiny()
    res, problem = run_orderings(tiny_data, settings, seed=1)
    direct = _direct_orderings(tiny_data, res, settings)
    by_name = {c["policy"]: c for c in res.curves}
    assert set(by_name) == set(ORDERING_POLICIES)
    for name in ("predicted-informativeness", "initial", "min-distance", "max-angle"):
        expected = cumulative_curves(direct[name], res.correct)[0]
        np.testing.assert_allclose(by_name[name]["mean"][1:], expected)
        assert by_name[name]["n_views"] == list(range(problem.n_views + 1))
    # Random orderings: every curve ends at the total; the mean is linear in expectation.
    rnd = by_name["random"]
    assert rnd["n_episodes"][-1] == settings.n_random
    np.testing.assert_allclose(rnd["mean"][-1], res.correct.sum())
    assert rnd["sd"][-1] == pytest.approx(0.0, abs=1e-9)
    # The predicted ordering is at least as good as random at the start when it predicts
    # the informative frames (tiny data: the target is seen in a handful of frames).
    assert by_name["predicted-informativeness"]["mean"][3] >= rnd["mean"][3]


def test_orderings_use_an_estimated_target_position_when_none_is_given(tiny_data) -> None:  # type: ignore[no-untyped-def]
    from dataclasses import replace

    settings = SonarSettings.tiny()
    res, _ = run_orderings(replace(tiny_data, target_position=None), settings, seed=0)
    assert res.target_position is not None
    assert np.linalg.norm(res.target_position[:2] - tiny_data.target_position[:2]) < 0.5
    assert {c["policy"] for c in res.curves} == set(ORDERING_POLICIES)
    # Without a target position or a sonar geometry, the two geometric orderings drop out.
    res2, _ = run_orderings(replace(tiny_data, target_position=None, config=None), settings, seed=0)
    assert {c["policy"] for c in res2.curves} == {
        "predicted-informativeness",
        "random",
        "initial",
    }


def test_predicted_pixels_are_the_regressors_along_each_ordering(tiny_data) -> None:  # type: ignore[no-untyped-def]
    from dataclasses import replace

    from activeclass.experiments.sonar.evaluation import NOT_PREDICTED, predict_sonar
    from activeclass.experiments.sonar.problem import train_counts

    # by default the orderings regress labelled pixels: the prediction regresses correct ones
    settings = SonarSettings.tiny()
    res, problem = run_orderings(tiny_data, settings, seed=1)
    pred = predict_sonar(tiny_data, res, problem, None, settings, seed=1)
    thr = res.threshold.threshold
    frac = (
        train_counts(tiny_data.train, thr, "correct").sum()
        / train_counts(tiny_data.train, thr, "labelled").sum()
    )
    rnd = next(p for p in pred.predicted if p["policy"] == "random")
    assert 0 < frac < 1 and rnd["mean"][-1] == pytest.approx(frac * res.predicted.sum())
    settings = replace(settings, count="correct")  # the orderings' regressor is the prediction
    res, problem = run_orderings(tiny_data, settings, seed=1)
    pred = predict_sonar(tiny_data, res, problem, None, settings, seed=1)
    direct = _direct_orderings(tiny_data, res, settings)
    by_name = {p["policy"]: p for p in pred.predicted}
    assert set(by_name) == set(ORDERING_POLICIES)
    for name in ("predicted-informativeness", "initial", "min-distance", "max-angle"):
        expected = cumulative_curves(direct[name], res.predicted)[0]
        np.testing.assert_allclose(by_name[name]["mean"][1:], expected)
        assert max(by_name[name]["se"]) == pytest.approx(0.0, abs=1e-9)
    rnd = by_name["random"]
    assert rnd["mean"][-1] == pytest.approx(res.predicted.sum())
    # the measured side is the harness's curve of correct pixels
    meas = {m["policy"]: m for m in pred.measured}
    curve = next(c for c in res.curves if c["policy"] == "initial")
    np.testing.assert_allclose(meas["initial"]["mean"], curve["mean"])
    assert meas["random"]["se"][-1] == pytest.approx(0.0, abs=1e-9)  # every ordering ends equal
    assert 0 < meas["random"]["se"][3]  # over the random orderings of the one pass
    from activeclass.report import views_to_reach

    v = pred.headline["views_to_target"]["15_pixels"]["predicted-informativeness"]
    best = next(c for c in res.curves if c["policy"] == "predicted-informativeness")
    assert v["measured"] == views_to_reach(best, 15.0)
    assert v["predicted"] == views_to_reach(by_name["predicted-informativeness"], 15.0)
    assert "path-rh" in NOT_PREDICTED and "detection" not in pred.headline
