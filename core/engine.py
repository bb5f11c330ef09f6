"""The sculpt session: a closed target mesh deformed by a moving rigid tool.

A :class:`SculptSession` holds the target (vertices, faces, rest positions),
the tool's signed distance, its current pose and the recording of every
engaged frame.  :meth:`SculptSession.step` moves the tool to a new pose; if
the tool is engaged the target's vertices follow the path lines of the curl
field, otherwise the tool moves without deforming anything (a brush lifted
off the surface).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from . import _kernels, constants
from .integrate import advect_recorded
from .mesh import as_faces, as_vertices, require_closed_manifold
from .motion import Pose, Recording, plan_frame


@dataclass
class StepStats:
    """What one frame did.

    ``ms`` maps a stage name (``plan``, ``cull``, ``advect``, ``remesh``,
    ``replay``, ``volume``) to milliseconds; ``engine_ms`` is their sum.
    """

    frame: int
    engaged: bool
    volume: float
    drift_pct: float
    vertices_advected: int
    vertices_moved: int
    substeps: int
    tris: int
    splits: int = 0
    collapses: int = 0
    ms: dict = field(default_factory=dict)

    @property
    def engine_ms(self) -> float:
        return float(sum(self.ms.values()))


class SculptSession:
    """Deform a closed target with a rigid tool moving through a curl field.

    Parameters
    ----------
    vertices : (n, 3) float64
        Target vertices; the mesh must be closed, manifold and outward
        oriented (positive volume).
    faces : (m, 3) int64
    tool : SphereSDF or SignedDistanceGrid
        The tool's signed distance in its own frame.
    pose : Pose
        Initial tool pose.
    R : float
        Band radius of the field (scene units), ``0 < R <= tool.max_band``.
    falloff : str
        ``"paper"`` (default) or ``"smooth"``.
    substep_fraction : float
        A substep moves a tool surface point by at most this fraction of R.
    remesher : object, optional
        Called after each engaged frame as ``remesher(session, moved_index)``
        and returns ``(splits, collapses, ms_remesh, ms_replay)``.
    """

    def __init__(self, vertices, faces, tool, pose: Pose, R: float = 0.1,
                 falloff: str = constants.DEFAULT_FALLOFF,
                 substep_fraction: float = constants.SUBSTEP_FRACTION, remesher=None):
        vertices = as_vertices(vertices, "target vertices")
        faces = as_faces(faces, len(vertices), "target faces")
        require_closed_manifold(vertices, faces, "target")
        R = float(R) if np.isscalar(R) else R
        if not isinstance(R, float) or not np.isfinite(R) or R <= 0:
            raise ValueError(f"field radius R must be a positive finite number, got {R!r}")
        if R > tool.max_band:
            raise ValueError(f"field radius R={R:g} exceeds what the tool's distance grid supports "
                             f"({tool.max_band:g}); rebuild the grid with a larger max_band")
        if falloff not in constants.FALLOFFS:
            raise ValueError(f"falloff must be one of {sorted(constants.FALLOFFS)}, got {falloff!r}")
        if not (0 < substep_fraction <= 1):
            raise ValueError(f"substep_fraction must be in (0, 1], got {substep_fraction!r}")
        if not isinstance(pose, Pose):
            raise TypeError(f"pose must be a core.motion.Pose, got {type(pose).__name__}")
        self.vertices = vertices.copy()
        self.faces = faces.copy()
        self.rest = vertices.copy()
        self.tool = tool
        self.pose = pose
        self.R = R
        self.falloff = falloff
        self.substep_fraction = float(substep_fraction)
        self.remesher = remesher
        self.recording = Recording()
        self.frame = 0
        # Volume bookkeeping: per-face tetrahedron volumes about a fixed
        # origin, updated only around moved vertices (DESIGN section 6).
        self._origin = self.vertices.mean(axis=0)
        self._rebuild_topology()
        self.volume_start = self.volume

    # ------------------------------------------------------------------
    def _rebuild_topology(self) -> None:
        # The cull index buckets reference positions (the vertices as they
        # are now); it is built lazily once the topology has stayed the same
        # for a few frames, since remeshing renumbers vertices.
        self._cell_index = None
        self._index_ref = None
        self._index_slack = 0.0
        self._steady_frames = 0
        self._offsets, self._vf = _kernels.vertex_faces(self.faces, len(self.vertices))
        self._fvol = _kernels.face_volumes(self.vertices, self.faces, self._origin)
        self._mark = np.zeros(len(self.faces), np.uint8)
        self.volume = float(self._fvol.sum())

    def replace_mesh(self, vertices: np.ndarray, faces: np.ndarray, rest: np.ndarray) -> None:
        """Swap in a remeshed target (same surface, new connectivity).

        Parameters
        ----------
        vertices, rest : (n, 3) float64
        faces : (m, 3) int64
        """
        self.vertices = np.ascontiguousarray(vertices, dtype=np.float64)
        self.faces = np.ascontiguousarray(faces, dtype=np.int64)
        self.rest = np.ascontiguousarray(rest, dtype=np.float64)
        self._rebuild_topology()

    def _cull(self, bound: np.ndarray) -> np.ndarray:
        """Indices (sorted) of the vertices inside a frame's bounding ball.

        A plain pass over all vertices, until the topology has been steady
        for ``CULL_INDEX_AFTER_FRAMES`` frames on a mesh of at least
        ``CULL_INDEX_MIN_VERTICES``: then a cell index of the current
        positions is built, and later culls visit only the cells within the
        ball's radius plus the farthest any vertex has moved since.
        """
        cx, cy, cz, radius = bound
        if self._cell_index is None:
            self._steady_frames += 1
            if (len(self.vertices) >= constants.CULL_INDEX_MIN_VERTICES
                    and self._steady_frames > constants.CULL_INDEX_AFTER_FRAMES):
                self._index_ref = self.vertices.copy()
                self._index_slack = 0.0
                self._cell_index = _kernels.build_cell_index(self._index_ref, self._cell_size())
            else:
                return _kernels.points_in_ball(self.vertices, cx, cy, cz, radius)
        lo, dims, start, items = self._cell_index
        return _kernels.points_in_ball_indexed(self.vertices, lo, dims, start, items, self._cell_size(),
                                               self._index_slack, cx, cy, cz, radius)

    def _cell_size(self) -> float:
        return 2.0 * self.R

    def _update_volume(self, moved: np.ndarray) -> None:
        self.volume += _kernels.update_face_volumes(self.vertices, self.faces, self._origin,
                                                    self._offsets, self._vf, moved,
                                                    self._fvol, self._mark)

    # ------------------------------------------------------------------
    def step(self, pose: Pose, engaged: bool = True) -> StepStats:
        """Move the tool to ``pose`` over one frame.

        Engaged, the target follows the field (and is remeshed if a remesher
        is set); disengaged, only the tool moves.
        """
        if not isinstance(pose, Pose):
            raise TypeError(f"pose must be a core.motion.Pose, got {type(pose).__name__}")
        ms: dict[str, float] = {}
        t0 = time.perf_counter()
        advected = moved = substeps = 0
        splits = collapses = 0
        if engaged:
            plan = plan_frame(self.pose, pose, self.tool.bounding_radius, self.R, self.substep_fraction)
            k = self.recording.append(plan)
            substeps = plan.substeps
            t1 = time.perf_counter()
            ms["plan"] = 1e3 * (t1 - t0)
            b = plan.bound
            index = self._cull(b)
            t2 = time.perf_counter()
            ms["cull"] = 1e3 * (t2 - t1)
            changed = advect_recorded(self.vertices, index, self.recording, k, k + 1,
                                      self.tool, self.R, self.falloff)
            t3 = time.perf_counter()
            ms["advect"] = 1e3 * (t3 - t2)
            advected = len(index)
            moved_index = index[changed]
            moved = len(moved_index)
            t4 = time.perf_counter()
            self._update_volume(moved_index)
            if self._cell_index is not None and moved:
                self._index_slack = max(self._index_slack, _kernels.max_distance(
                    self.vertices, self._index_ref, moved_index))
            ms["volume"] = 1e3 * (time.perf_counter() - t4)
            self.pose = pose
            if self.remesher is not None and moved:
                splits, collapses, ms["remesh"], ms["replay"] = self.remesher(self, moved_index)
        self.pose = pose
        self.frame += 1
        return StepStats(frame=self.frame, engaged=engaged, volume=self.volume,
                         drift_pct=self.drift_pct, vertices_advected=advected,
                         vertices_moved=moved, substeps=substeps, tris=len(self.faces),
                         splits=splits, collapses=collapses, ms=ms)

    @property
    def drift_pct(self) -> float:
        """Volume change since the session started, percent of the start volume."""
        return 100.0 * (self.volume - self.volume_start) / self.volume_start

    def replay(self, rest_points) -> np.ndarray:
        """Carry rest positions through every recorded frame.

        Parameters
        ----------
        rest_points : (k, 3) float64, positions before any deformation

        Returns
        -------
        (k, 3) float64, where the deformation has taken them now
        """
        pts = np.array(as_vertices(rest_points, "rest points"), order="C")
        advect_recorded(pts, np.arange(len(pts), dtype=np.int64), self.recording, 0,
                        self.recording.n_frames, self.tool, self.R, self.falloff)
        return pts
