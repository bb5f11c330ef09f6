"""numba kernels of :mod:`curlsculpt.core.geometry.mesh`: volumes, normals, crease splits and the triangle
predicates the remeshing kernels share.  Private: they check nothing.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from curlsculpt.core.constants import NUMBA_FLAGS


@nb.njit(inline="always", **NUMBA_FLAGS)
def _face_volume(vertices, faces, f, ox, oy, oz):
    a = faces[f, 0]
    b = faces[f, 1]
    c = faces[f, 2]
    ax = vertices[a, 0] - ox
    ay = vertices[a, 1] - oy
    az = vertices[a, 2] - oz
    bx = vertices[b, 0] - ox
    by = vertices[b, 1] - oy
    bz = vertices[b, 2] - oz
    cx = vertices[c, 0] - ox
    cy = vertices[c, 1] - oy
    cz = vertices[c, 2] - oz
    return (ax * (by * cz - bz * cy) + ay * (bz * cx - bx * cz) + az * (bx * cy - by * cx)) / 6.0


@nb.njit(**NUMBA_FLAGS)
def face_volumes(vertices, faces, origin):
    """(m,) signed volume of the tetrahedron (origin, face) for every face."""
    out = np.empty(faces.shape[0])
    for f in range(faces.shape[0]):
        out[f] = _face_volume(vertices, faces, f, origin[0], origin[1], origin[2])
    return out


@nb.njit(inline="always", **NUMBA_FLAGS)
def _face_edges(vertices, faces, f):
    """Face f's edges a->b, b->c, c->a and n = (b - a) x (c - b): (e0 (3), e1 (3), e2 (3), nx, ny, nz, |n|)."""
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
    return (e0x, e0y, e0z, e1x, e1y, e1z, e2x, e2y, e2z, nx, ny, nz, np.sqrt(nx * nx + ny * ny + nz * nz))


@nb.njit(inline="always", **NUMBA_FLAGS)
def _face_frame(vertices, faces, f):
    """(nx, ny, nz, |n|, angle at corner 0, 1, 2) of face f; n = (b - a) x (c - b), twice the area.

    The angles are 0 for a face without area.  The angle at a corner is
    atan2(|e x g|, e . g) for its two outgoing edges, and |e x g| is |n|
    at every corner.
    """
    e0x, e0y, e0z, e1x, e1y, e1z, e2x, e2y, e2z, nx, ny, nz, area2 = _face_edges(vertices, faces, f)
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
        total += _face_volume(vertices, faces, f, origin[0], origin[1], origin[2])
    return total


