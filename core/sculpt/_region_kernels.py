"""numba kernels of :meth:`curlsculpt.core.sculpt.editable.EditableMesh.apply_rows` (undo and redo of a region).

Private: they check nothing.  The corner lists they edit are compared with
lists built from scratch in tests/test_region.py.
"""
from __future__ import annotations

import numba as nb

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
