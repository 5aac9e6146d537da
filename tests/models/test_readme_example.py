"""The README's worked feature-model example, with the numbers it quotes."""

from __future__ import annotations

import numpy as np

import activeclass as ac
from activeclass.models import Categorical, FeatureModel, Gaussian
from activeclass.models.learn import calibration, fit_feature_model


def test_readme_feature_model_example() -> None:
    truth = FeatureModel(
        [Categorical([[0.2, 0.8], [0.6, 0.4]]), Gaussian(mean=[1.0, 1.6], std=[0.3, 0.5])],
        visibility=[[[1, 1], [0, 0]], [[0, 0], [1.0, 0.4]], [[1, 1], [1, 1]]],
    )
    rng = np.random.default_rng(0)
    h, v = rng.integers(2, size=3000), rng.integers(3, size=3000)
    x = truth.sample(v, h, rng=rng)
    model = fit_feature_model(x, h, v, kinds=["categorical", "gaussian"])
    np.testing.assert_allclose(model.features[1].mean.round(2), [1.0, 1.63])  # type: ignore[union-attr]
    np.testing.assert_allclose(model.visibility[1, 1].round(2), [1.0, 0.39])
    ht, vt = rng.integers(2, size=2000), rng.integers(3, size=2000)
    cal = calibration(model, truth.sample(vt, ht, rng=rng), ht, vt)
    assert round(cal.ece, 3) == 0.018 and round(cal.accuracy_overall, 3) == 0.812

    problem = ac.Problem(model, hypotheses=["mine", "rock"])
    est = model.information_gain_with_se(problem.prior)
    np.testing.assert_array_equal(est.exact, [True, False, False])
    np.testing.assert_allclose(est.value.round(3), [0.092, 0.431, 0.315])
    np.testing.assert_allclose(est.standard_error.round(4), [0.0, 0.0058, 0.0068])
    b = ac.update(problem, problem.initial_belief(), 1, [np.nan, 0.9])
    np.testing.assert_allclose(b.probs.round(3), [0.925, 0.075])

    df = ac.evaluate(problem, ["random", "ig-adaptive"], max_views=2, n_episodes=200, rng=0)
    acc = df.groupby(["policy", "step"])["correct"].mean().unstack()
    assert acc.loc["ig-adaptive", 1] > acc.loc["random", 1]
