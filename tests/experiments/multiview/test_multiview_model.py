"""Observation models, problems built from them, and the sweep policy."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import activeclass as ac
from activeclass.errors import InvalidProblem
from activeclass.experiments.multiview import model as mvm
from activeclass.experiments.multiview.descriptors import (
    HOGDescriptor,
    PixelPCA,
    area_resize,
    make_descriptor,
)
from activeclass.experiments.multiview.policies import Sweep


def _records(seed: int, n_classes: int = 3, n_views: int = 6, n_seq: int = 2) -> mvm.CVRecords:
    """Cross-validation records of random features with a class offset."""
    rng = np.random.default_rng(seed)
    label = np.repeat(np.arange(n_classes), n_views * n_seq)
    view = np.tile(np.arange(n_views), n_classes * n_seq)
    seq = np.repeat(np.arange(n_classes * n_seq), n_views).astype(str)
    yaw = view * 360.0 / n_views
    feats = (
        rng.normal(size=(len(label), 5)) + 2.0 * label[:, None] * np.cos(np.deg2rad(yaw))[:, None]
    )
    return mvm.cross_validate(feats, label, view, seq, yaw, n_classes=n_classes, n_views=n_views)


def test_class_distances_matches_brute_force() -> None:
    rng = np.random.default_rng(1)
    ref, q = rng.normal(size=(20, 4)), rng.normal(size=(7, 4))
    cls = rng.integers(0, 4, size=20)
    cls[cls == 3] = 2  # class 3 absent
    d = mvm.class_distances(ref, cls, q, 4)
    for i in range(7):
        for c in range(3):
            assert d[i, c] == pytest.approx(np.linalg.norm(ref[cls == c] - q[i], axis=1).min())
    assert np.isinf(d[:, 3]).all()


def test_cross_validation_holds_out_alternate_viewpoints() -> None:
    rec = _records(0)
    # within every sequence, folds alternate with the viewpoint
    assert set(np.unique(rec.fold)) == {0, 1}
    np.testing.assert_array_equal(rec.fold, rec.view % 2)
    assert rec.dist.shape == (len(rec.label), 3)
    np.testing.assert_array_equal(rec.pred, rec.dist.argmin(axis=1))


@given(
    seed=st.integers(0, 2**16),
    kind=st.sampled_from(mvm.MODELS),
    alpha=st.floats(0.1, 50),
    bandwidth=st.floats(0.0, 3.0),
    beta=st.floats(0.05, 5.0),
)
def test_likelihood_tables_are_valid(
    seed: int, kind: str, alpha: float, bandwidth: float, beta: float
) -> None:
    rec = _records(seed)
    tab = mvm.likelihood_table(
        kind, rec, n_classes=3, n_views=6, alpha=alpha, bandwidth=bandwidth, beta=beta
    )
    assert tab.shape == (6, 3, 3)
    assert (tab > 0).all()
    np.testing.assert_allclose(tab.sum(axis=1), 1.0, atol=1e-12)
    ac.Problem(tab)  # the library accepts it as a likelihood


def test_fit_model_picks_from_grid_and_is_valid() -> None:
    rec = _records(3)
    for kind in mvm.MODELS:
        f = mvm.fit_model(kind, rec, n_classes=3, n_views=6)
        np.testing.assert_allclose(f.likelihood.sum(axis=1), 1.0, atol=1e-12)
        assert f.cv_loglik == pytest.approx(max(ll for _, ll in f.grid))
        assert 0.0 <= f.cv_reliability.ece <= 1.0
        assert f.cv_loglik < 0


def test_confusion_counts_without_smoothing_limit() -> None:
    # With tiny alpha and no view smoothing the table approaches the empirical frequencies.
    rec = _records(5)
    tab = mvm.likelihood_table("confusion", rec, n_classes=3, n_views=6, alpha=1e-9, bandwidth=0)
    for c in range(3):
        for m in range(6):
            sel = (rec.label == c) & (rec.view == m)
            freq = np.bincount(rec.pred[sel], minlength=3) / sel.sum()
            np.testing.assert_allclose(tab[m, :, c], freq, atol=1e-6)


def test_reliability_of_perfect_table() -> None:
    tab = np.tile(np.eye(3) * 0.97 + 0.01, (2, 1, 1))  # (2 views, 3 outcomes, 3 classes)
    lab = np.array([0, 1, 2, 0])
    rel, ll, acc = mvm.reliability(tab, np.array([0, 1, 0, 1]), lab, lab)
    assert acc == 1.0
    assert ll == pytest.approx(np.log(0.98))
    assert rel.ece == pytest.approx(0.02)


def test_informativeness_zero_for_uninformative_view() -> None:
    tab = np.stack([np.full((3, 3), 1 / 3), np.eye(3) * 0.9 + 0.1 / 3 - 0.1 / 3 * np.eye(3)])
    tab /= tab.sum(axis=1, keepdims=True)
    info = mvm.informativeness(tab)
    assert info.shape == (3, 2)
    np.testing.assert_allclose(info[:, 0], 0.0, atol=1e-12)
    assert (info[:, 1] > 0.5).all()
    # prior-weighted mean = the library's information gain from the uniform prior
    p = ac.Problem(tab)
    np.testing.assert_allclose(info.mean(axis=0), ac.information_gain(p, p.initial_belief()))


def test_known_pose_problem_costs() -> None:
    tab = mvm.likelihood_table(
        "confusion", _records(0), n_classes=3, n_views=6, alpha=1, bandwidth=1
    )
    deg = np.arange(6) * 60.0
    p = mvm.known_pose_problem(tab, ["a", "b", "c"], deg, start_view=1)
    assert p.travel_costs[0, 5] == 60.0 and p.travel_costs[0, 3] == 180.0
    np.testing.assert_allclose(p.start_costs, [60, 0, 60, 120, 180, 120])


def test_unknown_pose_problem_shifts_views() -> None:
    tab = mvm.likelihood_table("kernel", _records(2), n_classes=3, n_views=6, alpha=1, bandwidth=1)
    deg = np.arange(6) * 60.0
    p = mvm.unknown_pose_problem(tab, ["a", "b", "c"], deg)
    assert (p.n_hypotheses, p.n_views, p.n_decisions) == (18, 6, 3)
    lik = p.likelihood
    for r in range(6):
        for c in range(3):
            for s in range(6):
                np.testing.assert_array_equal(lik[r, :, c * 6 + s], tab[(s + r) % 6, :, c])
    assert p.loss[1, 6:12].sum() == 0 and p.loss[1, :6].min() == 1
    assert p.start_costs[0] == 0


def test_unknown_pose_observations_and_problem_agree() -> None:
    obs = np.array([[0, 1, 2, 3], [4, 5, 6, 7]])
    exp, hyp, src = mvm.unknown_pose_observations(obs, np.array([1, 0]))
    assert exp.shape == (8, 4)
    np.testing.assert_array_equal(exp[4 * 0 + 2], [2, 3, 0, 1])  # instance 0 started at view 2
    np.testing.assert_array_equal(hyp, [4, 5, 6, 7, 0, 1, 2, 3])
    np.testing.assert_array_equal(src, [0, 0, 0, 0, 1, 1, 1, 1])


def test_sweep_policy_rotates_from_start() -> None:
    tab = np.tile(np.eye(2)[None] * 0.8 + 0.1, (6, 1, 1))
    deg = np.arange(6) * 60.0
    p = mvm.known_pose_problem(tab, ["a", "b"], deg, start_view=4)
    df = ac.evaluate(
        p,
        [Sweep(2)],
        max_views=6,
        n_episodes=3,
        rng=0,
        hypotheses=[0, 1, 0],
        observations=np.zeros((3, 6), dtype=int),
        random_orderings=1,
    )
    views = df[df.step >= 1].groupby("episode")["view"].apply(list).tolist()
    # 4 -> 0 -> 2, then 4 is taken: next available after 2+2 in the turning direction is 5
    assert views[0] == [4, 0, 2, 5, 1, 3]
    with pytest.raises(InvalidProblem, match="step"):
        Sweep(0)


def test_descriptors_shapes_and_fit_on_training_only() -> None:
    rng = np.random.default_rng(0)
    imgs = [rng.random((20 + i, 30)) for i in range(12)]
    d = PixelPCA(size=8, n_components=5).fit(imgs[:8])
    f = d.transform(imgs)
    assert f.shape == (12, 5)
    with pytest.raises(InvalidProblem, match="fit"):
        PixelPCA().transform(imgs)
    np.testing.assert_allclose(area_resize(np.ones((7, 5)), 3), np.ones((3, 3)))
    pytest.importorskip("skimage")
    h = make_descriptor("hog").fit(imgs).transform(imgs[:2])
    assert isinstance(make_descriptor("hog"), HOGDescriptor) and h.shape[0] == 2
    with pytest.raises(InvalidProblem, match="descriptor"):
        make_descriptor("sift")


def test_ig_first_then_random_takes_the_best_view_first_then_random_ones() -> None:
    from activeclass.experiments.multiview.policies import IGFirstThenRandom

    weak = np.array([[0.55, 0.45], [0.45, 0.55]])
    strong = np.array([[0.95, 0.05], [0.05, 0.95]])
    tab = np.stack([weak, weak, strong, weak, weak])  # view 2 is the informative one
    df = ac.evaluate(ac.Problem(tab), [IGFirstThenRandom()], max_views=3, n_episodes=40, rng=0)
    first = df[df["step"] == 1]["view"]
    assert (first == 2).all()
    second = df[df["step"] == 2]["view"]
    assert second.nunique() > 1 and (second != 2).all()
