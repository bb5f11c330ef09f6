"""numba kernels of :mod:`curlsculpt.app.render_chunks`: which render chunks a frame touched, and their faces.

A large target is drawn as up to 64 chunks (as Blender's PBVH keeps
nodes): each face belongs to one chunk (``fchunk``), the chunk of the grid
cell its centroid fell in when its row was last written, and each vertex
carries a bitmask ``vmask`` (uint64) with a bit set for every chunk one of
its faces belongs to (a superset: bits are added, never removed, until the
next full build).  From one frame to the next:

* :func:`diff_mesh` compares the mesh with the copy kept of the last frame
  (one pass over the vertices and one over the faces, memory in order) and
  returns the chunks whose drawing changed: those with a vertex that moved
  or lies on a face that moved, and those a face row left or joined.
* :func:`gather_faces` lists, for each of those chunks, its own faces and
  the faces around their vertices (the halo), in ascending face order, so
  that the crease split of the chunk sees every face around each of its
  vertices, in the order the whole mesh's split sees them: its render
  vertices' normals are the whole mesh's, bit for bit.
* :func:`local_mesh` numbers the gathered faces' vertices locally.

Each has a numpy reference (``*_reference``) beside it; tests/test_render_chunks.py
checks they agree.  Private: they check nothing.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from curlsculpt.core.constants import NUMBA_FLAGS

#: The most chunks: one bit each in a uint64 mask.
MAX_CHUNKS = 64


@nb.njit(inline="always", **NUMBA_FLAGS)
def _cell(vertices, a, b, c, lo, inv_h, dims):
    """Linear grid cell of the centroid of vertices a, b, c (clamped to the grid)."""
    k = 0
    for q in range(3):
        x = (vertices[a, q] + vertices[b, q] + vertices[c, q]) / 3.0
        i = int(np.floor((x - lo[q]) * inv_h))
        if i < 0:
            i = 0
        if i >= dims[q]:
            i = dims[q] - 1
        k = k * dims[q] + i
    return k


@nb.njit(**NUMBA_FLAGS)
def assign_faces(vertices, faces, lo, inv_h, dims, fchunk, vmask):
    """Put every face in the chunk of its centroid's cell (``fchunk`` (>= m,) int16) and set ``vmask`` (>= n,)
    uint64 from scratch; returns the mask of chunks with faces."""
    n = vertices.shape[0]
    for v in range(n):
        vmask[v] = 0
    used = np.uint64(0)
    for f in range(faces.shape[0]):
        a, b, c = faces[f, 0], faces[f, 1], faces[f, 2]
        k = _cell(vertices, a, b, c, lo, inv_h, dims)
        fchunk[f] = k
        bit = np.uint64(1) << np.uint64(k)
        vmask[a] |= bit
        vmask[b] |= bit
        vmask[c] |= bit
        used |= bit
    return used


@nb.njit(**NUMBA_FLAGS)
def diff_mesh(vertices, faces, seen_v, seen_f, n_seen, m_seen, fchunk, vmask, lo, inv_h, dims, moved):
    """The chunks whose drawing changed since ``seen_v`` (>= n, 3) and ``seen_f`` (>= m, 3), of which the first
    ``n_seen`` and ``m_seen`` rows hold the last frame, and those of them whose faces changed: two uint64
    masks (dirty, regather).  Both copies are brought up to date.

    A vertex moved when its row differs or is new (``moved``, uint8 >= n, is
    written; a new vertex's ``vmask`` starts at 0).  A face whose row is
    unchanged dirties the chunks of its vertices when one of them moved (its
    normal changed, hence theirs).  A face whose row changed or is new
    dirties, and makes gather again, the chunks of its old vertices and its
    old chunk; it then moves to the chunk of its centroid's cell, whose bit
    its new vertices take, and does the same to theirs.  The rows past
    ``m`` do what the changed rows do.
    """
    n = vertices.shape[0]
    m = faces.shape[0]
    for v in range(n):
        if v >= n_seen:
            moved[v] = 1
            vmask[v] = 0
        elif vertices[v, 0] != seen_v[v, 0] or vertices[v, 1] != seen_v[v, 1] or vertices[v, 2] != seen_v[v, 2]:
            moved[v] = 1
        else:
            moved[v] = 0
            continue
        seen_v[v, 0] = vertices[v, 0]
        seen_v[v, 1] = vertices[v, 1]
        seen_v[v, 2] = vertices[v, 2]
    dirty = np.uint64(0)
    regather = np.uint64(0)
    one = np.uint64(1)
    for f in range(m):
        a, b, c = faces[f, 0], faces[f, 1], faces[f, 2]
        if f < m_seen and a == seen_f[f, 0] and b == seen_f[f, 1] and c == seen_f[f, 2]:
            if moved[a] | moved[b] | moved[c]:
                dirty |= vmask[a] | vmask[b] | vmask[c]
            continue
        if f < m_seen:
            regather |= (one << np.uint64(fchunk[f])) | vmask[seen_f[f, 0]] | vmask[seen_f[f, 1]] \
                | vmask[seen_f[f, 2]]
        k = _cell(vertices, a, b, c, lo, inv_h, dims)
        fchunk[f] = k
        bit = one << np.uint64(k)
        vmask[a] |= bit
        vmask[b] |= bit
        vmask[c] |= bit
        regather |= vmask[a] | vmask[b] | vmask[c]
        seen_f[f, 0] = a
        seen_f[f, 1] = b
        seen_f[f, 2] = c
    for f in range(m, m_seen):
        regather |= (one << np.uint64(fchunk[f])) | vmask[seen_f[f, 0]] | vmask[seen_f[f, 1]] | vmask[seen_f[f, 2]]
    return dirty | regather, regather


@nb.njit(**NUMBA_FLAGS)
def gather_faces(faces, fchunk, vmask, chunks, start, members, core):
    """The faces of each chunk in ``chunks`` (k,) and the faces around their vertices, ascending.

    Chunk ``chunks[i]``'s faces are ``members[start[i]:start[i + 1]]``
    (``start`` (k + 1,) int64 is written; ``members`` int64 and ``core``
    uint8 must hold them all: call with ``start[k]`` from
    :func:`count_faces`); ``core`` says which are the chunk's own.
    """
    k = chunks.shape[0]
    fill = start[:k].copy()
    one = np.uint64(1)
    want = np.uint64(0)
    for i in range(k):
        want |= one << np.uint64(chunks[i])
    for f in range(faces.shape[0]):
        bits = (vmask[faces[f, 0]] | vmask[faces[f, 1]] | vmask[faces[f, 2]]) & want
        if bits == 0:
            continue
        for i in range(k):
            if (bits >> np.uint64(chunks[i])) & one:
                j = fill[i]
                members[j] = f
                core[j] = 1 if fchunk[f] == chunks[i] else 0
                fill[i] = j + 1


@nb.njit(**NUMBA_FLAGS)
def count_faces(faces, vmask, chunks, start):
    """Fill ``start`` (k + 1,) int64 with the offsets :func:`gather_faces` writes at (``start[k]``: the total)."""
    k = chunks.shape[0]
    counts = np.zeros(k, np.int64)
    one = np.uint64(1)
    want = np.uint64(0)
    for i in range(k):
        want |= one << np.uint64(chunks[i])
    for f in range(faces.shape[0]):
        bits = (vmask[faces[f, 0]] | vmask[faces[f, 1]] | vmask[faces[f, 2]]) & want
        if bits == 0:
            continue
        for i in range(k):
            if (bits >> np.uint64(chunks[i])) & one:
                counts[i] += 1
    start[0] = 0
    for i in range(k):
        start[i + 1] = start[i] + counts[i]


@nb.njit(**NUMBA_FLAGS)
def local_mesh(vertices, faces, members, core, gmap, lvertices, lfaces, lsrc):
    """The faces ``members`` (t,) on vertices numbered locally: first those of the faces ``core`` (t,) marks,
    in order of first use, then the others'; returns (their number, the core faces' vertices' number).

    Writes ``lfaces`` (>= t, 3) int64, ``lvertices`` (>= the count, 3) and
    ``lsrc`` (>= the count,) int64, the whole mesh's vertex of each local one.
    ``gmap`` (int64, >= n) is all -1 and left so.
    """
    nl = 0
    n_core = 0
    for rnd in range(2):
        for i in range(members.shape[0]):
            if (core[i] != 0) != (rnd == 0):
                continue
            f = members[i]
            for j in range(3):
                v = faces[f, j]
                u = gmap[v]
                if u < 0:
                    u = nl
                    gmap[v] = u
                    lsrc[u] = v
                    lvertices[u, 0] = vertices[v, 0]
                    lvertices[u, 1] = vertices[v, 1]
                    lvertices[u, 2] = vertices[v, 2]
                    nl += 1
                lfaces[i, j] = u
        if rnd == 0:
            n_core = nl
    for u in range(nl):
        gmap[lsrc[u]] = -1
    return nl, n_core


@nb.njit(**NUMBA_FLAGS)
def core_cells(conn, core, out):
    """Copy the render faces (rows of ``conn``, flattened (>= 3 t,) int32) where ``core`` (t,) is set into
    ``out`` (flattened int32); returns how many."""
    k = 0
    for i in range(core.shape[0]):
        if core[i]:
            out[3 * k] = conn[3 * i]
            out[3 * k + 1] = conn[3 * i + 1]
            out[3 * k + 2] = conn[3 * i + 2]
            k += 1
    return k


# ---------------------------------------------------------------------------- numpy references

def cells_reference(vertices, faces, lo, inv_h, dims) -> np.ndarray:
    """(m,) int64: the grid cell of each face's centroid, as :func:`_cell`."""
    centroid = vertices[faces].sum(axis=1) / 3.0
    i = np.clip(np.floor((centroid - lo) * inv_h).astype(np.int64), 0, np.asarray(dims) - 1)
    return (i[:, 0] * dims[1] + i[:, 1]) * dims[2] + i[:, 2]


def vmask_reference(faces, fchunk, n) -> np.ndarray:
    """(n,) uint64: for each vertex the bits of its faces' chunks (what :func:`assign_faces` writes)."""
    vmask = np.zeros(n, np.uint64)
    bits = np.left_shift(np.uint64(1), np.asarray(fchunk, np.uint64))
    for j in range(3):
        np.bitwise_or.at(vmask, faces[:, j], bits)
    return vmask


def gather_reference(faces, fchunk, vmask, chunk) -> tuple[np.ndarray, np.ndarray]:
    """(members, core) of one chunk, as :func:`gather_faces` lists them."""
    bit = np.uint64(1) << np.uint64(chunk)
    hit = ((vmask[faces[:, 0]] | vmask[faces[:, 1]] | vmask[faces[:, 2]]) & bit) != 0
    members = np.flatnonzero(hit)
    return members, (np.asarray(fchunk)[members] == chunk).astype(np.uint8)


def local_mesh_reference(faces, members, core) -> tuple[np.ndarray, np.ndarray, int]:
    """(lsrc, lfaces, core vertices) of :func:`local_mesh`: the core faces' vertices first, each in order of
    first use."""
    core = np.asarray(core, bool)
    order = [faces[members[core]].ravel(), faces[members[~core]].ravel()]
    corners = np.concatenate(order)
    _, first = np.unique(corners, return_index=True)
    lsrc = corners[np.sort(first)]
    n_core = len(np.unique(order[0]))
    local = np.empty(int(faces.max()) + 1 if len(faces) else 0, np.int64)
    local[lsrc] = np.arange(len(lsrc))
    return lsrc, local[faces[members]], n_core
