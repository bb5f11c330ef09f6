"""The chunked render mesh of large targets (curlsculpt.app.render_chunks) and its kernels.

Small meshes cut into many chunks stand in for a large target: the chunks
assembled are the whole mesh's render mesh, face for face, frame after
frame, and only the chunks a frame touched are split again.
"""
import numpy as np
import pytest
from PySide6 import QtWidgets

from curlsculpt.app import _chunk_kernels as ck
from curlsculpt.app.render_arrays import RowChanges, SeenMesh
from curlsculpt.app.render_chunks import chunk_grid
from curlsculpt.app.viewport import FEATURE_DEG, Viewport, _RenderSplit
from curlsculpt.core.geometry.shapes import earth_slab, icosphere_target


class _Host(QtWidgets.QMainWindow):
    def __init__(self, chunked: bool, chunk_faces: int = 120):
        super().__init__()
        self.viewport = Viewport(self)
        if chunked:
            self.viewport.chunk_from_faces = 0
            self.viewport.chunk_faces = chunk_faces
        self.setCentralWidget(self.viewport.widget)

    def closeEvent(self, event):
        self.viewport.close()
        super().closeEvent(event)


def _viewport(qtbot, chunked: bool, chunk_faces: int = 120) -> Viewport:
    host = _Host(chunked, chunk_faces)
    qtbot.addWidget(host)
    host.resize(480, 360)
    host.show()
    qtbot.waitExposed(host)
    return host


def _corners(vertices, faces):
    """{(sorted source vertices of a face): {source vertex: its normal there}} of the whole mesh's split."""
    split = _RenderSplit(FEATURE_DEG)
    src, render_faces, normals = split.split(vertices, faces)
    return _corner_table(src, render_faces, normals)


def _corner_table(src, render_faces, normals):
    table = {}
    for row in render_faces:
        table[tuple(sorted(src[row]))] = {int(src[i]): tuple(normals[i]) for i in row}
    return table


def _frames(v, f, rng):
    """A dent (creases), rows rewritten, a face split in three (a new vertex), a shorter mesh back."""
    dent = v.copy()
    top = np.flatnonzero((v[:, 2] == 0.0) & (np.abs(v[:, :2]).max(axis=1) < 0.8))
    dent[top[:80], 2] -= 0.25 * rng.random(80)
    swapped = f.copy()
    swapped[[4, 9, 200]] = swapped[[200, 4, 9]]
    a, b, c = swapped[100]
    grown_v = np.vstack([dent, dent[[a, b, c]].mean(axis=0)])
    w = len(dent)
    grown_f = np.vstack([swapped, [[b, c, w], [c, a, w]]])
    grown_f[100] = [a, b, w]
    return [(dent, f), (dent, swapped), (grown_v, grown_f), (v, f), (dent, swapped)]


def test_chunks_assembled_are_the_whole_meshs_render_mesh_frame_by_frame(qtbot):
    """Every face drawn once, on the vertices it has, with the whole mesh's normals bit for bit (its
    halo: the faces around its vertices, in the whole mesh's order): no seam, no lost face."""
    host = _viewport(qtbot, chunked=True)
    vp = host.viewport
    v, f = earth_slab(20)
    vp.set_target(v, f)
    assert vp.chunked and len(vp.chunks.chunks) > 4
    rng = np.random.default_rng(3)
    for vertices, faces in [(v, f)] + _frames(v, f, rng):
        vp.update_target(vertices, faces)
        mesh = vp.target_mesh
        got = _corner_table(vp.render_source, mesh.regular_faces, mesh.point_data["Normals"])
        assert mesh.n_cells == len(faces) == len(got)
        assert got == _corners(vertices, faces)
        np.testing.assert_array_equal(mesh.points, vertices[vp.render_source])


def test_a_frame_splits_only_the_chunks_it_touched(qtbot):
    host = _viewport(qtbot, chunked=True)
    vp = host.viewport
    v, f = earth_slab(20)
    vp.set_target(v, f)
    chunks = vp.chunks
    assert vp.update_target(v, f) is None and chunks.last_redone == []     # nothing changed: nothing split
    corner = np.flatnonzero((v[:, 0] < -0.9) & (v[:, 1] < -0.9) & (v[:, 2] == 0.0))[:1]
    moved = v.copy()
    moved[corner, 2] -= 0.01
    vp.update_target(moved, f)
    assert 0 < len(chunks.last_redone) < len(chunks.chunks)
    # the chunks split are exactly those with a face around a vertex of a face around the moved vertex
    around = np.flatnonzero(np.isin(f, corner).any(axis=1))
    near = np.unique(f[around])
    expected = np.unique(chunks._fchunk[np.flatnonzero(np.isin(f, near).any(axis=1))])
    assert chunks.last_redone == list(expected)


