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
    alpha : float or "cv"
        Additive smoothing of the learned confusion model (default 1.0, the Laplace rule the
        measured curves have always used); ``"cv"`` chooses it on the training renders by
        leave-one-render-out log-likelihood
        (:func:`~activeclass.experiments.polyhedra.correspondence.choose_alpha`). The model
        checks report the calibration under both.
    test_objects : tuple of str
        True classes of the test instances.
    extras : bool
        Also run ``ec2`` (when the policy registry has it) and ``lookahead-2``.
    predict_views : int or None
        The model's predicted curves (:mod:`activeclass.experiments.predicted`) reach this many
        views (default: every view).
    predict_nodes : int
        Largest policy tree the prediction expands exactly; deeper points are simulated.
    predict_episodes : int
        Episodes per test object the prediction simulates beyond the exact depth.
    predict_extras : bool
        Also predict the extras (``ec2``, ``lookahead-2``). Off by default: their trees and
        simulations cost about 140 s per experiment at the full settings (measured), against
        about 3 s for every other policy together.
    check_permutations : int
        Permutations of the null in the dependence check
        (:func:`~activeclass.experiments.polyhedra.checks.dependence`).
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
    alpha: float | str = 1.0
    test_objects: tuple[str, ...] = ("cube", "tetrahedron")
    extras: bool = True
    predict_views: int | None = None
    predict_nodes: int = 20_000
    predict_episodes: int = 200
    predict_extras: bool = False
    check_permutations: int = 20

    @classmethod
    def quick(cls, **overrides: Any) -> PolyhedraConfig:
        """Reduced repetitions (same geometry and views) for a run of about a minute."""
        base: dict[str, Any] = {
            "n_train": 12,
            "n_test": 12,
            "n_random": 25,
            "predict_views": 8,
            "predict_nodes": 300,
            "predict_episodes": 25,
            "check_permutations": 4,
        }
        base.update(overrides)
        return cls(**base)

    def __post_init__(self) -> None:
        for name in (
            "n_train",
            "n_test",
            "n_random",
            "predict_nodes",
            "predict_episodes",
            "check_permutations",
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or int(value) != value or value < 1:
                raise InvalidArgument(f"{name} must be a positive integer, got {value!r}")
        if self.predict_views is not None and (
            isinstance(self.predict_views, bool)
            or int(self.predict_views) != self.predict_views
            or self.predict_views < 1
        ):
            raise InvalidArgument(
                f"predict_views must be a positive integer or None, got {self.predict_views!r}"
            )
        if isinstance(self.alpha, str):
            if self.alpha != "cv":
                raise InvalidArgument(f"alpha must be a number > 0 or 'cv', got {self.alpha!r}")
        elif (
            isinstance(self.alpha, bool)
            or not isinstance(self.alpha, (int, float))
            or not self.alpha > 0
        ):
            raise InvalidArgument(f"alpha must be a number > 0 or 'cv', got {self.alpha!r}")
        if self.n_train < 2 and self.alpha == "cv":
            raise InvalidArgument("alpha = 'cv' needs n_train >= 2 (leave-one-render-out)")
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
