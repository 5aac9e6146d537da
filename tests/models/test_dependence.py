"""Dependent features: double counting under the conditional-independence model, and the remedy."""

from __future__ import annotations

import numpy as np
import pytest

import activeclass as ac
from activeclass.models import Categorical, FeatureModel
from activeclass.models.dependence import (
    conditional_mutual_information,
    find_dependent_features,
    merge_features,
)
from activeclass.models.learn import calibration, fit_feature_model

P_A = np.array([[0.7, 0.3], [0.2, 0.8]])  # P(A = v | h): rows h0, h1


def duplicated_data(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Columns: A, a duplicate of A, an independent fair coin C."""
    rng = np.random.default_rng(seed)
    y = rng.integers(2, size=n)
    a = (rng.random(n) < P_A[y, 1]).astype(float)
    c = (rng.random(n) < 0.5).astype(float)
    return np.c_[a, a, c], y


def test_duplicated_feature_double_counts_information_gain() -> None:
    uniform = np.array([0.5, 0.5])
    truth = FeatureModel([Categorical(P_A)], views=[[0]]).information_gain(uniform)[0]
    # I(H; A) by hand: H(A) - H(A | H) with P(A = 1) = 0.55
    h = lambda p: -p * np.log(p) - (1 - p) * np.log(1 - p)  # noqa: E731
    assert truth == pytest.approx(h(0.55) - 0.5 * (h(0.3) + h(0.8)), abs=1e-12)

    x, y = duplicated_data(4000, seed=0)
    views = np.zeros(y.size, dtype=np.intp)
    always = np.ones((1, 3, 2))
    naive = fit_feature_model(x, y, views, kinds="categorical", visibility=always)
    ig_naive = naive.information_gain(uniform)[0]
    # The CI model believes A and its copy are two independent looks: it reports
    # I(H; A, A') for independent copies, about 1.6x the truth here.
    assert ig_naive > 1.4 * truth

    found = find_dependent_features(x, y, kinds="categorical", threshold=0.05)
    assert found.groups == ((0, 1),)
    assert found.pairs[0][:2] == (0, 1) and found.pairs[0][2] > 0.3
    assert found.normalized[0, 1] > 0.95 and found.cmi[0, 2] < 0.01

    merged = merge_features(x, found.groups, kinds="categorical")
    assert merged.sources == ((0, 1), (2,)) and merged.kinds == ("categorical", "categorical")
    fixed = fit_feature_model(merged.X, y, views, kinds=merged.kinds, visibility=np.ones((1, 2, 2)))
    assert fixed.information_gain(uniform)[0] == pytest.approx(truth, abs=0.02)

    # The double counting also shows as overconfident posteriors on held-out data.
    xt, yt = duplicated_data(4000, seed=1)
    vt = np.zeros(yt.size, dtype=np.intp)
    over = calibration(naive, xt, yt, vt)
    xm = merge_features(np.vstack([x, xt]), found.groups, kinds="categorical").X[y.size :]
    good = calibration(fixed, xm, yt, vt)
    assert over.ece > 0.1 > 0.03 > good.ece
    assert over.log_loss > good.log_loss


def test_cmi_of_continuous_features() -> None:
    rng = np.random.default_rng(3)
    y = rng.integers(2, size=3000)
    g = rng.normal(y, 1.0)
    x = np.c_[g, g + 0.05 * rng.standard_normal(3000), rng.normal(y, 1.0)]
    cmi, _norm = conditional_mutual_information(x, y, kinds="gaussian")
    assert cmi[0, 1] > 1.0 and cmi[0, 2] < 0.02 and cmi[1, 2] < 0.02
    np.testing.assert_allclose(cmi, cmi.T)
    found = find_dependent_features(x, y, kinds="gaussian")
    assert found.groups == ((0, 1),)
    merged = merge_features(x, found.groups, kinds="gaussian")
    np.testing.assert_array_equal(merged.X, x[:, [0, 2]])


def test_merge_keeps_hidden_states_and_checks_groups() -> None:
    nan = np.nan
    x = np.array([[0.0, 1.0], [nan, 1.0], [nan, nan], [1.0, nan]])
    merged = merge_features(x, [[0, 1]], kinds="categorical")
    col = merged.X[:, 0]
    assert np.isnan(col[2]) and len(set(col[[0, 1, 3]].tolist())) == 3
    with pytest.raises(ac.InvalidProblem, match="feature 0 is in more than one group"):
        merge_features(x, [[0, 1], [0]], kinds="categorical")
    with pytest.raises(ac.InvalidProblem, match="feature 5 out of range"):
        merge_features(x, [[0, 5]], kinds="categorical")


def test_all_pairs_at_once_equals_the_pair_by_pair_count(monkeypatch: pytest.MonkeyPatch) -> None:
    import activeclass.models.dependence as dep

    rng = np.random.default_rng(5)
    y = rng.integers(3, size=400)
    a = rng.integers(4, size=400)
    x = np.c_[a, (a + (rng.random(400) < 0.2)) % 4, rng.integers(3, size=400), y % 2].astype(float)
    fast = conditional_mutual_information(x, y, kinds="categorical")
    monkeypatch.setattr(dep, "_MAX_JOINT_CODES", 0)  # the pair-by-pair reference
    slow = conditional_mutual_information(x, y, kinds="categorical")
    for f, s in zip(fast, slow, strict=True):
        np.testing.assert_allclose(f, s, rtol=1e-12, atol=1e-15)
    assert fast[0][0, 1] > 0.5 > 0.05 > fast[0][0, 2]
