"""numba kernels of :mod:`curlsculpt.core.tool.sdf`: the BVH that samples a mesh's distance onto the
tool's grid.  Private: they check nothing.  The distance at points is :mod:`curlsculpt.core.tool.distance_kernels`.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from curlsculpt.core.constants import NUMBA_FLAGS, NUMBA_PARALLEL_FLAGS, SDF_FAR_SKIP_CELLS


@nb.njit(**NUMBA_FLAGS)
def _bvh_build(cen, leaf_size):
    """Median-split tree over triangle centroids.

    Node n covers triangles order[start[n] : start[n] + count[n]]; its children
    are child[n] and child[n] + 1 (child[n] < 0 for a leaf).
    """
    m = len(cen)
    order = np.arange(m)
    cap_nodes = 2 * m + 1
    child = np.full(cap_nodes, -1, dtype=np.int64)
    start = np.zeros(cap_nodes, dtype=np.int64)
    count = np.zeros(cap_nodes, dtype=np.int64)
    st_n = np.empty(128, dtype=np.int64)
    top = 1
    st_n[0] = 0
    count[0] = m
    n_nodes = 1
    while top > 0:
        top -= 1
        node = st_n[top]
        s = start[node]
        e = s + count[node]
        if e - s <= leaf_size:
            continue
        axis, ext = 0, -1.0
        for a in range(3):
            cl, ch = np.inf, -np.inf
            for t in range(s, e):
                c = cen[order[t], a]
                cl = min(cl, c)
                ch = max(ch, c)
            if ch - cl > ext:
                axis, ext = a, ch - cl
        sub = order[s:e].copy()
        keys = np.empty(e - s)
        for t in range(e - s):
            keys[t] = cen[sub[t], axis]
        idx = np.argsort(keys, kind="mergesort")
        for t in range(e - s):
            order[s + t] = sub[idx[t]]
        mid = (s + e) // 2
        left = n_nodes
        n_nodes += 2
        child[node] = left
        start[left], count[left] = s, mid - s
        start[left + 1], count[left + 1] = mid, e - mid
        st_n[top] = left
        top += 1
        st_n[top] = left + 1
        top += 1
    return child[:n_nodes].copy(), start[:n_nodes].copy(), count[:n_nodes].copy(), order


@nb.njit(**NUMBA_PARALLEL_FLAGS)
def _bvh_bounds(tri, start, count):
    """Per node: box lo (0:3), hi (3:6); disc centre (6:9), unit axis (9:12),
    radius (12) and half thickness (13) of a cylinder holding its triangles."""
    n_nodes = len(start)
    out = np.empty((n_nodes, 14))
    for n in nb.prange(n_nodes):
        s, e = start[n], start[n] + count[n]
        lo0, lo1, lo2 = np.inf, np.inf, np.inf
        hi0, hi1, hi2 = -np.inf, -np.inf, -np.inf
        c0, c1, c2 = 0.0, 0.0, 0.0
        n0, n1, n2 = 0.0, 0.0, 0.0
        for t in range(s, e):
            for v in range(3):
                x, y, z = tri[t, v, 0], tri[t, v, 1], tri[t, v, 2]
                lo0, lo1, lo2 = min(lo0, x), min(lo1, y), min(lo2, z)
                hi0, hi1, hi2 = max(hi0, x), max(hi1, y), max(hi2, z)
            ux, uy, uz = tri[t, 1, 0] - tri[t, 0, 0], tri[t, 1, 1] - tri[t, 0, 1], tri[t, 1, 2] - tri[t, 0, 2]
            wx, wy, wz = tri[t, 2, 0] - tri[t, 0, 0], tri[t, 2, 1] - tri[t, 0, 1], tri[t, 2, 2] - tri[t, 0, 2]
            n0 += uy * wz - uz * wy
            n1 += uz * wx - ux * wz
            n2 += ux * wy - uy * wx
        c0, c1, c2 = 0.5 * (lo0 + hi0), 0.5 * (lo1 + hi1), 0.5 * (lo2 + hi2)
        nn = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
        if nn > 0.0:
            n0, n1, n2 = n0 / nn, n1 / nn, n2 / nn
        else:
            n0, n1, n2 = 0.0, 0.0, 1.0
        rad2, thick = 0.0, 0.0
        for t in range(s, e):
            for v in range(3):
                dx, dy, dz = tri[t, v, 0] - c0, tri[t, v, 1] - c1, tri[t, v, 2] - c2
                a = dx * n0 + dy * n1 + dz * n2
                thick = max(thick, abs(a))
                rx, ry, rz = dx - a * n0, dy - a * n1, dz - a * n2
                rad2 = max(rad2, rx * rx + ry * ry + rz * rz)
        out[n, 0], out[n, 1], out[n, 2] = lo0, lo1, lo2
        out[n, 3], out[n, 4], out[n, 5] = hi0, hi1, hi2
        out[n, 6], out[n, 7], out[n, 8] = c0, c1, c2
        out[n, 9], out[n, 10], out[n, 11] = n0, n1, n2
        # Widen by a few ulps so rounding never makes the bound exceed the truth.
        scale = max(abs(c0), abs(c1), abs(c2)) + np.sqrt(rad2) + thick
        out[n, 12] = np.sqrt(rad2) * (1.0 + 1e-12) + 1e-14 * scale
        out[n, 13] = thick * (1.0 + 1e-12) + 1e-14 * scale
    return out


@nb.njit(inline="always", **NUMBA_FLAGS)
def _seg_d2(px, py, pz, ax, ay, az, bx, by, bz):
    ux, uy, uz = bx - ax, by - ay, bz - az
    wx, wy, wz = px - ax, py - ay, pz - az
    uu = ux * ux + uy * uy + uz * uz
    t = 0.0
    if uu > 0.0:
        t = min(max((wx * ux + wy * uy + wz * uz) / uu, 0.0), 1.0)
    dx, dy, dz = wx - t * ux, wy - t * uy, wz - t * uz
    return dx * dx + dy * dy + dz * dz


@nb.njit(inline="always", **NUMBA_FLAGS)
def _corner_dots(q, ab, ac):
    """``(ab . q, ac . q, |q|^2)`` for the offset ``q`` of the point from a corner (tuples of 3)."""
    qx, qy, qz = q
    return (ab[0] * qx + ab[1] * qy + ab[2] * qz, ac[0] * qx + ac[1] * qy + ac[2] * qz,
            qx * qx + qy * qy + qz * qz)


@nb.njit(inline="always", **NUMBA_FLAGS)
def _tri_d2(px, py, pz, tri, t):
    """Squared distance from p to triangle t (Ericson's closest-point regions).

    The edge regions and the degenerate case (the nearest of the three edges) pick their corners
    (``_EDGE_CORNERS``) for one call site of :func:`_seg_d2`, not six: numba inlines at IR level, and
    each inlined copy cost the distance grid's cold compile time (the same arithmetic, the same bits).
    """
    ax, ay, az = tri[t, 0, 0], tri[t, 0, 1], tri[t, 0, 2]
    bx, by, bz = tri[t, 1, 0], tri[t, 1, 1], tri[t, 1, 2]
    cx, cy, cz = tri[t, 2, 0], tri[t, 2, 1], tri[t, 2, 2]
    abx, aby, abz = bx - ax, by - ay, bz - az
    acx, acy, acz = cx - ax, cy - ay, cz - az
    ab = (abx, aby, abz)
    ac = (acx, acy, acz)
    d1, d2, pa2 = _corner_dots((px - ax, py - ay, pz - az), ab, ac)
    if d1 <= 0.0 and d2 <= 0.0:
        return pa2
    d3, d4, pb2 = _corner_dots((px - bx, py - by, pz - bz), ab, ac)
    if d3 >= 0.0 and d4 <= d3:
        return pb2
    vc = d1 * d4 - d3 * d2
    first, edges = 0, 1                                  # edges first .. first + edges - 1 of _EDGE_CORNERS
    if not (vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0):      # not edge ab
        d5, d6, pc2 = _corner_dots((px - cx, py - cy, pz - cz), ab, ac)
        if d6 >= 0.0 and d5 <= d6:
            return pc2
        vb = d5 * d2 - d1 * d6
        if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
            first = 1                                    # edge ac
        else:
            va = d3 * d6 - d5 * d4
            if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
                first = 2                                # edge bc
            else:
                den = va + vb + vc
                if den > 0.0:
                    v = vb / den
                    w = vc / den
                    qx = ax + abx * v + acx * w - px
                    qy = ay + aby * v + acy * w - py
                    qz = az + abz * v + acz * w - pz
                    return qx * qx + qy * qy + qz * qz
                first, edges = 3, 3                      # degenerate triangle: nearest of ab, bc, ca
    best = np.inf
    for e in range(first, first + edges):
        i, j = _EDGE_CORNERS[e]
        d = _seg_d2(px, py, pz, tri[t, i, 0], tri[t, i, 1], tri[t, i, 2], tri[t, j, 0], tri[t, j, 1], tri[t, j, 2])
        if d < best:
            best = d
    return best


#: The corners (i, j) of the segments :func:`_tri_d2` measures: ab, ac, bc, then ab, bc, ca (a
#: degenerate triangle's three edges, in the order of the nearest-of-three it replaced).
_EDGE_CORNERS = ((0, 1), (0, 2), (1, 2), (0, 1), (1, 2), (2, 0))


@nb.njit(inline="always", **NUMBA_FLAGS)
def _node_d2(px, py, pz, b, n, lim):
    """Lower bound of the squared distance from p to node n's triangles
    (the box bound alone once that already reaches ``lim``)."""
    dx = max(b[n, 0] - px, 0.0, px - b[n, 3])
    dy = max(b[n, 1] - py, 0.0, py - b[n, 4])
    dz = max(b[n, 2] - pz, 0.0, pz - b[n, 5])
    box = dx * dx + dy * dy + dz * dz
    if box >= lim:
        return box
    qx, qy, qz = px - b[n, 6], py - b[n, 7], pz - b[n, 8]
    a = qx * b[n, 9] + qy * b[n, 10] + qz * b[n, 11]
    rx, ry, rz = qx - a * b[n, 9], qy - a * b[n, 10], qz - a * b[n, 11]
    ax = max(abs(a) - b[n, 13], 0.0)
    rr = max(np.sqrt(rx * rx + ry * ry + rz * rz) - b[n, 12], 0.0)
    return max(box, ax * ax + rr * rr)


@nb.njit(inline="always", **NUMBA_FLAGS)
def _prune_limit(best, tol):
    if tol <= 0.0:
        return best
    r = np.sqrt(best) - tol
    return r * r if r > 0.0 else 0.0


@nb.njit(inline="always", **NUMBA_FLAGS)
def _nearest_d2(p, best, best_t, tol, bvh, st, sd):
    """Closest-first descent from the upper bound ``best`` (squared, reached by ``best_t``) for the point
    ``p`` (a tuple of 3) in ``bvh`` (a :class:`~curlsculpt.core.tool.tool_arrays.TriangleBvh`); ``st``,
    ``sd`` (128,) are the stack's scratch.

    Prunes what cannot be nearer than sqrt(best) - tol, so the result is
    within ``tol`` of the true distance (exact to rounding for tol = 0).
    """
    px, py, pz = p
    b, child, start, count, tri = bvh
    lim = _prune_limit(best, tol)
    bd = _node_d2(px, py, pz, b, 0, lim)
    top = 0
    if bd < lim:
        st[0], sd[0] = 0, bd
        top = 1
    while top > 0:
        top -= 1
        if sd[top] >= lim:
            continue
        n = st[top]
        c = child[n]
        if c < 0:
            for t in range(start[n], start[n] + count[n]):
                d2 = _tri_d2(px, py, pz, tri, t)
                if d2 < best:
                    best, best_t = d2, t
                    lim = _prune_limit(best, tol)
            continue
        b0 = _node_d2(px, py, pz, b, c, lim)
        b1 = _node_d2(px, py, pz, b, c + 1, lim)
        # push the farther child first: the nearer is popped next
        near, dn, far, df = (c, b0, c + 1, b1) if b0 <= b1 else (c + 1, b1, c, b0)
        if df < lim:
            st[top], sd[top] = far, df
            top += 1
        if dn < lim:
            st[top], sd[top] = near, dn
            top += 1
    return best, best_t


@nb.njit(**NUMBA_FLAGS)
def _distance_column(i, j, origin, h, cap, tol, exact_below, bvh, out):
    """The column out[i, j, :] of :func:`_grid_unsigned_distance`.

    An ordinary (not inlined) call: the nearest-triangle descent, inlined
    once, is compiled once here, and the parallel loop around it stays
    small (numba's parfor passes on the whole body took most of a cold
    start's compile time, for no speed: a call per column of nz nodes).
    """
    tri = bvh.tri
    nz = out.shape[2]
    far = cap + tol + SDF_FAR_SKIP_CELLS * h
    far2 = far * far
    px = origin[0] + h * i
    py = origin[1] + h * j
    st = np.empty(128, dtype=np.int64)
    sd = np.empty(128)
    hint = -1
    k = 0
    while k < nz:
        pz = origin[2] + h * k
        # Search radius: the previous nearest triangle, and at most far
        # (a node with nothing within far is >= far away: skip ahead).
        best = far2
        if hint >= 0:
            best = min(best, _tri_d2(px, py, pz, tri, hint))
        # Within tol first; again exactly where the distance may be below exact_below.  One call site
        # in a loop, not two calls: the descent is inlined once (a cold compile took a third less).
        d = 0.0
        for attempt in range(2):
            best, hint = _nearest_d2((px, py, pz), best, hint, tol if attempt == 0 else 0.0, bvh, st, sd)
            d = np.sqrt(best)
            if not d - tol < exact_below:
                break
        if d < cap:
            out[i, j, k] = d
            k += 1
        else:
            # 1-Lipschitz: the next nodes up to distance (d - tol) - cap are still >= cap.
            skip = min(int((d - tol - cap) / h), nz - 1 - k) if d - tol > cap else 0
            for q in range(k, k + skip + 1):
                out[i, j, q] = cap
            k += skip + 1


@nb.njit(**NUMBA_PARALLEL_FLAGS)
def _grid_unsigned_distance(origin, h, cap, tol, exact_below, bvh, out):
    """out[i, j, k] = min(cap, unsigned distance of node origin + h (i, j, k)) to the triangles of ``bvh``
    (a ``TriangleBvh``), exact to rounding where the distance may be below ``exact_below``, within
    ``tol`` elsewhere.  One column (:func:`_distance_column`) a task."""
    nx, ny = out.shape[0], out.shape[1]
    for r in nb.prange(nx * ny):
        i = r // ny
        _distance_column(i, r - i * ny, origin, h, cap, tol, exact_below, bvh, out)
