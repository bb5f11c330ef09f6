"""An editable closed triangle mesh: growable buffers, incidence and volume.

:class:`EditableMesh` keeps the target of a sculpt session in the leading
rows of buffers with spare capacity (``vertices``, ``rest`` and ``faces``
are views of them), so that remeshing can append vertices and faces and
rewrite face rows in place.  Vertex -> face incidence is kept as corner
lists (:func:`curlsculpt.core.sculpt._corner_kernels.build_corner_lists`) that
such edits update in O(1) per corner, and the per-face tetrahedron volumes
about a fixed origin are updated on the edited rows only.  An edit
therefore costs in proportion to the edited region, not to the mesh.

The class checks nothing about the mesh it is given (the session does):
it must be closed, manifold and outward oriented.
"""
from __future__ import annotations

import numpy as np

from curlsculpt.core import constants
from curlsculpt.core.geometry.kernel_primitives import face_volumes
from curlsculpt.core.sculpt import _corner_kernels, _flip_kernels, _region_kernels, _remesh_kernels
from curlsculpt.core.sculpt._remesh_kernels import CollapseRule, EditBuffers, SplitBand
from curlsculpt.core.tool.tool_arrays import ToolAtPose

#: No known short edges for :func:`_remesh_kernels.collapse_around` (passed, not omitted, so that every
#: caller shares one compiled version of it).
_NO_PAIRS = np.empty((0, 2), np.int64)


