"""numba kernels of :mod:`curlsculpt.core.geometry.remesh` (the array remeshing functions).  Private: they
check nothing.

They assume a closed, consistently oriented 2-manifold, so that the number of
triangles around a vertex equals its number of neighbours (its valence).
"""
from __future__ import annotations

import numba as nb
import numpy as np

from curlsculpt.core.constants import NUMBA_FLAGS
from curlsculpt.core.geometry._kernels import _triangle_stays_sound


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


_KEY = np.int64(1) << 32      # edge key, as geometry.remesh._KEY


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
    """Split every terminal wanted edge 2-to-4 (see ``geometry.remesh._apply_splits``).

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

    Same arithmetic as ``geometry.remesh._new_edges_ok`` with a constant limit.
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
