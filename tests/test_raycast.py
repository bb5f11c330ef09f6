"""curlsculpt.core.geometry.raycast: first_hit against analytic answers and the numpy reference."""

import numpy as np
import pytest

from curlsculpt.core.geometry import _raycast_kernels as _rk
from curlsculpt.core.geometry.raycast import RayHit, first_hit
from curlsculpt.core.geometry.shapes import earth_slab, icosphere_target


@pytest.fixture(scope="module")
def sphere():
    """Unit geodesic sphere, outward oriented (its vertices on the sphere, its faces just inside)."""
    V, F = icosphere_target(radius=1.0, frequency=24)
    return V, F


def test_ray_into_sphere_hits_at_distance_origin_minus_one_with_radial_normal(sphere):
    V, F = sphere
    rng = np.random.default_rng(3)
    for _ in range(20):
        o = rng.normal(size=3)
        o *= rng.uniform(1.5, 4.0) / np.linalg.norm(o)
        hit = first_hit(V, F, o, -o * 2.5)  # a direction of any length: made unit
        assert isinstance(hit, RayHit)
        # the faces are chords: the surface lies between the insphere of the mesh and the unit sphere
        assert np.linalg.norm(o) - 1.0 <= hit.distance <= np.linalg.norm(o) - 1.0 + 2e-3
        np.testing.assert_allclose(hit.point, o + hit.distance * (-o / np.linalg.norm(o)), atol=1e-14)
        assert abs(np.linalg.norm(hit.normal) - 1.0) < 1e-14
        assert np.dot(hit.normal, o / np.linalg.norm(o)) > 0.999  # radial, outward
        a, b, c = V[F[hit.face]]
        assert abs(np.dot(hit.point - a, hit.normal)) < 1e-12  # on the face it names


def test_ray_that_misses_returns_none(sphere):
    V, F = sphere
    assert first_hit(V, F, [0.0, 0.0, 3.0], [0.0, 0.0, 1.0]) is None  # pointing away
    assert first_hit(V, F, [1.01, 0.0, 3.0], [0.0, 0.0, -1.0]) is None  # passing beside it
    assert first_hit(V, F, [0.0, 0.0, 3.0], [1.0, 0.0, 0.0]) is None
    assert first_hit(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64), [0, 0, 1], [0, 0, -1]) is None


def test_ray_from_inside_hits_the_far_wall_with_outward_normal(sphere):
    V, F = sphere
    hit = first_hit(V, F, [0.0, 0.0, 0.0], [0.3, -0.2, 0.5])
    d = np.array([0.3, -0.2, 0.5]) / np.linalg.norm([0.3, -0.2, 0.5])
    assert 1.0 - 2e-3 <= hit.distance <= 1.0
    assert np.dot(hit.normal, d) > 0.999  # outward: along the ray when it leaves


def test_slab_cast_down_hits_the_top(sphere):
    V, F = earth_slab()
    top = V[:, 2].max()
    hit = first_hit(V, F, [0.13, -0.41, 5.0], [0, 0, -1])
    assert abs(hit.point[2] - top) < 1e-12
    np.testing.assert_allclose(hit.normal, [0, 0, 1], atol=1e-12)
    assert abs(hit.distance - (5.0 - top)) < 1e-12


def test_hit_on_a_shared_edge_and_at_the_origin_counts():
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], dtype=np.float64)
    F = np.array([[0, 1, 2], [1, 3, 2]])
    hit = first_hit(V, F, [0.5, 0.5, 1.0], [0, 0, -1])  # on the diagonal both faces share
    assert hit.face == 0 and hit.distance == 1.0
    hit = first_hit(V, F, [0.25, 0.25, 0.0], [0, 0, -1])
    assert hit.distance == 0.0
    assert first_hit(V, F, [0.25, 0.25, -1e-9], [0, 0, -1]) is None  # behind the origin
    assert first_hit(V, F, [0.25, 0.25, 0.0], [1, 0, 0]) is None  # in the plane


def test_kernels_match_the_numpy_reference():
    V, F = icosphere_target(radius=0.8, frequency=10)
    V = V + np.random.default_rng(0).normal(scale=0.01, size=V.shape)
    rng = np.random.default_rng(1)
    for _ in range(50):
        o = rng.uniform(-1.5, 1.5, size=3)
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        ref = _rk.first_hit_reference(V, F, o, d)
        one = _rk.nearest_hit(V, F, o, d)
        par = _rk.nearest_hit_parallel(V, F, o, d, 7)
        assert one[1] == ref[1] == par[1]
        assert one[0] == par[0]
        if ref[1] >= 0:
            assert abs(one[0] - ref[0]) <= 1e-12
        hit = first_hit(V, F, o, d, parallel=True)
        assert (hit is None) == (ref[1] < 0)


@pytest.mark.parametrize("origin, direction, match", [
    ([0, 0], [0, 0, -1], "origin"),
    ([0, 0, np.nan], [0, 0, -1], "origin"),
    ([0, 0, 1], [0, 0, 0], "direction must be nonzero"),
    ([0, 0, 1], [0, np.inf, 0], "direction"),
    ([0, 0, 1], "down", "direction"),
])
def test_bad_rays_are_refused_quoting_them(origin, direction, match):
    V, F = icosphere_target(radius=1.0, frequency=2)
    with pytest.raises(ValueError, match=match):
        first_hit(V, F, origin, direction)


def test_bad_meshes_are_refused_quoting_them():
    V, F = icosphere_target(radius=1.0, frequency=2)
    with pytest.raises(ValueError, match=r"vertices must be an \(n, 3\).*shape \(3,\)"):
        first_hit(V[0], F, [0, 0, 2], [0, 0, -1])
    with pytest.raises(ValueError, match="faces must be an .*float64"):
        first_hit(V, F.astype(float), [0, 0, 2], [0, 0, -1])
    with pytest.raises(ValueError, match=r"ids in \[0, 9999\]"):
        first_hit(V, np.vstack([F, [[0, 1, 9999]]]), [0, 0, 2], [0, 0, -1])
    bad = V.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match="1 vertices with NaN"):
        first_hit(bad, F, [0, 0, 2], [0, 0, -1])
    with pytest.raises(TypeError, match="parallel must be a bool; got 'yes'"):
        first_hit(V, F, [0, 0, 2], [0, 0, -1], parallel="yes")