class EditableMesh:
    """A closed mesh edited in place: split, collapse, flip, move vertices.

    Parameters
    ----------
    vertices, rest : (n, 3) float64
        Current and rest (undeformed) positions.
    faces : (m, 3) int64
    origin : (3,) float64, optional
        Origin of the per-face tetrahedron volumes (default: the vertices'
        mean); fixed for the mesh's life so that volume updates stay exact
        under edits.

    Attributes
    ----------
    vertices, rest : (n, 3) float64 views of the buffers
    faces : (m, 3) int64 view
    volume : float, the enclosed volume, kept up to date by every edit
    renumbered : int, counts the edits that renumbered vertices (a
        replacement or a collapse); a cache keyed on vertex ids compares it
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, rest: np.ndarray | None = None,
                 origin: np.ndarray | None = None):
        self.origin = np.ascontiguousarray(np.mean(vertices, axis=0) if origin is None else origin,
                                           dtype=np.float64)
        self.renumbered = 0
        self._after_split = None
        self.replace(vertices, faces, vertices if rest is None else rest)

    def replace(self, vertices: np.ndarray, faces: np.ndarray, rest: np.ndarray) -> None:
        """Swap in new contents (same origin); O(n + m).

        Parameters
        ----------
        vertices, rest : (n, 3) float64
        faces : (m, 3) int64
        """
        n, m = len(vertices), len(faces)
        cap, fcap = n + n // 4 + 64, m + m // 4 + 128
        self._V = np.empty((cap, 3))
        self._R = np.empty((cap, 3))
        self._F = np.empty((fcap, 3), np.int64)
        self._V[:n], self._R[:n], self._F[:m] = vertices, rest, faces
        self._head = np.empty(cap, np.int64)
        self._next = np.empty(3 * fcap, np.int64)
        self._prev = np.empty(3 * fcap, np.int64)
        self._fvol = np.zeros(fcap)
        self._fmark = np.zeros(fcap, np.uint8)
        self._vmark = np.zeros(cap, np.uint8)
        self._set_counts(n, m)
        _corner_kernels.build_corner_lists(self.faces, n, self._head, self._next, self._prev)
        self._fvol[:m] = face_volumes(self.vertices, self.faces, self.origin)
        self.volume = float(self._fvol[:m].sum())
        self.renumbered += 1

    def _set_counts(self, n: int, m: int) -> None:
        self.vertices = self._V[:n]
        self.rest = self._R[:n]
        self.faces = self._F[:m]

    def _buffers(self) -> EditBuffers:
        return EditBuffers(self._V, self._R, self._F, self._head, self._next, self._prev, self._fvol,
                           self.origin, self._vmark)

    def _grow_face_arrays(self, fcap: int) -> None:
        old = self._fvol.shape[0]
        if fcap <= old:
            return
        for name, fill in (("_fvol", 0.0), ("_fmark", 0)):
            arr = getattr(self, name)
            bigger = np.full(fcap, fill, dtype=arr.dtype)
            bigger[:old] = arr
            setattr(self, name, bigger)
        for name in ("_next", "_prev"):
            arr = getattr(self, name)
            bigger = np.empty(3 * fcap, np.int64)
            bigger[:3 * old] = arr
            setattr(self, name, bigger)

    def reserve(self, extra_vertices: int, extra_faces: int) -> None:
        """Make room for ``extra_vertices`` more vertices and ``extra_faces`` faces (doubling)."""
        n, m = len(self.vertices), len(self.faces)
        if n + extra_vertices > self._V.shape[0]:
            cap = max(2 * self._V.shape[0], n + extra_vertices)
            for name in ("_V", "_R"):
                bigger = np.empty((cap, 3))
                bigger[:n] = getattr(self, name)[:n]
                setattr(self, name, bigger)
            head = np.empty(cap, np.int64)
            head[:n] = self._head[:n]
            self._head = head
            self._vmark = np.zeros(cap, np.uint8)
        if m + extra_faces > self._F.shape[0]:
            fcap = max(2 * self._F.shape[0], m + extra_faces)
            faces = np.empty((fcap, 3), np.int64)
            faces[:m] = self._F[:m]
            self._F = faces
            self._grow_face_arrays(fcap)
        self._set_counts(n, m)

    # ------------------------------------------------------------------
    def split_around(self, seeds: np.ndarray, tool: ToolAtPose, R: float, fine: float, outside: float,
                     max_splits: int, short: float = 0.0) -> tuple[np.ndarray, bool, float, bool]:
        """Split the too-long edges around ``seeds`` (k,) int64 in place (longest-edge bisection).

        An edge is too long above ``fine`` (scene units) where its midpoint
        lies in the band ``|d| < R`` of ``tool``, above ``outside``
        elsewhere (``fine >= outside`` turns the band test off); see
        :func:`curlsculpt.core.sculpt._remesh_kernels.split_around`.  New
        vertices sit at their edges' midpoints (current and rest); the
        volume is updated by the splits' rounding.  With ``short`` > 0 the
        kernel's pass over the seeds also notes the edges between seeds
        shorter than ``short``, for :meth:`collapse_after_split`.  Seeds
        with more corners than the mesh has faces (about a sixth of the
        vertices) are read by one pass over the face rows, as
        :meth:`refresh_volume` does.

        Returns
        -------
        new : (t,) int64, indices of the new vertices (appended)
        any_long : bool, whether an edge around ``seeds`` was too long
        shortest : float, the shortest edge around ``seeds`` before splitting
        stopped : bool, whether ``max_splits`` stopped splitting with work left
        """
        seeds = np.ascontiguousarray(seeds, dtype=np.int64)
        n0 = len(self.vertices)
        first = None
        total = 0
        self._after_split = None
        band = SplitBand(float(R), float(fine) * float(fine), float(outside) * float(outside))
        while True:
            room = max(256, len(self.vertices) // 16)
            self.reserve(room, 2 * room)
            nv, nf, k, any_long, shortest, delta, full, pairs = _remesh_kernels.split_around(
                self._buffers(), len(self.vertices), len(self.faces), seeds, tool, band, int(max_splits) - total,
                float(short) if first is None else 0.0, 6 * len(seeds) > len(self.faces),
                _remesh_kernels.NO_STRETCH)
            self._set_counts(nv, nf)
            self.volume += delta
            total += k
            if first is None:
                first = (bool(any_long), float(shortest))
                if short > 0:
                    # The noted edges hold when one pass made every split and
                    # none of them can have been split (short <= fine).
                    self._after_split = (seeds, pairs if not full and short <= fine else None, n0, float(short),
                                         nv, nf, self.renumbered)
            if not full:
                break
            # Stopped early: the kernel left flagged the new vertices that may
            # still refine.  Go on from the seeds and those, in bigger buffers.
            made = np.arange(n0, nv, dtype=np.int64)
            near = made[(self._vmark[made] & _remesh_kernels.NEAR) != 0]
            self._vmark[made] = 0
            if total >= max_splits:
                return made, first[0], first[1], True
            self.reserve(2 * (nv - n0) + room, 4 * (nv - n0) + 2 * room)
            seeds = np.concatenate([seeds, near])
        return np.arange(n0, len(self.vertices), dtype=np.int64), first[0], first[1], False

    def collapse_around(self, seeds: np.ndarray, short: float, tool: ToolAtPose, R: float, fine: float,
                        outside: float, max_normal_turn_deg: float = 60.0,
                        max_rounds: int = 8, flat_deg: float | None = None,
                        min_angle_deg: float | None = None) -> tuple[np.ndarray, int]:
        """Collapse edges shorter than ``short`` between ``seeds`` (k,) int64 vertices, in place.

        See :func:`curlsculpt.core.sculpt._remesh_kernels.collapse_around`:
        shortest first, each collapse checked for the link condition,
        valences, normal turns above ``max_normal_turn_deg`` and new edges
        too long for :meth:`split_around` with ``tool``, ``R``,
        ``fine``/``outside``; with ``flat_deg`` (coarsening), also only where
        every triangle around both ends lies within that many degrees of the
        edge's first triangle (a flat patch), and with ``min_angle_deg``
        only where every triangle left keeps its smallest angle above it.
        The buffers are compacted (vertices and faces
        renumbered: ``renumbered`` goes up); the volume is updated.

        Returns
        -------
        merged : (t,) int64, sorted indices of the vertices placed at an edge midpoint
        count : int, the number of collapses
        """
        rule = CollapseRule(float(short), float(np.cos(np.radians(max_normal_turn_deg))), constants.DEGENERATE_AREA_REL,
                            float(R), float(fine), float(outside), int(max_rounds),
                            -2.0 if flat_deg is None else float(np.cos(np.radians(flat_deg))),
                            2.0 if min_angle_deg is None else float(np.cos(np.radians(min_angle_deg))))
        return self._collapse(seeds, tool, rule)

    def _collapse(self, seeds: np.ndarray, tool: ToolAtPose, rule: CollapseRule, known=None) -> tuple[np.ndarray, int]:
        """:meth:`collapse_around` with its rule bundled; ``known``: (pairs, nv0), see :meth:`collapse_after_split`."""
        nv, nf, count, merged, delta = _remesh_kernels.collapse_around(
            self._buffers(), len(self.vertices), len(self.faces), np.ascontiguousarray(seeds, dtype=np.int64),
            tool, rule, *((_NO_PAIRS, 0) if known is None else known))
        if count == 0:
            return merged, 0
        self._set_counts(nv, nf)
        self.volume += delta
        self.renumbered += 1
        return np.unique(merged), int(count)

    def collapse_after_split(self, short: float, tool: ToolAtPose, R: float, fine: float, outside: float,
                             max_normal_turn_deg: float = 60.0, max_rounds: int = 8) -> tuple[np.ndarray, int]:
        """:meth:`collapse_around` of the last :meth:`split_around`'s seeds and then its new vertices.

        The first round's short edges between the split's seeds are those
        its pass noted (it was given ``short``): the edges of theirs that
        the splits left keep their length, so only the new vertices are
        walked, and the answer is that of :meth:`collapse_around`.  Valid
        only while no vertex but the new ones moved since the split (the
        remesher places those by replay).  Another edit of the mesh since
        (a flip forgets the notes), another ``short``, a split that took
        several passes (a buffer filled) or a ``short`` above its ``fine``
        fall back to the full walk.

        Returns
        -------
        merged : (t,) int64, sorted indices of the vertices placed at an edge midpoint
        count : int, the number of collapses
        """
        memo = self._after_split
        self._after_split = None
        if memo is None:
            raise ValueError("collapse_after_split needs a split_around with short > 0 before it, got none")
        seeds, pairs, n0, noted, nv, nf, stamp = memo
        seeds = np.concatenate([seeds, np.arange(n0, len(self.vertices), dtype=np.int64)])
        if pairs is None or (noted, nv, nf, stamp) != (float(short), len(self.vertices), len(self.faces),
                                                       self.renumbered):
            return self.collapse_around(seeds, short, tool, R, fine, outside, max_normal_turn_deg, max_rounds)
        rule = CollapseRule(float(short), float(np.cos(np.radians(max_normal_turn_deg))), constants.DEGENERATE_AREA_REL,
                            float(R), float(fine), float(outside), int(max_rounds), -2.0, 2.0)
        return self._collapse(seeds, tool, rule, known=(pairs, n0))

    def flip_edges(self, seeds: np.ndarray) -> int:
        """Flip edges of badly shaped triangles around ``seeds`` (k,) int64; returns the flips.

        See :func:`curlsculpt.core.sculpt._flip_kernels.flip_edges` and the
        ``FLIP_*`` constants.  The volume is updated by what the flips
        change (the tetrahedron between the two diagonals of each flipped
        quad).
        """
        c = constants
        if self._after_split is not None:    # flips change edges the split noted (or make short ones)
            self._after_split = (self._after_split[0], None) + self._after_split[2:]
        flips, delta = _flip_kernels.flip_edges(
            self.vertices, self.faces, self._head, self._next, self._prev, self._fvol, self.origin,
            np.ascontiguousarray(seeds, dtype=np.int64), self._fmark,
            _flip_kernels.FlipRule(float(np.cos(np.radians(c.FLIP_TRIGGER_DEG))),
                                   float(np.cos(np.radians(c.FLIP_PLANAR_DEG))), c.FLIP_GAIN_COS, 4 * len(seeds) + 16))
        self.volume += delta
        return int(flips)

    def place_unless_folding(self, index: np.ndarray, positions: np.ndarray, min_normal_cos: float,
                             max_angle_cos: float) -> int:
        """Move vertices ``index`` (k,) int64 to ``positions`` (k, 3) unless that folds a triangle.

        See :func:`curlsculpt.core.sculpt._remesh_kernels.place_unless_folding`.
        The volume is not updated: call :meth:`refresh_volume` with ``index``.

        Returns
        -------
        int, the vertices left where they were
        """
        index = np.ascontiguousarray(index, dtype=np.int64)
        return int(_remesh_kernels.place_unless_folding(
            self.vertices, self.faces, self.faces_around(index), index,
            np.ascontiguousarray(positions, dtype=np.float64), float(min_normal_cos), float(max_angle_cos),
            self._vmark))

    def faces_around(self, vertex_index: np.ndarray) -> np.ndarray:
        """Sorted ids (k,) int64 of the faces incident on ``vertex_index`` (i,) int64."""
        return np.sort(_corner_kernels.faces_around(self._head, self._next, vertex_index, self._fmark))

    def refresh_volume(self, vertex_index: np.ndarray) -> None:
        """Update the volume after the vertices ``vertex_index`` (k,) int64 moved.

        A few vertices: through their corner lists.  Many (their corners
        more than half the faces'): one pass over the face rows, which reads
        memory in order (the print's peak frames move most of the mesh).
        """
        vertex_index = np.ascontiguousarray(vertex_index, dtype=np.int64)
        if 6 * len(vertex_index) > len(self.faces):
            self.volume += _corner_kernels.update_face_volumes_in_pass(self.vertices, self.faces, self.origin,
                                                                     vertex_index, self._fvol, self._vmark)
            return
        self.volume += _corner_kernels.update_face_volumes(self.vertices, self.faces, self.origin, self._head,
                                                         self._next, vertex_index, self._fvol, self._fmark)

    def apply_rows(self, rows) -> None:
        """Put the side ``rows`` (:class:`curlsculpt.core.sculpt.region.MeshRows`) of an edit in place: undo
        and redo of a stroke, in proportion to the rows it changed.

        The counts become ``rows.n`` and ``rows.m``; the side's vertex rows
        (current and rest) and face rows are written; the corners of the
        rows written or dropped are re-filed in the corner lists; and the
        volume changes by the change of the signed-volume contributions of
        the faces written or dropped and of those around the vertices
        written (the rest keep theirs).  The numbering counts as changed
        (``renumbered`` goes up).
        """
        n_old, m_old = len(self.vertices), len(self.faces)
        n_new, m_new = int(rows.n), int(rows.m)
        self._after_split = None
        self.reserve(max(0, n_new - n_old), max(0, m_new - m_old))
        dropped = np.arange(m_new, m_old, dtype=np.int64)
        if len(dropped):
            self.volume -= float(self._fvol[dropped].sum())
            self._fvol[dropped] = 0.0
            _region_kernels.unlink_rows(dropped, self._head, self._next, self._prev)
        if n_new > n_old:
            self._head[n_old:n_new] = -1
        self._V[rows.vertex_ids] = rows.vertices
        self._R[rows.vertex_ids] = rows.rest
        self._F[rows.face_ids] = rows.faces
        self._set_counts(n_new, m_new)
        face_ids = np.ascontiguousarray(rows.face_ids, dtype=np.int64)
        _region_kernels.relink_rows_sorted(self.faces, face_ids, m_old, self._head, self._next, self._prev)
        around = _corner_kernels.faces_around(self._head, self._next,
                                            np.ascontiguousarray(rows.vertex_ids, dtype=np.int64), self._fmark)
        touched = _region_kernels.sorted_union(face_ids, around, self._fmark)
        self.volume += _corner_kernels.rows_volume_delta(self.vertices, self.faces, self.origin, touched, self._fvol)
        self.renumbered += 1
