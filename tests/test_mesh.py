"""curlsculpt.core.geometry.mesh: vertex normals (the viewport's shading)."""
import numpy as np
import pytest
import trimesh

from curlsculpt.core.geometry.mesh import vertex_normals
from curlsculpt.core.geometry.shapes import earth_slab


def _angle_weighted_reference(v, f):
    out = np.zeros_like(v)
    for tri in f:
        p = v[tri]
        n = np.cross(p[1] - p[0], p[2] - p[0])
        n /= np.linalg.norm(n)
        for j in range(3):
            e, g = p[(j + 1) % 3] - p[j], p[(j + 2) % 3] - p[j]
            out[tri[j]] += np.arccos(np.dot(e, g) / np.linalg.norm(e) / np.linalg.norm(g)) * n
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def test_vertex_normals_match_a_plain_angle_weighted_reference():
    sphere = trimesh.creation.icosphere(2)
    rng = np.random.default_rng(3)
    v = sphere.vertices * rng.uniform(0.8, 1.2, size=(len(sphere.vertices), 1))
    np.testing.assert_allclose(vertex_normals(v, sphere.faces), _angle_weighted_reference(v, sphere.faces),
                               rtol=0, atol=1e-12)


def test_vertex_normals_of_a_sphere_point_outwards_and_fill_out():
    s = trimesh.creation.icosphere(4)
    out = np.empty_like(s.vertices)
    n = vertex_normals(s.vertices, s.faces, out=out)
    assert n is out
    radial = s.vertices / np.linalg.norm(s.vertices, axis=1, keepdims=True)
    assert np.einsum("ij,ij->i", n, radial).min() > 0.9999


def test_vertex_normals_at_a_box_edge_do_not_depend_on_the_cut():
    """On the slab's rim the fine top and the coarse sides meet: the normal is the
    bisector of the two faces at every rim vertex, whatever the triangles' sizes."""
    v, f = earth_slab(20, size=2.0, thickness=0.5)
    n = vertex_normals(v, f)
    rim = (np.abs(v[:, 2]) < 1e-12) & (np.abs(np.abs(v[:, 0]) - 1.0) < 1e-12) & (np.abs(v[:, 1]) < 0.9)
    assert rim.sum() > 10
    expected = np.column_stack([np.sign(v[rim, 0]), np.zeros(rim.sum()), np.ones(rim.sum())]) / np.sqrt(2)
    np.testing.assert_allclose(n[rim], expected, atol=1e-12)


def test_vertex_normals_refuse_bad_input():
    v = np.eye(3)
    with pytest.raises(ValueError, match="shape"):
        vertex_normals(np.zeros((4, 2)), np.zeros((1, 3), np.int64))
    with pytest.raises(ValueError, match="index vertices 0..2"):       # once a segfault in the kernel
        vertex_normals(v, np.array([[0, 1, 2], [0, 2, 10 ** 9]]))
    with pytest.raises(ValueError, match="out must be"):
        vertex_normals(v, np.array([[0, 1, 2]]), out=np.zeros((3, 3), np.float32))


def test_self_intersections_finds_a_vertex_pushed_through_the_far_side():
    from curlsculpt.core.geometry.mesh import self_intersections
    v, f = earth_slab(8, size=2.0, thickness=0.5)
    assert self_intersections(v, f).shape == (0, 2)
    top = int(np.argmin(np.linalg.norm(v - [0.0, 0.0, 0.0], axis=1)))     # centre of the top
    assert v[top, 2] == 0.0
    v = v.copy()
    v[top, 2] = -1.0                                  # through the bottom (z = -0.5)
    pairs = self_intersections(v, f)
    moved = np.flatnonzero((f == top).any(axis=1))
    bottom = np.flatnonzero((v[f][:, :, 2] == -0.5).all(axis=1))
    assert len(pairs) > 0
    # every crossing is between a face of the moved vertex and a face it went through
    assert np.isin(pairs, moved).any(axis=1).all()
    other = np.where(np.isin(pairs[:, 0], moved), pairs[:, 1], pairs[:, 0])
    assert np.isin(other, bottom).all()


def test_self_intersections_refuse_bad_input():
    from curlsculpt.core.geometry.mesh import self_intersections
    v, f = earth_slab(4)
    with pytest.raises(ValueError, match="NaN"):
        self_intersections(np.where(np.arange(len(v))[:, None] == 3, np.nan, v), f)
    with pytest.raises(ValueError, match="index vertices"):
        self_intersections(v, f + len(v))


def _face_normals(v, f):
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def test_crease_split_normals_of_a_box_are_its_face_normals_at_every_corner():
    from curlsculpt.core.geometry.mesh import crease_split_normals
    v, f = earth_slab(6, size=2.0, thickness=0.5)
    src, rf, nrm = crease_split_normals(v, f, 60.0)
    np.testing.assert_allclose(nrm[rf], np.repeat(_face_normals(v, f)[:, None, :], 3, axis=1), atol=1e-12)
    np.testing.assert_array_equal(src[rf], f)                     # same triangles, same places
    assert np.all(np.diff(src) >= 0)
    copies = np.bincount(src, minlength=len(v))
    faces_met = (np.isclose(np.abs(v[:, 0]), 1.0).astype(int) + np.isclose(np.abs(v[:, 1]), 1.0)
                 + (np.isclose(v[:, 2], 0.0) | np.isclose(v[:, 2], -0.5)))
    np.testing.assert_array_equal(copies, np.maximum(faces_met, 1))   # corners 3, edges 2, else 1


