"""The five platonic solids, the viewpoints around them, and exact depth rendering.

Every solid is a convex polyhedron centred at the origin with circumradius 1 m (configurable by
``scale``), stored as a set of half-spaces :math:`\\{x : n_f \\cdot x \\le d_f\\}`. A depth map
is the exact ray distance from a pinhole camera to the first surface hit, computed by the
slab method for convex polyhedra (one vectorized pass over all pixels, views and faces):
for the ray :math:`o + t u` and face :math:`f`, the ray enters the half-space where
:math:`u \\cdot n_f < 0` at :math:`t_f = (d_f - n_f \\cdot o) / (n_f \\cdot u)` and leaves it
where :math:`u \\cdot n_f > 0`; it hits the solid iff
:math:`\\max_{\\text{enter}} t_f \\le \\min_{\\text{leave}} t_f`, at depth
:math:`\\max_{\\text{enter}} t_f`.

Pixels that miss the object get a constant, finite background depth,
:attr:`Camera.background_depth` (default ``distance + 1`` m, the far side of the bounding
sphere of a unit-circumradius solid), so that background and the farthest possible surface
point share one grey level after the depth-to-intensity mapping of
:mod:`activeclass.experiments.polyhedra.features`. No NaN or ``inf`` ever appears in a depth map.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from activeclass.errors import InvalidProblem

__all__ = [
    "SOLID_NAMES",
    "Camera",
    "Solid",
    "Viewpoints",
    "add_noise",
    "platonic_solid",
    "project_points",
    "ray_depth",
    "render",
    "silhouette_area",
]

#: Names of the five platonic solids, in the order used throughout the experiment.
SOLID_NAMES: tuple[str, ...] = ("tetrahedron", "cube", "octahedron", "dodecahedron", "icosahedron")

_PHI = (1.0 + np.sqrt(5.0)) / 2.0


def _cube_vertices() -> np.ndarray:
    s = np.array([-1.0, 1.0])
    return np.array(np.meshgrid(s, s, s, indexing="ij")).reshape(3, -1).T


def _octahedron_vertices() -> np.ndarray:
    eye = np.eye(3)
    return np.concatenate([eye, -eye])


def _tetrahedron_vertices() -> np.ndarray:
    cube = _cube_vertices()
    return cube[np.prod(cube, axis=1) > 0]  # even number of minus signs


def _cyclic(points: np.ndarray) -> np.ndarray:
    """All cyclic permutations of the coordinates of ``points`` (shape (K, 3))."""
    return np.concatenate([np.roll(points, k, axis=1) for k in range(3)])


def _icosahedron_vertices() -> np.ndarray:
    s = np.array([-1.0, 1.0])
    a, b = np.meshgrid(s, s * _PHI, indexing="ij")
    base = np.stack([np.zeros(a.size), a.ravel(), b.ravel()], axis=1)  # (0, ±1, ±φ)
    return _cyclic(base)


def _dodecahedron_vertices() -> np.ndarray:
    s = np.array([-1.0, 1.0])
    a, b = np.meshgrid(s / _PHI, s * _PHI, indexing="ij")
    base = np.stack([np.zeros(a.size), a.ravel(), b.ravel()], axis=1)  # (0, ±1/φ, ±φ)
    return np.concatenate([_cube_vertices(), _cyclic(base)])


_VERTICES = {
    "tetrahedron": _tetrahedron_vertices,
    "cube": _cube_vertices,
    "octahedron": _octahedron_vertices,
    "dodecahedron": _dodecahedron_vertices,
    "icosahedron": _icosahedron_vertices,
}


def _face_planes(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Outward unit normals (F, 3) and offsets (F,) of the convex hull's faces.

    The hull's triangles are merged into faces by their (rounded) plane equations.
    """
    from scipy.spatial import ConvexHull

    eq = ConvexHull(vertices).equations  # rows (n, c) with n @ x + c <= 0 inside
    _, first = np.unique(np.round(eq, 9), axis=0, return_index=True)
    eq = eq[np.sort(first)]
    return eq[:, :3], -eq[:, 3]


