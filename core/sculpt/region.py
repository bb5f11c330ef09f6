"""The region an edit changed: the rows of a mesh's arrays that differ before and after it.

Undo keeps a stroke as a :class:`MeshEdit` instead of copies of the whole
mesh: the vertex rows (current and rest positions) and the face rows that
differ between the mesh before the stroke and after it, with both sides'
values, and both sides' row counts.  Applied to the mesh after the
stroke, its ``before`` side gives back the mesh before it, bit for bit;
applied to that, its ``after`` side gives the mesh after it again (redo).
Rows are compared by index, so an edit that renumbered vertices or faces
(a collapse fills the holes it leaves with the last rows) is kept exactly
too: the rows it moved differ, and are kept.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from curlsculpt.core.sculpt import _region_kernels


class MeshRows(NamedTuple):
    """One side of a :class:`MeshEdit`: its row counts and the rows that differ from the other side.

    ``n``, ``m``: the side's vertex and face counts; ``vertex_ids`` (k,)
    int64, ascending, below ``n``, with ``vertices`` (k, 3) and ``rest``
    (k, 3) float64; ``face_ids`` (j,) int64, ascending, below ``m``, with
    ``faces`` (j, 3) int64.
    """

    n: int
    m: int
    vertex_ids: np.ndarray
    vertices: np.ndarray
    rest: np.ndarray
    face_ids: np.ndarray
    faces: np.ndarray


class MeshEdit(NamedTuple):
    """An edit as the rows it changed: its ``before`` and ``after`` sides (:class:`MeshRows`)."""

    before: MeshRows
    after: MeshRows

    @property
    def nbytes(self) -> int:
        """Bytes the edit's arrays hold."""
        return sum(a.nbytes for side in self for a in side[2:])


def _differing(a: np.ndarray, b: np.ndarray, na: int, nb: int, extra: np.ndarray | None = None,
               extra_b: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Row ids of ``a`` (first ``na`` rows) and of ``b`` (first ``nb``) that differ by index: those below
    both counts whose rows (or ``extra``'s rows) differ, then each side's rows past the other's count."""
    k = min(na, nb)
    a, b = np.ascontiguousarray(a), np.ascontiguousarray(b)
    if extra is None:
        common = _region_kernels.differing_rows(a, b, k, a, b, False)
    else:
        common = _region_kernels.differing_rows(a, b, k, np.ascontiguousarray(extra, dtype=a.dtype),
                                                np.ascontiguousarray(extra_b, dtype=a.dtype), True)
    return (np.concatenate([common, np.arange(k, na, dtype=np.int64)]),
            np.concatenate([common, np.arange(k, nb, dtype=np.int64)]))


def mesh_edit(before, after) -> MeshEdit:
    """The :class:`MeshEdit` from ``before`` to ``after``, each ``(vertices (n, 3), faces (m, 3), rest (n, 3))``.

    Raises
    ------
    ValueError
        If the arrays are not (n, 3), (m, 3), (n, 3).
    """
    (va, fa, ra), (vb, fb, rb) = before, after
    for v, f, r, what in ((va, fa, ra, "before"), (vb, fb, rb, "after")):
        if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3 or r.shape != v.shape:
            raise ValueError(f"mesh_edit needs (vertices (n, 3), faces (m, 3), rest (n, 3)) {what}, got "
                             f"{v.shape}, {f.shape}, {r.shape}")
    vid_a, vid_b = _differing(va, vb, len(va), len(vb), ra, rb)
    fid_a, fid_b = _differing(fa, fb, len(fa), len(fb))
    return MeshEdit(MeshRows(len(va), len(fa), vid_a, va[vid_a], ra[vid_a], fid_a, fa[fid_a]),
                    MeshRows(len(vb), len(fb), vid_b, vb[vid_b], rb[vid_b], fid_b, fb[fid_b]))


def apply_rows(rows: MeshRows, vertices: np.ndarray, faces: np.ndarray, rest: np.ndarray):
    """``(vertices, faces, rest)`` of the other side of an edit with ``rows`` written over copies of them.

    New arrays of ``rows.n`` and ``rows.m`` rows: the given arrays'
    leading rows, with the side's rows put in.
    """
    out = []
    for arr, count, ids, values in ((vertices, rows.n, rows.vertex_ids, rows.vertices),
                                    (faces, rows.m, rows.face_ids, rows.faces),
                                    (rest, rows.n, rows.vertex_ids, rows.rest)):
        new = np.empty((count, 3), arr.dtype)
        keep = min(count, len(arr))
        new[:keep] = arr[:keep]
        new[ids] = values
        out.append(new)
    return tuple(out)