def test_crease_split_normals_of_a_smooth_sphere_split_nothing():
    from curlsculpt.core.geometry.mesh import crease_split_normals
    s = trimesh.creation.icosphere(subdivisions=3)
    v, f = np.asarray(s.vertices), np.asarray(s.faces, dtype=np.int64)
    src, rf, nrm = crease_split_normals(v, f, 60.0)
    np.testing.assert_array_equal(src, np.arange(len(v)))
    np.testing.assert_array_equal(rf, f)
    np.testing.assert_allclose(nrm, vertex_normals(v, f), atol=1e-12)
    src, rf, nrm = crease_split_normals(*earth_slab(6), 180.0)    # nothing is a crease at 180 degrees
    v6, f6 = earth_slab(6)
    np.testing.assert_allclose(nrm[rf], vertex_normals(v6, f6)[f6], atol=1e-12)
    with pytest.raises(ValueError, match="feature_deg"):
        crease_split_normals(v, f, 200.0)


def test_crease_split_normals_a_zero_area_face_on_a_crease_keeps_the_crease_sharp():
    """Regression (review): a sliver along a box edge joined the faces of
    both sides, so the corner shaded rounded."""
    from curlsculpt.core.geometry.mesh import closed_manifold_problems, crease_split_normals
    box = trimesh.creation.box()
    v, f = np.asarray(box.vertices, dtype=np.float64), np.asarray(box.faces, dtype=np.int64)
    fn = _face_normals(v, f)
    # an edge (a, b) between two faces that meet at 90 degrees
    for i in range(len(f)):
        for j in range(3):
            a, b = f[i, j], f[i, (j + 1) % 3]
            k = [g for g in range(len(f)) if g != i and {a, b} <= set(f[g])]
            if k and abs(fn[i] @ fn[k[0]]) < 0.5:
                break
        else:
            continue
        break
    c = f[i, (j + 2) % 3]
    m = len(v)
    v = np.vstack([v, 0.5 * (v[a] + v[b])])
    f = np.vstack([np.delete(f, i, axis=0), [[a, m, c], [m, b, c], [a, b, m]]])   # split one side, add the sliver
    assert closed_manifold_problems(v, f) == []
    src, rf, nrm = crease_split_normals(v, f, 60.0)
    real = np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1) > 0
    np.testing.assert_allclose(nrm[rf[real]], np.repeat(_face_normals(v, f[real])[:, None, :], 3, axis=1),
                               atol=1e-12)
    np.testing.assert_array_equal(src[rf], f)


def test_bounding_box_and_highest_vertex_below_match_numpy():
    """The one-pass kernels against numpy: the box of random points, and the highest point in a vertical
    cylinder at or below a height (ties: the first index, as numpy's argmax; none: -1)."""
    from curlsculpt.core.geometry.mesh import bounding_box, highest_vertex_below
    rng = np.random.default_rng(3)
    p = rng.normal(size=(5000, 3))
    p[17, 2] = p[4000, 2] = 9.0                             # a tie at the top, far apart in index
    p[4000, :2] = p[17, :2]
    lo, hi = bounding_box(p)
    assert np.array_equal(lo, p.min(axis=0)) and np.array_equal(hi, p.max(axis=0))
    assert np.array_equal(bounding_box(p[:, [2, 0, 1]].T.copy().T)[0], p[:, [2, 0, 1]].min(axis=0))   # F order
    for x, y, r, z_max in ((p[17, 0], p[17, 1], 0.5, np.inf), (0.0, 0.0, 0.7, 0.5), (0.3, -0.2, 0.1, 0.0),
                           (50.0, 50.0, 1.0, np.inf), (0.0, 0.0, 0.0, np.inf)):
        near = ((p[:, 0] - x) ** 2 + (p[:, 1] - y) ** 2 <= r * r) & (p[:, 2] <= z_max)
        want = int(np.flatnonzero(near)[np.argmax(p[near, 2])]) if near.any() else -1
        assert highest_vertex_below(p, x, y, r, z_max) == want
    assert highest_vertex_below(p, p[17, 0], p[17, 1], 0.5) == 17


@pytest.mark.parametrize("bad, match", [(np.zeros((4, 2)), "shape"), ([[0.0, 0.0, 0.0]], "numpy"),
                                        (np.zeros((0, 3)), "empty")])
def test_bounding_box_refuses_what_is_not_points(bad, match):
    from curlsculpt.core.geometry.mesh import bounding_box
    with pytest.raises((ValueError, TypeError), match=match):
        bounding_box(bad)


def test_highest_vertex_below_refuses_a_bad_cylinder():
    from curlsculpt.core.geometry.mesh import highest_vertex_below
    for args in ((np.nan, 0.0, 1.0), (0.0, 0.0, -1.0), (0.0, np.inf, 1.0), (0.0, 0.0, "1")):
        with pytest.raises(ValueError, match="radius"):
            highest_vertex_below(np.zeros((3, 3)), *args)
