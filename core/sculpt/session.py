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

from curlsculpt.core import constants
from curlsculpt.core.flow.integrate import advect_recorded
from curlsculpt.core.flow.motion import Pose, Recording, plan_frame
from curlsculpt.core.geometry import _kernels as _geometry_kernels
from curlsculpt.core.geometry.mesh import as_faces, as_vertices, require_closed_manifold
from curlsculpt.core.sculpt import _culling_kernels, _remesh_kernels
from curlsculpt.core.sculpt import _kernels as _edit_kernels
from curlsculpt.core.tool import _kernels as _tool_kernels


class ToolInsideTargetError(ValueError):
    """An engaged frame would start with target vertices inside the tool."""


@dataclass
class StepStats:
    """What one frame did.

    ``ms`` maps a stage name (``plan``, ``cull``, ``advect``, ``remesh``,
    ``replay``, ``volume``) to milliseconds; ``engine_ms`` is their sum.
    ``advect_substeps`` and ``replay_substeps`` count the point-substeps
    of RK4 integrated by the frame's advection and by the replay of its
    new (and merged) vertices: the replay integrates each new vertex
    through every recorded frame whose band it reached.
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
    advect_substeps: int = 0
    replay_substeps: int = 0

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
            raise TypeError(f"pose must be a curlsculpt.core.flow.motion.Pose, got {type(pose).__name__}")
        self.tool = tool
        self.pose = pose
        self.R = R
        self.falloff = falloff
        self.substep_fraction = float(substep_fraction)
        self.remesher = remesher
        self.recording = Recording()
        self.frame = 0
        #: Point-substeps integrated by :meth:`replay` so far.
        self.replay_work = 0
        self._was_engaged = False
        # Volume bookkeeping: per-face tetrahedron volumes about a fixed
        # origin, updated only around moved vertices (DESIGN section 6).
        self._origin = vertices.mean(axis=0)
        self.replace_mesh(vertices, faces, vertices)
        self.volume_start = self.volume
        if hasattr(remesher, "attach"):
            remesher.attach(self)

    # ------------------------------------------------------------------
    # Storage.  The mesh lives in the leading rows of buffers with spare
    # capacity (``vertices``, ``rest`` and ``faces`` are views of them), so
    # that a remesher can append vertices and faces and rewrite face rows in
    # place; vertex -> face incidence is kept as corner lists
    # (``core._kernels.build_corner_lists``) that such edits update in
    # O(1) per corner, and the per-face volumes are updated on the edited
    # rows only.  A frame that only splits therefore costs in proportion to
    # the edited region, not to the mesh.

    def replace_mesh(self, vertices: np.ndarray, faces: np.ndarray, rest: np.ndarray) -> None:
        """Swap in a remeshed target (same surface, new connectivity); O(n + m).

        Parameters
        ----------
        vertices, rest : (n, 3) float64
        faces : (m, 3) int64
        """
        self._was_engaged = False          # the next engaged frame checks the start again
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
        self._mark = np.zeros(fcap, np.uint8)
        self._vmark = np.zeros(cap, np.uint8)
        self._set_counts(n, m)
        _edit_kernels.build_corner_lists(self.faces, n, self._head, self._next, self._prev)
        self._fvol[:m] = _geometry_kernels.face_volumes(self.vertices, self.faces, self._origin)
        self.volume = float(self._fvol[:m].sum())
        self._drop_cell_index()

    def _drop_cell_index(self) -> None:
        # The cull index buckets reference positions (the vertices as they
        # are now); it is built lazily once the numbering has stayed the same
        # for a few frames.  Splits append vertices and keep it (vertices
        # added since it was built are scanned plainly); replacing the mesh
        # or a collapse renumbers vertices and drops it.
        self._cell_index = None
        self._index_ref = None
        self._index_slack = 0.0
        self._steady_frames = 0

    def _set_counts(self, n: int, m: int) -> None:
        self.vertices = self._V[:n]
        self.rest = self._R[:n]
        self.faces = self._F[:m]

    def _grow_face_arrays(self, fcap: int) -> None:
        old = self._fvol.shape[0]
        if fcap <= old:
            return
        for name, fill in (("_fvol", 0.0), ("_mark", 0)):
            arr = getattr(self, name)
            bigger = np.full(fcap, fill, dtype=arr.dtype)
            bigger[:old] = arr
            setattr(self, name, bigger)
        for name in ("_next", "_prev"):
            arr = getattr(self, name)
            bigger = np.empty(3 * fcap, np.int64)
            bigger[:3 * old] = arr
            setattr(self, name, bigger)

    def _reserve(self, extra_vertices: int, extra_faces: int) -> None:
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

    def split_around(self, seeds: np.ndarray, fine: float, outside: float,
                     max_splits: int) -> tuple[np.ndarray, bool, float, bool]:
        """Split the too-long edges around ``seeds`` (k,) int64 in place (longest-edge bisection).

        An edge is too long above ``fine`` (scene units) where its midpoint
        lies in the tool's band ``|d| < R`` at the current pose, above
        ``outside`` elsewhere (``fine >= outside`` turns the band test off);
        see :func:`core._remesh_kernels.split_around`.  New vertices sit at
        their edges' midpoints (current and rest); the volume is updated by
        the splits' rounding.

        Returns
        -------
        new : (t,) int64, indices of the new vertices (appended)
        any_long : bool, whether an edge around ``seeds`` was too long
        shortest : float, the shortest edge around ``seeds`` before splitting
        stopped : bool, whether ``max_splits`` stopped splitting with work left
        """
        kind, params, coeffs, origin, spacing = self.tool.kernel_args()
        centre = np.ascontiguousarray(self.pose.position, dtype=np.float64)
        rot = np.ascontiguousarray(self.pose.rotation, dtype=np.float64).reshape(9)
        seeds = np.ascontiguousarray(seeds, dtype=np.int64)
        n0 = len(self.vertices)
        first = None
        total = 0
        while True:
            room = max(256, len(self.vertices) // 16)
            self._reserve(room, 2 * room)
            nv, nf, k, any_long, shortest, delta, full = _remesh_kernels.split_around(
                self._V, self._R, self._F, len(self.vertices), len(self.faces), self._head, self._next,
                self._prev, self._fvol, self._origin, self._vmark, seeds, centre, rot, kind, params,
                coeffs, origin, spacing, self.R, float(fine), float(outside), int(max_splits) - total)
            self._set_counts(nv, nf)
            self.volume += delta
            total += k
            if first is None:
                first = (bool(any_long), float(shortest))
            if not full:
                break
            # Stopped early: the kernel left flagged the new vertices that may
            # still refine.  Go on from the seeds and those, in bigger buffers.
            made = np.arange(n0, nv, dtype=np.int64)
            near = made[(self._vmark[made] & _remesh_kernels._NEAR) != 0]
            self._vmark[made] = 0
            if total >= max_splits:
                return made, first[0], first[1], True
            self._reserve(2 * (nv - n0) + room, 4 * (nv - n0) + 2 * room)
            seeds = np.concatenate([seeds, near])
        return np.arange(n0, len(self.vertices), dtype=np.int64), first[0], first[1], False

    def collapse_around(self, seeds: np.ndarray, short: float, fine: float, outside: float,
                        max_normal_turn_deg: float = 60.0, max_rounds: int = 8) -> tuple[np.ndarray, int]:
        """Collapse edges shorter than ``short`` between ``seeds`` (k,) int64 vertices, in place.

        See :func:`core._remesh_kernels.collapse_around`: shortest first,
        each collapse checked for the link condition, valences, normal turns
        above ``max_normal_turn_deg`` and new edges too long for
        :meth:`split_around` with ``fine``/``outside``.  The buffers are
        compacted (vertices and faces renumbered), so the cull index is
        dropped; the volume is updated.

        Returns
        -------
        merged : (t,) int64, sorted indices of the vertices placed at an edge midpoint
        count : int, the number of collapses
        """
        kind, params, coeffs, origin, spacing = self.tool.kernel_args()
        nv, nf, count, merged, delta = _remesh_kernels.collapse_around(
            self._V, self._R, self._F, len(self.vertices), len(self.faces), self._head, self._next,
            self._prev, self._fvol, self._origin, self._vmark, np.ascontiguousarray(seeds, dtype=np.int64),
            float(short), float(np.cos(np.radians(max_normal_turn_deg))), constants.DEGENERATE_AREA_REL,
            np.ascontiguousarray(self.pose.position, dtype=np.float64),
            np.ascontiguousarray(self.pose.rotation, dtype=np.float64).reshape(9), kind, params, coeffs,
            origin, spacing, self.R, float(fine), float(outside), int(max_rounds))
        if count == 0:
            return merged, 0
        self._set_counts(nv, nf)
        self.volume += delta
        self._drop_cell_index()
        return np.unique(merged), int(count)

    def flip_edges(self, seeds: np.ndarray) -> int:
        """Flip edges of badly shaped triangles around ``seeds`` (k,) int64; returns the flips.

        See :func:`core._kernels.flip_edges` and the ``FLIP_*`` constants.
        The volume is updated by what the flips change (the tetrahedron
        between the two diagonals of each flipped quad).
        """
        c = constants
        flips, delta = _edit_kernels.flip_edges(
            self.vertices, self.faces, self._head, self._next, self._prev, self._fvol, self._origin,
            np.ascontiguousarray(seeds, dtype=np.int64), self._mark,
            float(np.cos(np.radians(c.FLIP_TRIGGER_DEG))), float(np.cos(np.radians(c.FLIP_PLANAR_DEG))),
            c.FLIP_GAIN_COS, 4 * len(seeds) + 16)
        self.volume += delta
        return int(flips)

    def faces_around(self, vertex_index: np.ndarray) -> np.ndarray:
        """Sorted ids (k,) int64 of the faces incident on ``vertex_index`` (i,) int64."""
        return np.sort(_edit_kernels.faces_around(self._head, self._next, vertex_index, self._mark))

    def _cull(self, bound: np.ndarray) -> np.ndarray:
        """Indices (sorted) of the vertices inside a frame's bounding ball.

        A plain pass over all vertices, until the topology has been steady
        for ``CULL_INDEX_AFTER_FRAMES`` frames on a mesh of at least
        ``CULL_INDEX_MIN_VERTICES``: then a cell index of the current
        positions is built, and later culls visit only the cells within the
        ball's radius plus the farthest any vertex has moved since.  Vertices
        appended since the index was built are tested one by one; past an
        eighth of the indexed count the index is rebuilt.
        """
        cx, cy, cz, radius = bound
        if self._cell_index is None:
            self._steady_frames += 1
            if (len(self.vertices) >= constants.CULL_INDEX_MIN_VERTICES
                    and self._steady_frames > constants.CULL_INDEX_AFTER_FRAMES):
                self._build_cell_index()
            else:
                return _culling_kernels.points_in_ball(self.vertices, cx, cy, cz, radius)
        n_ref = len(self._index_ref)
        if len(self.vertices) - n_ref > n_ref // 8:
            self._build_cell_index()       # too many vertices added since: rebuild
            n_ref = len(self._index_ref)
        lo, dims, start, items = self._cell_index
        found = np.sort(_culling_kernels.points_in_ball_indexed(self.vertices, lo, dims, start, items,
                                                        self._cell_size(), self._index_slack,
                                                        cx, cy, cz, radius))
        if len(self.vertices) == n_ref:
            return found
        tail = _culling_kernels.points_in_ball(self.vertices[n_ref:], cx, cy, cz, radius)
        return np.concatenate([found, tail + n_ref])

    def _build_cell_index(self) -> None:
        self._index_ref = self.vertices.copy()
        self._index_slack = 0.0
        self._cell_index = _culling_kernels.build_cell_index(self._index_ref, self._cell_size())

    def _cell_size(self) -> float:
        return 2.0 * self.R

    def vertices_inside_tool(self, pose: Pose | None = None, depth: float | None = None) -> np.ndarray:
        """Indices (k,) int64 of the target vertices deeper than ``depth`` inside the tool.

        ``pose`` defaults to the current tool pose, ``depth`` (scene units,
        >= 0) to ``constants.INSIDE_TOLERANCE * R``.
        """
        pose = self.pose if pose is None else pose
        if not isinstance(pose, Pose):
            raise TypeError(f"pose must be a curlsculpt.core.flow.motion.Pose, got {type(pose).__name__}")
        depth = constants.INSIDE_TOLERANCE * self.R if depth is None else float(depth)
        if not (np.isfinite(depth) and depth >= 0):
            raise ValueError(f"depth must be a length >= 0, got {depth!r}")
        c = np.ascontiguousarray(pose.position, dtype=np.float64)
        near = _culling_kernels.points_in_ball(self.vertices, c[0], c[1], c[2], self.tool.bounding_radius)
        kind, params, coeffs, origin, spacing = self.tool.kernel_args()
        inside = _tool_kernels.points_inside_tool(
            self.vertices, near, c, np.ascontiguousarray(pose.rotation, dtype=np.float64).reshape(9),
            kind, params, coeffs, origin, spacing)
        if len(inside) == 0 or depth == 0:
            return inside
        d, _ = self.tool.evaluate((self.vertices[inside] - pose.position) @ pose.rotation)
        return inside[d < -depth]

    def refresh_volume(self, vertex_index: np.ndarray) -> None:
        """Update the volume after the vertices ``vertex_index`` (k,) int64 moved."""
        self.volume += _edit_kernels.update_face_volumes(self.vertices, self.faces, self._origin,
                                                    self._head, self._next, vertex_index,
                                                    self._fvol, self._mark)

    # ------------------------------------------------------------------
    def step(self, pose: Pose, engaged: bool = True) -> StepStats:
        """Move the tool to ``pose`` over one frame.

        Engaged, the target follows the field (and is remeshed if a remesher
        is set); disengaged, only the tool moves.

        Raises :class:`ToolInsideTargetError` (a ValueError), and changes
        nothing, when an engaged frame follows
        a disengaged one (or starts the session) while target vertices lie
        inside the tool (:meth:`vertices_inside_tool`): moved there lifted,
        the tool would drag that material through itself.
        """
        if not isinstance(pose, Pose):
            raise TypeError(f"pose must be a curlsculpt.core.flow.motion.Pose, got {type(pose).__name__}")
        if engaged and not self._was_engaged:
            inside = self.vertices_inside_tool()
            if len(inside):
                raise ToolInsideTargetError(
                    f"the tool is inside the target ({len(inside)} vertices deeper than "
                    f"{constants.INSIDE_TOLERANCE:g} R): lift it clear before engaging")
        self._was_engaged = bool(engaged)
        ms: dict[str, float] = {}
        t0 = time.perf_counter()
        advected = moved = substeps = advect_work = 0
        splits = collapses = 0
        replay_work = self.replay_work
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
            changed, advect_work = advect_recorded(self.vertices, index, self.recording, k, k + 1,
                                                   self.tool, self.R, self.falloff, return_work=True)
            t3 = time.perf_counter()
            ms["advect"] = 1e3 * (t3 - t2)
            advected = len(index)
            moved_index = index[changed]
            moved = len(moved_index)
            t4 = time.perf_counter()
            self.refresh_volume(moved_index)
            if self._cell_index is not None and moved:
                self._index_slack = max(self._index_slack, _culling_kernels.max_distance(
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
                         splits=splits, collapses=collapses, ms=ms, advect_substeps=advect_work,
                         replay_substeps=self.replay_work - replay_work)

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
        _, work = advect_recorded(pts, np.arange(len(pts), dtype=np.int64), self.recording, 0,
                                  self.recording.n_frames, self.tool, self.R, self.falloff, return_work=True)
        self.replay_work += work
        return pts