@dataclass(frozen=True, eq=False)
class Solid:
    """A convex polyhedron as vertices and half-spaces.

    Attributes
    ----------
    name : str
    vertices : ndarray of shape (n_vertices, 3)
        Vertex coordinates in metres.
    normals : ndarray of shape (n_faces, 3)
        Outward unit face normals.
    offsets : ndarray of shape (n_faces,)
        Plane offsets: the solid is ``{x : normals @ x <= offsets}``.
    """

    name: str
    vertices: np.ndarray = field(repr=False)
    normals: np.ndarray = field(repr=False)
    offsets: np.ndarray = field(repr=False)

    @property
    def circumradius(self) -> float:
        """Largest vertex distance from the origin, in metres."""
        return float(np.linalg.norm(self.vertices, axis=1).max())

    @property
    def inradius(self) -> float:
        """Distance from the origin to every face plane, in metres."""
        return float(self.offsets.min())

    def contains(self, points: np.ndarray, *, tol: float = 1e-9) -> np.ndarray:
        """Whether each point of ``points`` (shape (..., 3)) lies in the solid; bool (...,)."""
        return np.all(np.asarray(points) @ self.normals.T <= self.offsets + tol, axis=-1)


def platonic_solid(name: str, *, scale: float = 1.0) -> Solid:
    """One of the five platonic solids, centred at the origin with circumradius ``scale``.

    Parameters
    ----------
    name : {"tetrahedron", "cube", "octahedron", "dodecahedron", "icosahedron"}
    scale : float, default 1.0
        Circumradius in metres.

    Returns
    -------
    Solid

    Examples
    --------
    >>> cube = platonic_solid("cube")
    >>> cube.normals.shape, round(cube.inradius, 4)   # half side 1/sqrt(3)
    ((6, 3), 0.5774)
    >>> round(platonic_solid("tetrahedron").inradius, 4)
    0.3333
    """
    if name not in _VERTICES:
        raise InvalidProblem(f"name must be one of {SOLID_NAMES}, got {name!r}")
    if not (np.isfinite(scale) and scale > 0):
        raise InvalidProblem(f"scale must be a positive finite number, got {scale!r}")
    vertices = _VERTICES[name]()
    vertices = scale * vertices / np.linalg.norm(vertices, axis=1, keepdims=True)
    normals, offsets = _face_planes(vertices)
    return Solid(name=name, vertices=vertices, normals=normals, offsets=offsets)


@dataclass(frozen=True)
class Camera:
    """A square pinhole depth camera looking at the origin.

    Attributes
    ----------
    resolution : int, default 128
        Image width and height in pixels.
    fov_deg : float, default 45.0
        Full field of view in degrees (a unit-circumradius solid at 3 m spans about 39°).
    distance : float, default 3.0
        Distance from the camera centre to the origin, in metres.
    background : float or None, default None
        Depth given to pixels that miss the object; ``None`` means ``distance + 1`` m.
    """

    resolution: int = 128
    fov_deg: float = 45.0
    distance: float = 3.0
    background: float | None = None

    def __post_init__(self) -> None:
        if int(self.resolution) != self.resolution or self.resolution < 2:
            raise InvalidProblem(f"resolution must be an integer >= 2, got {self.resolution!r}")
        if not 0 < self.fov_deg < 180:
            raise InvalidProblem(f"fov_deg must lie in (0, 180), got {self.fov_deg!r}")
        if not (np.isfinite(self.distance) and self.distance > 0):
            raise InvalidProblem(f"distance must be positive and finite, got {self.distance!r}")
        if self.background is not None and not np.isfinite(self.background):
            raise InvalidProblem(f"background must be finite, got {self.background!r}")

    @property
    def background_depth(self) -> float:
        """Depth assigned to pixels that miss the object, in metres."""
        return self.distance + 1.0 if self.background is None else float(self.background)

    @property
    def focal_px(self) -> float:
        """Focal length in pixels."""
        return 0.5 * self.resolution / np.tan(np.radians(self.fov_deg) / 2.0)


