"""The view-specific density of held-out scores (activeclass.models.softscore.ScoreKDE)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import log_softmax

import activeclass as ac
from activeclass.errors import InvalidArgument, InvalidProblem
from activeclass.models.softscore import ScoreKDE, SoftScoreModel, fit_score_kde

M, C, D = 4, 3, 3


def _points(seed: int = 0, per: int = 3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``per`` held-out score vectors per (class, view); class c's scores lean to c."""
    rng = np.random.default_rng(seed)
    lab = np.repeat(np.arange(C), M * per)
    view = np.tile(np.repeat(np.arange(M), per), C)
    scores = rng.normal(size=(len(lab), D)) + 2.0 * np.eye(D)[lab] * (1 + view[:, None] % 2)
    return scores, lab, view


def _brute(kde: ScoreKDE, o: np.ndarray, leave_out: int | None = None) -> np.ndarray:
    """log[(1 - floor) mean_cell k + floor mean_class k] by explicit loops."""

    def embed(x: np.ndarray) -> np.ndarray:
        return np.sqrt(np.exp(log_softmax(x / kde.temperature)))

    e = embed(o)
    out = np.empty((kde.n_views, kde.n_classes))
    for m in range(kde.n_views):
        for c in range(kde.n_classes):
            cell, every = [], []
            for i, (z, lab, v) in enumerate(zip(kde.points, kde.label, kde.view, strict=True)):
                if lab != c or i == leave_out:
                    continue
                k = np.exp(-np.sum((e - embed(z)) ** 2) / (2 * kde.bandwidth**2))
                every.append(k)
                if any((v - w) % kde.n_views == m for w in kde.window):
                    cell.append(k)
            dc = np.mean(cell) if cell else 0.0
            out[m, c] = np.log((1 - kde.floor) * dc + kde.floor * np.mean(every))
    return out


@pytest.mark.parametrize("window", [(0, 1), (0,), (-1, 1)])
def test_density_and_leave_one_out_match_a_brute_force_sum(window: tuple[int, ...]) -> None:
    s, lab, view = _points()
    kde = ScoreKDE(s, lab, view, C, M, temperature=0.7, bandwidth=0.4, floor=0.2, window=window)
    o = np.random.default_rng(3).normal(size=(5, D)) * 2
    got = kde.log_likelihood_all(o)
    for b in range(len(o)):
        np.testing.assert_allclose(got[b], _brute(kde, o[b]), rtol=1e-10)
    loo = kde.log_likelihood_points()
    for i in (0, 7, len(s) - 1):
        np.testing.assert_allclose(loo[i], _brute(kde, s[i], leave_out=i), rtol=1e-10)


def test_floor_one_is_view_independent_and_cells_are_not() -> None:
    s, lab, view = _points()
    o = np.random.default_rng(4).normal(size=(6, D)) * 2
    flat = ScoreKDE(s, lab, view, C, M, floor=1.0).log_likelihood_all(o)
    np.testing.assert_allclose(flat, np.broadcast_to(flat[:, :1], flat.shape), rtol=1e-12)
    cells = ScoreKDE(s, lab, view, C, M, floor=0.05).log_likelihood_all(o)
    assert np.ptp(cells, axis=1).max() > 0.1


def test_far_outcomes_stay_finite() -> None:
    """Every kernel underflows relative to exp(0) far from the data: the shift keeps it finite
    and the ordering of classes by their nearest point."""
    s, lab, view = _points()
    kde = ScoreKDE(s, lab, view, C, M, bandwidth=0.01, floor=0.1)
    o = np.array([[40.0, 0.0, 0.0]])
    ll = kde.log_likelihood_all(o)
    assert np.isfinite(ll).all()
    assert (ll[0].argmax(axis=1) == 0).all()


def test_fit_chooses_the_grid_minimum_in_the_midway_geometry() -> None:
    s, lab, view = _points(per=2)
    fit = fit_score_kde(s, lab, view, n_classes=C, n_views=M, temperature=1.0)
    key = (fit.kde.bandwidth, fit.kde.floor)
    assert fit.grid[key] == min(fit.grid.values()) == fit.cv_logloss
    assert fit.kde.window == (0, 1)
    # the held-out evidence: each point scored by the cell of its two neighbouring views
    mid = ScoreKDE(s, lab, view, C, M, 1.0, fit.kde.bandwidth, fit.kde.floor, (-1, 1))
    np.testing.assert_allclose(fit.cv_log_lik, mid.log_likelihood_points(), rtol=1e-12)
    rows = np.arange(len(s))
    want = -np.mean(log_softmax(fit.cv_log_lik[rows, view], axis=1)[rows, lab])
    assert fit.cv_logloss == pytest.approx(want)


