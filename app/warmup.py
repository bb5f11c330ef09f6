"""The first stroke's kernels, loaded before it: a tiny stroke played on a thread when the window opens.

numba loads each compiled kernel from its cache (or compiles it) at its
first call, some tens of milliseconds each; a first stroke calls dozens
(the flow, the remesher, the volume, the contact tint, the viewport's
split and chunks, the checks), and on a large target the first engaged
frames froze the window for about a second.  :func:`warm_up` calls them
all once on a mesh of a few hundred triangles, on a worker thread
(:class:`curlsculpt.app.jobs.Job`), so that by the time the user engages
they are loaded.  The mesh is small enough that every kernel it reaches is
a serial one: numba's threading layer does not take parallel kernels
launched from two threads at once, and the window's own may run meanwhile.
"""
from __future__ import annotations

import time

import numpy as np


def warm_up() -> float:
    """Play a tiny press and drag, and draw it as the viewport would, without Qt; returns the seconds taken."""
    from curlsculpt.app import _chunk_kernels, _viewport_kernels
    from curlsculpt.app.render_arrays import RowChanges, SeenMesh
    from curlsculpt.app.render_chunks import chunk_grid
    from curlsculpt.app.viewport import FEATURE_DEG, _RenderSplit
    from curlsculpt.core.flow.motion import Pose
    from curlsculpt.core.geometry.crossings import find_crossings
    from curlsculpt.core.geometry.shapes import earth_slab
    from curlsculpt.core.sculpt.region import mesh_edit
    from curlsculpt.core.sculpt.remesher import Remesher
    from curlsculpt.core.sculpt.session import SculptSession
    from curlsculpt.core.tool.spec import make_tool

    t0 = time.perf_counter()
    v, f = earth_slab(10)
    tool = make_tool("sphere")
    R = 0.1
    z0 = float(v[:, 2].max()) + 1.05 * R - tool.lowest
    session = SculptSession(v, f, tool.sdf, Pose([0.0, 0.0, z0]), R=R, remesher=Remesher(tool.sdf.spacing))
    before = (session.vertices.copy(), session.faces.copy(), session.rest.copy())
    split = _RenderSplit(FEATURE_DEG)
    split.update(np.ascontiguousarray(session.vertices), np.ascontiguousarray(session.faces))
    poses = [Pose([0.0, 0.0, z0 - 0.02 * k]) for k in range(1, 5)] + [Pose([0.02 * k, 0.0, z0 - 0.08])
                                                                        for k in range(1, 3)]
    for pose in poses:
        session.step(pose, engaged=True)
        session.vertices_in_band()
        split.update(np.ascontiguousarray(session.vertices), np.ascontiguousarray(session.faces))
    session.step(Pose([0.04, 0.0, z0 + 0.2]), engaged=False)      # the lift: the stroke's checks
    vertices, faces = np.ascontiguousarray(session.vertices), np.ascontiguousarray(session.faces)
    find_crossings(vertices, faces, np.arange(min(len(faces), 16), dtype=np.int64), parallel=False)
    # the chunks' kernels
    g = chunk_grid(vertices, faces, max(len(faces) // 4, 1))
    n, m = len(vertices), len(faces)
    fchunk, vmask = np.empty(m, np.int16), np.empty(n, np.uint64)
    _chunk_kernels.assign_faces(vertices, faces, g.lo, g.scale, g.cuts, fchunk, vmask)
    seen_v, seen_f, moved = vertices.copy(), faces.copy(), np.empty(n, np.uint8)
    _chunk_kernels.diff_mesh(vertices, faces, SeenMesh(seen_v, seen_f, n, m), fchunk, vmask, g, moved,
                             RowChanges(np.empty(m, np.int64), np.empty(m, np.uint64), np.empty(m, np.uint64),
                                        np.empty(n, np.int64)))
    _chunk_kernels.faces_touching(faces, np.arange(2, dtype=np.int64), np.zeros(n, np.uint8))
    _chunk_kernels.take_rows(vertices, np.arange(n, dtype=np.int64), n, np.empty((n, 3)))
    ids = np.unique(fchunk).astype(np.int64)
    start = np.empty(len(ids) + 1, np.int64)
    _chunk_kernels.count_faces(faces, vmask, ids, start)
    members, core = np.empty(start[-1], np.int64), np.empty(start[-1], np.uint8)
    _chunk_kernels.gather_faces(faces, fchunk, vmask, ids, start, members, core)
    t = int(start[1])
    lv, lf, lsrc = np.empty((3 * t, 3)), np.empty((t, 3), np.int64), np.empty(3 * t, np.int64)
    _chunk_kernels.local_mesh(vertices, faces, members[:t], core[:t], np.full(n, -1, np.int64), lv, lf, lsrc)
    _chunk_kernels.core_cells(split.render_faces.reshape(-1), np.ones(m, np.uint8), np.empty(3 * m, np.int32))
    few = np.arange(3, dtype=np.int64)
    _chunk_kernels.update_list(few, few[:1].copy(), few[1:].copy(), np.empty(5, np.int64))
    _chunk_kernels.contact_bits(few[:2].copy(), few[1:].copy(), np.zeros(n + 1, np.uint8), vmask)
    _viewport_kernels.tint(split.src, split.r, np.arange(3, dtype=np.int64), np.zeros(n + 1, np.uint8),
                           np.empty((split.r, 3), np.uint8), np.zeros(3, np.uint8), np.ones(3, np.uint8))
    # undo's region
    edit = mesh_edit(before, (vertices, faces, np.ascontiguousarray(session.rest)))
    session.apply_rows(edit.before)
    return time.perf_counter() - t0
