"""numba kernels of :mod:`curlsculpt.core.geometry.mesh`: vertex normals, the signed volume and crease
splits.  Private: they check nothing.  Primitives shared with other packages are in
:mod:`curlsculpt.core.geometry.kernel_primitives`.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from curlsculpt.core.constants import NUMBA_FLAGS
from curlsculpt.core.geometry.kernel_primitives import corners_by_vertex, face_edges, face_volume, group_fan, root


@nb.njit(inline="always", **NUMBA_FLAGS)
def _face_frame(vertices, faces, f):
    """(nx, ny, nz, |n|, angle at corner 0, 1, 2) of face f; n = (b - a) x (c - b), twice the area.

    The angles are 0 for a face without area.  The angle at a corner is
    atan2(|e x g|, e . g) for its two outgoing edges, and |e x g| is |n|
    at every corner.
    """
    e0x, e0y, e0z, e1x, e1y, e1z, e2x, e2y, e2z, nx, ny, nz, area2 = face_edges(vertices, faces, f)
    if area2 == 0.0:
        return nx, ny, nz, area2, 0.0, 0.0, 0.0
    return (nx, ny, nz, area2, np.arctan2(area2, -(e2x * e0x + e2y * e0y + e2z * e0z)),
            np.arctan2(area2, -(e0x * e1x + e0y * e1y + e0z * e1z)),
            np.arctan2(area2, -(e1x * e2x + e1y * e2y + e1z * e2z)))


@nb.njit(**NUMBA_FLAGS)
def vertex_normals(vertices, faces, out):
    """Unit angle-weighted vertex normals into ``out`` (n, 3); zero where undefined.

    Each face adds its unit normal times its angle at the corner
    (Thurmer and Wuthrich 1998): unlike area weights, the result does not
    depend on how the faces around a vertex are cut.
    """
    out[:] = 0.0
    for f in range(faces.shape[0]):
        nx, ny, nz, area2, aa, ab, ac = _face_frame(vertices, faces, f)
        if area2 == 0.0:
            continue
        a = faces[f, 0]
        b = faces[f, 1]
        c = faces[f, 2]
        wa = aa / area2
        wb = ab / area2
        wc = ac / area2
        out[a, 0] += wa * nx
        out[a, 1] += wa * ny
        out[a, 2] += wa * nz
        out[b, 0] += wb * nx
        out[b, 1] += wb * ny
        out[b, 2] += wb * nz
        out[c, 0] += wc * nx
        out[c, 1] += wc * ny
        out[c, 2] += wc * nz
    for v in range(out.shape[0]):
        n = np.sqrt(out[v, 0] * out[v, 0] + out[v, 1] * out[v, 1] + out[v, 2] * out[v, 2])
        if n > 0.0:
            out[v, 0] /= n
            out[v, 1] /= n
            out[v, 2] /= n
    return out


@nb.njit(**NUMBA_FLAGS)
def signed_volume(vertices, faces, origin):
    total = 0.0
    for f in range(faces.shape[0]):
        total += face_volume(vertices, faces, f, origin[0], origin[1], origin[2])
    return total


@nb.njit(**NUMBA_FLAGS)
def crease_split(vertices, faces, cos_feature, cos_half):
    """Render vertices, faces and unit normals with vertices split along creases.

    Around each vertex, two faces that share an edge through it fall in
    the same group when their normals are within arccos(``cos_feature``)
    (a face without area joins the group of one neighbour, so it never
    bridges a crease); each group becomes one render vertex
    whose normal is the group's angle-weighted face normal.  Returns
    ``(src (r,), render_faces (m, 3), normals (r, 3))``, ``src`` giving
    each render vertex's source vertex, in ascending order.  ``cos_half``
    is the cosine of half the feature angle: where every face around a
    vertex is that close to the first one, any two are within the feature
    angle, so the fan is one group without pairing its faces.
    """
    m = faces.shape[0]
    fn = np.zeros((m, 3))
    ang = np.zeros((m, 3))
    for f in range(m):
        nx, ny, nz, area2, aa, ab, ac = _face_frame(vertices, faces, f)
        if area2 == 0.0:
            continue
        fn[f, 0] = nx / area2
        fn[f, 1] = ny / area2
        fn[f, 2] = nz / area2
        ang[f, 0] = aa
        ang[f, 1] = ab
        ang[f, 2] = ac
    return crease_split_from_frames(faces, vertices.shape[0], fn, ang, cos_feature, cos_half)


@nb.njit(**NUMBA_FLAGS)
def crease_split_from_frames(faces, n, fn, ang, cos_feature, cos_half):
    """:func:`crease_split` of ``faces`` (m, 3) on ``n`` vertices from their face frames.

    ``fn`` (>= m, 3) are the faces' unit normals (zero for a face without
    area) and ``ang`` (>= m, 3) their corner angles; the render mesh's
    split (:mod:`curlsculpt.app._viewport_kernels`) keeps them up frame by
    frame and groups from them.
    """
    m = faces.shape[0]
    start, order = corners_by_vertex(faces, n)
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
        group_fan(faces, fn, order, lo, hi, parent, cos_feature)
        for p in range(lo, hi):
            x = root(parent, p)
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


@nb.njit(**NUMBA_FLAGS)
def bounding_box(points, lo, hi):
    """The smallest and largest coordinate of ``points`` (n, 3) along each axis, into ``lo``, ``hi`` (3,).

    One pass over the rows (numpy's ``min(axis=0)`` and ``max(axis=0)`` read the strided columns in two:
    60 ms on 655,362 points, against about 1 ms here).
    """
    for a in range(3):
        lo[a] = np.inf
        hi[a] = -np.inf
    for i in range(points.shape[0]):
        for a in range(3):
            x = points[i, a]
            if x < lo[a]:
                lo[a] = x
            if x > hi[a]:
                hi[a] = x


@nb.njit(**NUMBA_FLAGS)
def highest_below(points, x, y, r2, z_max):
    """Index of the highest of ``points`` (n, 3) within ``sqrt(r2)`` horizontally of (x, y) and at or below
    ``z_max``, the first such in index order on a tie; -1 if none."""
    best = -1
    best_z = -np.inf
    for i in range(points.shape[0]):
        dx = points[i, 0] - x
        dy = points[i, 1] - y
        z = points[i, 2]
        if dx * dx + dy * dy <= r2 and z <= z_max and (best < 0 or z > best_z):
            best = i
            best_z = z
    return best