@dataclass(frozen=True)
class Viewpoints:
    """Camera positions on a sphere around the object: every azimuth at every elevation.

    View ``k`` has elevation index ``k // n_azimuths`` and azimuth index ``k % n_azimuths``.

    Attributes
    ----------
    n_azimuths : int, default 8
        Azimuths ``0, 360/n, ...`` degrees (offset by ``azimuth_offset_deg``).
    elevations_deg : tuple of float, default (-30.0, 0.0, 30.0)
    azimuth_offset_deg : float, default 0.0
    """

    n_azimuths: int = 8
    elevations_deg: tuple[float, ...] = (-30.0, 0.0, 30.0)
    azimuth_offset_deg: float = 0.0

    def __post_init__(self) -> None:
        if int(self.n_azimuths) != self.n_azimuths or self.n_azimuths < 1:
            raise InvalidProblem(f"n_azimuths must be a positive integer, got {self.n_azimuths!r}")
        for i, e in enumerate(self.elevations_deg):
            if not -90 < e < 90:
                raise InvalidProblem(f"elevations_deg[{i}] must lie in (-90, 90), got {e!r}")
        if len(self.elevations_deg) == 0:
            raise InvalidProblem("elevations_deg must not be empty")

    @property
    def n_views(self) -> int:
        """Number of views: azimuths x elevations."""
        return self.n_azimuths * len(self.elevations_deg)

    def angles_deg(self) -> np.ndarray:
        """(azimuth, elevation) of every view in degrees; shape (n_views, 2)."""
        az = self.azimuth_offset_deg + 360.0 * np.arange(self.n_azimuths) / self.n_azimuths
        el = np.asarray(self.elevations_deg, dtype=float)
        a, e = np.meshgrid(az, el)  # (n_el, n_az)
        return np.stack([a.ravel(), e.ravel()], axis=1)

    def names(self) -> list[str]:
        """Readable view names such as ``"az045_el+30"``."""
        return [f"az{a:03.0f}_el{e:+03.0f}" for a, e in self.angles_deg()]

    def directions(self) -> np.ndarray:
        """Unit vectors from the origin towards each camera; shape (n_views, 3)."""
        a, e = np.radians(self.angles_deg()).T
        return np.stack([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)], axis=1)


def _camera_frames(camera: Camera, views: Viewpoints) -> tuple[np.ndarray, np.ndarray]:
    """Camera centres (V, 3) and rotation rows [right, down, forward] (V, 3, 3)."""
    toward = views.directions()
    centres = camera.distance * toward
    forward = -toward
    up = np.array([0.0, 0.0, 1.0])
    right = np.cross(forward, up)
    right /= np.linalg.norm(right, axis=1, keepdims=True)
    down = np.cross(forward, right)
    return centres, np.stack([right, down, forward], axis=1)


def _pixel_rays(camera: Camera, views: Viewpoints) -> tuple[np.ndarray, np.ndarray]:
    """Ray origins (V, 3) and unit directions (V, R*R, 3), row-major pixels, row 0 at the top."""
    centres, frames = _camera_frames(camera, views)
    r = camera.resolution
    coords = (np.arange(r) + 0.5 - r / 2.0) / camera.focal_px
    v, u = np.meshgrid(coords, coords, indexing="ij")  # v: rows (down), u: columns (right)
    local = np.stack([u.ravel(), v.ravel(), np.ones(r * r)], axis=1)  # (P, 3)
    local /= np.linalg.norm(local, axis=1, keepdims=True)
    directions = np.einsum("pk,vkj->vpj", local, frames)
    return centres, directions


