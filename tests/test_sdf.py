import numpy as np
import pytest
from scipy.ndimage import map_coordinates

from curlsculpt.core.geometry.mesh import MeshError
from curlsculpt.core.tool.sdf import SignedDistanceGrid, SphereSDF, cached_grid


def test_sphere_sdf_is_analytic():
    s = SphereSDF(0.5)
    rng = np.random.default_rng(1)
    p = rng.normal(size=(1000, 3))
    d, g = s.evaluate(p)
    np.testing.assert_allclose(d, np.linalg.norm(p, axis=1) - 0.5, rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(g, axis=1), 1.0, atol=1e-15)


@pytest.mark.parametrize("radius", [0.0, -1.0, np.nan, np.inf])
def test_sphere_sdf_rejects_bad_radius(radius):
    with pytest.raises(ValueError, match="radius"):
        SphereSDF(radius)


def test_grid_matches_analytic_sphere_in_band(ico_grid):
    """Sign (positive outside) and value within the icosphere's faceting error."""
    rng = np.random.default_rng(2)
    p = rng.normal(size=(5000, 3))
    p /= np.linalg.norm(p, axis=1)[:, None]
    p *= rng.uniform(0.3 - 0.1, 0.3 + 0.1, size=(5000, 1))
    d, g = ico_grid.evaluate(p)
    exact = np.linalg.norm(p, axis=1) - 0.3
    # icosphere(3) of radius 0.3 lies up to 0.3*(1-cos(edge/2)) ~ 1.2e-3 inside the sphere
    assert np.abs(d - exact).max() < 2.5e-3
    assert np.all(np.sign(d[np.abs(exact) > 3e-3]) == np.sign(exact[np.abs(exact) > 3e-3]))
    cosang = np.einsum("ij,ij->i", g, p) / (np.linalg.norm(g, axis=1) * np.linalg.norm(p, axis=1))
    assert cosang.min() > 0.99


def test_grid_spline_matches_scipy_map_coordinates(ico_grid):
    rng = np.random.default_rng(3)
    p = rng.uniform(-0.4, 0.4, size=(3000, 3))
    d, _ = ico_grid.evaluate(p)
    u = ((p - ico_grid.origin) / ico_grid.spacing).T
    ref = map_coordinates(ico_grid.coeffs, u, order=3, prefilter=False, mode="mirror")
    ok = np.isfinite(d)
    assert ok.mean() > 0.9
    np.testing.assert_allclose(d[ok], ref[ok], rtol=0, atol=1e-12)


def test_grid_gradient_is_the_spline_derivative(ico_grid):
    rng = np.random.default_rng(4)
    p = rng.uniform(-0.35, 0.35, size=(500, 3))
    _, g = ico_grid.evaluate(p)
    eps = 1e-6
    fd = np.stack([(ico_grid.evaluate(p + eps * e)[0] - ico_grid.evaluate(p - eps * e)[0]) / (2 * eps)
                   for e in np.eye(3)], 1)
    np.testing.assert_allclose(g, fd, rtol=0, atol=1e-7)


def test_grid_outside_support_is_far():
    import trimesh
    m = trimesh.creation.box(extents=(0.2, 0.2, 0.2))
    grid = SignedDistanceGrid.from_mesh(m.vertices, m.faces, max_band=0.05, resolution=16)
    d, g = grid.evaluate(np.array([[5.0, 0, 0], [0.06, 0.01, 0], [0, 0, 0]]))
    assert d[0] == np.inf and np.all(g[0] == 0)
    assert d[1] == pytest.approx(-0.04, abs=1e-3)
    # deep inside, distances are clipped beyond the band but stay below -max_band
    assert -0.1 < d[2] < -0.05


def test_grid_refuses_open_tool_mesh(ico_tool_mesh):
    v, f = ico_tool_mesh
    with pytest.raises(MeshError, match="closed"):
        SignedDistanceGrid.from_mesh(v, f[1:], max_band=0.1, resolution=16)


