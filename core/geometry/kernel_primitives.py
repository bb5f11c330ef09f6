"""numba primitives shared by the kernels of every package: face volumes, a face's edges and normal, the
cross product of a triangle, its smallest angle's cosine, the corners of each vertex, union-find over a
vertex's fan, and (from :mod:`curlsculpt.core.geometry._crossing_kernels`) a triangle pair's crossing test.

These are kernels, not an API: they check nothing (shapes, dtypes, indices are the caller's), and most are
inlined into their callers.  Kernels of other packages import them from here, never from a private module.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from curlsculpt.core.constants import NUMBA_FLAGS
from curlsculpt.core.geometry._crossing_kernels import _face_ids as face_ids
from curlsculpt.core.geometry._crossing_kernels import _face_points as face_points
from curlsculpt.core.geometry._crossing_kernels import pair_crosses

__all__ = ["face_volume", "face_volumes", "face_edges", "cross", "smallest_angle_cos", "corners_by_vertex",
           "root", "join", "group_fan", "face_ids", "face_points", "pair_crosses"]


@nb.njit(inline="always", **NUMBA_FLAGS)
def face_volume(vertices, faces, f, ox, oy, oz):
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
        out[f] = face_volume(vertices, faces, f, origin[0], origin[1], origin[2])
    return out


@nb.njit(inline="always", **NUMBA_FLAGS)
def face_edges(vertices, faces, f):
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
def cross(vertices, p, q, r):
    ux = vertices[q, 0] - vertices[p, 0]
    uy = vertices[q, 1] - vertices[p, 1]
    uz = vertices[q, 2] - vertices[p, 2]
    wx = vertices[r, 0] - vertices[p, 0]
    wy = vertices[r, 1] - vertices[p, 1]
    wz = vertices[r, 2] - vertices[p, 2]
    return uy * wz - uz * wy, uz * wx - ux * wz, ux * wy - uy * wx


@nb.njit(inline="always", **NUMBA_FLAGS)
def smallest_angle_cos(vertices, p, q, r):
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


@nb.njit(**NUMBA_FLAGS)
def corners_by_vertex(faces, n_vertices):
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
def root(parent, p):
    """The root of p's group (union-find)."""
    x = p
    while parent[x] != x:
        x = parent[x]
    return x


@nb.njit(inline="always", **NUMBA_FLAGS)
def join(parent, p, q):
    """Union of the groups of p and q (union-find; the smaller root wins)."""
    x = root(parent, p)
    y = root(parent, q)
    if x != y:
        parent[max(x, y)] = min(x, y)


@nb.njit(inline="always", **NUMBA_FLAGS)
def group_fan(faces, fn, order, lo, hi, parent, cos_feature):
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
                join(parent, p, q)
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
                join(parent, p, q)
                break