def ray_depth(solid: Solid, origins: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """Distance along each ray to the first intersection with ``solid``; ``inf`` on a miss.

    Parameters
    ----------
    solid : Solid
    origins : ndarray of shape (..., 3)
        Ray origins, outside the solid.
    directions : ndarray of shape (..., 3)
        Unit ray directions (broadcast against ``origins``).

    Returns
    -------
    ndarray of shape (...)
        Ray parameter :math:`t \\ge 0` of the entry point (the ray distance for unit
        directions), or ``inf`` where the ray misses.

    Examples
    --------
    >>> cube = platonic_solid("cube")
    >>> round(float(ray_depth(cube, np.array([3.0, 0, 0]), np.array([-1.0, 0, 0]))), 4)
    2.4226
    """
    origins = np.asarray(origins, dtype=float)
    directions = np.asarray(directions, dtype=float)
    den = directions @ solid.normals.T  # (..., F)
    num = solid.offsets - origins @ solid.normals.T  # (..., F) broadcast
    num, den = np.broadcast_arrays(num, den)
    parallel = np.abs(den) < 1e-12
    t = np.divide(num, den, out=np.zeros(den.shape), where=~parallel)
    t_enter = np.where(~parallel & (den < 0), t, -np.inf).max(axis=-1)
    t_leave = np.where(~parallel & (den > 0), t, np.inf).min(axis=-1)
    # a ray parallel to a face plane misses when it starts outside that plane
    outside_parallel = np.any(parallel & (num < 0), axis=-1)
    hit = (t_enter <= t_leave) & (t_leave >= 0) & ~outside_parallel
    return np.where(hit, np.maximum(t_enter, 0.0), np.inf)


def render(
    solid: Solid, camera: Camera | None = None, views: Viewpoints | None = None
) -> np.ndarray:
    """Noise-free depth maps of ``solid`` from every viewpoint.

    Parameters
    ----------
    solid : Solid
    camera : Camera, optional
        Default ``Camera()``: 128 x 128 pixels, 45° field of view, 3 m away.
    views : Viewpoints, optional
        Default ``Viewpoints()``: 8 azimuths x elevations -30, 0, +30 degrees.

    Returns
    -------
    ndarray of shape (n_views, resolution, resolution), float64
        Ray distance in metres; pixels missing the object hold ``camera.background_depth``.
    """
    camera = Camera() if camera is None else camera
    views = Viewpoints() if views is None else views
    origins, directions = _pixel_rays(camera, views)
    # One view at a time: the (pixels, faces) temporaries stay small (and in cache); every
    # pixel's depth is the same computation as over all views at once.
    depth = np.concatenate(
        [
            ray_depth(solid, origins[v : v + 1, None, :], directions[v : v + 1])
            for v in range(views.n_views)
        ]
    )
    depth = np.where(np.isfinite(depth), depth, camera.background_depth)
    return depth.reshape(views.n_views, camera.resolution, camera.resolution)


def add_noise(depth: np.ndarray, sigma: float = 0.25, *, rng: np.random.Generator) -> np.ndarray:
    """Depth maps plus i.i.d. Gaussian white noise of standard deviation ``sigma`` metres.

    Parameters
    ----------
    depth : ndarray of any shape
    sigma : float, default 0.25
        Noise standard deviation in metres (the paper's test images use 0.25 m).
    rng : numpy.random.Generator

    Returns
    -------
    ndarray of the same shape as ``depth``
    """
    if not (np.isfinite(sigma) and sigma >= 0):
        raise InvalidProblem(f"sigma must be a non-negative finite number, got {sigma!r}")
    return depth + rng.normal(0.0, sigma, size=np.shape(depth))


def project_points(
    points: np.ndarray, camera: Camera | None = None, views: Viewpoints | None = None
) -> np.ndarray:
    """Pixel coordinates (column, row) of 3-D ``points`` (K, 3) in every view; shape (V, K, 2).

    Pixel ``(c, r)`` has its centre at ``(c + 0.5, r + 0.5)`` in these coordinates.
    """
    camera = Camera() if camera is None else camera
    views = Viewpoints() if views is None else views
    centres, frames = _camera_frames(camera, views)
    rel = np.asarray(points, dtype=float)[None, :, :] - centres[:, None, :]
    local = np.einsum("vkj,vpj->vpk", frames, rel)  # (V, K, [right, down, forward])
    xy = local[..., :2] / local[..., 2:3]
    return camera.focal_px * xy + camera.resolution / 2.0


def silhouette_area(
    solid: Solid, camera: Camera | None = None, views: Viewpoints | None = None
) -> np.ndarray:
    """Exact image area (pixels²) of the projected solid in each view; shape (n_views,).

    Under a pinhole camera the silhouette of a convex solid is the convex hull of its projected
    vertices, so this is the hull polygon's area (shoelace formula).
    """
    from scipy.spatial import ConvexHull

    pts = project_points(solid.vertices, camera, views)
    return np.array([ConvexHull(p).volume for p in pts])  # in 2-D, "volume" is the area
