"""numba kernels of :mod:`curlsculpt.core.geometry.raycast`: the nearest ray-triangle hit over all
faces (Moller-Trumbore).  Private: they check nothing; :func:`curlsculpt.core.geometry.raycast.first_hit`
validates its input.  :func:`first_hit_reference` is the numpy reference the parity test compares with.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from curlsculpt.core.constants import NUMBA_FLAGS, NUMBA_PARALLEL_FLAGS


@nb.njit(inline="always", **NUMBA_FLAGS)
def _ray_triangle(vertices, faces, f, ox, oy, oz, dx, dy, dz):
    """Distance t >= 0 from the origin to face f along the direction, or inf when the ray misses it.

    Closed triangle (a hit on an edge counts); a ray in the triangle's plane (det = 0), a
    degenerate face and a hit behind the origin (t < 0) are misses.
    """
    a = faces[f, 0]
    b = faces[f, 1]
    c = faces[f, 2]
    ax = vertices[a, 0]
    ay = vertices[a, 1]
    az = vertices[a, 2]
    e1x = vertices[b, 0] - ax
    e1y = vertices[b, 1] - ay
    e1z = vertices[b, 2] - az
    e2x = vertices[c, 0] - ax
    e2y = vertices[c, 1] - ay
    e2z = vertices[c, 2] - az
    px = dy * e2z - dz * e2y
    py = dz * e2x - dx * e2z
    pz = dx * e2y - dy * e2x
    det = e1x * px + e1y * py + e1z * pz
    if det == 0.0:
        return np.inf
    inv = 1.0 / det
    sx = ox - ax
    sy = oy - ay
    sz = oz - az
    u = (sx * px + sy * py + sz * pz) * inv
    if u < 0.0 or u > 1.0:
        return np.inf
    qx = sy * e1z - sz * e1y
    qy = sz * e1x - sx * e1z
    qz = sx * e1y - sy * e1x
    v = (dx * qx + dy * qy + dz * qz) * inv
    if v < 0.0 or u + v > 1.0:
        return np.inf
    t = (e2x * qx + e2y * qy + e2z * qz) * inv
    if t < 0.0:
        return np.inf
    return t


@nb.njit(**NUMBA_FLAGS)
def _nearest_in(vertices, faces, lo, hi, ox, oy, oz, dx, dy, dz):
    best_t = np.inf
    best_f = -1
    for f in range(lo, hi):
        t = _ray_triangle(vertices, faces, f, ox, oy, oz, dx, dy, dz)
        if t < best_t:
            best_t = t
            best_f = f
    return best_t, best_f


@nb.njit(**NUMBA_FLAGS)
def nearest_hit(vertices, faces, origin, direction):
    """(t, face) of the nearest hit, one thread; (inf, -1) on a miss.  Ties go to the lowest face id."""
    return _nearest_in(vertices, faces, 0, faces.shape[0], origin[0], origin[1], origin[2],
                       direction[0], direction[1], direction[2])


@nb.njit(**NUMBA_PARALLEL_FLAGS)
def nearest_hit_parallel(vertices, faces, origin, direction, blocks):
    """:func:`nearest_hit` over ``blocks`` contiguous blocks of faces on numba's threads (same answer)."""
    m = faces.shape[0]
    ts = np.full(blocks, np.inf)
    fs = np.full(blocks, -1, dtype=np.int64)
    for b in nb.prange(blocks):
        t, f = _nearest_in(vertices, faces, b * m // blocks, (b + 1) * m // blocks, origin[0], origin[1],
                           origin[2], direction[0], direction[1], direction[2])
        ts[b] = t
        fs[b] = f
    best_t = np.inf
    best_f = -1
    for b in range(blocks):  # blocks in face order: the first of equal t has the lowest id
        if ts[b] < best_t:
            best_t = ts[b]
            best_f = fs[b]
    return best_t, best_f


def first_hit_reference(vertices, faces, origin, direction):
    """numpy reference of :func:`nearest_hit`: (t, face), (inf, -1) on a miss."""
    a = vertices[faces[:, 0]]
    e1 = vertices[faces[:, 1]] - a
    e2 = vertices[faces[:, 2]] - a
    p = np.cross(direction, e2)
    det = np.einsum("ij,ij->i", e1, p)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / det
        s = origin - a
        u = np.einsum("ij,ij->i", s, p) * inv
        q = np.cross(s, e1)
        v = (q @ direction) * inv
        t = np.einsum("ij,ij->i", e2, q) * inv
        ok = (det != 0.0) & (u >= 0.0) & (u <= 1.0) & (v >= 0.0) & (u + v <= 1.0) & (t >= 0.0)
    if not ok.any():
        return np.inf, -1
    t = np.where(ok, t, np.inf)
    f = int(np.argmin(t))
    return float(t[f]), f
