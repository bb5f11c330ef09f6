"""numba kernels of :class:`curlsculpt.core.sculpt.effect_stroke.EffectStroke`: the split of the edges an
effect stretched, in place on an editable mesh's buffers (:class:`curlsculpt.core.sculpt.editable.EditableMesh`).
Private: they check nothing.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from curlsculpt.core.constants import NUMBA_FLAGS
from curlsculpt.core.sculpt._remesh_kernels import split_listed, too_long_stretched


@nb.njit(**NUMBA_FLAGS)
def split_stretched(mesh, nv, nf, stretch, tool, band, max_splits):
    """Split, by longest-edge bisection, every edge with a moving end that is too long for ``stretch``.

    ``tool`` and ``band`` are stand-ins, never read (a
    :class:`~curlsculpt.core.tool.tool_arrays.ToolAtPose` and
    ``_remesh_kernels.NO_BAND``, passed in rather than read as globals, which numba would freeze
    as constants of other types): :func:`split_listed` then gets the types the session's split
    passes it, and compiles once for both.
    ``stretch`` is a :class:`curlsculpt.core.sculpt._remesh_kernels.SplitStretch`
    (the rule :func:`too_long_stretched`, the effect and ``moving``, of the
    vertex capacity).  Every edge of the mesh with an end where ``moving``
    is set is tested, then (:func:`split_listed`, the split loop of the
    session's remeshing) the four edges at each new vertex.  The new vertex
    gets the midpoint of its edge's rest positions and, at once, that
    point's exact flow (so later length tests see the deformed surface).
    Rows, corner lists and face volumes of ``mesh`` (an ``EditBuffers``) are
    updated in place; new vertices and faces are appended at ``nv`` / ``nf``;
    ``moving`` is set for the new vertices.

    Stops after ``max_splits`` splits or when a buffer is full.  Returns
    (nv, nf, splits, stopped early).
    """
    V, Rr, F = mesh.vertices, mesh.rest, mesh.faces
    moving, split2, ratio2 = stretch.moving, stretch.split2, stretch.ratio2
    cap_v = V.shape[0]
    cap_f = F.shape[0]
    room = min(max_splits, cap_v - nv, (cap_f - nf) // 2)
    # Each edge once (a < b: on a closed manifold its other half-edge runs b -> a).
    # The work list is sized for every edge up front, one scan of the faces.
    work = np.empty(3 * nf + 8 * max(room, 0) + 8, np.int64)
    top = np.int64(0)        # not 0: a Literal[int](0) first typing compiles split_listed once more
    for f in range(nf):
        for j in range(3):
            a = F[f, j]
            b = F[f, j + 1 if j < 2 else 0]
            if a < b and (moving[a] or moving[b]) and too_long_stretched(V, Rr, a, b, split2, ratio2):
                work[top] = a
                work[top + 1] = b
                top += 2
    # np.bool_: a literal True would have numba prune the branches and compile split_listed once more.
    nv, nf, splits, _, full = split_listed(mesh, nv, nf, work, top, tool, band, stretch, np.bool_(True), max_splits)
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
