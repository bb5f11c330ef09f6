"""numba kernels of the corner lists of :class:`curlsculpt.core.sculpt.editable.EditableMesh`: vertex ->
corner lists kept under edits, the faces around vertices, an edge's two faces, and the per-face volumes
updated over edited rows.  Private: they check nothing.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from curlsculpt.core.constants import NUMBA_FLAGS
from curlsculpt.core.geometry.kernel_primitives import corners_by_vertex, face_volume


@nb.njit(**NUMBA_FLAGS)
def build_corner_lists(faces, n_vertices, head, nxt, prv):
    """Fill ``head`` (>= n,), ``nxt``, ``prv`` (>= 3m,) for ``faces`` (m, 3).

    A counting sort of the corners by vertex, then each vertex's run is
    chained in ascending corner order.
    """
    start, order = corners_by_vertex(faces, n_vertices)
    for v in range(n_vertices):
        lo = start[v]
        hi = start[v + 1]
        if lo == hi:
            head[v] = -1
            continue
        head[v] = order[lo]
        prv[order[lo]] = -(v + 1)
        for q in range(lo, hi - 1):
            nxt[order[q]] = order[q + 1]
            prv[order[q + 1]] = order[q]
        nxt[order[hi - 1]] = -1


@nb.njit(inline="always", **NUMBA_FLAGS)
def _link_corner(faces, f, j, head, nxt, prv):
    c = 3 * f + j
    v = faces[f, j]
    h = head[v]
    nxt[c] = h
    prv[c] = -(v + 1)
    if h >= 0:
        prv[h] = c
    head[v] = c


@nb.njit(inline="always", **NUMBA_FLAGS)
def _unlink_corner(c, head, nxt, prv):
    p = prv[c]
    q = nxt[c]
    if p >= 0:
        nxt[p] = q
    else:
        head[-p - 1] = q
    if q >= 0:
        prv[q] = p


@nb.njit(**NUMBA_FLAGS)
def relink_rows(faces, rows, m_old, head, nxt, prv):
    """Re-file the corners of face ``rows`` (unique, (k,)) after their rows changed.

    Rows below ``m_old`` were filed before (under their old vertices) and
    are unlinked first; rows from ``m_old`` on are new.  ``head`` of every
    new vertex must be -1 beforehand.
    """
    for i in range(rows.shape[0]):
        f = rows[i]
        for j in range(3):
            if f < m_old:
                _unlink_corner(3 * f + j, head, nxt, prv)
            _link_corner(faces, f, j, head, nxt, prv)


@nb.njit(**NUMBA_FLAGS)
def _corner_count_from(head, nxt, verts, nv0):
    """Corners of the vertices of ``verts`` (k,) int64 that are ``nv0`` or above (0: of all of them)."""
    total = 0
    for k in range(verts.shape[0]):
        if verts[k] < nv0:
            continue
        c = head[verts[k]]
        while c >= 0:
            total += 1
            c = nxt[c]
    return total


@nb.njit(**NUMBA_FLAGS)
def faces_around(head, nxt, vertices_index, mark):
    """Unique ids (unsorted) of the faces incident on the given vertices.

    ``mark`` is an (m,) uint8 scratch array of zeros, left zeroed.  Sort
    outside with ``np.sort`` if needed.  (The output is sized up front by
    ``mark``, which has a row per face id: growing it inside the loop makes
    numba reload and refcount the array every iteration, ten times slower,
    and a first walk to count the corners cost a third of the call.)
    """
    out = np.empty(mark.shape[0], np.int64)
    nt = 0
    for k in range(vertices_index.shape[0]):
        c = head[vertices_index[k]]
        while c >= 0:
            f = c // 3
            if mark[f] == 0:
                mark[f] = 1
                out[nt] = f
                nt += 1
            c = nxt[c]
    for k in range(nt):
        mark[out[k]] = 0
    return out[:nt]


@nb.njit(**NUMBA_FLAGS)
def rows_volume_delta(vertices, faces, origin, rows, fvol):
    """Recompute ``fvol`` on face ``rows`` (unique); returns the change of their sum.

    ``fvol`` entries of rows that did not exist before must be zero.
    """
    delta = 0.0
    for k in range(rows.shape[0]):
        f = rows[k]
        new = face_volume(vertices, faces, f, origin[0], origin[1], origin[2])
        delta += new - fvol[f]
        fvol[f] = new
    return delta


@nb.njit(**NUMBA_FLAGS)
def update_face_volumes(vertices, faces, origin, head, nxt, moved, fvol, mark):
    """Recompute ``fvol`` for faces around ``moved`` vertices; returns the change.

    ``mark`` is an (m,) uint8 scratch array of zeros, left zeroed.
    """
    return rows_volume_delta(vertices, faces, origin, faces_around(head, nxt, moved, mark), fvol)


_MOVED = 16      # ``update_face_volumes_in_pass``'s flag in a vertex scratch array


@nb.njit(**NUMBA_FLAGS)
def update_face_volumes_in_pass(vertices, faces, origin, moved, fvol, vmark):
    """:func:`update_face_volumes` by one pass over the faces, for when ``moved`` is much of the mesh.

    The faces with a vertex in ``moved`` are found by flagging the vertices
    (bit ``_MOVED`` of the uint8 scratch array ``vmark``, clear before and
    after) and reading the face rows in order: sequential reads instead of
    a walk of the corner lists.  The same faces get the same volumes; the
    change is summed in face order, so it may differ from
    :func:`update_face_volumes` in the last bits.
    """
    for k in range(moved.shape[0]):
        vmark[moved[k]] |= _MOVED
    ox = origin[0]
    oy = origin[1]
    oz = origin[2]
    delta = 0.0
    for f in range(faces.shape[0]):
        if (vmark[faces[f, 0]] | vmark[faces[f, 1]] | vmark[faces[f, 2]]) & _MOVED:
            new = face_volume(vertices, faces, f, ox, oy, oz)
            delta += new - fvol[f]
            fvol[f] = new
    for k in range(moved.shape[0]):
        vmark[moved[k]] &= ~_MOVED
    return delta


@nb.njit(**NUMBA_FLAGS)
def _valence(head, nxt, v):
    n = 0
    c = head[v]
    while c >= 0:
        n += 1
        c = nxt[c]
    return n


@nb.njit(**NUMBA_FLAGS)
def _has_edge(faces, head, nxt, p, q):
    c = head[p]
    while c >= 0:
        f = c // 3
        if faces[f, 0] == q or faces[f, 1] == q or faces[f, 2] == q:
            return True
        c = nxt[c]
    return False


@nb.njit(inline="always", **NUMBA_FLAGS)
def _edge_faces(F, head, nxt, a, b):
    """(f1, j1, f2, j2): the face with half-edge a->b (a at corner j1) and the
    face with b->a (b at corner j2); -1 where there is none."""
    f1 = -1
    j1 = -1
    f2 = -1
    j2 = -1
    c = head[a]
    while c >= 0:
        f = c // 3
        j = c % 3
        if F[f, (j + 1) % 3] == b:
            f1 = f
            j1 = j
        elif F[f, (j + 2) % 3] == b:
            f2 = f
            j2 = (j + 2) % 3
        c = nxt[c]
    return f1, j1, f2, j2


@nb.njit(inline="always", **NUMBA_FLAGS)
def _twin(F, head, nxt, a, b):
    """(f, j): the face with half-edge a -> b (a at corner j), -1 where there is none.

    :func:`_edge_faces`'s f1, j1, stopping at it (one on a manifold).
    """
    c = head[a]
    while c >= 0:
        f = c // 3
        j = c - 3 * f
        if F[f, j + 1 if j < 2 else 0] == b:
            return f, j
        c = nxt[c]
    return -1, -1
