"""numba kernels of :mod:`curlsculpt.app.viewport`: the render mesh's crease split, kept up frame by frame.

:func:`curlsculpt.core.geometry.mesh.crease_split_normals` computes every
face's normal and corner angles (three arctangents a face) before it groups
the corners; from one frame to the next only the faces that remeshing
rewrote or whose vertices moved change.  :func:`refresh_face_frames` redoes
those and keeps the rest, with two arctangents a face (the third angle is
pi less the other two); :func:`crease_split_from_frames` then groups and
sums as ``crease_split`` does.  The grouping only reads the face normals,
which are the same bits, so the render vertices and faces are the same;
the normals agree to rounding (1e-16).  Private: they check nothing.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from curlsculpt.core.constants import NUMBA_FLAGS
from curlsculpt.core.geometry._kernels import _corners_by_vertex, _join


@nb.njit(inline="always", **NUMBA_FLAGS)
def _face_frame2(vertices, faces, f):
    """:func:`curlsculpt.core.geometry._kernels._face_frame` with the angle at corner 2 as pi - (the other two)."""
    a = faces[f, 0]
    b = faces[f, 1]
    c = faces[f, 2]
    e0x = vertices[b, 0] - vertices[a, 0]
    e0y = vertices[b, 1] - vertices[a, 1]
    e0z = vertices[b, 2] - vertices[a, 2]
    e1x = vertices[c, 0] - vertices[b, 0]
    e1y = vertices[c, 1] - vertices[b, 1]
    e1z = vertices[c, 2] - vertices[b, 2]
    e2x = -e0x - e1x
    e2y = -e0y - e1y
    e2z = -e0z - e1z
    nx = e0y * e1z - e0z * e1y
    ny = e0z * e1x - e0x * e1z
    nz = e0x * e1y - e0y * e1x
    area2 = np.sqrt(nx * nx + ny * ny + nz * nz)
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


@nb.njit(**NUMBA_FLAGS)
def crease_split_from_frames(faces, n, fn, ang, cos_feature, cos_half):
    """``crease_split`` of ``faces`` (m, 3) on ``n`` vertices from their face frames ``fn``, ``ang`` (>= m, 3).

    The grouping and the angle-weighted sums of
    :func:`curlsculpt.core.geometry._kernels.crease_split`, in the same
    order.  Returns ``(src (r,), render_faces (m, 3), normals (r, 3))``.
    """
    m = faces.shape[0]
    start, order = _corners_by_vertex(faces, n)
    parent = np.empty(3 * m, np.int64)
    gid = np.empty(3 * m, np.int64)
    rid = np.empty(3 * m, np.int64)
    src = np.empty(3 * m, np.int64)
    r = 0
    for v in range(n):
        lo = start[v]
        hi = start[v + 1]
        f0 = order[lo] // 3 if hi > lo else 0
        one = True
        for p in range(lo, hi):
            g = order[p] // 3
            if fn[g, 0] * fn[f0, 0] + fn[g, 1] * fn[f0, 1] + fn[g, 2] * fn[f0, 2] < cos_half:
                one = False
                break
        if one:
            if hi > lo:
                src[r] = v
                for p in range(lo, hi):
                    rid[order[p]] = r
                r += 1
            continue
        for p in range(lo, hi):
            parent[p] = p
        for p in range(lo, hi):
            c = order[p]
            f = c // 3
            j = c - 3 * f
            a = faces[f, (j + 1) % 3]
            b = faces[f, (j + 2) % 3]
            zero_f = fn[f, 0] == 0.0 and fn[f, 1] == 0.0 and fn[f, 2] == 0.0
            for q in range(p + 1, hi):
                c2 = order[q]
                g = c2 // 3
                k = c2 - 3 * g
                ga = faces[g, (k + 1) % 3]
                gb = faces[g, (k + 2) % 3]
                if not (ga == a or ga == b or gb == a or gb == b):
                    continue
                zero_g = fn[g, 0] == 0.0 and fn[g, 1] == 0.0 and fn[g, 2] == 0.0
                dot = fn[f, 0] * fn[g, 0] + fn[f, 1] * fn[g, 1] + fn[f, 2] * fn[g, 2]
                if not (zero_f or zero_g) and dot >= cos_feature:
                    _join(parent, p, q)
        for p in range(lo, hi):
            c = order[p]
            f = c // 3
            if not (fn[f, 0] == 0.0 and fn[f, 1] == 0.0 and fn[f, 2] == 0.0):
                continue
            j = c - 3 * f
            a = faces[f, (j + 1) % 3]
            b = faces[f, (j + 2) % 3]
            for q in range(lo, hi):
                g = order[q] // 3
                k = order[q] - 3 * g
                ga = faces[g, (k + 1) % 3]
                gb = faces[g, (k + 2) % 3]
                if q != p and (ga == a or ga == b or gb == a or gb == b) and not (
                        fn[g, 0] == 0.0 and fn[g, 1] == 0.0 and fn[g, 2] == 0.0):
                    _join(parent, p, q)
                    break
        for p in range(lo, hi):
            x = p
            while parent[x] != x:
                x = parent[x]
            if x == p:
                gid[p] = r
                src[r] = v
                r += 1
            rid[order[p]] = gid[x]
    normals = np.zeros((r, 3))
    render_faces = np.empty((m, 3), np.int64)
    for f in range(m):
        for j in range(3):
            i = rid[3 * f + j]
            render_faces[f, j] = i
            normals[i, 0] += ang[f, j] * fn[f, 0]
            normals[i, 1] += ang[f, j] * fn[f, 1]
            normals[i, 2] += ang[f, j] * fn[f, 2]
    for i in range(r):
        s = np.sqrt(normals[i, 0] ** 2 + normals[i, 1] ** 2 + normals[i, 2] ** 2)
        if s > 0.0:
            normals[i, 0] /= s
            normals[i, 1] /= s
            normals[i, 2] /= s
    return src[:r].copy(), render_faces, normals
