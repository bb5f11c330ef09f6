"""numba kernels of undo and redo of a region: :func:`curlsculpt.core.sculpt.region.mesh_edit`'s diff and
:meth:`curlsculpt.core.sculpt.editable.EditableMesh.apply_rows`.

Private: they check nothing.  The corner lists they edit are compared with
lists built from scratch in tests/test_region.py.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from curlsculpt.core.constants import NUMBA_FLAGS
from curlsculpt.core.sculpt._corner_kernels import _unlink_corner


@nb.njit(**NUMBA_FLAGS)
def unlink_rows(rows, head, nxt, prv):
    """Take the corners of face ``rows`` (k,) out of the corner lists (the rows are dropped)."""
    for i in range(rows.shape[0]):
        for j in range(3):
            _unlink_corner(3 * rows[i] + j, head, nxt, prv)


@nb.njit(**NUMBA_FLAGS)
def relink_rows_sorted(faces, rows, m_old, head, nxt, prv):
    """Re-file the corners of face ``rows`` (unique, (k,)) after their rows changed, each at its place in
    its vertex's list in ascending corner order (where the lists are built so, they stay as a fresh
    build makes them; the editing kernels link new corners first).

    Rows below ``m_old`` were filed before and are unlinked first; rows
    from ``m_old`` on are new.  ``head`` of every new vertex must be -1.
    """
    for i in range(rows.shape[0]):
        f = rows[i]
        if f < m_old:
            for j in range(3):
                _unlink_corner(3 * f + j, head, nxt, prv)
    for i in range(rows.shape[0]):
        f = rows[i]
        for j in range(3):
            c = 3 * f + j
            v = faces[f, j]
            p = -(v + 1)                  # the list's head, as prv encodes it
            q = head[v]
            while q >= 0 and q < c:
                p = q
                q = nxt[q]
            nxt[c] = q
            prv[c] = p
            if p >= 0:
                nxt[p] = c
            else:
                head[v] = c
            if q >= 0:
                prv[q] = c


@nb.njit(**NUMBA_FLAGS)
def differing_rows(a, b, k, extra, extra_b, use_extra):
    """Ascending ids ``i < k`` where row ``a[i]`` differs from ``b[i]`` (``!=`` on any column), or, with
    ``use_extra``, ``extra[i]`` from ``extra_b[i]``: numpy's ``(a[:k] != b[:k]).any(axis=1)`` (or'ed with
    the extra rows') and ``flatnonzero``, in one pass without the boolean temporaries."""
    out = np.empty(k, np.int64)
    m = 0
    for i in range(k):
        d = a[i, 0] != b[i, 0] or a[i, 1] != b[i, 1] or a[i, 2] != b[i, 2]
        if not d and use_extra:
            d = extra[i, 0] != extra_b[i, 0] or extra[i, 1] != extra_b[i, 1] or extra[i, 2] != extra_b[i, 2]
        if d:
            out[m] = i
            m += 1
    return out[:m]


@nb.njit(inline="always", **NUMBA_FLAGS)
def _mark_ids(ids, mark, count, lo, hi):
    """Mark the unmarked ``ids`` in ``mark``; (count, lowest, highest) of the marked, updated."""
    for k in range(ids.shape[0]):
        x = ids[k]
        if mark[x] == 0:
            mark[x] = 1
            count += 1
            lo = min(lo, x)
            hi = max(hi, x)
    return count, lo, hi


@nb.njit(**NUMBA_FLAGS)
def sorted_union(a, b, mark):
    """``np.union1d(a, b)`` of two id arrays (int64, each id below ``len(mark)``): sorted, no repeats.

    ``mark`` is an (m,) uint8 scratch array of zeros, left zeroed; the ids' range is scanned once.
    """
    count, lo, hi = _mark_ids(a, mark, 0, mark.shape[0], -1)
    count, lo, hi = _mark_ids(b, mark, count, lo, hi)
    out = np.empty(count, np.int64)
    j = 0
    for x in range(lo, hi + 1):
        if mark[x]:
            mark[x] = 0
            out[j] = x
            j += 1
    return out
