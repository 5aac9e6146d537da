"""Matching, outcomes and the learned observation model."""

from __future__ import annotations

import numpy as np
import pytest

from activeclass.errors import InvalidProblem
from activeclass.experiments.polyhedra.correspondence import (
    CorrespondenceTable,
    extract_templates,
    fit_observation_model,
    match_counts,
    measure_correspondences,
    outcomes,
)
from activeclass.experiments.polyhedra.features import Features
from activeclass.experiments.polyhedra.geometry import Camera, Viewpoints, platonic_solid, render


def _features(desc: np.ndarray, pts: np.ndarray) -> Features:
    return Features(pts.astype(np.float32), np.ones(len(desc), np.float32), desc.astype(np.float32))


def test_ratio_test_and_offset_gate() -> None:
    # template: descriptors e0, e1, e2 at pixels (0,0), (10,0), (20,0)
    tmpl = _features(np.eye(3), np.array([[0, 0], [10, 0], [20, 0]]))
    # query 0 equals e0 (distinct: passes), query 1 is halfway between e1 and e2 (ambiguous:
    # d1 = d2, fails the ratio test), query 2 equals e2 but sits 30 px away from it
    query = _features(
        np.array([[1, 0, 0], [0, 0.5, 0.5], [0, 0, 1]]), np.array([[0, 0], [15, 0], [50, 0]])
    )
    counts, margin = match_counts(query, [tmpl], ratio=0.8, max_offset_px=None)
    assert counts.tolist() == [2]
    assert margin[0] == pytest.approx(1.0)  # exact matches: d1 = 0
    counts, _ = match_counts(query, [tmpl], ratio=0.8, max_offset_px=10.0)
    assert counts.tolist() == [1]
    counts, _ = match_counts(query, [tmpl], ratio=1.0, max_offset_px=None)
    assert counts.tolist() == [2]  # d1 < d2 is strict


def test_tiny_templates_and_empty_queries_give_zero() -> None:
    one = _features(np.eye(3)[:1], np.zeros((1, 2)))
    empty = _features(np.zeros((0, 3)), np.zeros((0, 2)))
    full = _features(np.eye(3), np.zeros((3, 2)))
    assert match_counts(full, [one, full], max_offset_px=None)[0].tolist() == [0, 3]
    assert match_counts(empty, [full])[0].tolist() == [0]
    with pytest.raises(InvalidProblem, match="ratio"):
        match_counts(full, [full], ratio=0.0)
    with pytest.raises(InvalidProblem, match=r"templates\[0\]"):
        match_counts(full, [_features(np.eye(4), np.zeros((4, 2)))])


def test_outcomes_ties_and_none() -> None:
    counts = np.array([[1, 4, 4], [0, 0, 0], [2, 1, 0], [3, 3, 0]])
    margin = np.array([[0.9, 0.2, 0.3], [0, 0, 0], [0.1, 0.9, 0], [0.5, 0.5, 0]])
    assert outcomes(counts, margin).tolist() == [2, 3, 0, 0]


def _table() -> CorrespondenceTable:
    # 2 classes, 1 view, 4 renders; counts[h, 0, r, j]
    counts = np.array(
        [
            [[[3, 1], [2, 0], [0, 0], [1, 2]]],  # class 0: outcomes 0, 0, none, 1
            [[[0, 5], [1, 1], [0, 2], [0, 3]]],  # class 1: outcomes 1, 0 (tie, margin), 1, 1
        ]
    )
    margin = np.zeros(counts.shape)
    margin[1, 0, 1] = [0.6, 0.3]
    return CorrespondenceTable(("a", "b"), counts, margin, np.ones(counts.shape[:3], int))


def test_fit_observation_model_by_hand() -> None:
    fit = fit_observation_model(_table(), alpha=1.0)
    assert fit.likelihood.shape == (1, 3, 2)
    np.testing.assert_array_equal(fit.confusion_counts[0], [[2, 1], [1, 3], [1, 0]])
    # (count + 1) / (4 + 3)
    np.testing.assert_allclose(fit.likelihood[0], np.array([[3, 2], [2, 4], [2, 1]]) / 7)
    np.testing.assert_allclose(fit.likelihood.sum(axis=1), 1.0)
    # correct: class a: 3, 2, 0, 1 -> 1.5; class b: 5, 1, 2, 3 -> 2.75
    np.testing.assert_allclose(fit.expected_correct, [[1.5, 2.75]])
    # false: class a: 1, 0, 0, 2 -> 0.75; class b: 0, 1, 0, 0 -> 0.25
    np.testing.assert_allclose(fit.expected_false, [[0.75, 0.25]])
    assert fit.outcome_names == ["a", "b", "none"]
    with pytest.raises(InvalidProblem, match="alpha"):
        fit_observation_model(_table(), alpha=0.0)


def test_subset_reorders_both_axes() -> None:
    sub = _table().subset(["b", "a"])
    np.testing.assert_array_equal(sub.counts[0, 0, 0], [5, 0])
    np.testing.assert_array_equal(sub.correct()[:, 0, 0], [5, 3])
    with pytest.raises(InvalidProblem, match=r"classes\[0\]"):
        _table().subset(["c"])


def test_measure_correspondences_tiny_pipeline() -> None:
    pytest.importorskip("cv2")
    cam = Camera(resolution=64)
    views = Viewpoints(n_azimuths=2, elevations_deg=(30.0,))
    names = ["tetrahedron", "cube"]
    clean = np.stack([render(platonic_solid(n), cam, views) for n in names])
    templates = extract_templates(clean, detector="sift")
    serial = extract_templates(clean, detector="sift", workers=1)
    pairs = zip(
        [f for per in templates for f in per], [f for per in serial for f in per], strict=True
    )
    for got, ref in pairs:
        np.testing.assert_array_equal(got.descriptors, ref.descriptors)
        np.testing.assert_array_equal(got.points, ref.points)
    kwargs = {"n_renders": 3, "detector": "sift", "rng": np.random.default_rng(5)}
    table = measure_correspondences(clean, templates, names, **kwargs)
    assert table.counts.shape == (2, 2, 3, 2)
    assert table.detector == "sift"
    assert (table.counts >= 0).all() and (table.n_keypoints > 0).all()
    assert (table.counts.sum(axis=3) <= table.n_keypoints).all()
    kwargs["rng"] = np.random.default_rng(5)
    again = measure_correspondences(clean, templates, names, **kwargs)
    np.testing.assert_array_equal(table.counts, again.counts)
    # the (class, view) pairs on threads or one after another: the same table, bit for bit
    for workers in (1, 3):
        kwargs["rng"] = np.random.default_rng(5)
        other = measure_correspondences(clean, templates, names, workers=workers, **kwargs)
        np.testing.assert_array_equal(other.counts, table.counts)
        np.testing.assert_array_equal(other.margin, table.margin)
        np.testing.assert_array_equal(other.n_keypoints, table.n_keypoints)