def test_a_view_specific_signal_is_found_and_used_by_the_planner() -> None:
    """Classes 0 and 1 look alike except at view 2: the fit keeps the cells, and from a belief
    split between 0 and 1 information gain picks view 2."""
    rng = np.random.default_rng(0)
    lab = np.repeat(np.arange(C), M * 4)
    view = np.tile(np.repeat(np.arange(M), 4), C)
    centre = np.eye(D)[np.where(lab == 2, 2, 0)] * 4.0
    centre[(lab == 1) & (view == 2)] = np.eye(D)[1] * 4.0
    s = centre + rng.normal(scale=0.3, size=centre.shape)
    fit = fit_score_kde(s, lab, view, n_classes=C, n_views=M, temperature=1.0, window=(0,))
    assert fit.kde.floor < 1.0
    idx = np.stack(
        [
            [np.flatnonzero((lab == c) & (view == m))[np.arange(4)] for c in range(C)]
            for m in range(M)
        ]
    )  # (M, C, 4)
    model = SoftScoreModel(fit.kde, s[idx], sample_log_lik=fit.kde.log_likelihood_points()[idx])
    ig = model.information_gain(np.array([0.5, 0.5, 0.0]))
    assert int(np.argmax(ig)) == 2
    problem = ac.Problem(model)
    df = ac.evaluate(problem, ["ig-adaptive"], max_views=1, n_episodes=4, rng=0)
    assert len(df)


def test_bad_input_is_named() -> None:
    s, lab, view = _points()
    bad = s.copy()
    bad[5, 1] = np.nan
    with pytest.raises(InvalidProblem, match=r"points\[5, 1\]: scores must be finite"):
        ScoreKDE(bad, lab, view, C, M)
    with pytest.raises(InvalidArgument, match="label: class indices"):
        ScoreKDE(s, lab + 1, view, C, M)
    with pytest.raises(InvalidArgument, match="view: view indices"):
        ScoreKDE(s, lab, view + M, C, M)
    with pytest.raises(InvalidProblem, match=r"classes \[2\] have no held-out scores"):
        keep = lab < 2
        ScoreKDE(s[keep], lab[keep], view[keep], C, M)
    with pytest.raises(InvalidArgument, match="bandwidth: must be > 0"):
        ScoreKDE(s, lab, view, C, M, bandwidth=0.0)
    with pytest.raises(InvalidArgument, match=r"floor: must be in \(0, 1\]"):
        ScoreKDE(s, lab, view, C, M, floor=0.0)
    with pytest.raises(InvalidArgument, match="label, view: expected shape"):
        ScoreKDE(s, lab[:-1], view, C, M)


# -- degenerate inputs (issue 24, item 4) -------------------------------------------------------


def test_fractional_labels_views_and_window_offsets_are_refused_not_truncated():
    pts = np.zeros((2, 2))
    with pytest.raises(
        InvalidArgument, match=r"label: class indices must be integers, got \[0.7, 1.9\]"
    ):
        ScoreKDE(pts, [0.7, 1.9], [0, 0], 2, 1)
    with pytest.raises(InvalidArgument, match=r"view: view indices must be integers"):
        ScoreKDE(pts, [0, 1], [0.5, 0], 2, 1)
    with pytest.raises(InvalidArgument, match=r"window\[0\] = 0.5: view offsets are integers"):
        ScoreKDE(pts, [0, 1], [0, 0], 2, 1, window=(0.5,))
    with pytest.raises(InvalidArgument, match=r"window = \[0\]: expected a tuple"):
        ScoreKDE(pts, [0, 1], [0, 0], 2, 1, window=[0])  # type: ignore[arg-type]
    with pytest.raises(InvalidArgument, match=r"n_classes = 2.0: expected an integer >= 1"):
        ScoreKDE(pts, [0, 1], [0, 0], 2.0, 1)  # type: ignore[arg-type]


def test_log_likelihood_all_of_a_nan_outcome_is_an_error():
    kde = ScoreKDE(np.zeros((2, 2)), [0, 1], [0, 0], 2, 1)
    with pytest.raises(InvalidProblem, match=r"outcomes\[0, 0\]: scores must be finite"):
        kde.log_likelihood_all(np.array([[np.nan, 0.0]]))
    assert np.isfinite(kde.log_likelihood_all(np.zeros((1, 2)))).all()