def test_the_contact_tint_of_chunks_is_the_whole_meshs(qtbot):
    from curlsculpt.app.viewport import CONTACT, EARTH
    host = _viewport(qtbot, chunked=True)
    vp = host.viewport
    v, f = earth_slab(20)
    vp.set_target(v, f)
    for index in (np.arange(0, 60), np.array([3, 5, len(v) - 1]), np.empty(0, np.int64), np.arange(10, 30)):
        vp.set_contact(index)
        src = vp.render_source
        assert vp.contact_count == int(np.isin(src, index).sum())
        if len(index):
            want = np.where(np.isin(src, index)[:, None], np.round(255 * np.array(CONTACT)),
                            np.round(255 * np.array(EARTH)))
            np.testing.assert_array_equal(vp.target_mesh.point_data["Contact"], want)
    dent = _frames(v, f, np.random.default_rng(1))[0][0]
    vp.update_target(dent, f)                  # re-split chunks keep the tint of their vertices
    src = vp.render_source
    assert vp.contact_count == int(np.isin(src, np.arange(10, 30)).sum()) > 0
    with pytest.raises(ValueError, match=str(len(v))):
        vp.set_contact([len(v)])


def test_a_chunked_target_draws_what_one_polydata_draws(qtbot):
    """The picture of a target in chunks is that of the same target drawn whole (no seams, no
    inside-out faces, shading continuous across the chunks' borders)."""
    whole, parts = _viewport(qtbot, chunked=False), _viewport(qtbot, chunked=True)
    v, f = icosphere_target(0.8, frequency=12)
    dent = v.copy()
    dent[v[:, 2] > 0.6] *= 0.9
    images = []
    for host in (whole, parts):
        vp = host.viewport
        vp.set_target(v, f)
        vp.update_target(dent, f)
        vp.view_preset("front")
        vp.render()
        images.append(np.asarray(vp.screenshot()).astype(int))
    assert parts.viewport.chunked and not whole.viewport.chunked
    assert np.abs(images[0] - images[1]).max() <= 1


# ---------------------------------------------------------------------------- kernels against numpy

def test_chunk_kernels_agree_with_their_numpy_references():
    v, f = icosphere_target(0.8, frequency=10)
    g = chunk_grid(v, f, 100)
    assert len(g.cuts) == round(len(f) / 100) - 1
    fchunk, vmask = np.empty(len(f), np.int16), np.empty(len(v), np.uint64)
    used = ck.assign_faces(v, f, g.lo, g.scale, g.cuts, fchunk, vmask)
    np.testing.assert_array_equal(fchunk, ck.cells_reference(v, f, g.lo, g.scale, g.cuts))
    sizes = np.bincount(fchunk)
    assert len(sizes) == len(g.cuts) + 1 and sizes.min() >= 90 and sizes.max() <= 110     # equal counts
    np.testing.assert_array_equal(vmask, ck.vmask_reference(f, fchunk, len(v)))
    assert int(used) == int(np.bitwise_or.reduce(np.left_shift(np.uint64(1), fchunk.astype(np.uint64))))
    ids = np.unique(fchunk)[::3].astype(np.int64)
    start = np.empty(len(ids) + 1, np.int64)
    ck.count_faces(f, vmask, ids, start)
    members, core = np.empty(start[-1], np.int64), np.empty(start[-1], np.uint8)
    ck.gather_faces(f, fchunk, vmask, ids, start, members, core)
    gmap = np.full(len(v), -1, np.int64)
    for i, k in enumerate(ids):
        want_m, want_c = ck.gather_reference(f, fchunk, vmask, k)
        np.testing.assert_array_equal(members[start[i]:start[i + 1]], want_m)
        np.testing.assert_array_equal(core[start[i]:start[i + 1]], want_c)
        t = len(want_m)
        lv, lf, lsrc = np.empty((3 * t, 3)), np.empty((t, 3), np.int64), np.empty(3 * t, np.int64)
        nl, n_core = ck.local_mesh(v, f, want_m, want_c, gmap, lv, lf, lsrc)
        ref_src, ref_faces, ref_core = ck.local_mesh_reference(f, want_m, want_c)
        assert n_core == ref_core < nl
        np.testing.assert_array_equal(lsrc[:nl], ref_src)
        np.testing.assert_array_equal(lf, ref_faces)
        np.testing.assert_array_equal(lv[:nl], v[ref_src])
        assert (gmap == -1).all()
    np.testing.assert_array_equal(ck.faces_touching(f, np.array([3, 9]), np.zeros(len(v), np.uint8)),
                                  np.flatnonzero(np.isin(f, [3, 9]).any(axis=1)))
    rng = np.random.default_rng(5)
    for _ in range(20):
        members, leave, join = (np.unique(rng.integers(0, 60, rng.integers(0, 30))) for _ in range(3))
        out = np.empty(len(members) + len(join), np.int64)
        got = out[:ck.update_list(members, leave[~np.isin(leave, join)], join, out)]
        np.testing.assert_array_equal(got, ck.update_list_reference(members, leave[~np.isin(leave, join)], join))
        old, new = (np.unique(rng.integers(0, len(v), rng.integers(0, 40))) for _ in range(2))
        assert int(ck.contact_bits(old, new, np.zeros(len(v), np.uint8), vmask)) == \
            ck.contact_bits_reference(old, new, vmask)
    # diff_mesh: a moved vertex dirties the chunks of the vertices of its faces; a changed row is listed
    seen_v, seen_f = v.copy(), f.copy()
    moved = np.empty(len(v), np.uint8)
    rows, old_bits, new_bits = np.empty(len(f), np.int64), np.empty(len(f), np.uint64), np.empty(len(f), np.uint64)
    w = v.copy()
    w[7] += 1e-3
    gainers = np.empty(len(v), np.int64)
    changes = RowChanges(rows, old_bits, new_bits, gainers)
    dirty, relocal, gained, k, _ = ck.diff_mesh(w, f, SeenMesh(seen_v, seen_f, len(v), len(f)), fchunk, vmask, g,
                                                moved, changes)
    around = np.flatnonzero((f == 7).any(axis=1))
    want = np.bitwise_or.reduce(vmask[f[around].ravel()])
    assert int(dirty) == int(want) and int(relocal) == int(gained) == k == 0
    assert np.flatnonzero(moved).tolist() == [7] and np.array_equal(seen_v, w)
    g2 = f.copy()
    g2[[0, 1]] = g2[[1, 0]]
    dirty, relocal, gained, k, _ = ck.diff_mesh(w, g2, SeenMesh(seen_v, seen_f, len(v), len(f)), fchunk, vmask, g,
                                                moved, changes)
    assert k == 2 and rows[:2].tolist() == [0, 1] and int(relocal) != 0 and int(dirty) == int(relocal)
    assert np.array_equal(seen_f, g2)
    for i in range(2):
        assert int(new_bits[i]) == int(np.bitwise_or.reduce(vmask[g2[rows[i]]]))


