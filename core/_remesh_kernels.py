"""numba kernels of :mod:`core.remesh`.  Private: they check nothing.

They assume a closed, consistently oriented 2-manifold, so that the number of
triangles around a vertex equals its number of neighbours (its valence).
"""
from __future__ import annotations

import numba as nb
import numpy as np

from ._kernels import (_corner_count, _cross, _edge_faces, _face_volume, _link_corner, _max_angle_cos,
                       _tool_distance, _unlink_corner, _valence)
from .constants import NUMBA_FLAGS


@nb.njit(**NUMBA_FLAGS)
def vertex_face_csr(faces, fids, n):
    """Triangles around each vertex among ``fids`` (k,), as
    ``vf[offsets[v]:offsets[v + 1]]``; dead triangles (first corner < 0)
    are skipped.  Returns offsets (n + 1,) int64, vf (<= 3k,) int64.
    """
    offsets = np.zeros(n + 1, np.int64)
    for i in range(fids.shape[0]):
        f = fids[i]
        if faces[f, 0] < 0:
            continue
        for j in range(3):
            offsets[faces[f, j] + 1] += 1
    for v in range(n):
        offsets[v + 1] += offsets[v]
    fill = offsets[:-1].copy()
    vf = np.empty(offsets[n], np.int64)
    for i in range(fids.shape[0]):
        f = fids[i]
        if faces[f, 0] < 0:
            continue
        for j in range(3):
            v = faces[f, j]
            vf[fill[v]] = f
            fill[v] += 1
    return offsets, vf


@nb.njit(**NUMBA_FLAGS)
def apply_collapses(faces, offsets, vf, ca, cb):
    """Merge cb[i] into ca[i] in ``faces`` (m, 3), in place.

    The two triangles on each edge die (first corner set to -1); the other
    triangles around cb[i] take ca[i] instead.  The collapses must be
    independent (see :func:`select_independent`).
    """
    for i in range(ca.shape[0]):
        a = ca[i]
        b = cb[i]
        for k in range(offsets[b], offsets[b + 1]):
            f = vf[k]
            if _has(faces, f, a):
                faces[f, 0] = -1
                faces[f, 1] = -1
                faces[f, 2] = -1
            else:
                for j in range(3):
                    if faces[f, j] == b:
                        faces[f, j] = a


@nb.njit(**NUMBA_FLAGS)
def _has(faces, f, v):
    return faces[f, 0] == v or faces[f, 1] == v or faces[f, 2] == v


@nb.njit(**NUMBA_FLAGS)
def _third(faces, f, a, b):
    for j in range(3):
        if faces[f, j] != a and faces[f, j] != b:
            return faces[f, j]
    return -1


@nb.njit(**NUMBA_FLAGS)
def _normal_and_edge2(x0, y0, z0, x1, y1, z1, x2, y2, z2):
    """Twice-area normal of a triangle and its longest edge squared."""
    ux, uy, uz = x1 - x0, y1 - y0, z1 - z0
    vx, vy, vz = x2 - x0, y2 - y0, z2 - z0
    wx, wy, wz = x2 - x1, y2 - y1, z2 - z1
    e2 = max(ux * ux + uy * uy + uz * uz, max(vx * vx + vy * vy + vz * vz, wx * wx + wy * wy + wz * wz))
    return uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx, e2


@nb.njit(**NUMBA_FLAGS)
def _link_ok(faces, offsets, vf, a, b):
    """Link condition plus valence bounds for collapsing edge (a, b)."""
    fa0, fa1 = offsets[a], offsets[a + 1]
    fb0, fb1 = offsets[b], offsets[b + 1]
    if (fa1 - fa0) + (fb1 - fb0) - 4 < 3:      # merged vertex valence
        return False
    # Triangles on the edge: exactly two, their third vertices c != d.
    n_shared = 0
    c = -1
    d = -1
    for k in range(fa0, fa1):
        f = vf[k]
        if _has(faces, f, b):
            n_shared += 1
            if c < 0:
                c = _third(faces, f, a, b)
            else:
                d = _third(faces, f, a, b)
    if n_shared != 2 or c == d:
        return False
    if offsets[c + 1] - offsets[c] < 4 or offsets[d + 1] - offsets[d] < 4:
        return False
    # Common neighbours of a and b must be exactly {c, d}.
    for k in range(fa0, fa1):
        f = vf[k]
        for j in range(3):
            u = faces[f, j]
            if u == a or u == b or u == c or u == d:
                continue
            for kk in range(fb0, fb1):
                if _has(faces, vf[kk], u):
                    return False
    return True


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


@nb.njit(**NUMBA_FLAGS)
def _ring_ok(vertices, faces, offsets, vf, v, other, mx, my, mz, cos_min, degenerate_rel):
    """Would the triangles around ``v`` (not on edge v-other) stay sound with v at m?"""
    for k in range(offsets[v], offsets[v + 1]):
        f = vf[k]
        i0, i1, i2 = faces[f, 0], faces[f, 1], faces[f, 2]
        if i0 == other or i1 == other or i2 == other:
            continue                  # removed by the collapse
        if not _triangle_stays_sound(vertices, i0, i1, i2, v, mx, my, mz, cos_min, degenerate_rel):
            return False
    return True


@nb.njit(**NUMBA_FLAGS)
def collapse_ok(vertices, faces, offsets, vf, ca, cb, cos_min, degenerate_rel):
    """(c,) bool: edge (ca[i], cb[i]) may collapse to its midpoint.

    Checks the link condition, the valences (no vertex left with fewer than
    three neighbours) and that no surviving triangle around either endpoint
    turns its normal by more than ``arccos(cos_min)`` or becomes degenerate
    (twice its area below ``degenerate_rel`` times its longest edge squared).
    """
    c = ca.shape[0]
    ok = np.zeros(c, np.bool_)
    for i in range(c):
        a = ca[i]
        b = cb[i]
        if not _link_ok(faces, offsets, vf, a, b):
            continue
        mx = 0.5 * (vertices[a, 0] + vertices[b, 0])
        my = 0.5 * (vertices[a, 1] + vertices[b, 1])
        mz = 0.5 * (vertices[a, 2] + vertices[b, 2])
        if not _ring_ok(vertices, faces, offsets, vf, a, b, mx, my, mz, cos_min, degenerate_rel):
            continue
        if not _ring_ok(vertices, faces, offsets, vf, b, a, mx, my, mz, cos_min, degenerate_rel):
            continue
        ok[i] = True
    return ok


