"""Learning feature models from labelled observations, and their calibration."""

from __future__ import annotations

import numpy as np
import pytest

import activeclass as ac
from activeclass.models import Categorical, FeatureModel, Gaussian
from activeclass.models.learn import (
    calibration,
    fit_feature_model,
    fit_features,
    fit_visibility,
)

KINDS = ["categorical", "gaussian", "categorical"]


def true_model() -> FeatureModel:
    rng = np.random.default_rng(42)
    n, m = 3, 4
    feats = [
        Categorical(rng.dirichlet(np.ones(4), size=n)),
        Gaussian(rng.normal(size=n), rng.uniform(0.5, 2.0, size=n)),
        Categorical(rng.dirichlet(np.ones(2), size=n)),
    ]
    vis = rng.uniform(0.2, 0.9, (m, 3, n))
    vis[0, 1] = 0.0  # feature 1 is not in G(view 0)
    return FeatureModel(feats, visibility=vis)


def draw(model: FeatureModel, n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    h = rng.integers(model.n_hypotheses, size=n)
    v = rng.integers(model.n_views, size=n)
    return model.sample(v, h, rng=rng), h, v


def errors(fit: FeatureModel, truth: FeatureModel) -> np.ndarray:
    f, t = fit.features, truth.features
    return np.array(
        [
            np.abs(f[0].probs - t[0].probs).max(),  # type: ignore[union-attr]
            np.abs(f[1].mean - t[1].mean).max(),  # type: ignore[union-attr]
            np.abs(f[1].std - t[1].std).max(),  # type: ignore[union-attr]
            np.abs(f[2].probs - t[2].probs).max(),  # type: ignore[union-attr]
            np.abs(fit.visibility - truth.visibility).max(),
        ]
    )


def test_learning_recovers_parameters_as_data_grows() -> None:
    truth = true_model()
    errs = []
    for n in (300, 3000, 30000):
        x, h, v = draw(truth, n, seed=n)
        fit = fit_feature_model(x, h, v, kinds=KINDS, backend="numpy")
        errs.append(errors(fit, truth))
    errs_arr = np.array(errs)
    # every parameter error shrinks from 300 to 30000 observations (about 1/sqrt(n): 10x)
    assert np.all(errs_arr[2] < errs_arr[0] / 2) and np.all(errs_arr[1] < errs_arr[0])
    assert errs_arr[2].max() < 0.05
    fit = fit_feature_model(*draw(truth, 3000, 0), kinds=KINDS)
    assert np.all(fit.visibility[0, 1] == 0.0)  # structural zero recovered exactly


def test_sklearn_backend_matches_numpy() -> None:
    pytest.importorskip("sklearn")
    x, h, _v = draw(true_model(), 2000, seed=1)
    a = fit_features(x, h, kinds=KINDS, backend="numpy")
    b = fit_features(x, h, kinds=KINDS, backend="sklearn")
    np.testing.assert_allclose(a[0].probs, b[0].probs, rtol=1e-12)  # type: ignore[union-attr]
    np.testing.assert_allclose(a[2].probs, b[2].probs, rtol=1e-12)  # type: ignore[union-attr]
    np.testing.assert_allclose(a[1].mean, b[1].mean, rtol=1e-10)  # type: ignore[union-attr]
    np.testing.assert_allclose(a[1].std, b[1].std, rtol=1e-10)  # type: ignore[union-attr]


def test_laplace_smoothing_by_hand() -> None:
    # class 0: codes 0, 0, 2 with n_values = 3 -> (2+1, 0+1, 1+1) / (3+3)
    x = np.array([[0.0], [0.0], [2.0], [1.0]])
    (f,) = fit_features(x, [0, 0, 0, 1], kinds="categorical", n_values=3, backend="numpy")
    np.testing.assert_allclose(f.probs[0], [3 / 6, 1 / 6, 2 / 6])  # type: ignore[union-attr]
    np.testing.assert_allclose(f.probs[1], [1 / 4, 2 / 4, 1 / 4])  # type: ignore[union-attr]


def test_visibility_per_class_and_pooled() -> None:
    nan = np.nan
    x = np.array([[1.0], [nan], [1.0], [1.0], [nan], [nan]])
    y = np.array([0, 0, 0, 1, 1, 1])
    v = np.zeros(6, dtype=np.intp)
    q = fit_visibility(x, y, v)  # (2 + 1) / (3 + 2), (1 + 1) / (3 + 2)
    np.testing.assert_allclose(q[0, 0], [0.6, 0.4])
    q = fit_visibility(x, y, v, per_class=False)  # (3 + 1) / (6 + 2)
    np.testing.assert_allclose(q[0, 0], [0.5, 0.5])


def test_zero_variance_feature_is_floored() -> None:
    rng = np.random.default_rng(0)
    y = np.repeat([0, 1], 50)
    x = np.c_[np.full(100, 3.0), rng.normal(y, 1.0)]
    fit = fit_feature_model(x, y, np.zeros(100, np.intp), kinds="gaussian")
    g = fit.features[0]
    assert np.all(g.std == 1.0)  # type: ignore[union-attr]  # a constant: unit variance
    problem = ac.Problem(fit)
    b = ac.update(problem, problem.initial_belief(), 0, [3.5, 0.0])  # off the constant: same
    assert np.isfinite(b.log_probs).all()  # under both classes, so it cancels
    ref = FeatureModel([fit.features[1]], views=[[0]])
    rp = ac.Problem(ref)
    np.testing.assert_allclose(
        b.probs, ac.update(rp, rp.initial_belief(), 0, [0.0]).probs, rtol=1e-12
    )
    # a class-specific constant keeps the floor relative to the pooled variance
    x2 = np.c_[np.where(y == 0, 1.0, 2.0)]
    (f2,) = fit_features(x2, y, kinds="gaussian", var_floor=1e-3)
    np.testing.assert_allclose(f2.std, np.sqrt(1e-3 * 0.25))  # type: ignore[union-attr]


def test_bad_training_input() -> None:
    x = np.array([[0.0, 1.0], [1.0, 0.5], [1.0, 0.2]])
    with pytest.raises(ac.InvalidProblem, match=r"class\(es\) \[1\] of 3 have no training"):
        fit_feature_model(x, [0, 2, 2], [0, 0, 0], kinds=["categorical", "gaussian"])
    with pytest.raises(ac.InvalidProblem, match=r"y: expected shape \(3,\).*got \(2,\)"):
        fit_feature_model(x, [0, 1], [0, 0, 0], kinds=["categorical", "gaussian"])
    with pytest.raises(ac.InvalidProblem, match=r"expected 2 kinds.*got 3"):
        fit_feature_model(x, [0, 1, 1], [0, 0, 0], kinds=["categorical"] * 3)
    with pytest.raises(ac.InvalidProblem, match=r"view\(s\) \[1\] of 3"):
        fit_feature_model(x, [0, 1, 1], [0, 2, 2], kinds=["categorical", "gaussian"])
    with pytest.raises(ac.InvalidProblem, match="codes must be integers"):
        fit_feature_model(x, [0, 1, 1], [0, 0, 0], kinds="categorical")


def test_unseen_value_at_test_time_never_crashes() -> None:
    x = np.array([[0.0], [1.0], [0.0], [1.0]])
    fit = fit_feature_model(x, [0, 0, 1, 1], [0, 0, 0, 0], kinds="categorical")
    problem = ac.Problem(fit)
    b0 = problem.initial_belief()
    b = ac.update(problem, b0, 0, [7.0])
    np.testing.assert_allclose(b.probs, b0.probs)
    cal = calibration(fit, [[7.0], [0.0]], [0, 1], [0, 0])
    assert np.isfinite(cal.log_loss)


def test_calibration_of_a_well_specified_model() -> None:
    truth = true_model()
    fit = fit_feature_model(*draw(truth, 20000, seed=5), kinds=KINDS)
    x, h, v = draw(truth, 4000, seed=6)
    cal = calibration(fit, x, h, v, n_bins=10)
    assert cal.n == 4000 and cal.count.sum() == 4000
    assert cal.ece < 0.03
    ok = cal.count > 0  # each bin's accuracy is within 3 binomial standard errors (+ 0.02 for
    # the learned parameters) of its confidence
    c, a, k = cal.confidence[ok], cal.accuracy[ok], cal.count[ok]
    assert np.all(np.abs(a - c) < 3 * np.sqrt(c * (1 - c) / k) + 0.02)
    ref = calibration(truth, x, h, v)
    assert abs(cal.mean_log_likelihood - ref.mean_log_likelihood) < 0.02
    # fused instances (5 observations each) are classified better than single observations
    inst = np.repeat(np.arange(800), 5)
    rng = np.random.default_rng(7)
    hi = rng.integers(3, size=800)[inst]
    xi = truth.sample(v, hi, rng=rng)
    fused = calibration(fit, xi, hi, v, instances=inst)
    assert fused.n == 800 and fused.accuracy_overall > cal.accuracy_overall
    with pytest.raises(ac.InvalidProblem, match="different classes"):
        calibration(fit, x[:2], [0, 1], v[:2], instances=[0, 0])
