"""numba kernels of :mod:`curlsculpt.app.viewport`: the render mesh's crease split, kept up frame by frame.

:func:`curlsculpt.core.geometry.mesh.crease_split_normals` computes every
face's normal and corner angles (three arctangents a face) before it groups
the corners; from one frame to the next only the faces that remeshing
rewrote or whose vertices moved change.  :func:`refresh_face_frames` redoes
those and keeps the rest, with two arctangents a face (the third angle is
pi less the other two); :func:`crease_split_from_frames` then groups and
sums as ``crease_split`` does
(:func:`curlsculpt.core.geometry._kernels.crease_split_from_frames`, which
``crease_split`` calls after computing every frame).  The grouping only reads the face normals,
which are the same bits, so the render vertices and faces are the same;
the normals agree to rounding (1e-16).  Private: they check nothing.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from curlsculpt.core.constants import NUMBA_FLAGS
from curlsculpt.core.geometry._kernels import _face_edges


@nb.njit(inline="always", **NUMBA_FLAGS)
def _face_frame2(vertices, faces, f):
    """:func:`curlsculpt.core.geometry._kernels._face_frame` with the angle at corner 2 as pi - (the other two)."""
    e0x, e0y, e0z, e1x, e1y, e1z, e2x, e2y, e2z, nx, ny, nz, area2 = _face_edges(vertices, faces, f)
    if area2 == 0.0:
        return nx, ny, nz, area2, 0.0, 0.0, 0.0
    aa = np.arctan2(area2, -(e2x * e0x + e2y * e0y + e2z * e0z))
    ab = np.arctan2(area2, -(e0x * e1x + e0y * e1y + e0z * e1z))
    return nx, ny, nz, area2, aa, ab, max(np.pi - aa - ab, 0.0)


@nb.njit(**NUMBA_FLAGS)
def refresh_face_frames(vertices, faces, seen_v, seen_f, n_seen, m_seen, fn, ang, moved):
    """Bring the unit normals ``fn`` and corner angles ``ang`` (>= m, 3) up to date; returns the faces redone.

    ``seen_v`` (>= n, 3) and ``seen_f`` (>= m, 3) hold the vertices and
    faces the frames were last computed for (their first ``n_seen`` and
    ``m_seen`` rows); they are updated.  A face is redone when its row is
    new or changed, or a vertex of it moved or is new.  ``moved`` is a
    uint8 scratch array (>= n).  The values are those of
    ``crease_split`` (the normals bit for bit, the angles to rounding): a
    face without area gets zeros.
    """
    n = vertices.shape[0]
    m = faces.shape[0]
    for v in range(n):
        if v >= n_seen or (vertices[v, 0] != seen_v[v, 0] or vertices[v, 1] != seen_v[v, 1]
                           or vertices[v, 2] != seen_v[v, 2]):
            moved[v] = 1
            seen_v[v, 0] = vertices[v, 0]
            seen_v[v, 1] = vertices[v, 1]
            seen_v[v, 2] = vertices[v, 2]
        else:
            moved[v] = 0
    redone = 0
    for f in range(m):
        a = faces[f, 0]
        b = faces[f, 1]
        c = faces[f, 2]
        if f < m_seen and a == seen_f[f, 0] and b == seen_f[f, 1] and c == seen_f[f, 2] \
                and (moved[a] | moved[b] | moved[c]) == 0:
            continue
        seen_f[f, 0] = a
        seen_f[f, 1] = b
        seen_f[f, 2] = c
        redone += 1
        nx, ny, nz, area2, aa, ab, ac = _face_frame2(vertices, faces, f)
        if area2 == 0.0:
            for q in range(3):
                fn[f, q] = 0.0
                ang[f, q] = 0.0
            continue
        fn[f, 0] = nx / area2
        fn[f, 1] = ny / area2
        fn[f, 2] = nz / area2
        ang[f, 0] = aa
        ang[f, 1] = ab
        ang[f, 2] = ac
    return redone
