"""numba kernels of :mod:`curlsculpt.core.sculpt.culling`: the vertices inside a frame's ball, plainly or
through a cell index (and the remesher's trail ring).  Private: they check nothing.
"""
from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np

from curlsculpt.core.constants import NUMBA_FLAGS


@nb.njit(**NUMBA_FLAGS)
def points_in_ball(points, cx, cy, cz, radius):
    """Indices (ascending) of points strictly inside a ball.

    Serial on purpose: one pass over memory is bandwidth bound, and a
    parallel region stalls whenever the other core is busy (rendering).
    """
    r2 = radius * radius
    n = points.shape[0]
    out = np.empty(n, np.int64)
    m = 0
    for i in range(n):
        dx = points[i, 0] - cx
        dy = points[i, 1] - cy
        dz = points[i, 2] - cz
        if dx * dx + dy * dy + dz * dz < r2:
            out[m] = i
            m += 1
    return out[:m]


@nb.njit(**NUMBA_FLAGS)
def trail_ring(points, rest, cx, cy, cz, inner, outer, hx, hy, hz):
    """Indices (ascending) of the moved points in a shell, on the back side of a plane.

    Those with ``inner**2 <= |p - c|**2 < outer**2``, ``(p - c) . h <= 0``
    and ``p != rest`` (any coordinate): :meth:`Remesher.trail` in one pass,
    without the temporaries of the ball's many points.
    """
    i2 = inner * inner
    o2 = outer * outer
    n = points.shape[0]
    out = np.empty(n, np.int64)
    m = 0
    for i in range(n):
        dx = points[i, 0] - cx
        dy = points[i, 1] - cy
        dz = points[i, 2] - cz
        d2 = dx * dx + dy * dy + dz * dz
        if d2 < o2 and d2 >= i2 and dx * hx + dy * hy + dz * hz <= 0.0 and (
                points[i, 0] != rest[i, 0] or points[i, 1] != rest[i, 1] or points[i, 2] != rest[i, 2]):
            out[m] = i
            m += 1
    return out[:m]


class CellIndex(NamedTuple):
    """:func:`build_cell_index`'s bucketing of points in a regular grid (``CellIndex(*build_cell_index(...))``)."""

    lo: np.ndarray          # (3,) float64, the grid's origin
    dims: np.ndarray        # (3,) int64, cells per axis
    start: np.ndarray       # (cells + 1,) int64
    items: np.ndarray       # (n,) int64, point ids, cell by cell


@nb.njit(**NUMBA_FLAGS)
def build_cell_index(points, cell):
    """Bucket points (n, 3) in a regular grid of cubes of side ``cell``.

    Returns (origin (3,), dims (3,) int64, start (cells + 1,) int64,
    items (n,) int64): the points of cell ``(i, j, k)`` are
    ``items[start[c]:start[c + 1]]`` with ``c = (i * dims[1] + j) * dims[2] + k``.
    """
    n = points.shape[0]
    lo = np.empty(3)
    hi = np.empty(3)
    for a in range(3):
        lo[a] = np.inf
        hi[a] = -np.inf
    for i in range(n):
        for a in range(3):
            lo[a] = min(lo[a], points[i, a])
            hi[a] = max(hi[a], points[i, a])
    dims = np.empty(3, np.int64)
    for a in range(3):
        dims[a] = max(1, int(np.floor((hi[a] - lo[a]) / cell)) + 1)
    ncell = dims[0] * dims[1] * dims[2]
    cid = np.empty(n, np.int64)
    start = np.zeros(ncell + 1, np.int64)
    for i in range(n):
        ci = min(int((points[i, 0] - lo[0]) / cell), dims[0] - 1)
        cj = min(int((points[i, 1] - lo[1]) / cell), dims[1] - 1)
        ck = min(int((points[i, 2] - lo[2]) / cell), dims[2] - 1)
        c = (ci * dims[1] + cj) * dims[2] + ck
        cid[i] = c
        start[c + 1] += 1
    for c in range(ncell):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    items = np.empty(n, np.int64)
    for i in range(n):
        items[fill[cid[i]]] = i
        fill[cid[i]] += 1
    return lo, dims, start, items


@nb.njit(**NUMBA_FLAGS)
def points_in_ball_indexed(points, index, cell, slack, cx, cy, cz, radius):
    """:func:`points_in_ball` through a cell index of *reference* positions.

    ``index`` is a :class:`CellIndex` (:func:`build_cell_index`'s, cells of
    side ``cell``).  Every point lies within ``slack`` of its reference
    position, so only the cells within ``radius + slack`` of the centre are
    visited.  Unsorted output (in cell order): sort it outside with
    ``np.sort``.
    """
    lo, dims, start, items = index.lo, index.dims, index.start, index.items
    r2 = radius * radius
    reach = radius + slack
    i0 = max(0, int(np.floor((cx - reach - lo[0]) / cell)))
    j0 = max(0, int(np.floor((cy - reach - lo[1]) / cell)))
    k0 = max(0, int(np.floor((cz - reach - lo[2]) / cell)))
    i1 = min(dims[0] - 1, int(np.floor((cx + reach - lo[0]) / cell)))
    j1 = min(dims[1] - 1, int(np.floor((cy + reach - lo[1]) / cell)))
    k1 = min(dims[2] - 1, int(np.floor((cz + reach - lo[2]) / cell)))
    cap = 0
    for i in range(i0, i1 + 1):
        for j in range(j0, j1 + 1):
            for k in range(k0, k1 + 1):
                c = (i * dims[1] + j) * dims[2] + k
                cap += start[c + 1] - start[c]
    # Sized up front: an array grown inside the loop is reloaded and
    # refcounted every iteration.
    out = np.empty(cap, np.int64)
    m = 0
    for i in range(i0, i1 + 1):
        for j in range(j0, j1 + 1):
            for k in range(k0, k1 + 1):
                c = (i * dims[1] + j) * dims[2] + k
                for q in range(start[c], start[c + 1]):
                    v = items[q]
                    dx = points[v, 0] - cx
                    dy = points[v, 1] - cy
                    dz = points[v, 2] - cz
                    if dx * dx + dy * dy + dz * dz < r2:
                        out[m] = v
                        m += 1
    return out[:m]


@nb.njit(**NUMBA_FLAGS)
def max_distance(a, b, index):
    """Largest |a[i] - b[i]| over ``index``; indices past the end of ``b`` are skipped."""
    best = 0.0
    for k in range(index.shape[0]):
        i = index[k]
        if i >= b.shape[0]:
            continue
        dx = a[i, 0] - b[i, 0]
        dy = a[i, 1] - b[i, 1]
        dz = a[i, 2] - b[i, 2]
        best = max(best, np.sqrt(dx * dx + dy * dy + dz * dz))
    return best