@nb.njit(**NUMBA_FLAGS)
def ring_pairs(faces, offsets, vf, ca, cb):
    """Edges a collapse would create: (candidate index, neighbour vertex) pairs.

    For each candidate i, every distinct vertex of the triangles around
    ca[i] or cb[i], other than ca[i] and cb[i], once.  Returns two (p,) int64.
    """
    c = ca.shape[0]
    total = 0
    for i in range(c):
        total += 3 * (offsets[ca[i] + 1] - offsets[ca[i]] + offsets[cb[i] + 1] - offsets[cb[i]])
    cand = np.empty(total, np.int64)
    verts = np.empty(total, np.int64)
    p = 0
    for i in range(c):
        a = ca[i]
        b = cb[i]
        start = p
        for v in (a, b):
            for k in range(offsets[v], offsets[v + 1]):
                f = vf[k]
                for j in range(3):
                    u = faces[f, j]
                    if u == a or u == b:
                        continue
                    seen = False
                    for q in range(start, p):
                        if verts[q] == u:
                            seen = True
                            break
                    if not seen:
                        cand[p] = i
                        verts[p] = u
                        p += 1
    return cand[:p], verts[:p]


@nb.njit(**NUMBA_FLAGS)
def select_independent(faces, offsets, vf, ca, cb, order, n):
    """Greedy independent set of collapses, in the given priority order.

    A collapse claims every vertex of the triangles around both endpoints;
    a later candidate that touches a claimed vertex is skipped.  So no two
    selected collapses share a vertex of their 1-rings, and each one's checks
    stay valid when all are applied at once.  Returns (c,) bool.
    """
    locked = np.zeros(n, np.bool_)
    chosen = np.zeros(ca.shape[0], np.bool_)
    for idx in range(order.shape[0]):
        i = order[idx]
        a = ca[i]
        b = cb[i]
        free = True
        for v in (a, b):
            for k in range(offsets[v], offsets[v + 1]):
                f = vf[k]
                for j in range(3):
                    if locked[faces[f, j]]:
                        free = False
        if not free:
            continue
        for v in (a, b):
            for k in range(offsets[v], offsets[v + 1]):
                f = vf[k]
                for j in range(3):
                    locked[faces[f, j]] = True
        chosen[i] = True
    return chosen


# --------------------------------------------------------------------------
# Splitting
# --------------------------------------------------------------------------

@nb.njit(**NUMBA_FLAGS)
def faces_touching(faces, fids, mask):
    """Those of the triangles ``fids`` (k,) with a vertex where ``mask`` (n,) is set."""
    out = np.empty(fids.shape[0], np.int64)
    p = 0
    for i in range(fids.shape[0]):
        f = fids[i]
        if mask[faces[f, 0]] or mask[faces[f, 1]] or mask[faces[f, 2]]:
            out[p] = f
            p += 1
    return out[:p]


@nb.njit(**NUMBA_FLAGS)
def faces_touching_all(faces, mask):
    """(k,) int64 indices of the triangles with a vertex where ``mask`` is set."""
    out = np.empty(faces.shape[0], np.int64)
    p = 0
    for f in range(faces.shape[0]):
        if mask[faces[f, 0]] or mask[faces[f, 1]] or mask[faces[f, 2]]:
            out[p] = f
            p += 1
    return out[:p]


@nb.njit(**NUMBA_FLAGS)
def local_halfedges(vertices, faces, fids):
    """Half-edges of the triangles ``fids`` (k,): half-edge 3 i + j runs from
    corner j to corner j + 1 of ``faces[fids[i]]``.

    Returns a, b (3k,) tail and head vertex; twin (3k,) the opposite
    half-edge or -1 when its triangle is not among ``fids``; length (3k,);
    longest (k,) the longest half-edge of each triangle, ties going to the
    edge with the larger (min, max) vertex pair so that both triangles of an
    edge rank it alike; bad, the number of half-edges with two twins
    (non-manifold edges).
    """
    k = fids.shape[0]
    nh = 3 * k
    a = np.empty(nh, np.int64)
    b = np.empty(nh, np.int64)
    length = np.empty(nh, np.float64)
    for i in range(k):
        f = fids[i]
        for j in range(3):
            h = 3 * i + j
            a[h] = faces[f, j]
            b[h] = faces[f, (j + 1) % 3]
            s = 0.0
            for c in range(3):
                d = vertices[b[h], c] - vertices[a[h], c]
                s += d * d
            length[h] = np.sqrt(s)
    # Half-edges sorted by tail vertex (stable), then each twin by binary
    # search.  A counting sort over all n vertices is fastest while n is
    # small next to the half-edges; on a large mesh a merge sort of the 3k
    # tails keeps the cost with the triangles given, not the mesh.
    n = vertices.shape[0]
    if n <= 16 * nh:
        start = np.zeros(n + 1, np.int64)
        for h in range(nh):
            start[a[h] + 1] += 1
        for v in range(n):
            start[v + 1] += start[v]
        out = np.empty(nh, np.int64)
        for h in range(nh):
            out[start[a[h]]] = h
            start[a[h]] += 1
    else:
        out = np.argsort(a, kind="mergesort")
    tails = a[out]
    twin = np.full(nh, -1, np.int64)
    bad = 0
    for h in range(nh):
        t = a[h]
        if t > b[h]:
            continue                  # found from the other side
        lo = np.searchsorted(tails, b[h], side="left")
        hi = np.searchsorted(tails, b[h], side="right")
        for q in range(lo, hi):
            g = out[q]
            if b[g] == t:
                if twin[h] >= 0:
                    bad += 1
                twin[h] = g
                twin[g] = h
    longest = np.empty(k, np.int64)
    for i in range(k):
        best = 3 * i
        for j in range(1, 3):
            h = 3 * i + j
            if length[h] > length[best] or (length[h] == length[best] and _edge_after(a, b, h, best)):
                best = h
        longest[i] = best
    return a, b, twin, length, longest, bad


