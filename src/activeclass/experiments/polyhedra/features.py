"""Salient features of depth maps: the depth-to-intensity mapping and the keypoint detector.

The paper extracted OpenCV SURF features. SURF is patented and missing from every OpenCV build
on PyPI, so :func:`resolve_detector` picks SURF only when the installed OpenCV has it and falls
back to SIFT (``opencv-python-headless`` ships it); ORB can be chosen explicitly. Every result
records the detector that actually ran.

Depth-to-intensity mapping (fixed)
----------------------------------
A depth map becomes an 8-bit grey image by the linear ramp

.. math:: I = \\operatorname{round}\\left(255 \\cdot \\operatorname{clip}\\left(
          \\frac{\\text{far} - z}{\\text{far} - \\text{near}}, 0, 1\\right)\\right),

with ``near = distance - 1`` m and ``far = distance + 1`` m for the default camera (the bounding
sphere of a unit-circumradius solid): nearer is brighter, the background (at ``far``) is black,
and noise pushing a depth outside ``[near, far]`` saturates.

OpenCV is optional: it is imported inside the functions that need it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from activeclass.errors import InvalidProblem

__all__ = [
    "DETECTORS",
    "Features",
    "depth_to_intensity",
    "detect",
    "make_detector",
    "resolve_detector",
    "surf_available",
]

#: Detector names accepted by :func:`resolve_detector` (``"auto"`` = SURF if present, else SIFT).
DETECTORS: tuple[str, ...] = ("auto", "surf", "sift", "orb")


@dataclass(frozen=True, eq=False)
class Features:
    """Keypoints and descriptors of one image.

    Attributes
    ----------
    points : ndarray of shape (n_keypoints, 2), float32
        Keypoint (column, row) positions in pixels.
    sizes : ndarray of shape (n_keypoints,), float32
        Keypoint diameters in pixels.
    descriptors : ndarray of shape (n_keypoints, n_dims), float32
        Descriptors compared by Euclidean distance (ORB's binary descriptors are unpacked to
        0/1 floats, so the distance is the square root of the Hamming distance).
    detector : str
        The detector that ran: ``"surf"``, ``"sift"`` or ``"orb"``.
    """

    points: np.ndarray = field(repr=False)
    sizes: np.ndarray = field(repr=False)
    descriptors: np.ndarray = field(repr=False)
    detector: str = "sift"

    def __len__(self) -> int:
        return int(self.points.shape[0])


def depth_to_intensity(depth: np.ndarray, *, near: float = 2.0, far: float = 4.0) -> np.ndarray:
    """Map depth in metres to 8-bit intensity: ``near`` -> 255, ``far`` -> 0, linear between.

    Parameters
    ----------
    depth : ndarray of shape (..., H, W)
    near, far : float
        Depths (metres) mapped to white and black; ``far > near``.

    Returns
    -------
    ndarray of shape (..., H, W), uint8

    Examples
    --------
    >>> depth_to_intensity(np.array([[1.0, 2.0, 3.0, 4.0, 9.0]])).tolist()
    [[255, 255, 128, 0, 0]]
    """
    if not far > near:
        raise InvalidProblem(f"far must exceed near, got near={near!r}, far={far!r}")
    scaled = np.clip((far - np.asarray(depth, dtype=float)) / (far - near), 0.0, 1.0)
    return np.round(255.0 * scaled).astype(np.uint8)


def surf_available() -> bool:
    """Whether the installed OpenCV can create a SURF detector (needs a non-free build)."""
    try:
        import cv2
    except ImportError:
        return False
    xf = getattr(cv2, "xfeatures2d", None)
    if xf is None or not hasattr(xf, "SURF_create"):
        return False
    try:
        xf.SURF_create()
    except cv2.error:  # "This algorithm is patented and is excluded in this configuration"
        return False
    return True


def resolve_detector(name: str = "auto") -> str:
    """The detector that will run for ``name``: ``"auto"`` means SURF if available, else SIFT.

    Raises
    ------
    InvalidProblem
        If ``name`` is unknown, or ``"surf"`` is requested but the installed OpenCV lacks it.
    """
    if name not in DETECTORS:
        raise InvalidProblem(f"detector must be one of {DETECTORS}, got {name!r}")
    if name == "auto":
        return "surf" if surf_available() else "sift"
    if name == "surf" and not surf_available():
        raise InvalidProblem(
            "detector='surf' requested but the installed OpenCV has no SURF (it is patented and "
            "absent from PyPI builds); use 'sift' or 'auto'"
        )
    return name


def make_detector(name: str = "auto") -> Any:
    """A configured OpenCV feature detector/extractor for ``name`` (resolved first).

    SURF uses a Hessian threshold of 400 (OpenCV's documented example); SIFT uses OpenCV's
    defaults; ORB uses 15-pixel patches, 8-pixel edge margins and a FAST threshold of 10 so it
    finds keypoints on small, smooth depth images (OpenCV's defaults find none at 64 x 64).
    """
    import cv2

    cv: Any = cv2  # OpenCV's bindings are untyped
    resolved = resolve_detector(name)
    if resolved == "surf":
        return cv.xfeatures2d.SURF_create(hessianThreshold=400)
    if resolved == "sift":
        return cv.SIFT_create()
    return cv.ORB_create(nfeatures=500, edgeThreshold=8, patchSize=15, fastThreshold=10)


def detect(image: np.ndarray, detector: str = "auto", *, engine: Any = None) -> Features:
    """Detect keypoints and compute descriptors on one 8-bit image.

    Parameters
    ----------
    image : ndarray of shape (H, W), uint8
        For a depth map, pass ``depth_to_intensity(depth)``.
    detector : {"auto", "surf", "sift", "orb"}
    engine : OpenCV Feature2D, optional
        A detector from :func:`make_detector` to reuse (saves construction per image).

    Returns
    -------
    Features
    """
    image = np.asarray(image)
    if image.ndim != 2 or image.dtype != np.uint8:
        raise InvalidProblem(
            f"image must be a 2-D uint8 array, got shape {image.shape} dtype {image.dtype}"
        )
    resolved = resolve_detector(detector)
    engine = make_detector(resolved) if engine is None else engine
    keypoints, desc = engine.detectAndCompute(image, None)
    n = len(keypoints)
    points = np.array([kp.pt for kp in keypoints], dtype=np.float32).reshape(n, 2)
    sizes = np.array([kp.size for kp in keypoints], dtype=np.float32).reshape(n)
    if desc is None:
        dims = 256 if resolved == "orb" else 128 if resolved == "sift" else 64
        desc = np.zeros((0, dims), dtype=np.float32)
    elif resolved == "orb":
        desc = np.unpackbits(desc, axis=1).astype(np.float32)
    return Features(
        points=points, sizes=sizes, descriptors=desc.astype(np.float32), detector=resolved
    )
