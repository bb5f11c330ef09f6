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

import numpy as np

from curlsculpt.core import constants
from curlsculpt.core.flow.integrate import advect_recorded
from curlsculpt.core.flow.motion import Pose, Recording, plan_frame
from curlsculpt.core.geometry.crossings import find_crossings
from curlsculpt.core.geometry.mesh import as_faces, as_vertices, require_closed_manifold
from curlsculpt.core.sculpt import _culling_kernels
from curlsculpt.core.sculpt.culling import BandCuller
from curlsculpt.core.sculpt.editable import EditableMesh
from curlsculpt.core.sculpt.stats import StepStats
from curlsculpt.core.tool import _kernels as _tool_kernels
from curlsculpt.core.tool.sdf import ToolAtPose, tool_at_pose


class ToolInsideTargetError(ValueError):
    """An engaged frame would start with target vertices inside the tool."""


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
    check_crossings : bool
        After each engaged frame that moved vertices, find the crossing
        triangle pairs among the faces the frame changed (around the moved
        and the new vertices; after a collapse, which renumbers vertices,
        every face with a vertex in the frame's bounding ball), against
        every face of the mesh
        (:func:`curlsculpt.core.geometry.crossings.find_crossings`);
        ``StepStats.crossings`` reports them and ``ms["check"]`` the time.
        A crossing a frame makes involves a face it changed, so it is found
        in that frame.
    """

    def __init__(self, vertices, faces, tool, pose: Pose, R: float = 0.1,
                 falloff: str = constants.DEFAULT_FALLOFF,
                 substep_fraction: float = constants.SUBSTEP_FRACTION, remesher=None,
                 check_crossings: bool = False):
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
        self.check_crossings = bool(check_crossings)
        self.recording = Recording()
        self.frame = 0
        #: Point-substeps integrated by :meth:`replay` so far.
        self.replay_work = 0
        self._was_engaged = False
        #: Why the current stroke was stopped (the remesher's
        #: ``stop_reason``: the triangle cap, or folding faster than
        #: refinement), else None.  Until the next disengaged frame, engaged
        #: frames move the tool as if lifted and deform nothing: the
        #: stroke ends cleanly instead of degrading.  A new stroke clears it.
        self.stroke_stopped: str | None = None
        self.mesh = EditableMesh(vertices, faces)
        self.culler = BandCuller(2.0 * R)
        self.volume_start = self.volume
        if hasattr(remesher, "attach"):
            remesher.attach(self)

    # ------------------------------------------------------------------
    # The mesh and its edits live in ``self.mesh`` (an :class:`EditableMesh`);
    # the session's own edit methods apply them with the tool at its pose.
    @property
    def vertices(self) -> np.ndarray:
        """(n, 3) float64, the target's current positions (a view of the mesh's buffer)."""
        return self.mesh.vertices

    @property
    def rest(self) -> np.ndarray:
        """(n, 3) float64, the target's rest positions."""
        return self.mesh.rest

    @property
    def faces(self) -> np.ndarray:
        """(m, 3) int64."""
        return self.mesh.faces

    @property
    def volume(self) -> float:
        """The target's enclosed volume now."""
        return self.mesh.volume

    def tool_at_pose(self) -> ToolAtPose:
        """The kernels' bundle of the tool at its current pose."""
        return tool_at_pose(self.tool, self.pose.position, self.pose.rotation)

    def replace_mesh(self, vertices: np.ndarray, faces: np.ndarray, rest: np.ndarray) -> None:
        """Swap in a remeshed target (same surface, new connectivity); O(n + m).

        Parameters
        ----------
        vertices, rest : (n, 3) float64
        faces : (m, 3) int64
        """
        self._was_engaged = False          # the next engaged frame checks the start again
        self.mesh.replace(vertices, faces, rest)

    def split_around(self, seeds: np.ndarray, fine: float, outside: float,
                     max_splits: int) -> tuple[np.ndarray, bool, float, bool]:
        """:meth:`EditableMesh.split_around` with the tool's band at its current pose."""
        return self.mesh.split_around(seeds, self.tool_at_pose(), self.R, fine, outside, max_splits)

    def collapse_around(self, seeds: np.ndarray, short: float, fine: float, outside: float,
                        max_normal_turn_deg: float = 60.0, max_rounds: int = 8) -> tuple[np.ndarray, int]:
        """:meth:`EditableMesh.collapse_around` with the tool's band at its current pose."""
        return self.mesh.collapse_around(seeds, short, self.tool_at_pose(), self.R, fine, outside,
                                         max_normal_turn_deg, max_rounds)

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
        inside = _tool_kernels.points_inside_tool(self.vertices, near,
                                                  *tool_at_pose(self.tool, c, pose.rotation))
        if len(inside) == 0 or depth == 0:
            return inside
        d, _ = self.tool.evaluate((self.vertices[inside] - pose.position) @ pose.rotation)
        return inside[d < -depth]

    def vertices_in_band(self, pose: Pose | None = None) -> np.ndarray:
        """Indices (k,) int64 of the target vertices where the field acts: ``d < R`` at ``pose``.

        ``d`` is the tool's signed distance (negative inside); ``pose``
        defaults to the current one.  The window tints them (the contact
        region).  Costs a ball cull over the vertices and one distance
        evaluation per vertex near the tool.
        """
        pose = self.pose if pose is None else pose
        if not isinstance(pose, Pose):
            raise TypeError(f"pose must be a curlsculpt.core.flow.motion.Pose, got {type(pose).__name__}")
        c = np.ascontiguousarray(pose.position, dtype=np.float64)
        near = _culling_kernels.points_in_ball(self.vertices, c[0], c[1], c[2],
                                               self.tool.bounding_radius + self.R)
        if len(near) == 0:
            return near
        d, _ = self.tool.evaluate((self.vertices[near] - c) @ pose.rotation)
        return near[d < self.R]

    # ------------------------------------------------------------------
    def step(self, pose: Pose, engaged: bool = True) -> StepStats:
        """Move the tool to ``pose`` over one frame.

        Engaged, the target follows the field (and is remeshed if a remesher
        is set); disengaged, only the tool moves.

        An engaged frame after the stroke was stopped
        (:attr:`stroke_stopped`) is played disengaged.

        Raises :class:`ToolInsideTargetError` (a ValueError), and changes
        nothing, when an engaged frame follows
        a disengaged one (or starts the session) while target vertices lie
        inside the tool (:meth:`vertices_inside_tool`): moved there lifted,
        the tool would drag that material through itself.
        """
        if not isinstance(pose, Pose):
            raise TypeError(f"pose must be a curlsculpt.core.flow.motion.Pose, got {type(pose).__name__}")
        if not engaged:
            self.stroke_stopped = None         # a lifted frame ends a stopped stroke
        elif self.stroke_stopped is not None:
            engaged = False                    # stopped: the tool moves on as if lifted
        if engaged and not self._was_engaged:
            inside = self.vertices_inside_tool()
            if len(inside):
                raise ToolInsideTargetError(
                    f"the tool is inside the target ({len(inside)} vertices deeper than "
                    f"{constants.INSIDE_TOLERANCE:g} R): lift it clear before engaging")
        if engaged and not self._was_engaged and hasattr(self.remesher, "new_stroke"):
            self.remesher.new_stroke()
        self._was_engaged = bool(engaged)
        ms: dict[str, float] = {}
        t0 = time.perf_counter()
        advected = moved = substeps = advect_work = crossings = 0
        splits = collapses = 0
        replay_work = self.replay_work
        if engaged:
            plan = plan_frame(self.pose, pose, self.tool.bounding_radius, self.R, self.substep_fraction)
            k = self.recording.append(plan)
            substeps = plan.substeps
            t1 = time.perf_counter()
            ms["plan"] = 1e3 * (t1 - t0)
            b = plan.bound
            index = self.culler.cull(self.vertices, b, self.mesh.renumbered)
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
            self.mesh.refresh_volume(moved_index)
            self.culler.note_moved(self.vertices, moved_index)
            ms["volume"] = 1e3 * (time.perf_counter() - t4)
            self.pose = pose
            numbering, n_before = self.mesh.renumbered, len(self.vertices)
            if self.remesher is not None and moved:
                splits, collapses, ms["remesh"], ms["replay"] = self.remesher(self, moved_index)
                self.stroke_stopped = getattr(self.remesher, "stop_reason", None)
            if self.check_crossings and moved:
                t5 = time.perf_counter()
                if self.mesh.renumbered == numbering:     # no collapse: the moved and the new vertices
                    changed = np.concatenate([moved_index, np.arange(n_before, len(self.vertices))])
                    crossings = len(find_crossings(self.vertices, self.faces, self.mesh.faces_around(changed)))
                else:
                    crossings = len(self.crossings_in_ball(b))
                ms["check"] = 1e3 * (time.perf_counter() - t5)
        self.pose = pose
        self.frame += 1
        return StepStats(frame=self.frame, engaged=engaged, volume=self.volume,
                         drift_pct=self.drift_pct, vertices_advected=advected,
                         vertices_moved=moved, substeps=substeps, tris=len(self.faces),
                         splits=splits, collapses=collapses, ms=ms, advect_substeps=advect_work,
                         replay_substeps=self.replay_work - replay_work, crossings=crossings)

    def crossings_in_ball(self, bound) -> np.ndarray:
        """Crossing face pairs (p, 2) int64 with a face that has a vertex in ``bound`` = (cx, cy, cz, radius)."""
        cx, cy, cz, radius = bound
        near = _culling_kernels.points_in_ball(self.vertices, cx, cy, cz, radius)
        return find_crossings(self.vertices, self.faces, self.mesh.faces_around(near))

    def off_surface(self, tolerance: float | None = None) -> np.ndarray:
        """Indices (k,) int64 of the vertices off the exact deformed surface.

        A vertex is on it when it lies where replaying its own rest position
        through the recording puts it (advected vertices, and new ones
        placed by replay, are there to rounding).  The remesher leaves a
        vertex off it where the exact position would fold a triangle (kept
        at its chord midpoint) or lies inside the tool (pushed out).
        ``tolerance`` (scene units) defaults to
        ``constants.OFF_SURFACE_TOLERANCE`` times the target's size.  Costs
        one replay of every vertex (not counted in :attr:`replay_work`).
        """
        if tolerance is None:
            tolerance = constants.OFF_SURFACE_TOLERANCE * float(np.ptp(self.vertices, axis=0).max())
        pts = np.array(self.rest, order="C")
        advect_recorded(pts, np.arange(len(pts), dtype=np.int64), self.recording, 0,
                        self.recording.n_frames, self.tool, self.R, self.falloff)
        return np.flatnonzero(np.linalg.norm(pts - self.vertices, axis=1) > tolerance).astype(np.int64)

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
