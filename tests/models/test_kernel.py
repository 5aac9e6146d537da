"""Kernel predictors of informativeness and likelihood parameters at untried locations."""

from __future__ import annotations

import numpy as np
import pytest

import activeclass as ac
from activeclass.models import Categorical, FeatureModel
from activeclass.models.kernel import (
    GaussianProcess,
    NadarayaWatson,
    interpolate_visibility,
    predict_information_gain,
)


def smooth(x: np.ndarray) -> np.ndarray:
    return np.sin(2 * np.pi * x[:, 0]) * np.cos(np.pi * x[:, 1])


def test_nadaraya_watson_interpolates_a_smooth_function() -> None:
    rng = np.random.default_rng(0)
    x = rng.uniform(0, 1, (150, 2))
    y = smooth(x) + 0.05 * rng.standard_normal(150)
    nw = NadarayaWatson().fit(x, y)
    # the cross-validated bandwidth is an interior minimum of the LOO error
    i = int(np.argmin(nw.cv_errors_))
    assert 0 < i < nw.cv_errors_.size - 1
    xt = rng.uniform(0.15, 0.85, (200, 2))
    mean, std = nw.predict(xt, return_std=True)
    rmse = float(np.sqrt(np.mean((mean - smooth(xt)) ** 2)))
    assert rmse < 0.15  # the function spans [-1, 1]
    base = float(np.sqrt(np.mean((y.mean() - smooth(xt)) ** 2)))
    assert rmse < base / 3
    assert std.shape == (200,) and np.all(std > 0)
    # a tiny fixed bandwidth reproduces the training values
    exact = NadarayaWatson(bandwidth=1e-4).fit(x, y)
    np.testing.assert_allclose(exact.predict(x), y, atol=1e-9)
    ess = nw.effective_sample_size(np.array([[0.5, 0.5], [40.0, 40.0]]))
    assert ess[0] > 2.0 and ess[1] == pytest.approx(1.0)


def test_nadaraya_watson_circular_heading() -> None:
    rng = np.random.default_rng(1)
    th = rng.uniform(-np.pi, np.pi, 200)
    x = np.c_[rng.uniform(0, 1, 200), th]
    y = np.cos(th) + x[:, 0]
    query = np.array([[0.5, np.pi - 0.01], [0.5, -np.pi + 0.01]])  # 0.02 rad apart
    circ = NadarayaWatson(circular=[1]).fit(x, y).predict(query)
    assert abs(circ[0] - circ[1]) < 0.01  # neighbours across the wrap are neighbours
    assert np.all(np.abs(circ - (np.cos(query[:, 1]) + 0.5)) < 0.15)
    # in degrees, with explicit scales: same answer as radians with matching scales
    deg = NadarayaWatson(circular=[1], period=360.0, scales=[0.3, 60.0], bandwidth=0.5)
    rad = NadarayaWatson(circular=[1], scales=[0.3, np.pi / 3], bandwidth=0.5)
    a = deg.fit(np.c_[x[:, 0], np.degrees(th)], y).predict(
        np.c_[query[:, 0], np.degrees(query[:, 1])]
    )
    b = rad.fit(x, y).predict(query)
    np.testing.assert_allclose(a, b, rtol=1e-10)


def test_nadaraya_watson_multi_output_and_errors() -> None:
    x = np.linspace(0, 1, 20)
    y = np.c_[x, x**2]
    nw = NadarayaWatson().fit(x, y)
    m, s = nw.predict([[0.5]], return_std=True)
    assert m.shape == s.shape == (1, 2)
    with pytest.raises(ac.InvalidProblem, match=r"expected 1 columns.*got shape \(1, 4\)"):
        nw.predict([[0.1, 0.2, 0.3, 0.4]])
    with pytest.raises(ac.InvalidProblem, match="y: expected 20 rows"):
        NadarayaWatson().fit(x, y[:5])
    with pytest.raises(ac.InvalidProblem, match="circular: dimension 3 out of range"):
        NadarayaWatson(circular=[3]).fit(x, y)
    with pytest.raises(ac.InvalidProblem, match="call fit"):
        NadarayaWatson().predict([[0.0]])


def test_gaussian_process_interpolates_with_uncertainty() -> None:
    pytest.importorskip("sklearn")
    rng = np.random.default_rng(2)
    x = rng.uniform(0, 1, (60, 2))
    y = smooth(x) + 0.05 * rng.standard_normal(60)
    gp = GaussianProcess().fit(x, y)
    xt = rng.uniform(0.15, 0.85, (100, 2))
    mean, std = gp.predict(xt, return_std=True)
    assert float(np.sqrt(np.mean((mean - smooth(xt)) ** 2))) < 0.1
    far = gp.predict(np.array([[5.0, 5.0]]), return_std=True)[1]
    assert far[0] > 5 * std.mean()  # uncertainty grows away from the data
    with pytest.raises(ac.InvalidProblem, match="expected 2 columns"):
        gp.predict(np.zeros((3, 3)))


def test_interpolate_visibility_and_information_gain() -> None:
    # a feature visible with probability that falls off linearly with distance along a line
    locs = np.linspace(0, 1, 21)[:, None]
    q = np.clip(1.0 - locs[:, 0], 0, 1)
    vis = np.stack([q, q], axis=-1)[:, None, :]  # (21, 1, 2)
    model = FeatureModel([Categorical([[0.9, 0.1], [0.1, 0.9]])], visibility=vis)
    new = np.array([[0.25], [0.5], [0.75]])
    moved = interpolate_visibility(model, locs, new)
    assert moved.n_views == 3
    np.testing.assert_allclose(moved.visibility[:, 0, 0], [0.75, 0.5, 0.25], atol=0.03)
    mean, _std = predict_information_gain(model, locs, new)
    truth = FeatureModel(model.features, visibility=moved.visibility).information_gain(
        np.array([0.5, 0.5])
    )
    np.testing.assert_allclose(mean, truth, atol=0.02)
    assert np.all(np.diff(mean) < 0)  # farther is less informative
    with pytest.raises(ac.InvalidProblem, match="expected 21 rows"):
        interpolate_visibility(model, locs[:5], new)


def test_per_dimension_cross_validation_drops_an_irrelevant_dimension() -> None:
    # pose-like rows (x, y, z, heading); the value depends on x and the heading only
    rng = np.random.default_rng(0)

    def f(x: np.ndarray) -> np.ndarray:
        return np.exp(-((x[:, 0] - 5) ** 2) / 4) * np.cos(x[:, 3])

    def poses(n: int) -> np.ndarray:
        return np.c_[
            rng.uniform(2, 8, n),
            rng.uniform(0, 10, n),
            rng.uniform(0, 1, n),
            rng.uniform(-np.pi, np.pi, n),
        ]

    x = poses(175)
    y = f(x) + 0.05 * rng.standard_normal(175)
    xt = poses(300)
    plain = NadarayaWatson(circular=[3]).fit(x, y)
    ard = NadarayaWatson(circular=[3], per_dimension=True).fit(x, y)
    assert ard.cv_error_ <= plain.cv_error_
    assert ard.scales_[1] / plain.scales_[1] >= 4  # y is irrelevant: widened or dropped
    rmse = lambda m: float(np.sqrt(np.mean((m.predict(xt) - f(xt)) ** 2)))  # noqa: E731
    assert rmse(ard) < 0.6 * rmse(plain)
