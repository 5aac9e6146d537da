"""Geometry, radiometry and noise of the forward-looking sonar simulator."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from activeclass.errors import InvalidProblem
from activeclass.experiments.sonar.simulator import (
    HullConfig,
    Pose,
    SonarConfig,
    SonarScene,
    TargetConfig,
    ray_directions,
    render,
    target_corners,
)

# A featureless plane: no curvature, no texture, seams as bright as plating.
FLAT = HullConfig(curvature=0.0, texture_sd=0.0, seam_reflectivity=1.0)


def _scene(target: TargetConfig | None = None, hull: HullConfig = FLAT) -> SonarScene:
    return SonarScene.make(
        hull, target, rng=np.random.default_rng(0), with_target=target is not None
    )


def _pencil(**kw: float) -> SonarConfig:
    """A sonar with a very thin vertical aperture: each beam hits the plane at one range."""
    base = dict(
        n_beams=5,
        horizontal_fov_deg=20.0,
        vertical_aperture_deg=0.05,
        n_elevation_rays=8,
        n_azimuth_rays=1,
        absorption_db_per_m=0.0,
    )
    base.update(kw)
    return SonarConfig(**base)  # type: ignore[arg-type]


def _mean_range(image: np.ndarray, config: SonarConfig) -> np.ndarray:
    """Intensity-weighted range per beam, shape (n_beams,)."""
    r = config.range_bin_centres()
    return (r @ image) / image.sum(axis=0)


def test_ray_directions_are_unit_and_span_the_fan() -> None:
    c = SonarConfig(n_beams=8, n_elevation_rays=16, n_azimuth_rays=2, tilt_deg=0.0)
    d, beam, el = ray_directions(c, heading=0.3)
    assert d.shape == (8 * 2 * 16, 3)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-12)
    # Horizontal angle of each ray relative to the heading, positive to starboard.
    az = -(np.arctan2(d[:, 1], d[:, 0]) - 0.3)
    half = np.deg2rad(c.horizontal_fov_deg) / 2
    assert az.min() > -half and az.max() < half
    assert np.all(np.diff(az.reshape(8, -1).mean(axis=1)) > 0)  # beam 0 is port-most
    assert np.abs(el).max() < np.deg2rad(c.vertical_aperture_deg) / 2
    assert set(np.unique(beam)) == set(range(8))


@pytest.mark.parametrize(("height", "tilt"), [(1.5, 30.0), (1.0, 20.0), (2.0, 45.0)])
def test_beam_hits_plane_at_known_range(height: float, tilt: float) -> None:
    # A ray at azimuth a, depressed by the tilt, meets z = 0 at r = h / (cos a sin t).
    c = _pencil(tilt_deg=tilt)
    frame = render(
        _scene(), Pose(0.0, 0.0, height, 0.7), c, rng=np.random.default_rng(1), noiseless=True
    )
    expected = height / (np.cos(c.beam_azimuths()) * np.sin(np.deg2rad(tilt)))
    got = _mean_range(frame.image, c)
    np.testing.assert_allclose(got, expected, atol=c.bin_size)
    # ... and the energy sits in the bin containing that range (or its neighbour).
    peak = frame.image.argmax(axis=0)
    true_bin = np.floor((expected - c.min_range) / c.bin_size)
    assert np.all(np.abs(peak - true_bin) <= 1)


def test_relative_intensity_spreading_and_incidence() -> None:
    # Same tilt, twice the height: same incidence, twice the range -> energy ratio 2**-p.
    c = _pencil(tilt_deg=30.0, n_beams=1, horizontal_fov_deg=1.0)
    rng = np.random.default_rng(2)
    e1 = render(_scene(), Pose(0, 0, 1.0, 0), c, rng=rng, noiseless=True).image.sum()
    e2 = render(_scene(), Pose(0, 0, 2.0, 0), c, rng=rng, noiseless=True).image.sum()
    np.testing.assert_allclose(e2 / e1, 2.0**-c.spreading_exponent, rtol=1e-3)
    # Same range (3 m), tilts 30 and 60 deg: cos(incidence) = sin(tilt) -> ratio (sin)^k.
    c30 = _pencil(tilt_deg=30.0, n_beams=1, horizontal_fov_deg=1.0, lambert_exponent=2.0)
    c60 = _pencil(tilt_deg=60.0, n_beams=1, horizontal_fov_deg=1.0, lambert_exponent=2.0)
    h30 = 3.0 * np.sin(np.deg2rad(30.0))
    h60 = 3.0 * np.sin(np.deg2rad(60.0))
    a = render(_scene(), Pose(0, 0, h30, 0), c30, rng=rng, noiseless=True).image.sum()
    b = render(_scene(), Pose(0, 0, h60, 0), c60, rng=rng, noiseless=True).image.sum()
    expected = (np.sin(np.deg2rad(30.0)) / np.sin(np.deg2rad(60.0))) ** 2
    np.testing.assert_allclose(a / b, expected, rtol=1e-3)


def test_absorption_and_elevation_pattern() -> None:
    rng = np.random.default_rng(3)
    base = dict(tilt_deg=30.0, n_beams=1, horizontal_fov_deg=1.0)
    e0 = render(_scene(), Pose(0, 0, 1.5, 0), _pencil(**base), rng=rng, noiseless=True)
    ea = render(
        _scene(),
        Pose(0, 0, 1.5, 0),
        _pencil(**base, absorption_db_per_m=1.0),
        rng=rng,
        noiseless=True,
    )
    # 1 dB/m two-way over 3 m slant range.
    np.testing.assert_allclose(ea.image.sum() / e0.image.sum(), 10 ** (-0.3), rtol=1e-3)
    # The full 14-deg aperture with -6 dB edges: the near and far edges are weaker than
    # the boresight's bin although they come from larger / smaller ranges.
    c = SonarConfig(
        n_beams=1,
        horizontal_fov_deg=1.0,
        n_azimuth_rays=1,
        absorption_db_per_m=0,
        spreading_exponent=0.0,
        lambert_exponent=0.0,
        n_elevation_rays=4096,
        tilt_deg=30.0,
        min_range=0.5,
    )
    img = render(_scene(), Pose(0, 0, 1.5, 0), c, rng=rng, noiseless=True).image[:, 0]
    r = c.range_bin_centres()
    # With no spreading and no incidence term, energy per bin ~ pattern * rays per bin,
    # and rays per bin ~ |d phi / d r| = h / (r sqrt(r^2 - h^2)).
    lit = img > 0
    phi = np.arcsin(1.5 / r[lit]) - np.deg2rad(30.0)  # depression relative to boresight
    density = 1.5 / (r[lit] * np.sqrt(r[lit] ** 2 - 1.5**2))
    pattern = 10 ** (-0.6 * (phi / np.deg2rad(7.0)) ** 2)
    model = density * pattern
    inner = slice(3, -3)  # skip the partially covered end bins
    ratio = img[lit][inner] / model[inner]
    np.testing.assert_allclose(ratio / ratio.mean(), 1.0, atol=0.05)


def test_target_mask_matches_its_projection() -> None:
    target = TargetConfig(size=(0.3, 0.2, 0.15), position=(0.0, 0.0), yaw_deg=20.0)
    scene = _scene(target)
    c = SonarConfig(n_elevation_rays=2048)
    pose = Pose(-3.2, 0.2, 1.2, np.deg2rad(8.0))
    frame = render(scene, pose, c, rng=np.random.default_rng(4), noiseless=True)
    assert frame.mask.any()
    rows, cols = np.nonzero(frame.mask)
    # Project the box corners: slant range -> row, horizontal bearing -> column.
    pts = target_corners(scene) - np.array([pose.x, pose.y, pose.z])
    rng_ = np.linalg.norm(pts, axis=1)
    # Bearing in the sonar frame: rotate into the heading frame, then the azimuth of the
    # ray is atan2(starboard, forward-in-the-tilted-plane).
    ch, sh = np.cos(pose.heading), np.sin(pose.heading)
    fwd = pts[:, 0] * ch + pts[:, 1] * sh
    stb = pts[:, 0] * sh - pts[:, 1] * ch
    up = pts[:, 2]
    t = np.deg2rad(c.tilt_deg)
    bore = fwd * np.cos(t) - up * np.sin(t)
    az = np.arctan2(stb, bore)
    row_p = (rng_ - c.min_range) / c.bin_size
    col_p = (az + np.deg2rad(c.horizontal_fov_deg) / 2) / np.deg2rad(c.beam_width_deg)
    # The mask lies within the projected box (one pixel of slack) ...
    assert rows.min() >= np.floor(row_p.min()) - 1 and rows.max() <= np.ceil(row_p.max()) + 1
    assert cols.min() >= np.floor(col_p.min()) - 1 and cols.max() <= np.ceil(col_p.max()) + 1
    # ... and fills most of its extent (the hidden back-bottom edge is the only gap).
    assert (cols.max() - cols.min() + 1) >= 0.8 * (col_p.max() - col_p.min())
    assert (rows.max() - rows.min() + 1) >= 0.6 * (row_p.max() - row_p.min())
    # Mask pixels receive target energy: removing the target changes them.
    clean = render(_scene(), pose, c, rng=np.random.default_rng(4), noiseless=True)
    assert np.all(frame.image[frame.mask] != clean.image[frame.mask])


def test_acoustic_shadow_behind_target() -> None:
    target = TargetConfig(position=(0.0, 0.0))
    c = SonarConfig(n_elevation_rays=2048)
    pose = Pose(-3.0, 0.0, 1.2, 0.0)
    rng = np.random.default_rng(5)
    with_t = render(_scene(target), pose, c, rng=rng, noiseless=True)
    without = render(_scene(), pose, c, rng=rng, noiseless=True)
    rows, cols = np.nonzero(with_t.mask)
    beams = np.unique(cols)
    behind = slice(rows.max() + 3, rows.max() + 20)
    shadow = with_t.image[behind][:, beams].mean()
    lit = without.image[behind][:, beams].mean()
    assert lit > 0 and shadow < 0.2 * lit


def test_target_is_bright_from_the_side_and_weak_from_above() -> None:
    # Side-on (specular face towards the sonar) versus steep (mostly the top face).
    target = TargetConfig(position=(0.0, 0.0), yaw_deg=0.0)
    scene = _scene(target)
    c = SonarConfig(n_elevation_rays=2048)
    rng = np.random.default_rng(6)
    side = render(scene, Pose(-3.0, 0.0, 1.0, 0.0), c, rng=rng, noiseless=True)
    steep = render(
        scene,
        Pose(-1.6, 0.0, 2.4, 0.0),
        SonarConfig(n_elevation_rays=2048, tilt_deg=55.0),
        rng=rng,
        noiseless=True,
    )
    assert side.mask.any() and steep.mask.any()
    assert side.image[side.mask].max() > 5 * steep.image[steep.mask].max()


def test_cylinder_target_renders_and_masks() -> None:
    target = TargetConfig(shape="cylinder", size=(0.3, 0.3, 0.2))
    frame = render(
        _scene(target),
        Pose(-3.0, 0.1, 1.2, 0.0),
        SonarConfig(),
        rng=np.random.default_rng(7),
        noiseless=True,
    )
    assert 20 < frame.mask.sum() < 2000


@pytest.mark.parametrize("looks", [1.0, 2.0, 4.0])
def test_speckle_is_unit_mean_gamma(looks: float) -> None:
    # Intensity / expected intensity is Gamma(L, 1/L): mean 1, variance 1/L.
    hull = HullConfig(curvature=0.0)
    scene = SonarScene.make(hull, rng=np.random.default_rng(8), with_target=False)
    c = SonarConfig(speckle_looks=looks, noise_floor=0.0, n_elevation_rays=512)
    pose = Pose(0.0, 0.0, 1.3, 0.0)
    clean = render(scene, pose, c, rng=np.random.default_rng(9), noiseless=True).image
    noisy = render(scene, pose, c, rng=np.random.default_rng(10)).image
    lit = clean > 1e-3 * clean.max()
    ratio = noisy[lit].astype(float) / clean[lit]
    assert lit.sum() > 10_000
    np.testing.assert_allclose(ratio.mean(), 1.0, atol=0.03)
    np.testing.assert_allclose(ratio.var(), 1.0 / looks, rtol=0.08)
    assert stats.kstest(ratio, stats.gamma(looks, scale=1 / looks).cdf).pvalue > 1e-3


def test_noise_floor_where_nothing_returns() -> None:
    c = SonarConfig(noise_floor=0.05)
    # Looking at the hull from 1.5 m at 20 deg tilt: nothing returns before ~3 m.
    img = render(_scene(), Pose(0, 0, 1.0, 0), c, rng=np.random.default_rng(11)).image
    empty = img[: int(1.0 / c.bin_size)]
    np.testing.assert_allclose(empty.mean(), 0.05, rtol=0.05)
    assert stats.kstest(empty.ravel(), stats.expon(scale=0.05).cdf).pvalue > 1e-3


def test_seeds_and_speed_independent_shapes() -> None:
    scene = SonarScene.make(rng=np.random.default_rng(0))
    pose = Pose(-3.5, 0.0, 1.2, 0.0)
    a = render(scene, pose, rng=np.random.default_rng(1)).image
    b = render(scene, pose, rng=np.random.default_rng(1)).image
    d = render(scene, pose, rng=np.random.default_rng(2)).image
    assert a.shape == (512, 96) and a.dtype == np.float32
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, d)


def test_bad_input() -> None:
    with pytest.raises(InvalidProblem, match="n_beams"):
        SonarConfig(n_beams=0)
    with pytest.raises(InvalidProblem, match="min_range"):
        SonarConfig(min_range=5.0, max_range=2.0)
    with pytest.raises(InvalidProblem, match="shape"):
        TargetConfig(shape="sphere")
    with pytest.raises(InvalidProblem, match=r"pose\.z"):
        render(_scene(), Pose(0, 0, -1.0, 0), rng=np.random.default_rng(0))
    with pytest.raises(InvalidProblem, match="finite"):
        render(_scene(), Pose(0, float("nan"), 1.0, 0), rng=np.random.default_rng(0))


@pytest.mark.parametrize("with_target", [True, False])
def test_expected_frames_then_noise_equals_rendering_each_pass(with_target: bool) -> None:
    from activeclass.experiments.sonar.simulator import expected_frames, render_many

    cfg = SonarConfig(n_beams=24, n_range_bins=128, n_elevation_rays=256, n_azimuth_rays=1)
    scene = SonarScene.make(rng=np.random.default_rng(5), with_target=with_target)
    # passing over the target, then beside it (some rays out of range, some on the target)
    poses = np.array([[-2.5, 0.0, 1.2, 0.0], [-1.5, 0.3, 1.0, 0.2], [0.0, 2.0, 1.5, -1.4]])
    expected = expected_frames(scene, poses, cfg)
    assert expected[0].dtype == np.float64 and not expected[0].flags.writeable
    serial = expected_frames(scene, poses, cfg, workers=1)  # frames on threads or not
    np.testing.assert_array_equal(serial[0], expected[0])
    np.testing.assert_array_equal(serial[1], expected[1])
    assert expected[1].any() == with_target
    for noiseless in (False, True):
        full = render_many(scene, poses, cfg, rng=np.random.default_rng(9), noiseless=noiseless)
        fast = render_many(
            scene, poses, cfg, rng=np.random.default_rng(9), noiseless=noiseless, expected=expected
        )
        np.testing.assert_array_equal(fast[0], full[0])  # the same noise draws, bit for bit
        np.testing.assert_array_equal(fast[1], full[1])
    np.testing.assert_array_equal(full[0], expected[0].astype(np.float32))  # noiseless
    one = render(scene, Pose(*poses[1]), cfg, rng=np.random.default_rng(9), noiseless=True)
    np.testing.assert_array_equal(one.image, full[0][1])
    with pytest.raises(
        InvalidProblem, match=r"expected must be two arrays of shape \(2, 128, 24\)"
    ):
        render_many(scene, poses[:2], cfg, rng=np.random.default_rng(0), expected=expected)
