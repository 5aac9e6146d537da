"""Renderer tests: analytic ray depths, silhouette areas, noise level."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from activeclass.errors import InvalidProblem
from activeclass.experiments.polyhedra.geometry import (
    SOLID_NAMES,
    Camera,
    Viewpoints,
    add_noise,
    platonic_solid,
    ray_depth,
    render,
    silhouette_area,
)

SQRT3 = np.sqrt(3.0)
# (faces, vertices, vertices per face, inradius / circumradius) of the platonic solids
FACTS = {
    "tetrahedron": (4, 4, 3, 1 / 3),
    "cube": (6, 8, 4, 1 / SQRT3),
    "octahedron": (8, 6, 3, 1 / SQRT3),
    "dodecahedron": (12, 20, 5, 0.7946544722917661),
    "icosahedron": (20, 12, 3, 0.7946544722917661),
}


@pytest.mark.parametrize("name", SOLID_NAMES)
def test_solid_combinatorics(name: str) -> None:
    n_faces, n_vertices, per_face, ratio = FACTS[name]
    solid = platonic_solid(name, scale=2.0)
    assert solid.normals.shape == (n_faces, 3)
    assert solid.vertices.shape == (n_vertices, 3)
    np.testing.assert_allclose(np.linalg.norm(solid.vertices, axis=1), 2.0)
    np.testing.assert_allclose(np.linalg.norm(solid.normals, axis=1), 1.0)
    np.testing.assert_allclose(solid.offsets, 2.0 * ratio)
    on_face = np.abs(solid.vertices @ solid.normals.T - solid.offsets) < 1e-9
    assert (on_face.sum(axis=0) == per_face).all()


def test_cube_ray_depths() -> None:
    # circumradius 1 => half side 1/sqrt(3); axis-parallel rays hit the face x = 1/sqrt(3)
    cube = platonic_solid("cube")
    origins = np.array([[3.0, 0.0, 0.0], [3.0, 0.3, -0.4], [0.0, 0.0, -5.0], [3.0, 0.7, 0.0]])
    dirs = np.array([[-1.0, 0, 0], [-1.0, 0, 0], [0, 0, 1.0], [-1.0, 0, 0]])
    expected = [3 - 1 / SQRT3, 3 - 1 / SQRT3, 5 - 1 / SQRT3, np.inf]  # last: 0.7 > 1/sqrt(3)
    np.testing.assert_allclose(ray_depth(cube, origins, dirs), expected)
    # towards a vertex along the body diagonal: the vertex is at distance 1 from the centre
    d = np.array([1.0, 1.0, 1.0]) / SQRT3
    np.testing.assert_allclose(ray_depth(cube, 3 * d, -d), 2.0)
    # pointing away misses
    assert np.isinf(ray_depth(cube, np.array([3.0, 0, 0]), np.array([1.0, 0, 0])))


def test_tetrahedron_ray_depths() -> None:
    # vertices (1,1,1), (1,-1,-1), (-1,1,-1), (-1,-1,1) / sqrt(3); the face opposite v lies on
    # {x : -v.x = 1/3}. Towards a vertex: depth 3 - 1; towards a face centre: 3 - 1/3.
    tet = platonic_solid("tetrahedron")
    v = np.array([1.0, 1.0, 1.0]) / SQRT3
    np.testing.assert_allclose(ray_depth(tet, 3 * v, -v), 2.0)
    np.testing.assert_allclose(ray_depth(tet, -3 * v, v), 3 - 1 / 3)
    # ray (3 - t, 0.1, 0.2): the faces with s = (-1, 1, -1) and (-1, -1, 1) require
    # x <= 1/sqrt(3) + s2 * 0.1 + s3 * 0.2, the tighter is x <= 1/sqrt(3) - 0.1, so the ray
    # enters at t = 3 - 1/sqrt(3) + 0.1 (and leaves at x = -1/sqrt(3) + 0.3, beyond the entry)
    depth = ray_depth(tet, np.array([3.0, 0.1, 0.2]), np.array([-1.0, 0.0, 0.0]))
    np.testing.assert_allclose(depth, 3 - 1 / SQRT3 + 0.1)


def test_render_centre_pixel_matches_analytic_depth() -> None:
    # odd resolution: the centre pixel's ray passes through the origin
    camera = Camera(resolution=33, distance=3.0)
    views = Viewpoints(n_azimuths=4, elevations_deg=(0.0,))  # view 0 at (3, 0, 0)
    depth = render(platonic_solid("cube"), camera, views)
    assert depth.shape == (4, 33, 33)
    np.testing.assert_allclose(depth[:, 16, 16], 3 - 1 / SQRT3)
    assert depth[0, 0, 0] == camera.background_depth == 4.0
    assert np.isfinite(depth).all()


@pytest.mark.parametrize("name", SOLID_NAMES)
def test_silhouette_area_matches_projected_hull(name: str) -> None:
    camera = Camera(resolution=96)
    views = Viewpoints(n_azimuths=4, elevations_deg=(-30.0, 30.0))
    depth = render(platonic_solid(name), camera, views)
    pixels = (depth < camera.background_depth).sum(axis=(1, 2))
    area = silhouette_area(platonic_solid(name), camera, views)
    # pixel counting errs only along the boundary: a few percent at this resolution
    np.testing.assert_allclose(pixels, area, rtol=0.03)


@settings(max_examples=40, deadline=None)
@given(
    name=st.sampled_from(SOLID_NAMES),
    weights=st.lists(st.floats(0.01, 1.0), min_size=4, max_size=4),
    direction=st.tuples(*[st.floats(-1, 1)] * 3).filter(lambda d: np.linalg.norm(d) > 0.1),
)
def test_ray_towards_interior_point_enters_on_the_boundary(name, weights, direction) -> None:
    solid = platonic_solid(name)
    w = np.asarray(weights) / np.sum(weights)
    inside = 0.9 * (w @ solid.vertices[:4])  # a convex combination, strictly inside
    u = np.asarray(direction) / np.linalg.norm(direction)
    origin = inside - 5.0 * u
    t = float(ray_depth(solid, origin, u))
    assert t <= 5.0 + 1e-9
    entry = origin + t * u
    assert np.max(solid.normals @ entry - solid.offsets) == pytest.approx(0.0, abs=1e-9)


def test_noise_has_requested_sigma_and_is_seeded() -> None:
    clean = np.full((4, 128, 128), 3.0)
    noisy = add_noise(clean, 0.25, rng=np.random.default_rng(0))
    resid = noisy - clean
    # 65536 samples: the sample sd is within 1% of sigma with overwhelming probability
    assert resid.std() == pytest.approx(0.25, rel=0.01)
    assert abs(resid.mean()) < 0.01
    again = add_noise(clean, 0.25, rng=np.random.default_rng(0))
    np.testing.assert_array_equal(noisy, again)
    other = add_noise(clean, 0.25, rng=np.random.default_rng(1))
    assert not np.array_equal(noisy, other)


def test_bad_input_raises() -> None:
    with pytest.raises(InvalidProblem, match="name"):
        platonic_solid("sphere")
    with pytest.raises(InvalidProblem, match="resolution"):
        Camera(resolution=1)
    with pytest.raises(InvalidProblem, match=r"elevations_deg\[1\]"):
        Viewpoints(elevations_deg=(0.0, 95.0))
    with pytest.raises(InvalidProblem, match="sigma"):
        add_noise(np.zeros(3), -1.0, rng=np.random.default_rng(0))


def test_view_layout() -> None:
    views = Viewpoints()
    assert views.n_views == 24
    assert views.names()[0] == "az000_el-30"
    assert views.names()[9] == "az045_el+00"
    np.testing.assert_allclose(np.linalg.norm(views.directions(), axis=1), 1.0)


@pytest.mark.parametrize("name", ["tetrahedron", "icosahedron"])
def test_render_one_view_at_a_time_equals_all_views_at_once(name: str) -> None:
    from activeclass.experiments.polyhedra.geometry import _pixel_rays, ray_depth

    cam, views = Camera(resolution=48), Viewpoints(n_azimuths=3, elevations_deg=(-30.0, 20.0))
    solid = platonic_solid(name)
    origins, directions = _pixel_rays(cam, views)
    ref = ray_depth(solid, origins[:, None, :], directions)  # every view in one call
    ref = np.where(np.isfinite(ref), ref, cam.background_depth).reshape(views.n_views, 48, 48)
    np.testing.assert_array_equal(render(solid, cam, views), ref)
