"""curlsculpt.core.geometry.subdivide: Loop subdivision (the library feet's smooth surface)."""
import numpy as np
import pytest
import trimesh
from trimesh.remesh import subdivide_loop

from curlsculpt.core.geometry.mesh import MeshError, closed_manifold_problems, signed_volume
from curlsculpt.core.geometry.subdivide import loop_subdivide

OCTAHEDRON_V = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
OCTAHEDRON_F = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4],
                         [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]], np.int64)


def _rows(a):
    return a[np.lexsort(a.T[::-1])]


def test_one_step_of_the_octahedron_by_hand():
    v, f = loop_subdivide(OCTAHEDRON_V, OCTAHEDRON_F)
    assert v.shape == (6 + 12, 3) and f.shape == (32, 3)
    # Valence 4: beta = (5/8 - (3/8)^2) / 4 = 31/256; the four neighbours sum to zero.
    np.testing.assert_allclose(v[:6], OCTAHEDRON_V * (1 - 4 * 31 / 256), rtol=0, atol=1e-15)
    # An edge point: 3/8 of each end, 1/8 of each opposite corner (they cancel here).
    edge_points = {tuple(np.round(p, 12)) for p in v[6:]}
    assert (0.375, 0.375, 0.0) in edge_points and (0.0, -0.375, -0.375) in edge_points
    assert closed_manifold_problems(v, f) == [] and signed_volume(v, f) > 0


@pytest.mark.parametrize("levels", [1, 2])
def test_matches_trimesh_loop_on_a_bumpy_closed_mesh(levels):
    sphere = trimesh.creation.icosphere(1)
    rng = np.random.default_rng(5)
    v0 = sphere.vertices * rng.uniform(0.7, 1.3, size=(len(sphere.vertices), 1))
    v, f = loop_subdivide(v0, sphere.faces, levels)
    rv, rf = subdivide_loop(v0, sphere.faces, iterations=levels)
    assert len(f) == 4 ** levels * len(sphere.faces) and len(v) == len(rv)
    np.testing.assert_allclose(_rows(v), _rows(rv), rtol=0, atol=1e-14)
    assert closed_manifold_problems(v, f) == []
    assert signed_volume(v, f) == pytest.approx(trimesh.Trimesh(rv, rf, process=False).volume, rel=1e-12)


def test_zero_levels_give_the_mesh_back():
    v, f = loop_subdivide(OCTAHEDRON_V, OCTAHEDRON_F, 0)
    assert np.array_equal(v, OCTAHEDRON_V) and np.array_equal(f, OCTAHEDRON_F)


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="levels must be an integer >= 0, got -1"):
        loop_subdivide(OCTAHEDRON_V, OCTAHEDRON_F, -1)
    with pytest.raises(ValueError, match="levels must be an integer >= 0, got 1.5"):
        loop_subdivide(OCTAHEDRON_V, OCTAHEDRON_F, 1.5)
    with pytest.raises(MeshError, match="exactly two faces"):
        loop_subdivide(OCTAHEDRON_V, OCTAHEDRON_F[:-1])