@nb.njit(**NUMBA_FLAGS)
def _corners_by_vertex(faces, n_vertices):
    """Counting sort of the corners ``c = 3 f + j`` by vertex: (start (n + 1,), order (3 m,)).

    The corners of vertex v are ``order[start[v]:start[v + 1]]``, ascending.
    """
    m = faces.shape[0]
    start = np.zeros(n_vertices + 1, np.int64)
    for f in range(m):
        for j in range(3):
            start[faces[f, j] + 1] += 1
    for v in range(n_vertices):
        start[v + 1] += start[v]
    fill = start[:-1].copy()
    order = np.empty(3 * m, np.int64)
    for c in range(3 * m):
        v = faces[c // 3, c % 3]
        order[fill[v]] = c
        fill[v] += 1
    return start, order


@nb.njit(inline="always", **NUMBA_FLAGS)
def _max_angle_cos(vertices, p, q, r):
    """Largest cosine of the three angles of triangle (p, q, r): its smallest angle's cosine."""
    best = -1.0
    for i in range(3):
        if i == 0:
            o, s, t = p, q, r
        elif i == 1:
            o, s, t = q, r, p
        else:
            o, s, t = r, p, q
        ax = vertices[s, 0] - vertices[o, 0]
        ay = vertices[s, 1] - vertices[o, 1]
        az = vertices[s, 2] - vertices[o, 2]
        bx = vertices[t, 0] - vertices[o, 0]
        by = vertices[t, 1] - vertices[o, 1]
        bz = vertices[t, 2] - vertices[o, 2]
        den = np.sqrt((ax * ax + ay * ay + az * az) * (bx * bx + by * by + bz * bz))
        if den <= 0.0:
            return 1.0
        best = max(best, (ax * bx + ay * by + az * bz) / den)
    return best


@nb.njit(inline="always", **NUMBA_FLAGS)
def _cross(vertices, p, q, r):
    ux = vertices[q, 0] - vertices[p, 0]
    uy = vertices[q, 1] - vertices[p, 1]
    uz = vertices[q, 2] - vertices[p, 2]
    wx = vertices[r, 0] - vertices[p, 0]
    wy = vertices[r, 1] - vertices[p, 1]
    wz = vertices[r, 2] - vertices[p, 2]
    return uy * wz - uz * wy, uz * wx - ux * wz, ux * wy - uy * wx


@nb.njit(inline="always", **NUMBA_FLAGS)
def _root(parent, p):
    """The root of p's group (union-find)."""
    x = p
    while parent[x] != x:
        x = parent[x]
    return x


@nb.njit(inline="always", **NUMBA_FLAGS)
def _join(parent, p, q):
    """Union of the groups of p and q (union-find; the smaller root wins)."""
    x = _root(parent, p)
    y = _root(parent, q)
    if x != y:
        parent[max(x, y)] = min(x, y)


@nb.njit(inline="always", **NUMBA_FLAGS)
def _group_fan(faces, fn, order, lo, hi, parent, cos_feature):
    """Union-find groups of one vertex's corners ``order[lo:hi]`` (corner ids 3 f + j) in ``parent[lo:hi]``.

    Two corners whose faces share an edge of the fan join when their unit
    normals ``fn`` meet within the feature angle (``dot >= cos_feature``);
    a face without area (zero normal) joins one neighbour afterwards.
    """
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
    # A face without area has no normal: it must not bridge a crease,
    # so it joins one neighbour's group afterwards (its angle weight is 0).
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
        _group_fan(faces, fn, order, lo, hi, parent, cos_feature)
        for p in range(lo, hi):
            x = _root(parent, p)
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
def _normal_and_edge2(x0, y0, z0, x1, y1, z1, x2, y2, z2):
    """Twice-area normal of a triangle and its longest edge squared."""
    ux, uy, uz = x1 - x0, y1 - y0, z1 - z0
    vx, vy, vz = x2 - x0, y2 - y0, z2 - z0
    wx, wy, wz = x2 - x1, y2 - y1, z2 - z1
    e2 = max(ux * ux + uy * uy + uz * uz, max(vx * vx + vy * vy + vz * vz, wx * wx + wy * wy + wz * wz))
    return uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx, e2


@nb.njit(**NUMBA_FLAGS)
def _triangle_stays_sound(vertices, i0, i1, i2, v, mx, my, mz, cos_min, degenerate_rel):
    """Triangle (i0, i1, i2) with its corner ``v`` moved to m: its normal turns by
    at most arccos(cos_min) and twice its area stays above ``degenerate_rel``
    times its longest edge squared."""
    x0, y0, z0 = vertices[i0, 0], vertices[i0, 1], vertices[i0, 2]
    x1, y1, z1 = vertices[i1, 0], vertices[i1, 1], vertices[i1, 2]
    x2, y2, z2 = vertices[i2, 0], vertices[i2, 1], vertices[i2, 2]
    ox, oy, oz, _ = _normal_and_edge2(x0, y0, z0, x1, y1, z1, x2, y2, z2)
    if i0 == v:
        x0, y0, z0 = mx, my, mz
    elif i1 == v:
        x1, y1, z1 = mx, my, mz
    else:
        x2, y2, z2 = mx, my, mz
    nx, ny, nz, e2 = _normal_and_edge2(x0, y0, z0, x1, y1, z1, x2, y2, z2)
    n_new2 = nx * nx + ny * ny + nz * nz
    if n_new2 <= (degenerate_rel * e2) ** 2:
        return False
    n_old = np.sqrt(ox * ox + oy * oy + oz * oz)
    return ox * nx + oy * ny + oz * nz > cos_min * n_old * np.sqrt(n_new2)
