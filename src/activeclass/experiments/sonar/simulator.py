"""A vectorized forward-looking imaging-sonar simulator (DIDSON / ARIS kind).

The sonar forms a fan of ``n_beams`` beams over a horizontal field of view; each beam is
wide in elevation (the *vertical aperture*) and cannot resolve elevation, so every surface
patch inside the beam lands in the range bin of its slant range. The image is therefore
``image[range_bin, beam]`` (row 0 is the nearest range bin, column 0 the port-most beam).

Image formation, per frame (all rays of all beams at once, no Python loop over rays):

1. For every beam, ``n_azimuth_rays`` sub-rays across the beam's horizontal width times
   ``n_elevation_rays`` rays uniformly over the vertical aperture are cast from the sonar.
2. Each ray is intersected with the hull (a plane, or the gently curved surface
   :math:`z = -\\kappa y^2 / 2`) and with the target (box or upright cylinder); the first hit
   wins, so the hull behind the target receives no rays: the *acoustic shadow*.
3. A ray's energy is :math:`\\rho \\cos^k\\theta_i \\, B(\\phi) \\, r^{-p} \\, 10^{-\\alpha r/10}`
   with reflectivity :math:`\\rho` (hull texture and weld seams, or the target face's
   material), incidence angle :math:`\\theta_i`, the Gaussian elevation beam pattern
   :math:`B(\\phi)`, slant range :math:`r` and absorption :math:`\\alpha` (dB/m, two-way).
   With rays uniform in solid angle a ray's footprint on the surface is
   :math:`r^2 d\\Omega / \\cos\\theta_i`; Lambert's backscatter law :math:`\\cos^2\\theta_i` and
   two-way spreading :math:`r^{-4}` then give the defaults :math:`k = 1`, :math:`p = 2`. The
   target adds a specular lobe :math:`s \\cos^n\\theta_i`.
4. Energies are summed per (range bin, beam) with ``np.bincount``.
5. Multiplicative speckle (gamma with ``speckle_looks`` looks and mean 1; one look is the
   exponential intensity of Rayleigh amplitude) and an additive exponential noise floor
   are applied; the result is optionally saturated.

The ground-truth mask marks the pixels that received at least one first-hit ray on the
target. Coordinates: world z is the hull's outward normal at the target (the vehicle is at
``z > 0``), heading is measured from +x towards +y, and the sonar's boresight is depressed
by ``tilt_deg`` towards the hull.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from activeclass.errors import InvalidProblem

__all__ = [
    "HullConfig",
    "Pose",
    "SonarConfig",
    "SonarFrame",
    "SonarScene",
    "TargetConfig",
    "expected_frames",
    "ray_directions",
    "render",
    "render_many",
    "target_corners",
]


@dataclass(frozen=True)
class SonarConfig:
    """Sonar head and image-formation parameters.

    Parameters
    ----------
    n_beams : int
        Number of beams (image columns) across the horizontal field of view.
    horizontal_fov_deg : float
        Horizontal field of view in degrees, split evenly among the beams.
    vertical_aperture_deg : float
        Full vertical (elevation) aperture of each beam in degrees; rays are spread
        uniformly over it.
    n_range_bins : int
        Number of range bins (image rows) over ``[min_range, max_range)``.
    min_range, max_range : float
        Range window in metres.
    tilt_deg : float
        Depression of the boresight below the vehicle's horizontal plane, towards the hull.
    n_elevation_rays : int
        Rays per beam over the vertical aperture. At grazing incidence the slant range
        changes fast with elevation, so this must be large enough for every range bin on
        the hull to receive rays (1024 for 512 bins over 5 m).
    n_azimuth_rays : int
        Sub-rays per beam across its horizontal width (anti-aliasing of small targets).
    elevation_edge_gain_db : float
        Two-way gain (dB, negative) of the Gaussian elevation beam pattern at the edges of
        the vertical aperture, relative to the boresight.
    lambert_exponent : float
        Exponent ``k`` of :math:`\\cos^k` of the incidence angle in a ray's energy.
    spreading_exponent : float
        Exponent ``p`` of the range spreading loss :math:`r^{-p}` of a ray's energy.
    absorption_db_per_m : float
        Two-way absorption in dB per metre of slant range.
    gain : float
        Overall receiver gain applied to the summed energies.
    speckle_looks : float
        Shape ``L`` of the gamma speckle (mean 1, variance ``1 / L``); ``inf`` disables it.
    noise_floor : float
        Mean of the additive exponential noise intensity (0 disables it).
    saturation : float or None
        Intensities are clipped to ``[0, saturation]``; None leaves them unclipped.
    """

    n_beams: int = 96
    horizontal_fov_deg: float = 29.0
    vertical_aperture_deg: float = 14.0
    n_range_bins: int = 512
    min_range: float = 1.0
    max_range: float = 6.0
    tilt_deg: float = 20.0
    n_elevation_rays: int = 1024
    n_azimuth_rays: int = 2
    elevation_edge_gain_db: float = -6.0
    lambert_exponent: float = 1.0
    spreading_exponent: float = 2.0
    absorption_db_per_m: float = 0.4
    gain: float = 1500.0
    speckle_looks: float = 2.0
    noise_floor: float = 0.02
    saturation: float | None = None

    def __post_init__(self) -> None:
        for name in ("n_beams", "n_range_bins", "n_elevation_rays", "n_azimuth_rays"):
            value = getattr(self, name)
            if not isinstance(value, int | np.integer) or value < 1:
                raise InvalidProblem(
                    f"SonarConfig.{name} must be a positive integer, got {value!r}"
                )
        for name in ("horizontal_fov_deg", "vertical_aperture_deg", "gain", "speckle_looks"):
            value = getattr(self, name)
            if not value > 0:
                raise InvalidProblem(f"SonarConfig.{name} must be positive, got {value!r}")
        if not 0 <= self.min_range < self.max_range:
            raise InvalidProblem(
                "SonarConfig needs 0 <= min_range < max_range, got "
                f"min_range={self.min_range!r}, max_range={self.max_range!r}"
            )
        if self.noise_floor < 0 or self.absorption_db_per_m < 0:
            raise InvalidProblem(
                "SonarConfig.noise_floor and absorption_db_per_m must be >= 0, got "
                f"{self.noise_floor!r}, {self.absorption_db_per_m!r}"
            )
        if self.saturation is not None and not self.saturation > 0:
            raise InvalidProblem(
                f"SonarConfig.saturation must be positive or None, got {self.saturation!r}"
            )

    @property
    def bin_size(self) -> float:
        """Range-bin size in metres."""
        return (self.max_range - self.min_range) / self.n_range_bins

    @property
    def beam_width_deg(self) -> float:
        """Horizontal width of one beam in degrees."""
        return self.horizontal_fov_deg / self.n_beams

    def beam_azimuths(self) -> np.ndarray:
        """Beam-centre azimuths in radians, port (negative) to starboard, shape (n_beams,)."""
        w = np.deg2rad(self.beam_width_deg)
        return (np.arange(self.n_beams) + 0.5) * w - np.deg2rad(self.horizontal_fov_deg) / 2

    def range_bin_centres(self) -> np.ndarray:
        """Range-bin centres in metres, shape (n_range_bins,)."""
        return self.min_range + (np.arange(self.n_range_bins) + 0.5) * self.bin_size


@dataclass(frozen=True)
class HullConfig:
    """The hull section: geometry and reflectivity texture.

    Parameters
    ----------
    curvature : float
        Curvature :math:`\\kappa` (1/m) of the surface :math:`z = -\\kappa y^2 / 2`; 0 is a plane.
    reflectivity : float
        Mean reflectivity of bare hull plating.
    texture_sd : float
        Relative standard deviation of the log-normal plating texture (paint, growth).
    texture_cell : float
        Cell size (m) of the value-noise texture grid; the finer octave uses a third of it.
    texture_extent : float
        Half-width (m) of the square texture tile; the texture repeats outside it.
    seam_spacing : tuple of float
        Spacing (m) of weld seams running along y (first) and along x (second).
    seam_width : float
        Width (m) of a weld seam.
    seam_reflectivity : float
        Reflectivity multiplier on a seam.
    """

    curvature: float = 0.04
    reflectivity: float = 1.0
    texture_sd: float = 0.35
    texture_cell: float = 0.25
    texture_extent: float = 12.0
    seam_spacing: tuple[float, float] = (1.6, 1.1)
    seam_width: float = 0.03
    seam_reflectivity: float = 2.2

    def __post_init__(self) -> None:
        for name in ("texture_cell", "texture_extent", "seam_width"):
            if not getattr(self, name) > 0:
                raise InvalidProblem(
                    f"HullConfig.{name} must be positive, got {getattr(self, name)!r}"
                )
        if len(self.seam_spacing) != 2 or min(self.seam_spacing) <= 0:
            raise InvalidProblem(
                f"HullConfig.seam_spacing must be two positive spacings, got {self.seam_spacing!r}"
            )


@dataclass(frozen=True)
class TargetConfig:
    """The object attached to the hull (the "explosive").

    Parameters
    ----------
    shape : {"box", "cylinder"}
        A box, or a cylinder standing on the hull (axis along the hull normal).
    size : tuple of float
        ``(length, width, height)`` in metres; a cylinder uses ``length`` as its diameter.
    position : tuple of float
        ``(x, y)`` of the target's footprint centre on the hull.
    yaw_deg : float
        Rotation of the box about the hull normal (degrees from +x).
    side_reflectivity : float
        Lambertian reflectivity of the side faces (strong: seen from the side).
    top_reflectivity : float
        Lambertian reflectivity of the top face (weak: seen from above).
    specular : float
        Weight ``s`` of the specular lobe :math:`s \\cos^n \\theta_i` of the side faces.
    specular_exponent : float
        Sharpness ``n`` of the specular lobe.
    """

    shape: str = "box"
    size: tuple[float, float, float] = (0.30, 0.20, 0.15)
    position: tuple[float, float] = (0.0, 0.0)
    yaw_deg: float = 20.0
    side_reflectivity: float = 0.5
    top_reflectivity: float = 0.5
    specular: float = 15.0
    specular_exponent: float = 20.0

    def __post_init__(self) -> None:
        if self.shape not in ("box", "cylinder"):
            raise InvalidProblem(
                f"TargetConfig.shape must be 'box' or 'cylinder', got {self.shape!r}"
            )
        if len(self.size) != 3 or min(self.size) <= 0:
            raise InvalidProblem(f"TargetConfig.size must be 3 positive lengths, got {self.size!r}")


@dataclass(frozen=True)
class Pose:
    """Vehicle (sonar) pose: position in metres, heading in radians from +x towards +y."""

    x: float
    y: float
    z: float
    heading: float

    def as_array(self) -> np.ndarray:
        """``[x, y, z, heading]``, shape (4,)."""
        return np.array([self.x, self.y, self.z, self.heading], dtype=float)


@dataclass(frozen=True, eq=False)  # holds arrays: compare by identity
class SonarFrame:
    """One simulated frame.

    Attributes
    ----------
    image : ndarray of shape (n_range_bins, n_beams), float32
        Intensity; row 0 is the nearest range bin, column 0 the port-most beam.
    mask : ndarray of shape (n_range_bins, n_beams), bool
        Pixels that received at least one first-hit ray on the target.
    pose : Pose
        The true pose the frame was rendered from.
    """

    image: np.ndarray
    mask: np.ndarray
    pose: Pose


_TEXTURE_RES = 0.02  # metres per texel of the precomputed plating-reflectivity map


@dataclass(frozen=True, eq=False)  # holds arrays: compare by identity
class SonarScene:
    """Hull + optional target, with the hull's reflectivity texture; build with :meth:`make`.

    Attributes
    ----------
    hull : HullConfig
    target : TargetConfig or None
        None is a clean hull section.
    texture : ndarray of shape (n_texels, n_texels)
        Plating reflectivity (without seams) on a ``_TEXTURE_RES`` grid over
        ``[-texture_extent, texture_extent)^2``, tiled outside it.
    """

    hull: HullConfig
    target: TargetConfig | None
    texture: np.ndarray = field(repr=False)

    @classmethod
    def make(
        cls,
        hull: HullConfig | None = None,
        target: TargetConfig | None = None,
        *,
        rng: np.random.Generator,
        with_target: bool = True,
    ) -> SonarScene:
        """Build a scene, drawing the hull texture from ``rng`` (keyword-only).

        ``target=None`` with ``with_target=True`` uses the default :class:`TargetConfig`;
        ``with_target=False`` is a clean hull section.
        """
        hull = HullConfig() if hull is None else hull
        if with_target and target is None:
            target = TargetConfig()
        if not with_target:
            target = None
        n = int(np.ceil(2 * hull.texture_extent / hull.texture_cell))
        coarse = rng.standard_normal((n + 1, n + 1))
        fine = rng.standard_normal((3 * n + 1, 3 * n + 1))
        m = int(np.ceil(2 * hull.texture_extent / _TEXTURE_RES))
        # Two octaves of value noise (unit variance at the grid nodes), bilinearly upsampled
        # to the texel grid; log-normal reflectivity.
        field_ = 0.8 * _upsample(coarse, m) + 0.6 * _upsample(fine, m)
        sigma = np.log1p(hull.texture_sd**2) ** 0.5
        texture = hull.reflectivity * np.exp(sigma * field_ - sigma**2 / 2)
        texture.setflags(write=False)
        return cls(hull=hull, target=target, texture=texture)

    def hull_reflectivity(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Hull reflectivity (texture times weld seams) at points ``(x, y)`` of equal shapes."""
        h = self.hull
        m = self.texture.shape[0]
        i = ((x + h.texture_extent) * (1 / _TEXTURE_RES)).astype(np.intp) % m
        j = ((y + h.texture_extent) * (1 / _TEXTURE_RES)).astype(np.intp) % m
        rho = self.texture.ravel()[i * m + j]
        sx, sy = h.seam_spacing
        dx = np.abs((x + sx / 2) % sx - sx / 2)
        dy = np.abs((y + sy / 2) % sy - sy / 2)
        on_seam = np.minimum(dx, dy) < h.seam_width / 2
        return np.where(on_seam, rho * h.seam_reflectivity, rho)

    def hull_height(self, x: ArrayLike, y: ArrayLike) -> np.ndarray:
        """Hull surface height ``z`` at ``(x, y)`` (arrays of equal shapes or scalars)."""
        return -0.5 * self.hull.curvature * np.asarray(y) ** 2 + 0.0 * np.asarray(x)


