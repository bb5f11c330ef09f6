"""Undo's region of an edit (curlsculpt.core.sculpt.region) and EditableMesh.apply_rows, and the volume
kept up band-locally: equal to the whole mesh's sum."""
import numpy as np

from curlsculpt.core.geometry import kernel_primitives as geometry_kernels
from curlsculpt.core.geometry.shapes import earth_slab
from curlsculpt.core.sculpt.editable import EditableMesh
from curlsculpt.core.sculpt.region import apply_rows, mesh_edit


def _edited(v, f, rng):
    """A slab edited as remeshing does: moved vertices, a face split in three, a collapse's renumbering."""
    v2, f2 = v.copy(), f.copy()
    v2[rng.choice(len(v), 30, replace=False)] += rng.normal(0, 1e-3, (30, 3))
    a, b, c = f2[40]
    w = len(v2)
    v2 = np.vstack([v2, v2[[a, b, c]].mean(axis=0)])
    f2 = np.vstack([f2, [[b, c, w], [c, a, w]]])
    f2[40] = [a, b, w]
    return v2, f2


def _full_state(mesh):
    return mesh.vertices.copy(), mesh.faces.copy(), mesh.rest.copy()


def _incidence(mesh):
    """Each vertex's sorted incident faces, through the mesh's corner lists."""
    return [tuple(mesh.faces_around(np.array([v]))) for v in range(len(mesh.vertices))]


def test_an_edit_undone_and_redone_gives_the_arrays_back_bit_for_bit():
    rng = np.random.default_rng(0)
    v, f = earth_slab(12)
    r = v + 1.0
    v2, f2 = _edited(v, f, rng)
    r2 = np.vstack([r, [[7.0, 7.0, 7.0]]])
    f2[[3, len(f2) - 1]] = f2[[len(f2) - 1, 3]]                 # rows moved, as a collapse's compaction does
    edit = mesh_edit((v, f, r), (v2, f2, r2))
    assert edit.nbytes < 0.25 * (v.nbytes + f.nbytes + r.nbytes)
    back = apply_rows(edit.before, v2, f2, r2)
    for got, want in zip(back, (v, f, r)):
        assert got.dtype == want.dtype and np.array_equal(got, want)
    again = apply_rows(edit.after, *back)
    for got, want in zip(again, (v2, f2, r2)):
        assert np.array_equal(got, want)


def test_apply_rows_in_place_keeps_the_corner_lists_and_the_volume_of_a_fresh_mesh():
    rng = np.random.default_rng(1)
    v, f = earth_slab(12)
    v2, f2 = _edited(v, f, rng)
    mesh = EditableMesh(v2, f2)
    fresh_before = EditableMesh(v, f, origin=mesh.origin)
    edit = mesh_edit((v, f, v), _full_state(mesh))
    mesh.apply_rows(edit.before)                              # undo: back to the slab
    for got, want in zip(_full_state(mesh), (v, f, v)):
        assert np.array_equal(got, want)
    assert _incidence(mesh) == _incidence(fresh_before)
    full = float(geometry_kernels.face_volumes(mesh.vertices, mesh.faces, mesh.origin).sum())
    assert abs(mesh.volume - full) <= 1e-12 * abs(full)
    mesh.apply_rows(edit.after)                               # redo
    assert np.array_equal(mesh.vertices, v2) and np.array_equal(mesh.faces, f2)
    assert _incidence(mesh) == _incidence(EditableMesh(v2, f2))
    full = float(geometry_kernels.face_volumes(mesh.vertices, mesh.faces, mesh.origin).sum())
    assert abs(mesh.volume - full) <= 1e-12 * abs(full)


def test_band_local_volume_of_a_remeshed_stroke_equals_the_whole_sum():
    """The session's volume, kept by the change of the touched faces' signed-volume contributions
    frame after frame (advection, splits, collapses, flips), equals the sum over every face."""
    from curlsculpt.core.flow.motion import Pose
    from curlsculpt.core.sculpt.remesher import Remesher
    from curlsculpt.core.sculpt.session import SculptSession
    from curlsculpt.core.tool.spec import make_tool
    v, f = earth_slab(30)
    tool = make_tool("sphere")
    top = float(v[:, 2].max())
    z0 = top + 1.05 * 0.1 - tool.lowest
    s = SculptSession(v, f, tool.sdf, Pose([0.0, 0.0, z0]), R=0.1, remesher=Remesher(tool.sdf.spacing))
    for k in range(1, 16):
        s.step(Pose([0.01 * max(0, k - 8), 0.0, z0 - 0.012 * min(k, 8)]), engaged=True)
    s.step(Pose([0.07, 0.0, z0 + 0.2]), engaged=False)
    assert len(s.faces) > len(f)                                # remeshed
    full = float(geometry_kernels.face_volumes(s.vertices, s.faces, s.mesh.origin).sum())
    assert abs(s.volume - full) <= 1e-12 * abs(full)
    # the per-face contributions are those of the mesh now
    fvol = s.mesh._fvol[:len(s.faces)]
    np.testing.assert_allclose(fvol, geometry_kernels.face_volumes(s.vertices, s.faces, s.mesh.origin),
                               rtol=0, atol=1e-15)


def test_region_kernels_match_numpy_diff_and_union():
    """The undo's one-pass kernels against numpy: rows that differ (any column, or the extra rows'),
    NaN and -0.0 as ``!=`` takes them, and the sorted union of two id lists, the scratch marks left zero."""
    from curlsculpt.core.sculpt import _region_kernels
    rng = np.random.default_rng(8)
    a = rng.normal(size=(3000, 3))
    b = a.copy()
    b[rng.choice(3000, 40, replace=False), rng.integers(0, 3, 40)] += 1e-300
    b[5, 1] = np.nan
    a[6, 2], b[6, 2] = 0.0, -0.0                       # equal under !=
    extra, extra_b = a.copy(), a.copy()
    extra_b[[7, 2999]] += 1.0
    for k in (3000, 1500, 0):
        want = np.flatnonzero((a[:k] != b[:k]).any(axis=1))
        assert np.array_equal(_region_kernels.differing_rows(a, b, k, a, b, False), want)
        want = np.flatnonzero((a[:k] != b[:k]).any(axis=1) | (extra[:k] != extra_b[:k]).any(axis=1))
        assert np.array_equal(_region_kernels.differing_rows(a, b, k, extra, extra_b, True), want)
    f = rng.integers(0, 50, (500, 3))
    g = f.copy()
    g[[3, 77, 499], 0] += 1
    assert np.array_equal(_region_kernels.differing_rows(f, g, 500, f, g, False), [3, 77, 499])
    mark = np.zeros(10_000, np.uint8)
    for _ in range(5):
        x, y = rng.integers(0, 10_000, rng.integers(0, 300)), rng.integers(0, 10_000, rng.integers(0, 300))
        assert np.array_equal(_region_kernels.sorted_union(x, y, mark), np.union1d(x, y))
        assert not mark.any()
