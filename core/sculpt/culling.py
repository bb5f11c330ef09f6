"""Culling a frame to its band: the target vertices a frame's field can reach.

A frame's field vanishes outside a ball around the swept tool
(:attr:`curlsculpt.core.flow.motion.FramePlan.bound`), so each engaged frame
advects only the vertices inside that ball.  :class:`BandCuller` finds them
with a plain pass over all vertices or, on large meshes whose numbering
has stayed the same for a few frames, through a cell index of the vertex
positions, so that the cost follows the band, not the mesh.
"""
from __future__ import annotations

import numpy as np

from curlsculpt.core import constants
from curlsculpt.core.sculpt import _culling_kernels


class BandCuller:
    """The vertices inside a frame's bounding ball, by a plain pass or a cell index.

    Until the mesh's numbering has been steady for
    ``CULL_INDEX_AFTER_FRAMES`` frames on a mesh of at least
    ``CULL_INDEX_MIN_VERTICES``, each cull is a plain pass.  Then a cell
    index of the current positions is built (cells of ``cell_size``), and
    later culls visit only the cells within the ball's radius plus the
    farthest any vertex has moved since (the slack, kept by
    :meth:`note_moved`).  Vertices appended since the index was built are
    tested one by one; past an eighth of the indexed count the index is
    rebuilt.  A renumbering of the mesh (``EditableMesh.renumbered``
    changes) drops the index.

    Parameters
    ----------
    cell_size : float
        Cell edge of the index (scene units; twice the band radius works well).
    """

    def __init__(self, cell_size: float):
        self.cell_size = float(cell_size)
        self.drop()

    def drop(self) -> None:
        """Forget the index (the next culls are plain passes until the mesh is steady again)."""
        self._index = None
        self._ref = None
        self._slack = 0.0
        self._steady_frames = 0
        self._numbering = None

    @property
    def indexed(self) -> bool:
        """Whether culls currently go through the cell index."""
        return self._index is not None

    def cull(self, vertices: np.ndarray, bound, numbering: int) -> np.ndarray:
        """Sorted indices (k,) int64 of ``vertices`` (n, 3) inside ``bound`` = (cx, cy, cz, radius).

        ``numbering`` identifies the vertex numbering (the mesh's
        ``renumbered`` count): when it changes the index is dropped.
        """
        if numbering != self._numbering:
            self.drop()
            self._numbering = numbering
        cx, cy, cz, radius = bound
        if self._index is None:
            self._steady_frames += 1
            if (len(vertices) >= constants.CULL_INDEX_MIN_VERTICES
                    and self._steady_frames > constants.CULL_INDEX_AFTER_FRAMES):
                self._build(vertices)
            else:
                return _culling_kernels.points_in_ball(vertices, cx, cy, cz, radius)
        n_ref = len(self._ref)
        if len(vertices) - n_ref > n_ref // 8:
            self._build(vertices)       # too many vertices added since: rebuild
            n_ref = len(self._ref)
        found = np.sort(_culling_kernels.points_in_ball_indexed(vertices, self._index, self.cell_size, self._slack,
                                                                cx, cy, cz, radius))
        if len(vertices) == n_ref:
            return found
        tail = _culling_kernels.points_in_ball(vertices[n_ref:], cx, cy, cz, radius)
        return np.concatenate([found, tail + n_ref])

    def note_moved(self, vertices: np.ndarray, moved: np.ndarray) -> None:
        """Widen the slack by how far the vertices ``moved`` (k,) int64 now are from their indexed positions."""
        if self._index is not None and len(moved):
            self._slack = max(self._slack, _culling_kernels.max_distance(vertices, self._ref, moved))

    def _build(self, vertices: np.ndarray) -> None:
        self._ref = vertices.copy()
        self._slack = 0.0
        self._index = _culling_kernels.CellIndex(*_culling_kernels.build_cell_index(self._ref, self.cell_size))
