"""Tests of the generated multi-view image set (activeclass.bench.synthetic_views)."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from activeclass.bench.synthetic_views import render_views, write_synthetic_manifest
from activeclass.errors import InvalidArgument


def test_the_manifest_lists_every_image_once_with_its_class_and_yaw(tmp_path) -> None:
    from PIL import Image

    path = write_synthetic_manifest(tmp_path / "set", n_classes=3, n_views=4, size=8)
    rows = list(csv.DictReader(path.open()))
    assert len(rows) == 12
    assert sorted({r["label"] for r in rows}) == ["obj0000", "obj0001", "obj0002"]
    assert sorted({float(r["view_deg"]) for r in rows}) == [0.0, 90.0, 180.0, 270.0]
    img = np.asarray(Image.open(tmp_path / "set" / rows[5]["path"]))
    assert img.shape == (8, 8) and img.dtype == np.uint8
    # the same seed writes the same images; another seed others
    again = write_synthetic_manifest(tmp_path / "again", n_classes=3, n_views=4, size=8)
    other = write_synthetic_manifest(tmp_path / "other", n_classes=3, n_views=4, size=8, seed=1)
    first = np.asarray(Image.open(tmp_path / "set" / rows[5]["path"]))
    assert np.array_equal(first, np.asarray(Image.open(again.parent / rows[5]["path"])))
    assert not np.array_equal(first, np.asarray(Image.open(other.parent / rows[5]["path"])))


def test_an_object_looks_different_from_its_mirror_view() -> None:
    pts = np.array([[0.5, 0.0, 0.3], [-0.2, 0.4, -0.5]])
    img = render_views(
        pts, np.array([0.1, 0.15]), np.array([1.0, 0.7]), np.array([0.0, 180.0]), size=16
    )
    assert img.shape == (2, 16, 16)
    assert not np.allclose(img[0], img[1][:, ::-1])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n_classes": 1}, "n_classes: expected an integer in"),
        ({"n_views": 2.5}, "n_views: expected an integer in"),
        ({"size": 1000}, "size: expected an integer in"),
        ({"noise": -1.0}, "noise: expected a finite number"),
    ],
)
def test_sizes_out_of_range_are_refused_by_name(tmp_path, kwargs, match) -> None:
    with pytest.raises(InvalidArgument, match=match):
        write_synthetic_manifest(tmp_path, **kwargs)