@nb.njit(**NUMBA_FLAGS)
def _edge_after(a, b, h, g):
    """Is edge h after edge g in (min vertex, max vertex) order?"""
    h0, h1 = min(a[h], b[h]), max(a[h], b[h])
    g0, g1 = min(a[g], b[g]), max(a[g], b[g])
    return h0 > g0 or (h0 == g0 and h1 > g1)


@nb.njit(**NUMBA_FLAGS)
def propagate_wanted(longest, twin, wanted):
    """Close ``wanted`` (3k,) bool in place under: a triangle with a wanted
    edge wants its longest edge (both half-edges of it).

    Returns the wanted half-edges whose twin is outside the local triangles
    (empty when the closure is complete).
    """
    k = longest.shape[0]
    stack = np.empty(2 * k, np.int64)   # k at start + one per longest edge set
    top = 0
    for i in range(k):
        if wanted[3 * i] or wanted[3 * i + 1] or wanted[3 * i + 2]:
            stack[top] = i
            top += 1
    outside = np.empty(k, np.int64)
    n_out = 0
    while top > 0:
        top -= 1
        h = longest[stack[top]]
        if wanted[h]:
            continue
        wanted[h] = True
        g = twin[h]
        if g < 0:
            outside[n_out] = h
            n_out += 1
            continue
        wanted[g] = True
        t = g // 3
        if not wanted[longest[t]]:
            stack[top] = t
            top += 1
    return outside[:n_out]


# --------------------------------------------------------------------------
# Fused per-pass steps (fewer numpy round trips on the small local sets)
# --------------------------------------------------------------------------

_KEY = np.int64(1) << 32      # edge key, as core.remesh._KEY


@nb.njit(**NUMBA_FLAGS)
def long_candidates(a, b, test):
    """Half-edges h with a[h] < b[h] (each local edge once) and an end where ``test`` is set."""
    out = np.empty(a.shape[0], np.int64)
    p = 0
    for h in range(a.shape[0]):
        if a[h] < b[h] and (test[a[h]] or test[b[h]]):
            out[p] = h
            p += 1
    return out[:p]


@nb.njit(**NUMBA_FLAGS)
def mark_long(a, b, twin, cand, hit, pending):
    """(3k,) bool long half-edges, and whether one of them has no local twin.

    Marks ``cand[hit]``, the first half-edges (a < b) whose key is in the
    sorted ``pending`` keys, then the twins of all of them.
    """
    nh = a.shape[0]
    long_h = np.zeros(nh, np.bool_)
    for i in range(cand.shape[0]):
        if hit[i]:
            long_h[cand[i]] = True
    npend = pending.shape[0]
    if npend > 0:
        for h in range(nh):
            if a[h] < b[h]:
                key = a[h] * _KEY + b[h]
                j = np.searchsorted(pending, key)
                if j < npend and pending[j] == key:
                    long_h[h] = True
    holes = False
    for h in range(nh):
        if long_h[h]:
            if twin[h] < 0:
                holes = True
    if not holes:
        for h in range(nh):
            if long_h[h]:
                long_h[twin[h]] = True
    return long_h, holes



@nb.njit(**NUMBA_FLAGS)
def apply_splits(a, b, twin, longest, fids, wanted, long_h, nv, faces):
    """Split every terminal wanted edge 2-to-4 (see ``core.remesh._apply_splits``).

    Rows of ``faces`` are replaced in place.  Returns parents pa, pb (t,),
    the extra triangles (2t, 3) and the sorted keys of the long edges left
    unsplit; new vertex i gets index ``nv + i``.
    """
    nh = a.shape[0]
    is_longest = np.zeros(nh, np.bool_)
    for i in range(longest.shape[0]):
        is_longest[longest[i]] = True
    terminal = np.zeros(nh, np.bool_)
    n_term = 0
    for h in range(nh):
        g = twin[h]
        if wanted[h] and is_longest[h] and g >= 0 and is_longest[g]:
            terminal[h] = True
            n_term += 1
    new_id = np.full(nh, -1, np.int64)
    pa = np.empty(n_term, np.int64)
    pb = np.empty(n_term, np.int64)
    t = 0
    n_left = 0
    for h in range(nh):
        if a[h] < b[h]:
            if terminal[h]:
                new_id[h] = nv + t
                new_id[twin[h]] = nv + t
                pa[t] = a[h]
                pb[t] = b[h]
                t += 1
            elif long_h[h]:
                n_left += 1
    extra = np.empty((n_term, 3), np.int64)
    e = 0
    for h in range(nh):
        if terminal[h]:
            i = h // 3
            row = fids[i]
            m = new_id[h]
            vc = b[3 * i + (h % 3 + 1) % 3]
            faces[row, 0] = a[h]
            faces[row, 1] = m
            faces[row, 2] = vc
            extra[e, 0] = m
            extra[e, 1] = b[h]
            extra[e, 2] = vc
            e += 1
    pending = np.empty(n_left, np.int64)
    q = 0
    for h in range(nh):
        if a[h] < b[h] and long_h[h] and not terminal[h]:
            pending[q] = a[h] * _KEY + b[h]
            q += 1
    pending.sort()
    return pa[:t], pb[:t], extra, pending


