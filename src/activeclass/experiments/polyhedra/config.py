"""Settings of the polyhedra experiment (paper Section 5.1)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from activeclass.errors import InvalidArgument
from activeclass.experiments.polyhedra.geometry import SOLID_NAMES, Camera, Viewpoints

__all__ = ["TWO_CLASSES", "PolyhedraConfig"]

#: The classes of the paper's two-class experiment (Figure 4a): tetrahedron and cube.
TWO_CLASSES: tuple[str, ...] = ("tetrahedron", "cube")


@dataclass(frozen=True)
class PolyhedraConfig:
    """Every setting of the polyhedra experiment.

    Attributes
    ----------
    resolution, fov_deg, distance : camera (pixels, degrees, metres), see
        :class:`~activeclass.experiments.polyhedra.geometry.Camera`.
    n_azimuths, elevations_deg : viewpoints, see :class:`~activeclass.experiments.polyhedra.geometry.Viewpoints`.
    sigma : float
        Depth noise of training and test renders, metres.
    detector : {"auto", "surf", "sift", "orb"}
    ratio : float
        Lowe ratio-test threshold.
    max_offset_px : float or None
        Optional spatial gate on correspondences (off by default).
    n_train, n_test : int
        Noisy renders per (class, view) for learning and for testing.
    n_random : int
        Random orderings per test instance.
    alpha : float
        Additive smoothing of the learned confusion model.
    test_objects : tuple of str
        True classes of the test instances.
    extras : bool
        Also run ``ec2`` (when the policy registry has it) and ``lookahead-2``.
    """

    resolution: int = 128
    fov_deg: float = 45.0
    distance: float = 3.0
    n_azimuths: int = 8
    elevations_deg: tuple[float, ...] = (-30.0, 0.0, 30.0)
    sigma: float = 0.25
    detector: str = "auto"
    ratio: float = 0.8
    max_offset_px: float | None = None
    n_train: int = 30
    n_test: int = 50
    n_random: int = 100
    alpha: float = 1.0
    test_objects: tuple[str, ...] = ("cube", "tetrahedron")
    extras: bool = True

    @classmethod
    def quick(cls, **overrides: Any) -> PolyhedraConfig:
        """Reduced repetitions (same geometry and views) for a run of about a minute."""
        base: dict[str, Any] = {"n_train": 12, "n_test": 12, "n_random": 25}
        base.update(overrides)
        return cls(**base)

    def __post_init__(self) -> None:
        for name in ("n_train", "n_test", "n_random"):
            value = getattr(self, name)
            if int(value) != value or value < 1:
                raise InvalidArgument(f"{name} must be a positive integer, got {value!r}")
        for i, obj in enumerate(self.test_objects):
            if obj not in SOLID_NAMES:
                raise InvalidArgument(f"test_objects[{i}] = {obj!r} is not one of {SOLID_NAMES}")
        if self.depth_range[0] <= 0:
            raise InvalidArgument(
                f"distance must exceed 1 m (the circumradius), got {self.distance}"
            )

    @property
    def camera(self) -> Camera:
        """The :class:`~activeclass.experiments.polyhedra.geometry.Camera` of these settings."""
        return Camera(resolution=self.resolution, fov_deg=self.fov_deg, distance=self.distance)

    @property
    def views(self) -> Viewpoints:
        """The :class:`~activeclass.experiments.polyhedra.geometry.Viewpoints` of these settings."""
        return Viewpoints(n_azimuths=self.n_azimuths, elevations_deg=tuple(self.elevations_deg))

    @property
    def depth_range(self) -> tuple[float, float]:
        """(near, far) of the depth-to-intensity mapping: the unit bounding sphere's extent."""
        return self.distance - 1.0, self.distance + 1.0
