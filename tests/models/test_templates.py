"""Tests of the pose-aware templates (activeclass.models.templates)."""

from __future__ import annotations

import numpy as np
import pytest

from activeclass.errors import InvalidArgument, InvalidProblem
from activeclass.models.softscore import SoftScoreModel
from activeclass.models.templates import (
    PoseTemplates,
    fit_templates,
    gap_shrink,
    sequence_grid,
)


def _grid(seed: int = 0, q_per_class: int = 2, c: int = 3, m: int = 6, d: int = 4):
    """Sequences whose descriptor turns on a circle, offset along a third axis by class."""
    rng = np.random.default_rng(seed)
    yaw = np.arange(m) * 2 * np.pi / m
    rows, cls = [], []
    for k in range(c):
        for _ in range(q_per_class):
            base = np.zeros((m, d))
            base[:, 0] = np.cos(yaw + k)
            base[:, 1] = np.sin(yaw + k)
            base[:, 2] = 1.5 * k
            rows.append(base + rng.normal(0, 0.05, size=(m, d)))
            cls.append(k)
    return np.stack(rows), np.array(cls)


def test_sequence_grid_keeps_complete_sequences() -> None:
    x = np.arange(10, dtype=float)[:, None] * np.ones((1, 2))
    label = np.array([0, 0, 0, 1, 1, 1, 1, 0, 0, 1])
    view = np.array([0, 1, 2, 0, 1, 2, 2, 0, 1, 0])
    seq = np.array(["a", "a", "a", "b", "b", "b", "b", "c", "c", "d"])
    grid, gcls, names = sequence_grid(x, label, view, seq, n_classes=2, n_views=3)
    assert names == ("a", "b") and gcls.tolist() == [0, 1]  # c and d miss a view
    np.testing.assert_allclose(grid[1, 2], [5.5, 5.5])  # two images in one bin: their mean
    with pytest.raises(InvalidProblem, match=r"classes \[1\] have no training sequence"):
        sequence_grid(x[:3], label[:3] * 0, view[:3], seq[:3], n_classes=2, n_views=3)


def test_templates_interpolate_between_training_yaws() -> None:
    grid, gcls = _grid()
    tpl = PoseTemplates.from_grid(grid, gcls, n_classes=3, temperature=1.0, offset=0.5)
    np.testing.assert_allclose(tpl.templates[:, 2], 0.5 * (grid[:, 2] + grid[:, 3]))
    np.testing.assert_allclose(tpl.templates[:, 5], 0.5 * (grid[:, 5] + grid[:, 0]))  # wraps
    x = tpl.templates[2, 4][None]  # sequence 2 is class 1
    ll = tpl.log_likelihood_all(x)
    assert ll.shape == (1, 6, 3)
    assert np.unravel_index(np.argmax(ll[0]), (6, 3)) == (4, 1)
    # the mixture over the class's sequences, by hand
    d2 = ((tpl.templates[gcls == 1, 4] - x) ** 2).sum(axis=1)
    assert ll[0, 4, 1] == pytest.approx(np.log(np.mean(np.exp(-d2))))
    with pytest.raises(InvalidArgument, match="offset"):
        PoseTemplates.from_grid(grid, gcls, n_classes=3, temperature=1.0, offset=1.0)
    with pytest.raises(InvalidArgument, match="temperature"):
        PoseTemplates(tpl.templates, gcls, 0.0, 3)


def test_fit_templates_is_leave_one_view_out_and_serves_both_poses() -> None:
    grid, gcls = _grid(1)
    fit = fit_templates(grid, gcls, n_classes=3, n_samples=8, rng=np.random.default_rng(0))
    q, m, _ = grid.shape
    assert fit.cv_log_lik.shape == (q * m, m, 3) and fit.samples.shape == (m, 3, 8, 4)
    # the held-out image never sees itself: perturbing it leaves its own-view templates alone
    own = fit.cv_log_lik[np.arange(q * m), fit.cv_view]
    assert (own.argmax(axis=1) == fit.cv_label).mean() > 0.9
    known = SoftScoreModel(fit.templates, fit.samples)
    unknown = SoftScoreModel(fit.templates, fit.samples, pose="unknown")
    assert unknown.n_hypotheses == 3 * m
    b = np.full(3 * m, 1 / (3 * m))
    ig_u = unknown.information_gain(b)
    # with a uniform start every rotation is worth the same, and a pose-aware first look gains
    # more than the class alone is worth (it also tells the pose)
    np.testing.assert_allclose(ig_u, ig_u[0], rtol=1e-9)
    assert ig_u[0] > known.information_gain(np.full(3, 1 / 3)).min()


def test_gap_shrink_on_a_smooth_curve_and_a_noisy_one() -> None:
    m = 72
    yaw = np.arange(m) * 2 * np.pi / m
    smooth = np.stack([np.cos(yaw), np.sin(yaw)], axis=1)[None]  # R(g) ~ a g^4, no noise
    assert gap_shrink(smooth) == pytest.approx(1 / 16, abs=0.01)
    rng = np.random.default_rng(0)
    noise = rng.normal(size=(1, m, 50))  # pure noise: R does not change with the gap
    assert gap_shrink(noise) == pytest.approx(1.0, abs=0.05)
    assert gap_shrink(smooth[:, :4]) == 1.0