@nb.njit(**NUMBA_FLAGS)
def short_refresh(vertices, faces, fids, active, touched, everything, value, ha, hb, hl, short_h):
    """(Re)compute the short-edge state of the half-edges of triangles ``fids`` (k,).

    Half-edge 3 i + j runs from corner j to corner j + 1 of ``faces[fids[i]]``;
    ha, hb, hl (3k,) hold its ends and current length, short_h (3k,) bool
    whether it is a candidate short edge (a < b, both ends active, shorter
    than the limit).  Only dead triangles (cleared) and, unless
    ``everything``, triangles with a vertex where ``touched`` is set are
    recomputed.  With ``value > 0`` the limit is that constant and the
    half-edges are decided here; otherwise they are returned, (p,) int64,
    for the caller to decide (``short_h`` left False for them).
    """
    k = fids.shape[0]
    cand = np.empty(3 * k, np.int64)
    p = 0
    for i in range(k):
        f = fids[i]
        if faces[f, 0] < 0:
            short_h[3 * i] = False
            short_h[3 * i + 1] = False
            short_h[3 * i + 2] = False
            continue
        if not everything and not (touched[faces[f, 0]] or touched[faces[f, 1]] or touched[faces[f, 2]]):
            continue
        for j in range(3):
            h = 3 * i + j
            u = faces[f, j]
            w = faces[f, (j + 1) % 3]
            short_h[h] = False
            if u < w and active[u] and active[w]:
                dx = vertices[w, 0] - vertices[u, 0]
                dy = vertices[w, 1] - vertices[u, 1]
                dz = vertices[w, 2] - vertices[u, 2]
                # Same summation order as numpy's einsum("ij,ij->i") on 3 columns.
                length = np.sqrt((dx * dx + dz * dz) + dy * dy)
                ha[h] = u
                hb[h] = w
                hl[h] = length
                if value > 0:
                    short_h[h] = length < value
                else:
                    cand[p] = h
                    p += 1
    return cand[:p]


@nb.njit(**NUMBA_FLAGS)
def edges_at(vertices, faces, fids, test):
    """Edges of the triangles ``fids`` with an end where ``test`` is set, each once.

    Returns a, b (c,) int64 with a < b and their current length (c,),
    computed exactly as in :func:`local_halfedges`.
    """
    k = fids.shape[0]
    a = np.empty(3 * k, np.int64)
    b = np.empty(3 * k, np.int64)
    length = np.empty(3 * k, np.float64)
    p = 0
    for i in range(k):
        f = fids[i]
        for j in range(3):
            u = faces[f, j]
            w = faces[f, (j + 1) % 3]
            if u < w and (test[u] or test[w]):
                s = 0.0
                for c in range(3):
                    d = vertices[w, c] - vertices[u, c]
                    s += d * d
                a[p] = u
                b[p] = w
                length[p] = np.sqrt(s)
                p += 1
    return a[:p], b[:p], length[:p]


@nb.njit(**NUMBA_FLAGS)
def mesh_arrays_ok(vertices, rest, faces):
    """True when every coordinate is finite and every index in 0 .. n - 1
    (C-contiguous inputs; branch-free sweeps)."""
    n = vertices.shape[0]
    v = vertices.ravel()
    r = rest.ravel()
    finite = True
    for i in range(v.shape[0]):
        # x - x is 0 for a finite x, NaN for NaN and inf.
        finite &= (v[i] - v[i] == 0.0) & (r[i] - r[i] == 0.0)
    f = faces.ravel()
    lo = f[0]
    hi = f[0]
    for i in range(f.shape[0]):
        lo = min(lo, f[i])
        hi = max(hi, f[i])
    return finite and lo >= 0 and hi < n


@nb.njit(**NUMBA_FLAGS)
def new_edges_ok_const(vertices, faces, offsets, vf, ca, cb, value):
    """(c,) bool: no edge from the midpoint of (ca[i], cb[i]) to a vertex of
    the triangles around its ends is longer than ``value``.

    Same arithmetic as ``core.remesh._new_edges_ok`` with a constant limit.
    """
    c = ca.shape[0]
    ok = np.ones(c, np.bool_)
    for i in range(c):
        a = ca[i]
        b = cb[i]
        mx = 0.5 * (vertices[a, 0] + vertices[b, 0])
        my = 0.5 * (vertices[a, 1] + vertices[b, 1])
        mz = 0.5 * (vertices[a, 2] + vertices[b, 2])
        for v in (a, b):
            for k in range(offsets[v], offsets[v + 1]):
                f = vf[k]
                for j in range(3):
                    u = faces[f, j]
                    if u == a or u == b:
                        continue
                    dx = vertices[u, 0] - mx
                    dy = vertices[u, 1] - my
                    dz = vertices[u, 2] - mz
                    if np.sqrt((dx * dx + dz * dz) + dy * dy) > value:
                        ok[i] = False
    return ok


@nb.njit(**NUMBA_FLAGS)
def ring_csr(faces, fids, ca, cb, n):
    """:func:`vertex_face_csr` of the triangles among ``fids`` around the
    vertices of the triangles around ca, cb: complete for those ends and
    their neighbours when ``fids`` holds every triangle around them."""
    seed = np.zeros(n, np.bool_)
    for i in range(ca.shape[0]):
        seed[ca[i]] = True
        seed[cb[i]] = True
    ring = np.zeros(n, np.bool_)
    for i in range(fids.shape[0]):
        f = fids[i]
        if faces[f, 0] < 0:
            continue
        if seed[faces[f, 0]] or seed[faces[f, 1]] or seed[faces[f, 2]]:
            ring[faces[f, 0]] = True
            ring[faces[f, 1]] = True
            ring[faces[f, 2]] = True
    sel = np.empty(fids.shape[0], np.int64)
    p = 0
    for i in range(fids.shape[0]):
        f = fids[i]
        if faces[f, 0] < 0:
            continue
        if ring[faces[f, 0]] or ring[faces[f, 1]] or ring[faces[f, 2]]:
            sel[p] = f
            p += 1
    return vertex_face_csr(faces, sel[:p], n)