def test_cache_hit_returns_same_grid_and_rebuilds_corrupt_file(ico_tool_mesh, tmp_path):
    v, f = ico_tool_mesh
    g1, hit1 = cached_grid(v, f, max_band=0.1, resolution=16, cache_dir=tmp_path)
    g2, hit2 = cached_grid(v, f, max_band=0.1, resolution=16, cache_dir=tmp_path)
    assert (hit1, hit2) == (False, True)
    np.testing.assert_array_equal(g1.coeffs, g2.coeffs)
    (cache_file,) = tmp_path.glob("sdf-*.npz")
    cache_file.write_bytes(b"not a zip file")
    g3, hit3 = cached_grid(v, f, max_band=0.1, resolution=16, cache_dir=tmp_path)
    assert hit3 is False
    np.testing.assert_array_equal(g1.coeffs, g3.coeffs)
    g4, hit4 = cached_grid(v, f, max_band=0.1, resolution=16, cache_dir=tmp_path)
    assert hit4 is True


@pytest.mark.parametrize("kind", ["grid", "sphere"])
def test_numba_tool_distance_matches_evaluate_at_a_pose(ico_grid, kind):
    """The band-detail kernel's distance equals the reference in the tool's frame."""
    from curlsculpt.core.flow.motion import Pose
    from curlsculpt.core.tool.distance_kernels import tool_distance_many
    from curlsculpt.core.tool.sdf import tool_at_pose
    sdf = ico_grid if kind == "grid" else SphereSDF(0.25)
    from scipy.spatial.transform import Rotation
    pose = Pose([0.1, -0.2, 0.3], Rotation.from_rotvec([0.3, 0.6, 0.15]).as_matrix())
    rng = np.random.default_rng(5)
    world = pose.position + rng.uniform(-0.5, 0.5, size=(2000, 3))
    ref, _ = sdf.evaluate((world - pose.position) @ pose.rotation)
    d = tool_distance_many(world, tool_at_pose(sdf, pose.position, pose.rotation))
    assert np.isfinite(ref).mean() > 0.5
    np.testing.assert_array_equal(np.isinf(d), np.isinf(ref))
    ok = np.isfinite(ref)
    np.testing.assert_allclose(d[ok], ref[ok], rtol=0, atol=1e-12)


def _reach_down_layer_by_layer(grid):
    """The plain reference of SignedDistanceGrid.reach_down: every layer of nodes through evaluate, bottom up."""
    nx, ny, nz = grid.coeffs.shape
    axes = [grid.origin[a] + grid.spacing * np.arange(1, n - 2) for a, n in enumerate((nx, ny, nz))]
    x, y = np.meshgrid(axes[0], axes[1], indexing="ij")
    for z in axes[2]:
        d, _ = grid.evaluate(np.column_stack([x.ravel(), y.ravel(), np.full(x.size, z)]))
        if (d < 0).any():
            return max(0.0, -float(z))
    return 0.0


@pytest.mark.parametrize("lift", [0.0, -0.37, 0.21, 5.0])
def test_reach_down_is_the_layer_by_layer_test_to_the_bit_and_computed_once(ico_grid, lift, monkeypatch):
    """The carve window's drop (flow.fields.carve_drop) of a mesh tool: the node filter only skips
    layers, so the answer is the reference's; lifted 5 units the tool lies above its pivot (0)."""
    grid = SignedDistanceGrid(ico_grid.coeffs, ico_grid.origin + [0.0, 0.0, lift], ico_grid.spacing,
                              ico_grid.max_band, ico_grid.bounding_radius)
    want = _reach_down_layer_by_layer(grid)
    assert grid.reach_down() == want
    assert (want == 0.0) == (lift == 5.0)
    monkeypatch.setattr(grid, "evaluate", None)                   # a second call evaluates nothing
    assert grid.reach_down() == want
