"""numba kernels of :class:`curlsculpt.core.sculpt.effect_stroke.EffectStroke`: the split of the edges an
effect stretched, in place on an editable mesh's buffers (:class:`curlsculpt.core.sculpt.editable.EditableMesh`).
Private: they check nothing.

An effect is passed as in :mod:`curlsculpt.core.flow.effect_flow_kernels`.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from curlsculpt.core.constants import NUMBA_FLAGS
from curlsculpt.core.flow.effect_flow_kernels import flow_row
from curlsculpt.core.flow.field_arrays import EffectParams
from curlsculpt.core.geometry._kernels import _face_volume
from curlsculpt.core.sculpt._kernels import _edge_faces
from curlsculpt.core.sculpt._remesh_kernels import _LEPP_MAX, _bisect_terminal, _walk_to_terminal


@nb.njit(inline="always", **NUMBA_FLAGS)
def _too_long(V, Rr, a, b, split2, ratio2):
    """Edge (a, b) is longer than sqrt(split2) and (ratio2 > 0) than sqrt(ratio2) times its rest length."""
    dx = V[a, 0] - V[b, 0]
    dy = V[a, 1] - V[b, 1]
    dz = V[a, 2] - V[b, 2]
    l2 = dx * dx + dy * dy + dz * dz
    if l2 <= split2:
        return False
    if ratio2 <= 0.0:
        return True
    ex = Rr[a, 0] - Rr[b, 0]
    ey = Rr[a, 1] - Rr[b, 1]
    ez = Rr[a, 2] - Rr[b, 2]
    return l2 > ratio2 * (ex * ex + ey * ey + ez * ez)


@nb.njit(**NUMBA_FLAGS)
def split_stretched(mesh, nv, nf, moving, split2, ratio2, ax, ay, az, ox, oy, oz, kind, lo, hi, ramp, kt,
                    max_splits):
    """Split, by longest-edge bisection, every edge with a moving end that :func:`_too_long` finds too long.

    Every edge of the mesh with an end where ``moving`` is set is tested,
    then the four edges at each new vertex.  A long edge is split once it is
    the longest edge of both its faces (Rivara's longest-edge propagation
    path), so no T-junction is made.  The new vertex gets the midpoint of
    its edge's rest positions and, at once, that point's exact flow (so
    later length tests see the deformed surface).  Rows, corner lists and
    face volumes of ``mesh`` (an ``EditBuffers``) are updated in place; new
    vertices and faces are appended at ``nv`` / ``nf``; ``moving`` (of the
    vertex capacity) is set for the new vertices.

    Stops after ``max_splits`` splits or when a buffer is full.  Returns
    (nv, nf, splits, stopped early).
    """
    V, Rr, F, head, nxt, prv = mesh.vertices, mesh.rest, mesh.faces, mesh.head, mesh.nxt, mesh.prv
    fvol, origin = mesh.fvol, mesh.origin
    cap_v = V.shape[0]
    cap_f = F.shape[0]
    room = min(max_splits, cap_v - nv, (cap_f - nf) // 2)
    # Each edge once (a < b: on a closed manifold its other half-edge runs b -> a).
    # The work list is sized for every edge up front, one scan of the faces.
    work = np.empty(3 * nf + 8 * max(room, 0) + 8, np.int64)
    top = 0
    for f in range(nf):
        for j in range(3):
            a = F[f, j]
            b = F[f, j + 1 if j < 2 else 0]
            if a < b and (moving[a] or moving[b]) and _too_long(V, Rr, a, b, split2, ratio2):
                work[top] = a
                work[top + 1] = b
                top += 2
    splits = 0
    full = False
    path = np.empty(2 * _LEPP_MAX, np.int64)
    px = origin[0]
    py = origin[1]
    pz = origin[2]
    while top > 0 and not full:
        top -= 2
        a0 = work[top]
        b0 = work[top + 1]
        f1, j1, f2, j2 = _edge_faces(F, head, nxt, a0, b0)
        if f1 < 0 or f2 < 0 or not _too_long(V, Rr, a0, b0, split2, ratio2):
            continue                      # split since it was listed, or no longer long
        path[0] = a0
        path[1] = b0
        ptop = 2
        while True:
            ptop, f1, j1, f2, j2 = _walk_to_terminal(V, F, head, nxt, path, ptop)
            if ptop <= 0:
                break                     # done, or a path too long: left to the next step
            if splits >= max_splits or nv >= cap_v or nf + 2 > cap_f:
                full = True
                break
            u = path[ptop - 2]
            w = path[ptop - 1]
            m = nv
            nv += 1
            for q in range(3):
                Rr[m, q] = 0.5 * (Rr[u, q] + Rr[w, q])
            moving[m] = 1 if flow_row(Rr, m, V, m, EffectParams(ax, ay, az, ox, oy, oz, kind, lo, hi, ramp, kt)) else 0
            c1, c2 = _bisect_terminal(F, head, nxt, prv, f1, j1, f2, j2, u, w, m, nf)
            g1 = nf
            g2 = nf + 1
            nf += 2
            for g in (f1, f2, g1, g2):
                fvol[g] = _face_volume(V, F, g, px, py, pz)
            splits += 1
            ptop -= 2
            for e in range(4):            # the four edges at m may still be too long
                o = u if e == 0 else (w if e == 1 else (c1 if e == 2 else c2))
                if _too_long(V, Rr, m, o, split2, ratio2):
                    work[top] = m
                    work[top + 1] = o
                    top += 2
    return nv, nf, splits, full


@nb.njit(**NUMBA_FLAGS)
def short_edge_ends(V, F, first, short2, mark):
    """Sorted ends (k,) of the edges between vertices ``>= first`` shorter than sqrt(short2).

    One pass over the face rows (contiguous), where walking the corner lists
    of every vertex from ``first`` on costs a cache miss a corner.  ``mark``
    is a zeroed uint8 scratch array over the vertices, left zeroed.
    """
    k = 0
    for f in range(F.shape[0]):
        for j in range(3):
            a = F[f, j]
            b = F[f, j + 1 if j < 2 else 0]
            if a < b and a >= first:
                dx = V[a, 0] - V[b, 0]
                dy = V[a, 1] - V[b, 1]
                dz = V[a, 2] - V[b, 2]
                if dx * dx + dy * dy + dz * dz < short2:
                    if not mark[a]:
                        mark[a] = 1
                        k += 1
                    if not mark[b]:
                        mark[b] = 1
                        k += 1
    out = np.empty(k, np.int64)
    t = 0
    for v in range(first, V.shape[0]):
        if mark[v]:
            mark[v] = 0
            out[t] = v
            t += 1
            if t == k:
                break
    return out