@nb.njit(**NUMBA_FLAGS)
def compact_mesh_inplace(vertices, faces, rest, merged, removed):
    """Drop dead triangles and the ``removed`` vertices (k,) in one sweep.

    Writes into the leading rows of its (scratch) inputs and returns the row
    counts (n', m'), the new indices of the merged vertices (sorted) and
    old_to_new (n,) (-1 for removed).
    """
    n = vertices.shape[0]
    keep = np.ones(n, np.bool_)
    for i in range(removed.shape[0]):
        keep[removed[i]] = False
    old_to_new = np.empty(n, np.int64)
    p = 0
    n_merged = 0
    for v in range(n):
        if keep[v]:
            old_to_new[v] = p
            p += 1
            if merged[v]:
                n_merged += 1
        else:
            old_to_new[v] = -1
    mi = np.empty(n_merged, np.int64)
    q = 0
    for v in range(n):
        o = old_to_new[v]
        if o >= 0:
            if o != v:
                for c in range(3):
                    vertices[o, c] = vertices[v, c]
                    rest[o, c] = rest[v, c]
            if merged[v]:
                mi[q] = o
                q += 1
    q = 0
    for f in range(faces.shape[0]):
        if faces[f, 0] < 0:
            continue
        for j in range(3):
            faces[q, j] = old_to_new[faces[f, j]]
        q += 1
    return p, q, mi, old_to_new


@nb.njit(**NUMBA_FLAGS)
def place_unless_folding(vertices, faces, tri, new, exact, min_normal_cos, max_angle_cos, vmark):
    """Move vertices ``new`` (k,) to ``exact`` (k, 3) unless that folds a triangle.

    ``tri`` (t,) are the ids of every triangle around a new vertex.  A new
    vertex stays where it is (its edge midpoint) if one of its triangles
    would turn its normal by more than arccos(min_normal_cos) or get an angle
    whose cosine exceeds ``max_angle_cos``.  ``vmark`` is a zeroed uint8
    scratch array over the vertices (bits ``_IS_NEW`` and ``_KEEP``), left
    zeroed, so the work follows ``tri``, not the mesh.  Returns how many
    stayed.
    """
    t = tri.shape[0]
    before = np.empty((t, 3))
    for i in range(t):
        f = tri[i]
        before[i, 0], before[i, 1], before[i, 2] = _cross(vertices, faces[f, 0], faces[f, 1], faces[f, 2])
    mid = np.empty((new.shape[0], 3))
    for i in range(new.shape[0]):
        v = new[i]
        vmark[v] |= _IS_NEW
        for c in range(3):
            mid[i, c] = vertices[v, c]
            vertices[v, c] = exact[i, c]
    for i in range(t):
        f = tri[i]
        nx, ny, nz = _cross(vertices, faces[f, 0], faces[f, 1], faces[f, 2])
        bx, by, bz = before[i, 0], before[i, 1], before[i, 2]
        dot = nx * bx + ny * by + nz * bz
        lim = min_normal_cos * np.sqrt((nx * nx + ny * ny + nz * nz) * (bx * bx + by * by + bz * bz))
        if dot <= lim or _max_angle_cos(vertices, faces[f, 0], faces[f, 1], faces[f, 2]) > max_angle_cos:
            for j in range(3):
                if vmark[faces[f, j]] & _IS_NEW:
                    vmark[faces[f, j]] |= _KEEP
    stayed = 0
    for i in range(new.shape[0]):
        v = new[i]
        if vmark[v] & _KEEP:
            stayed += 1
            for c in range(3):
                vertices[v, c] = mid[i, c]
        vmark[v] &= ~(_IS_NEW | _KEEP)
    return stayed


_IS_NEW = 1       # ``place_unless_folding`` flags in ``vmark``
_KEEP = 2


@nb.njit(**NUMBA_FLAGS)
def band_limits(vertices, a, b, centre, rot, kind, params, coeffs, origin, spacing, R, fine, outside):
    """(k,) split limit of edges (a[i], b[i]): see ``core.remesh.BandLimit``."""
    out = np.empty(a.shape[0])
    inv_sp = 1.0 / spacing
    for i in range(a.shape[0]):
        p = a[i]
        q = b[i]
        dx = vertices[p, 0] - vertices[q, 0]
        dy = vertices[p, 1] - vertices[q, 1]
        dz = vertices[p, 2] - vertices[q, 2]
        length = np.sqrt(dx * dx + dy * dy + dz * dz)
        out[i] = outside
        if fine < length <= outside and _midpoint_in_band(vertices, p, q, centre, rot, kind, params,
                                                          coeffs, origin, inv_sp, R):
            out[i] = fine
    return out


# --------------------------------------------------------------------------
# In-place longest-edge bisection on a session's buffers (corner lists)
# --------------------------------------------------------------------------

@nb.njit(**NUMBA_FLAGS)
def _midpoint_in_band(V, a, b, centre, rot, kind, params, coeffs, sdf_origin, inv_sp, R):
    """Whether the midpoint of edge (a, b) lies in the tool's band ``|d| < R``.

    An edge of squared length l2 is too long (:func:`split_around`) when
    ``l2 > fine**2 and (l2 > outside**2 or _midpoint_in_band(...))``.  That
    test is written out where it is used: wrapped in an inlined function
    that takes the tool's arrays, it made the loops calling it fivefold
    slower, whether the distance was evaluated or not.
    """
    d = _tool_distance(0.5 * (V[a, 0] + V[b, 0]), 0.5 * (V[a, 1] + V[b, 1]), 0.5 * (V[a, 2] + V[b, 2]),
                       centre, rot, kind, params, coeffs, sdf_origin, inv_sp)
    return abs(d) < R


@nb.njit(inline="always", **NUMBA_FLAGS)
def _len2(V, a, b):
    dx = V[a, 0] - V[b, 0]
    dy = V[a, 1] - V[b, 1]
    dz = V[a, 2] - V[b, 2]
    return dx * dx + dy * dy + dz * dz


@nb.njit(inline="always", **NUMBA_FLAGS)
def _longest_corner(V, F, f):
    """Corner j whose half-edge (j -> j + 1) is face f's longest edge.

    Ties go to the larger (min, max) vertex pair, so both faces of an edge,
    and every visit, rank it alike: longest-edge paths cannot cycle.
    """
    best = -1
    bl = -1.0
    bk = -1
    for j in range(3):
        a = F[f, j]
        b = F[f, (j + 1) % 3]
        l2 = _len2(V, a, b)
        key = min(a, b) * 4294967296 + max(a, b)
        if l2 > bl or (l2 == bl and key > bk):
            best = j
            bl = l2
            bk = key
    return best