def _upsample(grid: np.ndarray, m: int) -> np.ndarray:
    """Bilinear upsampling of a square node grid to an (m, m) texel grid over the same span.

    Separable: ``W @ grid @ W.T`` with ``W`` (m, n + 1) the linear-interpolation weights.
    """
    n = grid.shape[0] - 1
    u = (np.arange(m) + 0.5) * (n / m)
    i = np.minimum(np.floor(u).astype(np.intp), n - 1)
    f = u - i
    w = np.zeros((m, n + 1))
    w[np.arange(m), i] = 1.0 - f
    w[np.arange(m), i + 1] = f
    return w @ grid @ w.T


# -- geometry -------------------------------------------------------------------------------


@functools.lru_cache(maxsize=8)
def _local_rays(config: SonarConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ray directions in the sonar's heading frame (x forward, y port, z up), cached."""
    c = config
    w = np.deg2rad(c.beam_width_deg)
    half_fov = np.deg2rad(c.horizontal_fov_deg) / 2
    az = (
        np.arange(c.n_beams)[:, None] * w
        + (np.arange(c.n_azimuth_rays)[None, :] + 0.5) * (w / c.n_azimuth_rays)
        - half_fov
    )  # (n_beams, n_az), positive to starboard
    half_ap = np.deg2rad(c.vertical_aperture_deg) / 2
    el = (np.arange(c.n_elevation_rays) + 0.5) / c.n_elevation_rays * 2 * half_ap - half_ap
    az_g = np.broadcast_to(az[:, :, None], (c.n_beams, c.n_azimuth_rays, c.n_elevation_rays))
    el_g = np.broadcast_to(el[None, None, :], az_g.shape)
    t = np.deg2rad(c.tilt_deg)
    # Boresight (cos t, 0, -sin t); sonar "up" (sin t, 0, cos t); starboard (0, -1, 0).
    ce = np.cos(el_g)
    a = ce * np.cos(az_g)
    b = np.sin(el_g)
    dirs = np.stack(
        [a * np.cos(t) + b * np.sin(t), -ce * np.sin(az_g), -a * np.sin(t) + b * np.cos(t)],
        axis=-1,
    ).reshape(-1, 3)
    # float32 halves the memory traffic of the per-ray arithmetic; ranges stay exact to
    # ~1e-6 m, far below a range bin.
    dirs = np.ascontiguousarray(dirs, dtype=np.float32)
    beam = np.broadcast_to(np.arange(c.n_beams)[:, None, None], az_g.shape).reshape(-1)
    dirs.setflags(write=False)
    beam = np.ascontiguousarray(beam)
    beam.setflags(write=False)
    el_flat = np.ascontiguousarray(el_g.reshape(-1), dtype=np.float32)
    el_flat.setflags(write=False)
    return dirs, beam, el_flat


@functools.lru_cache(maxsize=8)
def _beam_pattern(config: SonarConfig) -> np.ndarray:
    """Per ray (as :func:`_local_rays`), the Gaussian two-way elevation pattern, cached."""
    _, _, el = _local_rays(config)
    half_ap = np.deg2rad(config.vertical_aperture_deg) / 2
    # elevation_edge_gain_db at +-half aperture
    pattern = 10.0 ** (config.elevation_edge_gain_db / 10.0 * (el / half_ap) ** 2)
    pattern.setflags(write=False)
    return pattern


def ray_directions(
    config: SonarConfig, heading: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit ray directions in the world frame for a sonar at ``heading``.

    Returns
    -------
    dirs : ndarray of shape (n_rays, 3)
        ``n_rays = n_beams * n_azimuth_rays * n_elevation_rays``, beam-major.
    beam : ndarray of shape (n_rays,), int
        Beam index of each ray.
    elevation : ndarray of shape (n_rays,)
        Elevation of each ray relative to the boresight, radians (positive away from hull).
    """
    local, beam, el = _local_rays(config)
    c, s = np.cos(heading), np.sin(heading)
    # Elementwise rotation about z: a (n, 3) @ (3, 3) product would go through BLAS threads.
    dirs = np.empty_like(local)
    dirs[:, 0] = c * local[:, 0] - s * local[:, 1]
    dirs[:, 1] = s * local[:, 0] + c * local[:, 1]
    dirs[:, 2] = local[:, 2]
    return dirs, beam, el


def _hit_hull(o: np.ndarray, d: np.ndarray, curvature: float) -> np.ndarray:
    """Smallest positive t with ``o + t d`` on ``z = -kappa y^2 / 2`` (inf when none).

    ``d`` has shape (n, 3); returns ``t`` (n,) (normals: :func:`_hull_normals`).
    """
    dy, dz = d[:, 1], d[:, 2]
    cc = o[2] + 0.5 * curvature * o[1] ** 2  # > 0: the sonar is above the hull
    b = dz + curvature * o[1] * dy
    if curvature == 0:
        with np.errstate(divide="ignore"):
            t = np.where(b < 0, cc / np.where(b < 0, -b, 1.0), np.inf)
    else:
        a = 0.5 * curvature * dy**2
        disc = b * b - 4 * a * cc
        ok = disc >= 0
        sq = np.sqrt(np.where(ok, disc, 0.0))
        # Stable roots: q / a and cc / q.
        q = -0.5 * (b + np.where(b >= 0, sq, -sq))
        with np.errstate(divide="ignore", invalid="ignore"):
            t1 = np.where(a != 0, q / np.where(a != 0, a, 1.0), np.inf)
            t2 = np.where(q != 0, cc / np.where(q != 0, q, 1.0), np.inf)
        t1 = np.where(ok & (t1 > 1e-9), t1, np.inf)
        t2 = np.where(ok & (t2 > 1e-9), t2, np.inf)
        t = np.minimum(t1, t2)
    return t


def _hull_normals(o: np.ndarray, d: np.ndarray, t: np.ndarray, curvature: float) -> np.ndarray:
    """Unit hull normals (n, 3) where rays ``d`` (n, 3) with :func:`_hit_hull` ``t`` (n,) land.

    Elementwise, so computing it for the rays that are kept only gives the same numbers.
    """
    y_hit = o[1] + np.where(np.isfinite(t), t, 0.0) * d[:, 1]
    n = np.empty_like(d)
    n[:, 0] = 0.0
    n[:, 1] = curvature * y_hit
    n[:, 2] = 1.0
    n /= np.sqrt(1.0 + n[:, 1:2] ** 2)
    return n


def _rotz(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _target_frame(scene: SonarScene) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centre (3,), half extents (3,) and rotation (3, 3) of the target's solid."""
    tg = scene.target
    if tg is None:
        raise InvalidProblem("scene.target is None: a clean hull has no target")
    length, width, height = tg.size
    cx, cy = tg.position
    base = float(scene.hull_height(np.float64(cx), np.float64(cy)))
    # Sink the footprint slightly so the curved hull never leaves a gap under it.
    # The hull drops by at most kappa * rr * (rr + 2 |cy|) / 2 within the footprint radius rr.
    rr = np.hypot(length, width) / 2
    sink = 0.5 * abs(scene.hull.curvature) * rr * (rr + 2 * abs(cy)) + 1e-3
    centre = np.array([cx, cy, base - sink + (height + sink) / 2])
    half = np.array([length / 2, width / 2, (height + sink) / 2])
    return centre, half, _rotz(np.deg2rad(tg.yaw_deg))


def target_corners(scene: SonarScene) -> np.ndarray:
    """World coordinates of points on the target's visible surface, shape (n, 3).

    For a box these are its 8 corners; for a cylinder 16 points on each rim.
    """
    centre, half, rot = _target_frame(scene)
    tg = scene.target
    if tg is not None and tg.shape == "cylinder":
        ang = np.linspace(0, 2 * np.pi, 16, endpoint=False)
        ring = np.stack([half[0] * np.cos(ang), half[0] * np.sin(ang)], axis=-1)
        pts = np.concatenate([np.column_stack([ring, np.full(16, z)]) for z in (-half[2], half[2])])
    else:
        signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1], indexing="ij")).reshape(3, -1).T
        pts = signs * half
    return pts @ rot.T + centre


