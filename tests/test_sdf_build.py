"""The fast band sampler of SignedDistanceGrid.from_mesh against full libigl sampling."""
import numpy as np
import pytest
import trimesh

from curlsculpt.core import constants
from curlsculpt.core.tool.sdf import SignedDistanceGrid, _sample_band_distance, _sample_band_distance_libigl


def _grid_params(v, max_band, resolution):
    lo, hi = v.min(axis=0), v.max(axis=0)
    h = float((hi - lo).max()) / resolution
    extra = constants.SDF_GRID_EXTRA_CELLS
    pad = max_band + extra * h
    cap = max_band + (extra - 1) * h
    shape = np.ceil((hi - lo + 2 * pad) / h).astype(int) + 1
    return lo - pad, h, shape, cap


def _two_boxes():
    a = trimesh.creation.box((0.3, 0.2, 0.25))
    b = trimesh.creation.box((0.15, 0.15, 0.15))
    b.apply_translation((0.28, 0.05, 0.0))  # gap of 0.055 between the boxes
    return trimesh.util.concatenate([a, b])


MESHES = {
    "icosphere": lambda: trimesh.creation.icosphere(3, 0.3),
    "torus": lambda: trimesh.creation.torus(major_radius=0.25, minor_radius=0.08,
                                            major_sections=48, minor_sections=24),
    "two_boxes": _two_boxes,
}


@pytest.mark.parametrize("name", sorted(MESHES))
def test_fast_sampler_matches_libigl(name):
    m = MESHES[name]()
    v = np.asarray(m.vertices, dtype=np.float64)
    f = np.asarray(m.faces, dtype=np.int64)
    max_band, resolution = 0.12, 28
    origin, h, shape, cap = _grid_params(v, max_band, resolution)
    fast = _sample_band_distance(v, f, origin, h, shape, cap)
    ref = _sample_band_distance_libigl(v, f, origin, h, shape, cap)
    assert fast.shape == ref.shape == tuple(shape)
    near = np.abs(ref) < 3 * h
    mid = (np.abs(ref) >= 3 * h) & (np.abs(ref) < cap)
    far = np.abs(ref) >= cap
    assert near.sum() > 100 and mid.sum() > 100 and far.sum() > 100
    np.testing.assert_allclose(fast[near], ref[near], rtol=0, atol=1e-12)
    assert np.abs(fast[mid] - ref[mid]).max() < 0.02 * h
    np.testing.assert_array_equal(np.sign(fast), np.sign(ref))
    np.testing.assert_array_equal(fast[far], ref[far])          # clipped to +-cap
    assert np.abs(fast).max() <= cap


def test_from_mesh_uses_the_fast_sampler_consistently():
    m = MESHES["torus"]()
    v = np.asarray(m.vertices, dtype=np.float64)
    f = np.asarray(m.faces, dtype=np.int64)
    g = SignedDistanceGrid.from_mesh(v, f, max_band=0.1, resolution=24)
    # Points on the surface: spline distance near zero; off the surface: the right sign.
    rng = np.random.default_rng(0)
    pts, fid = trimesh.sample.sample_surface(m, 500, seed=1)
    d, grad = g.evaluate(pts)
    assert np.abs(d).max() < 0.2 * g.spacing
    n = m.face_normals[fid]
    d_out, _ = g.evaluate(pts + 0.04 * n)
    d_in, _ = g.evaluate(pts - 0.04 * n)
    assert np.all(d_out > 0) and np.all(d_in < 0)
    assert np.all(np.einsum("ij,ij->i", grad, n) > 0.9 * np.linalg.norm(grad, axis=1))
    del rng