@nb.njit(inline="always", **NUMBA_FLAGS)
def _refile_corner(F, f, j, v, head, nxt, prv):
    _unlink_corner(3 * f + j, head, nxt, prv)
    F[f, j] = v
    _link_corner(F, f, j, head, nxt, prv)


#: Longest-edge paths longer than this are left for the next frame (each
#: step along a path is to a strictly longer edge, so real paths are short).
_LEPP_MAX = 4096


_NEAR = 8         # ``split_around``: a seed, or a vertex made by splitting an edge at one


@nb.njit(**NUMBA_FLAGS)
def split_around(V, Rr, F, nv, nf, head, nxt, prv, fvol, origin, vmark, seeds,
                 centre, rot, kind, params, coeffs, sdf_origin, spacing, R, fine, outside, max_splits):
    """Split every too-long edge around ``seeds`` by longest-edge bisection, in place.

    The edges of the faces around ``seeds`` (k,) and every edge a split
    creates are tested: an edge is too long above ``fine`` where its
    midpoint lies in the tool's band ``|d| < R``, above ``outside`` elsewhere.  A long edge is split
    once it is the longest edge of both its faces (a terminal edge, Rivara's
    longest-edge propagation path): the two faces are bisected through the
    new vertex, so no T-junction is ever made.  The new vertex is the
    midpoint of its edge, in current and in rest positions.  Rows and corner
    lists (``head``, ``nxt``, ``prv``), face volumes ``fvol`` about
    ``origin`` are updated in place; new vertices and faces are appended at
    ``nv`` / ``nf``.

    Only splits of edges with an end at a seed or at a vertex such a split
    made put their new edges back on the work list; the new vertex of a
    propagation step elsewhere does not.  Otherwise, where every edge is
    over the limit (a target refined unevenly), each split would feed the
    next across the whole mesh in one frame.  ``vmark`` is a uint8 scratch
    array of the vertex capacity whose ``_NEAR`` bits are clear; they are
    cleared again on return, except, when a buffer filled (``full``), on
    the new vertices that may still refine, so that the caller can go on
    from exactly those.

    Stops after ``max_splits`` splits or when a buffer is full.  Returns
    (nv, nf, splits, any long edge around the seeds, shortest edge length
    around the seeds before splitting, volume change, stopped early).
    """
    cap_v = V.shape[0]
    cap_f = F.shape[0]
    inv_sp = 1.0 / spacing
    fine2 = fine * fine
    outside2 = outside * outside
    # Long edges at the seeds, and the shortest there.  Each corner of a
    # seed looks at its outgoing half-edge: every edge with a seed end is
    # seen (from either end), and no edge without one can have changed.
    # Work lists are sized up front: an array grown inside the loops makes
    # numba reload and refcount it at every access.
    n_around = _corner_count(head, nxt, seeds)
    room = min(max_splits, cap_v - nv, (cap_f - nf) // 2)
    work = np.empty(2 * n_around + 8 * max(room, 0) + 8, np.int64)
    top = 0
    shortest = np.inf
    nv0 = nv
    for k in range(seeds.shape[0]):
        vmark[seeds[k]] |= _NEAR
    for k in range(seeds.shape[0]):
        c = head[seeds[k]]
        while c >= 0:
            f = c // 3
            j = c - 3 * f
            c = nxt[c]
            a = F[f, j]
            b = F[f, j + 1 if j < 2 else 0]
            l2 = _len2(V, a, b)
            if l2 < shortest:
                shortest = l2
            if l2 > fine2 and (l2 > outside2 or _midpoint_in_band(
                    V, a, b, centre, rot, kind, params, coeffs, sdf_origin, inv_sp, R)):
                work[top] = a
                work[top + 1] = b
                top += 2
    any_long = top > 0
    splits = 0
    delta = 0.0
    full = False
    path = np.empty(2 * _LEPP_MAX, np.int64)
    ox = origin[0]
    oy = origin[1]
    oz = origin[2]
    while top > 0 and not full:
        top -= 2
        a0 = work[top]
        b0 = work[top + 1]
        f1, j1, f2, j2 = _edge_faces(F, head, nxt, a0, b0)
        if f1 < 0 or f2 < 0:
            continue                      # split since it was listed
        l2 = _len2(V, a0, b0)
        if not (l2 > fine2 and (l2 > outside2 or _midpoint_in_band(
                V, a0, b0, centre, rot, kind, params, coeffs, sdf_origin, inv_sp, R))):
            continue
        path[0] = a0
        path[1] = b0
        ptop = 2
        while ptop > 0:
            u = path[ptop - 2]
            w = path[ptop - 1]
            f1, j1, f2, j2 = _edge_faces(F, head, nxt, u, w)
            if f1 < 0 or f2 < 0:
                ptop -= 2
                continue
            step = -1
            jl = _longest_corner(V, F, f1)
            if jl != j1:
                step = f1
            else:
                jl = _longest_corner(V, F, f2)
                if jl != j2:
                    step = f2
            if step >= 0:                 # walk on along the longest-edge path
                if ptop == path.shape[0]:
                    break                 # (never seen) leave this edge to the next frame
                path[ptop] = F[step, jl]
                path[ptop + 1] = F[step, (jl + 1) % 3]
                ptop += 2
                continue
            if splits >= max_splits or nv >= cap_v or nf + 2 > cap_f:
                full = True
                break
            # Terminal edge u-w: f1 = (u, w, c) and f2 = (w, u, d) become
            # (u, m, c), (m, w, c), (w, m, d), (m, u, d).
            c1 = F[f1, (j1 + 2) % 3]
            c2 = F[f2, (j2 + 2) % 3]
            m = nv
            nv += 1
            for q in range(3):
                V[m, q] = 0.5 * (V[u, q] + V[w, q])
                Rr[m, q] = 0.5 * (Rr[u, q] + Rr[w, q])
            head[m] = -1
            delta -= fvol[f1] + fvol[f2]
            _refile_corner(F, f1, (j1 + 1) % 3, m, head, nxt, prv)
            _refile_corner(F, f2, (j2 + 1) % 3, m, head, nxt, prv)
            g1 = nf
            g2 = nf + 1
            nf += 2
            F[g1, 0] = m
            F[g1, 1] = w
            F[g1, 2] = c1
            F[g2, 0] = m
            F[g2, 1] = u
            F[g2, 2] = c2
            for q in range(3):
                _link_corner(F, g1, q, head, nxt, prv)
                _link_corner(F, g2, q, head, nxt, prv)
            for g in (f1, f2, g1, g2):
                fvol[g] = _face_volume(V, F, g, ox, oy, oz)
                delta += fvol[g]
            splits += 1
            ptop -= 2
            if not ((vmark[u] | vmark[w]) & _NEAR):
                continue                  # a propagation step away from the seeds
            vmark[m] |= _NEAR
            # The four edges at m may still be too long.
            for e in range(4):
                o = u if e == 0 else (w if e == 1 else (c1 if e == 2 else c2))
                l2 = _len2(V, m, o)
                if l2 > fine2 and (l2 > outside2 or _midpoint_in_band(
                        V, m, o, centre, rot, kind, params, coeffs, sdf_origin, inv_sp, R)):
                    work[top] = m
                    work[top + 1] = o
                    top += 2
    for k in range(seeds.shape[0]):
        vmark[seeds[k]] &= ~_NEAR
    if not full:                          # (full: the caller goes on from the flagged ones)
        for m in range(nv0, nv):
            vmark[m] &= ~_NEAR
    return nv, nf, splits, any_long, np.sqrt(shortest), delta, full


# --------------------------------------------------------------------------
# In-place edge collapses on a session's buffers (corner lists)
# --------------------------------------------------------------------------

_ACTIVE = 1       # vertex flags in the ``vmark`` scratch array
_NEIGHBOUR = 2
_GONE = 4


@nb.njit(**NUMBA_FLAGS)
def _link_sound(F, head, nxt, vmark, a, b, c, d):
    """Link condition of edge (a, b) with opposite vertices c, d: a and b
    share no neighbour but c and d.  Each corner's next vertex lists a
    vertex's neighbours once each on a closed manifold."""
    k = head[a]
    while k >= 0:
        f = k // 3
        vmark[F[f, (k - 3 * f + 1) % 3]] |= _NEIGHBOUR
        k = nxt[k]
    ok = True
    k = head[b]
    while k >= 0:
        f = k // 3
        u = F[f, (k - 3 * f + 1) % 3]
        if u != a and u != c and u != d and (vmark[u] & _NEIGHBOUR):
            ok = False
        k = nxt[k]
    k = head[a]
    while k >= 0:
        f = k // 3
        vmark[F[f, (k - 3 * f + 1) % 3]] &= ~_NEIGHBOUR
        k = nxt[k]
    return ok


@nb.njit(**NUMBA_FLAGS)
def _ring_sound(V, F, head, nxt, v, other, mx, my, mz, cos_min, degenerate_rel):
    """Would the triangles around ``v`` (not on edge v-other) stay sound with v at m?

    See :func:`_triangle_stays_sound`; :func:`_ring_ok` is the same test
    over a vertex -> face table.
    """
    k = head[v]
    while k >= 0:
        f = k // 3
        k = nxt[k]
        i0, i1, i2 = F[f, 0], F[f, 1], F[f, 2]
        if i0 == other or i1 == other or i2 == other:
            continue
        if not _triangle_stays_sound(V, i0, i1, i2, v, mx, my, mz, cos_min, degenerate_rel):
            return False
    return True


@nb.njit(**NUMBA_FLAGS)
def _new_edges_short(V, F, head, nxt, v, mx, my, mz, centre, rot, kind, params, coeffs, sdf_origin,
                     inv_sp, R, fine2, outside2):
    """No edge from m to a neighbour of ``v`` would be too long (split test of :func:`split_around`)."""
    k = head[v]
    while k >= 0:
        f = k // 3
        u = F[f, (k - 3 * f + 1) % 3]
        k = nxt[k]
        dx = V[u, 0] - mx
        dy = V[u, 1] - my
        dz = V[u, 2] - mz
        l2 = dx * dx + dy * dy + dz * dz
        if l2 > fine2:
            if l2 > outside2:
                return False
            d = _tool_distance(0.5 * (V[u, 0] + mx), 0.5 * (V[u, 1] + my), 0.5 * (V[u, 2] + mz),
                               centre, rot, kind, params, coeffs, sdf_origin, inv_sp)
            if abs(d) < R:
                return False
    return True


@nb.njit(**NUMBA_FLAGS)
def _short_edges_at(V, F, head, nxt, vmark, verts, short2):
    """Edges (a < b, both active) at ``verts`` shorter than sqrt(short2), shortest first: (a, b)."""
    n = _corner_count(head, nxt, verts)
    ea = np.empty(n, np.int64)
    eb = np.empty(n, np.int64)
    el = np.empty(n)
    m = 0
    for k in range(verts.shape[0]):
        c = head[verts[k]]
        while c >= 0:
            f = c // 3
            j = c - 3 * f
            c = nxt[c]
            a = F[f, j]
            b = F[f, (j + 1) % 3]
            if a >= b or not (vmark[a] & _ACTIVE) or not (vmark[b] & _ACTIVE):
                continue
            l2 = _len2(V, a, b)
            if l2 < short2:
                ea[m] = a
                eb[m] = b
                el[m] = l2
                m += 1
    order = np.argsort(el[:m])
    return ea[order], eb[order]


@nb.njit(**NUMBA_FLAGS)
def collapse_around(V, Rr, F, nv, nf, head, nxt, prv, fvol, origin, vmark, seeds, short, cos_min,
                    degenerate_rel, centre, rot, kind, params, coeffs, sdf_origin, spacing, R, fine,
                    outside, max_rounds):
    """Collapse edges shorter than ``short`` between ``seeds`` (k,) vertices, in place.

    Candidates go shortest first, each checked against the mesh as it is
    then: the link condition, valences (every vertex keeps at least three
    neighbours), no surviving triangle around either end turning its normal
    by more than arccos(cos_min) or becoming degenerate, and no edge from
    the midpoint too long for :func:`split_around` (``fine``/``outside``),
    which would undo the collapse.  A collapse keeps the lower-index end at
    the midpoint (current and rest) and removes the other end and the two
    triangles on the edge.  Later rounds look at the edges around the
    merged vertices.  Dead rows are then filled with the last live rows and
    removed vertices with the last live vertices; corner lists and ``fvol``
    stay exact.  ``vmark`` is a zeroed uint8 scratch array of the vertex
    capacity, left zeroed.

    Returns (nv, nf, collapses, merged (t,) int64 renumbered, volume change).
    """
    inv_sp = 1.0 / spacing
    fine2 = fine * fine
    outside2 = outside * outside
    ox = origin[0]
    oy = origin[1]
    oz = origin[2]
    for k in range(seeds.shape[0]):
        vmark[seeds[k]] |= _ACTIVE
    dead = np.empty(2 * seeds.shape[0] + 2, np.int64)
    removed = np.empty(seeds.shape[0] + 1, np.int64)
    merged = np.empty(seeds.shape[0] + 1, np.int64)
    count = 0
    delta = 0.0
    verts = seeds
    for rnd in range(max_rounds):
        ca, cb = _short_edges_at(V, F, head, nxt, vmark, verts, short * short)
        first = count
        for i in range(ca.shape[0]):
            a = ca[i]
            b = cb[i]
            if (vmark[a] & _GONE) or (vmark[b] & _GONE):
                continue
            f1, j1, f2, j2 = _edge_faces(F, head, nxt, a, b)
            if f1 < 0 or f2 < 0 or _len2(V, a, b) >= short * short:
                continue
            c = F[f1, (j1 + 2) % 3]
            d = F[f2, (j2 + 2) % 3]
            if c == d:
                continue
            va = _valence(head, nxt, a)
            vb = _valence(head, nxt, b)
            if va + vb - 4 < 3 or _valence(head, nxt, c) < 4 or _valence(head, nxt, d) < 4:
                continue
            if not _link_sound(F, head, nxt, vmark, a, b, c, d):
                continue
            mx = 0.5 * (V[a, 0] + V[b, 0])
            my = 0.5 * (V[a, 1] + V[b, 1])
            mz = 0.5 * (V[a, 2] + V[b, 2])
            if not (_ring_sound(V, F, head, nxt, a, b, mx, my, mz, cos_min, degenerate_rel)
                    and _ring_sound(V, F, head, nxt, b, a, mx, my, mz, cos_min, degenerate_rel)):
                continue
            if not (_new_edges_short(V, F, head, nxt, a, mx, my, mz, centre, rot, kind, params, coeffs,
                                     sdf_origin, inv_sp, R, fine2, outside2)
                    and _new_edges_short(V, F, head, nxt, b, mx, my, mz, centre, rot, kind, params,
                                         coeffs, sdf_origin, inv_sp, R, fine2, outside2)):
                continue
            keep = min(a, b)
            gone = max(a, b)
            V[keep, 0] = mx
            V[keep, 1] = my
            V[keep, 2] = mz
            for q in range(3):
                Rr[keep, q] = 0.5 * (Rr[a, q] + Rr[b, q])
            for r in (f1, f2):
                delta -= fvol[r]
                fvol[r] = 0.0
                for q in range(3):
                    _unlink_corner(3 * r + q, head, nxt, prv)
                    F[r, q] = -1
                dead[2 * count + (0 if r == f1 else 1)] = r
            k = head[gone]
            while k >= 0:
                nk = nxt[k]
                f = k // 3
                j = k - 3 * f
                _unlink_corner(k, head, nxt, prv)
                F[f, j] = keep
                _link_corner(F, f, j, head, nxt, prv)
                k = nk
            k = head[keep]
            while k >= 0:
                f = k // 3
                k = nxt[k]
                delta -= fvol[f]
                fvol[f] = _face_volume(V, F, f, ox, oy, oz)
                delta += fvol[f]
            vmark[gone] = _GONE
            removed[count] = gone
            merged[count] = keep
            count += 1
        if count == first:
            break
        verts = merged[first:count].copy()
    for k in range(seeds.shape[0]):
        vmark[seeds[k]] &= ~_ACTIVE
    # Compact the faces: each dead row takes the last live row.
    deads = np.sort(dead[:2 * count])
    m = nf
    for i in range(deads.shape[0]):
        dr = deads[i]
        while m > 0 and F[m - 1, 0] < 0:
            m -= 1
        if dr >= m:
            break
        last = m - 1
        for q in range(3):
            _unlink_corner(3 * last + q, head, nxt, prv)
            F[dr, q] = F[last, q]
            F[last, q] = -1
        for q in range(3):
            _link_corner(F, dr, q, head, nxt, prv)
        fvol[dr] = fvol[last]
        fvol[last] = 0.0
        m -= 1
    while m > 0 and F[m - 1, 0] < 0:
        m -= 1
    # Keep the merged vertices that survived, then compact the vertices.
    out = np.empty(count, np.int64)
    t = 0
    for i in range(count):
        if not (vmark[merged[i]] & _GONE):
            out[t] = merged[i]
            t += 1
    out = out[:t]
    gone_sorted = np.sort(removed[:count])
    n = nv
    for i in range(gone_sorted.shape[0]):
        h = gone_sorted[i]
        while n > 0 and (vmark[n - 1] & _GONE):
            n -= 1
        if h >= n:
            break
        last = n - 1
        for q in range(3):
            V[h, q] = V[last, q]
            Rr[h, q] = Rr[last, q]
        k = head[last]
        head[h] = k
        if k >= 0:
            prv[k] = -(h + 1)
        while k >= 0:
            F[k // 3, k % 3] = h
            k = nxt[k]
        head[last] = -1
        vmark[h] = 0
        vmark[last] = _GONE
        for q in range(t):
            if out[q] == last:
                out[q] = h
        n -= 1
    while n > 0 and (vmark[n - 1] & _GONE):
        n -= 1
    for v in range(n, nv):
        vmark[v] = 0
    return n, m, count, out, delta
