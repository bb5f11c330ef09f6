"""numba kernels of :mod:`curlsculpt.app.render_chunks`: which render chunks a frame touched, and their faces.

A large target is drawn as up to 64 chunks (as Blender's PBVH keeps
nodes): each face belongs to one chunk (``fchunk``), the one its centroid
fell in when its row was last written, and each vertex
carries a bitmask ``vmask`` (uint64) with a bit set for every chunk one of
its faces belongs to (a superset: bits are added, never removed, until the
next full build).  From one frame to the next:

* The chunks are runs of the Morton order of the faces' centroids, cut
  into equal counts when the target is set (:func:`_cell`): compact in
  space, each about as large as the others.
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
def _spread(q):
    """The 10 bits of ``q`` spread to every third bit (a Morton code's interleave)."""
    q &= 0x3FF
    q = (q | (q << 16)) & 0x030000FF
    q = (q | (q << 8)) & 0x0300F00F
    q = (q | (q << 4)) & 0x030C30C3
    q = (q | (q << 2)) & 0x09249249
    return q


@nb.njit(inline="always", **NUMBA_FLAGS)
def _code(vertices, a, b, c, lo, scale):
    """Morton code (30 bits) of the centroid of vertices a, b, c on a 1024^3 lattice from ``lo`` at ``scale``."""
    code = 0
    for q in range(3):
        x = (vertices[a, q] + vertices[b, q] + vertices[c, q]) / 3.0
        i = int(np.floor((x - lo[q]) * scale))
        if i < 0:
            i = 0
        if i > 1023:
            i = 1023
        code |= _spread(i) << (2 - q)
    return code


@nb.njit(inline="always", **NUMBA_FLAGS)
def _cell(vertices, a, b, c, lo, scale, cuts):
    """The chunk of a face (vertices a, b, c): how many of the sorted Morton codes ``cuts`` its centroid's
    code reaches (the chunks are runs of the Morton order)."""
    code = _code(vertices, a, b, c, lo, scale)
    lo_i = 0
    hi_i = cuts.shape[0]
    while lo_i < hi_i:
        mid = (lo_i + hi_i) // 2
        if cuts[mid] <= code:
            lo_i = mid + 1
        else:
            hi_i = mid
    return lo_i


@nb.njit(inline="always", **NUMBA_FLAGS)
def _join(vmask, a, b, c):
    """The lowest chunk every vertex of a, b, c with a chunk is in, or -1 when they share none (or have none)."""
    both = ~np.uint64(0)
    seen = False
    for v in (a, b, c):
        if vmask[v] != np.uint64(0):
            both &= vmask[v]
            seen = True
    if not seen or both == np.uint64(0):
        return -1
    k = 0
    while ((both >> np.uint64(k)) & np.uint64(1)) == np.uint64(0):
        k += 1
    return k


@nb.njit(**NUMBA_FLAGS)
def assign_faces(vertices, faces, lo, scale, cuts, fchunk, vmask):
    """Put every face in its chunk (``fchunk`` (>= m,) int16: :func:`_cell`) and set ``vmask`` (>= n,) uint64
    from scratch; returns the mask of chunks with faces."""
    n = vertices.shape[0]
    for v in range(n):
        vmask[v] = 0
    used = np.uint64(0)
    for f in range(faces.shape[0]):
        a, b, c = faces[f, 0], faces[f, 1], faces[f, 2]
        k = _cell(vertices, a, b, c, lo, scale, cuts)
        fchunk[f] = k
        bit = np.uint64(1) << np.uint64(k)
        vmask[a] |= bit
        vmask[b] |= bit
        vmask[c] |= bit
        used |= bit
    return used


@nb.njit(**NUMBA_FLAGS)
def diff_mesh(vertices, faces, seen, fchunk, vmask, grid, moved, changes):
    """What changed since ``seen`` (a :class:`~curlsculpt.app.render_arrays.SeenMesh`: ``seen_v`` (>= n, 3)
    and ``seen_f`` (>= m, 3), of which the first ``n_seen`` and ``m_seen`` rows hold the last frame); both
    copies are brought up to date.  ``grid`` is the :class:`~curlsculpt.app.render_chunks.ChunkGrid`
    (``lo``, ``scale``, ``cuts``), ``changes`` a :class:`~curlsculpt.app.render_arrays.RowChanges`
    (``rows``, ``old_bits``, ``new_bits``, ``gainers``).

    Returns ``(dirty, relocal, gained, k, g)``: uint64 masks of the chunks
    whose drawing changed, of those whose faces' rows changed (their local
    mesh is made again), and of those a vertex with faces already joined
    (that vertex's other faces join their lists: the ``g`` vertices
    ``gainers`` (>= n,) int64 lists); and the number ``k`` of rows that changed, were added or were
    dropped, listed in ``rows`` (>= max(m, m_seen),) int64 with the chunks
    whose lists held them (``old_bits``, the masks of their old vertices)
    and should hold them now (``new_bits``, 0 for a dropped row).

    A changed or new row goes to a chunk all its vertices that have faces
    are in already (:func:`_join`: a split's faces stay with the face they
    split), so that no vertex's lists change; only where they share none,
    to the chunk of its centroid (:func:`_cell`).

    A vertex moved when its row differs or is new (``moved``, uint8 >= n, is
    written; a new vertex's ``vmask`` starts at 0).  A face whose row is
    unchanged dirties the chunks of its vertices when one of them moved (its
    normal changed, hence theirs).  A face whose row changed or is new moves
    to its chunk now, whose bit its new vertices take.
    """
    seen_v, seen_f, n_seen, m_seen = seen
    lo, scale, cuts = grid
    rows, old_bits, new_bits, gainers = changes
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
    relocal = np.uint64(0)
    gained = np.uint64(0)
    one = np.uint64(1)
    zero = np.uint64(0)
    k = 0
    g = 0
    for f in range(m):
        a, b, c = faces[f, 0], faces[f, 1], faces[f, 2]
        if f < m_seen and a == seen_f[f, 0] and b == seen_f[f, 1] and c == seen_f[f, 2]:
            if moved[a] | moved[b] | moved[c]:
                dirty |= vmask[a] | vmask[b] | vmask[c]
            continue
        old = zero
        if f < m_seen:
            old = (one << np.uint64(fchunk[f])) | vmask[seen_f[f, 0]] | vmask[seen_f[f, 1]] | vmask[seen_f[f, 2]]
        ch = _join(vmask, a, b, c)
        if ch < 0:
            ch = _cell(vertices, a, b, c, lo, scale, cuts)
        fchunk[f] = ch
        bit = one << np.uint64(ch)
        for v in (a, b, c):
            if (vmask[v] & bit) == zero:
                if v < n_seen:
                    gained |= bit          # a vertex that may have had faces joins a chunk
                    gainers[g] = v
                    g += 1
                vmask[v] |= bit
        rows[k] = f
        old_bits[k] = old
        k += 1
        relocal |= old
        seen_f[f, 0] = a
        seen_f[f, 1] = b
        seen_f[f, 2] = c
    # A new vertex takes the bits of its faces' chunks one row at a time: the rows read before its last
    # bit came are read again here, so that every chunk it is in lists all its faces (its halo).
    for i in range(k):
        f = rows[i]
        now = vmask[faces[f, 0]] | vmask[faces[f, 1]] | vmask[faces[f, 2]]
        new_bits[i] = now
        relocal |= now
    for f in range(m, m_seen):
        old = (one << np.uint64(fchunk[f])) | vmask[seen_f[f, 0]] | vmask[seen_f[f, 1]] | vmask[seen_f[f, 2]]
        rows[k] = f
        old_bits[k] = old
        new_bits[k] = zero
        k += 1
        relocal |= old
    return dirty | relocal, relocal, gained, k, g


@nb.njit(**NUMBA_FLAGS)
def faces_touching(faces, index, mark):
    """Ascending ids (k,) int64 of the faces with a vertex in ``index`` (int64): one pass over the rows.
    ``mark`` (uint8, > every vertex) is all zero and left so."""
    for i in range(index.shape[0]):
        mark[index[i]] = 1
    out = np.empty(faces.shape[0], np.int64)
    k = 0
    for f in range(faces.shape[0]):
        if mark[faces[f, 0]] | mark[faces[f, 1]] | mark[faces[f, 2]]:
            out[k] = f
            k += 1
    for i in range(index.shape[0]):
        mark[index[i]] = 0
    return out[:k].copy()


@nb.njit(inline="always", **NUMBA_FLAGS)
def _walk_chunk_faces(faces, fchunk, vmask, chunks, fill, members, core, write):
    """For each face with a vertex in chunk ``chunks[i]`` (k,), ascending: ``fill[i] += 1``, and with
    ``write`` (a literal) ``members[fill[i]] = f`` and ``core[fill[i]]`` = whether it is the chunk's own
    (``fchunk``) before the increment."""
    k = chunks.shape[0]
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
                if write:
                    members[j] = f
                    core[j] = 1 if fchunk[f] == chunks[i] else 0
                fill[i] = j + 1


@nb.njit(**NUMBA_FLAGS)
def gather_faces(faces, fchunk, vmask, chunks, start, members, core):
    """The faces of each chunk in ``chunks`` (k,) and the faces around their vertices, ascending.

    Chunk ``chunks[i]``'s faces are ``members[start[i]:start[i + 1]]``
    (``start`` (k + 1,) int64 is written; ``members`` int64 and ``core``
    uint8 must hold them all: call with ``start[k]`` from
    :func:`count_faces`); ``core`` says which are the chunk's own.
    """
    fill = start[:chunks.shape[0]].copy()
    _walk_chunk_faces(faces, fchunk, vmask, chunks, fill, members, core, True)


@nb.njit(**NUMBA_FLAGS)
def count_faces(faces, vmask, chunks, start):
    """Fill ``start`` (k + 1,) int64 with the offsets :func:`gather_faces` writes at (``start[k]``: the total)."""
    k = chunks.shape[0]
    counts = np.zeros(k, np.int64)
    _walk_chunk_faces(faces, np.empty(0, np.int16), vmask, chunks, counts, np.empty(0, np.int64),
                      np.empty(0, np.uint8), False)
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
def update_list(members, leave, join, out):
    """``members`` (ascending) without ``leave`` and with ``join`` (both ascending), into ``out``
    (>= len(members) + len(join)); returns the count."""
    i = j = q = t = 0
    nm, nl, nj = members.shape[0], leave.shape[0], join.shape[0]
    while i < nm or q < nj:
        if q >= nj or (i < nm and members[i] < join[q]):
            x = members[i]
            i += 1
            while j < nl and leave[j] < x:
                j += 1
            if j < nl and leave[j] == x:
                continue
        else:
            x = join[q]
            q += 1
            if i < nm and members[i] == x:
                i += 1
        out[t] = x
        t += 1
    return t


@nb.njit(**NUMBA_FLAGS)
def contact_bits(old, new, mark, vmask):
    """The chunks (uint64 mask) of the vertices in exactly one of ``old`` and ``new`` (int64 indices) whose
    contact state changed.  ``mark`` (uint8, > every index) is all zero and left so."""
    for i in range(old.shape[0]):
        mark[old[i]] |= 1
    for i in range(new.shape[0]):
        mark[new[i]] |= 2
    bits = np.uint64(0)
    for i in range(old.shape[0]):
        if mark[old[i]] == 1:
            bits |= vmask[old[i]]
    for i in range(new.shape[0]):
        if mark[new[i]] == 2:
            bits |= vmask[new[i]]
    for i in range(old.shape[0]):
        mark[old[i]] = 0
    for i in range(new.shape[0]):
        mark[new[i]] = 0
    return bits


@nb.njit(**NUMBA_FLAGS)
def take_rows(vertices, src, count, out):
    """``out[:count] = vertices[src[:count]]`` ((>= count, 3) float64)."""
    for u in range(count):
        v = src[u]
        out[u, 0] = vertices[v, 0]
        out[u, 1] = vertices[v, 1]
        out[u, 2] = vertices[v, 2]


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

def morton_reference(vertices, faces, lo, scale) -> np.ndarray:
    """(m,) int64: the Morton code of each face's centroid, as :func:`_code`."""
    centroid = vertices[faces].sum(axis=1) / 3.0
    q = np.clip(np.floor((centroid - lo) * scale).astype(np.int64), 0, 1023)
    code = np.zeros(len(faces), np.int64)
    for bit in range(10):
        for axis in range(3):
            code |= ((q[:, axis] >> bit) & 1) << (3 * bit + 2 - axis)
    return code


def cells_reference(vertices, faces, lo, scale, cuts) -> np.ndarray:
    """(m,) int64: the chunk of each face, as :func:`_cell`."""
    return np.searchsorted(cuts, morton_reference(vertices, faces, lo, scale), side="right")


def update_list_reference(members, leave, join) -> np.ndarray:
    """:func:`update_list` by numpy's set operations."""
    return np.union1d(np.setdiff1d(members, leave), join)


def contact_bits_reference(old, new, vmask) -> int:
    """:func:`contact_bits` by numpy's set operations."""
    changed = np.setxor1d(old, new)
    return int(np.bitwise_or.reduce(vmask[changed])) if len(changed) else 0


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
