"""Threshold learning, kernel prediction of informativeness and view orderings."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from activeclass.errors import InvalidProblem
from activeclass.experiments.sonar.pipeline import (
    PoseKernelRegressor,
    correct_target_pixels,
    cumulative_curves,
    learn_threshold,
    orderings,
    pose_sq_distances,
    view_angles,
    views_to_reach,
)


def _shared_data() -> Path:
    env = os.environ.get("ACTIVECLASS_SHARED_DATA")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[3] / ".." / "shared" / "data"


def _brute_errors(x: np.ndarray, y: np.ndarray, thr: float) -> int:
    return int(((x > thr) != y).sum())


def test_threshold_separable_data_is_found_exactly() -> None:
    rng = np.random.default_rng(0)
    bg = rng.uniform(0.0, 1.0, 5000)
    tg = rng.uniform(1.5, 3.0, 80)
    x = np.r_[bg, tg]
    y = np.r_[np.zeros(bg.size, bool), np.ones(tg.size, bool)]
    res = learn_threshold(x, y)
    assert res.n_errors == 0 and res.accuracy == 1.0
    assert bg.max() < res.threshold < tg.min()


def test_threshold_known_optimum_for_overlapping_classes() -> None:
    # Background Exp(1), target N(6, 1) with 2% prevalence; the optimal cut t solves
    # pi_t N(t; 6, 1) = pi_b exp(-t)  (equal densities weighted by prevalence).
    rng = np.random.default_rng(1)
    n = 400_000
    y = rng.random(n) < 0.02
    x = np.where(y, rng.normal(6.0, 1.0, n), rng.exponential(1.0, n))
    res = learn_threshold(x, y)
    from scipy.optimize import brentq
    from scipy.stats import norm

    t_star = brentq(lambda t: 0.02 * norm.pdf(t, 6, 1) - 0.98 * np.exp(-t), 2.0, 6.0)
    assert abs(res.threshold - t_star) < 0.25
    assert res.n_errors == _brute_errors(x, y, res.threshold)


@given(
    st.lists(st.tuples(st.integers(0, 6), st.booleans()), min_size=1, max_size=40),
)
def test_threshold_equals_brute_force(pairs: list[tuple[int, bool]]) -> None:
    x = np.array([p[0] for p in pairs], dtype=float)
    y = np.array([p[1] for p in pairs])
    res = learn_threshold(x, y)
    cands = np.r_[x.min() - 1, np.unique(x)]
    best = min(_brute_errors(x, y, t) for t in cands)
    assert res.n_errors == best == _brute_errors(x, y, res.threshold)


def test_threshold_bad_input() -> None:
    with pytest.raises(InvalidProblem, match="same shape"):
        learn_threshold(np.zeros(3), np.zeros(4, bool))
    with pytest.raises(InvalidProblem, match="finite"):
        learn_threshold(np.array([0.0, np.nan]), np.zeros(2, bool))


def test_correct_target_pixels_counts() -> None:
    img = np.array([[[0.1, 0.9], [0.8, 0.2]]])
    mask = np.array([[[True, True], [False, False]]])
    np.testing.assert_array_equal(correct_target_pixels(img, mask, 0.5), [1])


def _poses_around(rng: np.random.Generator, n: int) -> np.ndarray:
    return np.column_stack(
        [
            rng.uniform(-6, 0, n),
            rng.uniform(-1.5, 1.5, n),
            rng.uniform(1.0, 1.6, n),
            rng.uniform(-0.6, 0.6, n),
        ]
    )


def _informativeness(poses: np.ndarray) -> np.ndarray:
    """Target pixels seen from a pose: large near 3.5 m ahead of the target, facing it."""
    d = np.hypot(poses[:, 0] + 3.5, poses[:, 1])
    return 100 * np.exp(-(d**2) / 0.5) * np.exp(-(poses[:, 3] ** 2) / 0.1)


def test_kernel_predictor_ranks_near_frames_above_far_ones() -> None:
    rng = np.random.default_rng(2)
    train = _poses_around(rng, 150)
    values = _informativeness(train) + rng.normal(0, 3, 150)
    reg = PoseKernelRegressor.fit(train, values)
    near = np.array([[-3.5, 0.0, 1.3, 0.0], [-3.3, 0.2, 1.2, 0.1], [-3.7, -0.1, 1.4, -0.1]])
    far = np.array([[-0.5, 1.2, 1.3, 0.0], [-5.8, -1.2, 1.2, 0.4], [-3.5, 0.0, 1.3, 2.5]])
    pred_near, pred_far = reg.predict(near), reg.predict(far)
    assert pred_near.min() > pred_far.max()
    # Bandwidth by cross-validation beats the extremes of the grid.
    test = _poses_around(rng, 300)
    truth = _informativeness(test)
    err = np.mean((reg.predict(test) - truth) ** 2)
    for ps, hs in ((0.05, 0.035), (5.0, np.pi)):
        other = PoseKernelRegressor(train, values, ps, hs)
        assert err < np.mean((other.predict(test) - truth) ** 2)
    # The heading wraps: +179 deg and -179 deg are 2 deg apart.
    a = np.array([[0, 0, 0, np.deg2rad(179.0)]])
    b = np.array([[0, 0, 0, np.deg2rad(-179.0)]])
    np.testing.assert_allclose(pose_sq_distances(a, b, 1.0, 1.0), np.deg2rad(2.0) ** 2)


def test_kernel_predictor_is_finite_far_from_data() -> None:
    train = np.array([[0.0, 0, 0, 0], [1.0, 0, 0, 0]])
    reg = PoseKernelRegressor(train, np.array([1.0, 5.0]), 0.01, 0.01)
    out = reg.predict(np.array([[100.0, 0, 0, 0]]))
    np.testing.assert_allclose(out, [5.0])  # the nearest frame's value, not NaN


def test_orderings_and_curves() -> None:
    rng = np.random.default_rng(3)
    m = 20
    poses = np.column_stack([np.linspace(-8, 0, m), np.zeros(m), np.ones(m), np.zeros(m)])
    pred = rng.random(m)
    target = np.array([-3.0, 0.0, 0.0])
    o = orderings(pred, poses, target, rng=rng, n_random=7)
    assert set(o) == {"predicted-informativeness", "random", "initial", "min-distance", "max-angle"}
    assert o["random"].shape == (7, m)
    for v in o.values():
        assert np.all(np.sort(v, axis=1) == np.arange(m))
    assert o["predicted-informativeness"][0, 0] == np.argmax(pred)
    assert o["min-distance"][0, 0] == np.argmin(np.abs(poses[:, 0] + 3.0))
    ang = view_angles(poses, target)
    assert o["max-angle"][0, 0] == np.argmax(ang)
    np.testing.assert_allclose(view_angles(np.array([[0.0, 0, 1, 0]]), np.zeros(3)), 0.0)
    per_view = np.arange(m, dtype=float)
    curves = cumulative_curves(o["initial"], per_view)
    np.testing.assert_array_equal(curves[0], np.cumsum(per_view))
    np.testing.assert_array_equal(views_to_reach(curves, 10.0), [5.0])  # 0+1+2+3+4
    assert np.isnan(views_to_reach(curves, 1e9)[0])
    assert "min-distance" not in orderings(pred, poses, None, rng=rng)


def test_threshold_on_real_aris_frames() -> None:
    """Learn on ARIS water-tank frames with masks; report held-out pixel accuracy."""
    root = _shared_data() / "marine-debris-fls" / "watertank-segmentation"
    if not (root / "Images").is_dir():
        pytest.skip(f"real ARIS frames not found at {root} (set ACTIVECLASS_SHARED_DATA)")
    cv2 = pytest.importorskip("cv2")

    def load(ids: range) -> tuple[np.ndarray, np.ndarray]:
        imgs, masks = [], []
        for i in ids:
            name = f"marine-debris-aris3k-{i}.png"
            img = cv2.imread(str(root / "Images" / name), cv2.IMREAD_GRAYSCALE)
            mask = cv2.imread(str(root / "Masks" / name), cv2.IMREAD_GRAYSCALE)
            if img is None or mask is None:
                continue
            imgs.append(img.astype(np.float32) / 255.0)
            # Objects of interest; the tank wall (label 11) counts as background.
            masks.append((mask > 0) & (mask != 11))
        return np.stack(imgs), np.stack(masks)

    # Every tenth frame for learning, the frames halfway between for testing (60 each).
    train_x, train_y = load(range(0, 600, 10))
    test_x, test_y = load(range(5, 600, 10))
    res = learn_threshold(train_x, train_y)
    pred = test_x > res.threshold
    acc = float((pred == test_y).mean())
    baseline = 1.0 - float(test_y.mean())
    tp = int((pred & test_y).sum())
    print(
        f"ARIS threshold={res.threshold:.3f} train_acc={res.accuracy:.4f} "
        f"test_acc={acc:.4f} all-background={baseline:.4f} "
        f"tp={tp} recall={tp / test_y.sum():.4f} precision={tp / max(pred.sum(), 1):.3f}"
    )
    # The learned cut can never do worse than "all background" on its own training data,
    # and brightness does separate some objects from the tank floor.
    assert res.accuracy >= 1.0 - float(train_y.mean())
    assert acc >= baseline - 0.002
    assert tp > 0