def test_chunks_follow_a_remeshed_stroke_and_split_only_what_it_touched(qtbot):
    """A press with remeshing (splits, flips; rows rewritten and appended) followed frame by frame:
    the chunks stay the whole mesh's render mesh, and chunks far from the tool are never split."""
    _follow_a_remeshed_press(qtbot, chunk_faces=120, x0=-0.5)


def test_a_new_vertex_on_a_chunk_border_is_shaded_by_all_its_faces(qtbot):
    """A split of an edge between two chunks makes a vertex in both; the chunk whose face came first in
    the rows did not list the other's face, and the vertex's normal there missed it (a shading seam)."""
    _follow_a_remeshed_press(qtbot, chunk_faces=30, x0=0.5)


def _follow_a_remeshed_press(qtbot, chunk_faces: int, x0: float) -> None:
    """Press the 0.15 sphere into a slab at (x0, -0.5) with remeshing, cut into chunks of ``chunk_faces``,
    checking every frame that the chunks assembled are the whole mesh's split."""
    from curlsculpt.core.flow.motion import Pose
    from curlsculpt.core.sculpt.remesher import Remesher
    from curlsculpt.core.sculpt.session import SculptSession
    from curlsculpt.core.tool.spec import make_tool
    host = _viewport(qtbot, chunked=True, chunk_faces=chunk_faces)
    vp = host.viewport
    v, f = earth_slab(24)
    tool = make_tool("sphere", size=0.15)
    z0 = float(v[:, 2].max()) + 1.05 * 0.05 - tool.lowest
    s = SculptSession(v, f, tool.sdf, Pose([x0, -0.5, z0]), R=0.05, remesher=Remesher(tool.sdf.spacing))
    vp.set_target(s.vertices, s.faces)
    ever = set()
    for k in range(1, 9):
        s.step(Pose([x0 + 0.01 * max(0, k - 4), -0.5, z0 - 0.015 * min(k, 4)]), engaged=True)
        vp.update_target(s.vertices, s.faces)
        ever |= set(vp.chunks.last_redone)
        mesh = vp.target_mesh
        got = _corner_table(vp.render_source, mesh.regular_faces, mesh.point_data["Normals"])
        assert mesh.n_cells == len(s.faces) and got == _corners(s.vertices, s.faces)
    assert len(s.faces) > len(f)                                   # remeshed
    assert 0 < len(ever) < len(vp.chunks.chunks) // 2              # the far side never split
    assert len(vp.chunks.chunks) == round(len(f) / chunk_faces)
