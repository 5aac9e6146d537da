"""Depth-to-intensity mapping and feature detection on tiny renders (needs OpenCV)."""

from __future__ import annotations

import numpy as np
import pytest

from activeclass.errors import InvalidProblem
from activeclass.experiments.polyhedra.features import (
    depth_to_intensity,
    detect,
    resolve_detector,
    surf_available,
)
from activeclass.experiments.polyhedra.geometry import (
    Camera,
    Viewpoints,
    add_noise,
    platonic_solid,
    render,
)


def test_depth_to_intensity_is_the_documented_ramp() -> None:
    depth = np.array([1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5])
    # (4 - z) / 2 * 255, clipped to [0, 255], rounded half to even
    assert depth_to_intensity(depth).tolist() == [255, 255, 191, 128, 64, 0, 0]
    assert depth_to_intensity(depth, near=3.0, far=3.5).tolist() == [255, 255, 255, 255, 0, 0, 0]
    with pytest.raises(InvalidProblem, match="far must exceed near"):
        depth_to_intensity(depth, near=2.0, far=2.0)


def test_background_maps_to_black() -> None:
    cam = Camera(resolution=32)
    img = depth_to_intensity(render(platonic_solid("cube"), cam, Viewpoints(n_azimuths=1)))
    assert img.dtype == np.uint8
    assert img[0, 0, 0] == 0
    assert img[0, 16, 16] > 100


@pytest.fixture(scope="module")
def tiny_images() -> np.ndarray:
    cam = Camera(resolution=64)
    views = Viewpoints(n_azimuths=2, elevations_deg=(30.0,))
    depth = render(platonic_solid("cube"), cam, views)
    noisy = add_noise(depth, 0.25, rng=np.random.default_rng(3))
    return depth_to_intensity(np.concatenate([depth, noisy]))


@pytest.mark.parametrize("name", ["auto", "sift", "orb"])
def test_detect_on_tiny_render(tiny_images: np.ndarray, name: str) -> None:
    pytest.importorskip("cv2")
    resolved = resolve_detector(name)
    dims = {"sift": 128, "orb": 256, "surf": 64}[resolved]
    for img in tiny_images:
        feats = detect(img, name)
        assert feats.detector == resolved
        assert feats.descriptors.shape == (len(feats), dims)
        assert feats.points.shape == (len(feats), 2)
        assert ((feats.points >= 0) & (feats.points < 64)).all()
    # the vertex-on view of a cube has corners: the noise-free render yields keypoints,
    # and white noise adds more
    clean, noisy = detect(tiny_images[1], name), detect(tiny_images[3], name)
    assert len(clean) > 0
    assert len(noisy) >= len(clean)


def test_detector_resolution() -> None:
    pytest.importorskip("cv2")
    assert resolve_detector("auto") == ("surf" if surf_available() else "sift")
    if not surf_available():
        with pytest.raises(InvalidProblem, match="SURF"):
            resolve_detector("surf")
    with pytest.raises(InvalidProblem, match="detector must be one of"):
        resolve_detector("harris")


def test_detect_rejects_float_images() -> None:
    pytest.importorskip("cv2")
    with pytest.raises(InvalidProblem, match="uint8"):
        detect(np.zeros((8, 8)), "sift")