def _hit_target(
    o: np.ndarray, d: np.ndarray, scene: SonarScene
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """First positive hit with the target of the rays that pass near it.

    Returns the candidate rays' indices ``cand`` (C,) (ascending) and their ``t`` (C,) (inf
    on a miss), normals (C, 3) and ``is_side`` (C,); every other ray misses the target.
    """
    tg = scene.target
    centre, half, rot = _target_frame(scene)
    # Cull with the bounding sphere: only rays passing within its radius are tested exactly.
    oc = centre - o
    proj = d[:, 0] * oc[0] + d[:, 1] * oc[1] + d[:, 2] * oc[2]
    radius2 = float(half @ half)
    cand = np.flatnonzero((proj > 0) & (float(oc @ oc) - proj**2 <= radius2))
    if cand.size == 0:
        return cand, np.zeros(0), np.zeros((0, 3)), np.zeros(0, dtype=bool)
    ol = rot.T @ (o - centre)
    dl = d[cand] @ rot  # rows are rot.T @ d
    if tg is not None and tg.shape == "cylinder":
        r = half[0]
        a = dl[:, 0] ** 2 + dl[:, 1] ** 2
        b = 2 * (ol[0] * dl[:, 0] + ol[1] * dl[:, 1])
        c = ol[0] ** 2 + ol[1] ** 2 - r * r
        disc = b * b - 4 * a * c
        ok = (disc >= 0) & (a > 1e-12)
        ts = (-b - np.sqrt(np.where(ok, disc, 0.0))) / np.where(ok, 2 * a, 1.0)
        zs = ol[2] + ts * dl[:, 2]
        t_side = np.where(ok & (ts > 1e-9) & (np.abs(zs) <= half[2]), ts, np.inf)
        dz_ok = np.abs(dl[:, 2]) > 1e-12
        tt = (half[2] - ol[2]) / np.where(dz_ok, dl[:, 2], 1.0)
        xt = ol[0] + tt * dl[:, 0]
        yt = ol[1] + tt * dl[:, 1]
        t_top = np.where(dz_ok & (tt > 1e-9) & (xt**2 + yt**2 <= r * r), tt, np.inf)
        is_side = t_side <= t_top
        t = np.minimum(t_side, t_top)
        ps = ol + np.where(np.isfinite(t_side), t_side, 0.0)[:, None] * dl
        nl = np.where(
            is_side[:, None],
            np.column_stack([ps[:, 0] / r, ps[:, 1] / r, np.zeros(cand.size)]),
            np.array([0.0, 0.0, 1.0]),
        )
    else:
        safe = np.where(np.abs(dl) < 1e-12, 1e-12, dl)
        ta = (-half - ol) / safe
        tb = (half - ol) / safe
        tnear = np.minimum(ta, tb)
        t_in = tnear.max(axis=1)
        t_ex = np.maximum(ta, tb).min(axis=1)
        hit = (t_ex >= t_in) & (t_in > 1e-9)
        axis = tnear.argmax(axis=1)
        nl = np.zeros((cand.size, 3))
        nl[np.arange(cand.size), axis] = -np.sign(safe[np.arange(cand.size), axis])
        t = np.where(hit, t_in, np.inf)
        is_side = axis != 2
    return cand, t, nl @ rot.T, is_side


def _splat(r: np.ndarray, beam: np.ndarray, weight: np.ndarray, config: SonarConfig) -> np.ndarray:
    """Sum ``weight`` into (range bin, beam) with linear interpolation between bin centres.

    Linear splatting removes the striping a nearest-bin histogram shows where only one or
    two rays fall in a bin (far range at grazing incidence).
    """
    c = config
    u = (r - c.min_range) / c.bin_size - 0.5
    i0 = np.floor(u).astype(np.intp)
    f = u - i0
    n_pix = c.n_range_bins * c.n_beams
    out = np.zeros(n_pix)
    for idx, w in ((i0, 1.0 - f), (i0 + 1, f)):
        ok = (idx >= 0) & (idx < c.n_range_bins)
        if ok.all():  # the same sums without the copies
            out += np.bincount(idx * c.n_beams + beam, weights=weight * w, minlength=n_pix)
            continue
        out += np.bincount(
            idx[ok] * c.n_beams + beam[ok], weights=(weight * w)[ok], minlength=n_pix
        )
    return out.reshape(c.n_range_bins, c.n_beams)


def render(
    scene: SonarScene,
    pose: Pose,
    config: SonarConfig | None = None,
    *,
    rng: np.random.Generator,
    noiseless: bool = False,
) -> SonarFrame:
    """Render one frame of ``scene`` seen from ``pose``.

    Parameters
    ----------
    scene : SonarScene
    pose : Pose
        Sonar position and heading.
    config : SonarConfig, optional
        Defaults to ``SonarConfig()``.
    rng : numpy.random.Generator
        Speckle and noise (keyword-only).
    noiseless : bool
        Skip speckle, noise floor and saturation (the expected image).

    Returns
    -------
    SonarFrame
    """
    c = SonarConfig() if config is None else config
    image, mask = _expected_frame(scene, pose, c)
    return SonarFrame(image=_noisy(image, c, rng=rng, noiseless=noiseless), mask=mask, pose=pose)


def _expected_frame(scene: SonarScene, pose: Pose, c: SonarConfig) -> tuple[np.ndarray, np.ndarray]:
    """The expected (noise-free, float64) image of one frame and its target mask."""
    if not np.all(np.isfinite(pose.as_array())):
        raise InvalidProblem(f"pose must be finite, got {pose!r}")
    if pose.z <= float(scene.hull_height(np.float64(pose.x), np.float64(pose.y))):
        raise InvalidProblem(f"pose.z must be above the hull surface, got {pose!r}")
    o = np.array([pose.x, pose.y, pose.z], dtype=np.float32)
    dirs, beam, _ = ray_directions(c, pose.heading)
    t_h = _hit_hull(o, dirs, scene.hull.curvature)
    # The first hit: the target where it is nearer than the hull (float64 then, as t_t).
    on_target = np.zeros(t_h.shape, dtype=bool)
    if scene.target is not None:
        cand, t_c, n_c, side_c = _hit_target(o, dirs, scene)
        front = t_c < t_h[cand]
        hit = cand[front]
        on_target[hit] = True
        t = t_h.astype(np.float64)
        t[hit] = t_c[front]
    else:
        t = t_h
    keep = np.flatnonzero(np.isfinite(t) & (t >= c.min_range - c.bin_size) & (t < c.max_range))
    every = keep.size == t.size  # then the gathers below would only copy

    def kept(a: np.ndarray) -> np.ndarray:
        return a if every else a[keep]

    t = kept(t)
    d = kept(dirs)
    on_t = kept(on_target)
    normal = _hull_normals(o, d, kept(t_h), scene.hull.curvature)
    if scene.target is not None:
        normal = normal.astype(np.float64)
        # rows of the kept target rays among the hits (both ascending)
        at = np.searchsorted(hit, kept(np.arange(t_h.size))[on_t])
        normal[on_t] = n_c[front][at]
    cos_i = np.clip(-np.einsum("ij,ij->i", d, normal), 0.0, 1.0)
    lam = cos_i**c.lambert_exponent
    # Only x and y of the hit points are needed (the hull's texture and seams).
    energy = np.where(
        on_t, 0.0, scene.hull_reflectivity(o[0] + t * d[:, 0], o[1] + t * d[:, 1]) * lam
    )
    if scene.target is not None and on_t.any():
        tg = scene.target
        side = side_c[front][at]
        ci = cos_i[on_t]
        energy[on_t] = np.where(side, tg.side_reflectivity, tg.top_reflectivity) * lam[
            on_t
        ] + np.where(side, tg.specular * ci**tg.specular_exponent, 0.0)
    energy *= (
        kept(_beam_pattern(c))
        * t ** (-c.spreading_exponent)
        * 10.0 ** (-c.absorption_db_per_m * t / 10.0)
    )
    # Normalise by rays per beam so the image does not depend on the ray counts.
    scale = c.gain / (c.n_azimuth_rays * c.n_elevation_rays) * (c.n_range_bins / 512)
    beam = kept(beam)
    image = _splat(t, beam, energy * scale, c)
    bins = np.floor((t - c.min_range) / c.bin_size).astype(np.intp)
    hit_bins = bins[on_t]
    ok = (hit_bins >= 0) & (hit_bins < c.n_range_bins)
    mask = np.zeros((c.n_range_bins, c.n_beams), dtype=bool)
    mask[hit_bins[ok], beam[on_t][ok]] = True
    return image, mask


def _noisy(
    image: np.ndarray, c: SonarConfig, *, rng: np.random.Generator, noiseless: bool
) -> np.ndarray:
    """Speckle, noise floor and saturation on an expected image (a new float32 array)."""
    if not noiseless:
        if np.isfinite(c.speckle_looks):
            image = image * rng.gamma(c.speckle_looks, 1.0 / c.speckle_looks, size=image.shape)
        if c.noise_floor > 0:
            image = image + rng.exponential(c.noise_floor, size=image.shape)
        if c.saturation is not None:
            image = np.minimum(image, c.saturation)
    return image.astype(np.float32)


def _check_poses(poses: ArrayLike) -> np.ndarray:
    poses = np.asarray(poses, dtype=float)
    if poses.ndim != 2 or poses.shape[1] != 4:
        raise InvalidProblem(f"poses must have shape (n_frames, 4), got {poses.shape}")
    return poses


def expected_frames(
    scene: SonarScene,
    poses: ArrayLike,
    config: SonarConfig | None = None,
    *,
    workers: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The expected (noise-free) images and the target masks of a sequence of frames.

    Everything :func:`render` does before the speckle and the noise floor, so passes that fly
    the same poses over the same scene render their geometry once: ``render_many(...,
    expected=expected_frames(scene, poses, config))`` gives the same frames as
    ``render_many(scene, poses, config, ...)`` with the same ``rng``.

    Parameters
    ----------
    poses : ndarray of shape (n_frames, 4)
        Rows ``[x, y, z, heading]``.
    workers : int, optional
        Frames rendered at once on that many threads (default: the available cores); the
        images do not depend on it.

    Returns
    -------
    images : ndarray of shape (n_frames, n_range_bins, n_beams), float64
    masks : ndarray of shape (n_frames, n_range_bins, n_beams), bool
    """
    from activeclass.experiments._threads import thread_map

    c = SonarConfig() if config is None else config
    poses = _check_poses(poses)
    _local_rays(c)  # cached before the threads start
    _beam_pattern(c)
    frames = thread_map(
        lambda row: _expected_frame(scene, Pose(*map(float, row)), c), poses, workers=workers
    )
    images = np.empty((len(poses), c.n_range_bins, c.n_beams))
    masks = np.empty((len(poses), c.n_range_bins, c.n_beams), dtype=bool)
    for k, (image, mask) in enumerate(frames):
        images[k], masks[k] = image, mask
    images.setflags(write=False)
    masks.setflags(write=False)
    return images, masks


def render_many(
    scene: SonarScene,
    poses: np.ndarray,
    config: SonarConfig | None = None,
    *,
    rng: np.random.Generator,
    noiseless: bool = False,
    expected: tuple[np.ndarray, np.ndarray] | None = None,
    workers: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Render a sequence of frames.

    Parameters
    ----------
    poses : ndarray of shape (n_frames, 4)
        Rows ``[x, y, z, heading]``.
    expected : (images, masks), optional
        :func:`expected_frames` of the same scene, poses and config, computed once for
        several passes; only the noise is drawn (the same draws as without it).
    workers : int, optional
        Threads for :func:`expected_frames` (default: the available cores); the frames do not
        depend on it: the noise is drawn in frame order from ``rng``.

    Returns
    -------
    images : ndarray of shape (n_frames, n_range_bins, n_beams), float32
    masks : ndarray of shape (n_frames, n_range_bins, n_beams), bool
    """
    c = SonarConfig() if config is None else config
    poses = _check_poses(poses)
    shape = (len(poses), c.n_range_bins, c.n_beams)
    if expected is None:
        expected = expected_frames(scene, poses, c, workers=workers)
    elif expected[0].shape != shape or expected[1].shape != shape:
        raise InvalidProblem(
            f"expected must be two arrays of shape {shape} (frames, range bins, beams), got "
            f"{expected[0].shape} and {expected[1].shape}"
        )
    images = np.empty(shape, dtype=np.float32)
    for k in range(len(poses)):
        images[k] = _noisy(expected[0][k], c, rng=rng, noiseless=noiseless)
    return images, np.array(expected[1])
