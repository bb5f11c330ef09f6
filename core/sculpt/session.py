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
from dataclasses import dataclass
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np

from curlsculpt.core import constants
from curlsculpt.core.flow.fields import CarveWindow, LeverBand, carve_drop, lever_kernel_args
from curlsculpt.core.flow.integrate import advect_recorded, field_params
from curlsculpt.core.flow.motion import Pose, Recording, motion_parts, plan_frame, without_twist
from curlsculpt.core.geometry.crossings import find_crossings
from curlsculpt.core.geometry.matrix3 import det3, solve3
from curlsculpt.core.geometry.mesh import as_faces, as_vertices, require_closed_manifold
from curlsculpt.core.sculpt import _culling_kernels
from curlsculpt.core.sculpt.backstop import BackstopJob, BackstopResult, resolve_crossings, run_backstop_job
from curlsculpt.core.sculpt.culling import BandCuller
from curlsculpt.core.sculpt.editable import EditableMesh
from curlsculpt.core.sculpt.stats import StepStats
from curlsculpt.core.tool import distance_kernels as _tool_kernels
from curlsculpt.core.tool.sdf import ToolAtPose, tool_at_pose


def enclosing_sphere(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest sphere (4,) holding spheres ``a`` and ``b``, each (cx, cy, cz, radius)."""
    d = float(np.linalg.norm(b[:3] - a[:3]))
    if d + b[3] <= a[3]:
        return a.copy()
    if d + a[3] <= b[3]:
        return b.copy()
    radius = 0.5 * (d + a[3] + b[3])
    centre = a[:3] + (b[:3] - a[:3]) * ((radius - a[3]) / d)
    return np.array([centre[0], centre[1], centre[2], radius])


class ToolInsideTargetError(ValueError):
    """An engaged frame would start with target vertices inside the tool."""


class RegionCheck(NamedTuple):
    """The check of a deferred stroke-end backstop's region, to run elsewhere (:meth:`SculptSession.region_check`).

    Attributes
    ----------
    version : int
        Which region due it was made for (:meth:`SculptSession.backstop_job` takes its pairs only for that one).
    query : (k,) int64
        The faces with a vertex in the region: the crossing pairs due are
        ``find_crossings(vertices, faces, query)``.
    """

    version: int
    query: np.ndarray


def backstop_new_points(result: BackstopResult) -> np.ndarray:
    """The vertices (k, 3) a backstop's ``result`` made or moved, whose rest positions :meth:`SculptSession.unreplay` finds.

    Empty when the session would not take the result (unchanged, or not a closed manifold).
    """
    if not (result.changed and result.manifold):
        return np.empty((0, 3))
    return result.vertices[result.source < 0]


def run_session_backstop(job: BackstopJob, session: "SculptSession") -> tuple[BackstopResult, np.ndarray]:
    """A deferred backstop, whole: :func:`~curlsculpt.core.sculpt.backstop.run_backstop_job` and the rest positions
    (:meth:`SculptSession.unreplay`) of the vertices it made or moved (:func:`backstop_new_points`).

    ``session`` is the session that made ``job`` (or a copy of it, pickled
    to a worker process with the job: the recording and the tools are what
    ``unreplay`` runs backwards through); it is not changed.  Returns the
    result and the rest positions (k, 3) float64 for
    :meth:`SculptSession.apply_backstop`.
    """
    result = run_backstop_job(job)
    points = backstop_new_points(result)
    return result, (session.unreplay(points) if len(points) else np.empty((0, 3)))


@dataclass(frozen=True)
class FieldTuning:
    """The field's less common choices, :class:`SculptSession`'s keywords beside ``field`` and ``mode``.

    Attributes
    ----------
    falloff : str
        ``"paper"`` (default) or ``"smooth"``.
    substep_fraction : float
        A substep moves a tool surface point by at most this fraction of R.
    band_max : float, optional
        The lever band's widest (scene units); by default
        ``constants.LEVER_BAND_RATIO`` times R, at most the tool's
        ``max_band``.  Ignored by the paper field.

    Raises
    ------
    ValueError
        A value out of its range, quoting what was received.
    """

    falloff: str = constants.DEFAULT_FALLOFF
    substep_fraction: float = constants.SUBSTEP_FRACTION
    band_max: float | None = None

    def __post_init__(self):
        if self.falloff not in constants.FALLOFFS:
            raise ValueError(f"falloff must be one of {sorted(constants.FALLOFFS)}, got {self.falloff!r}")
        if not (0 < self.substep_fraction <= 1):
            raise ValueError(f"substep_fraction must be in (0, 1], got {self.substep_fraction!r}")
        object.__setattr__(self, "substep_fraction", float(self.substep_fraction))
        band_max = self.band_max
        if band_max is not None and not (isinstance(band_max, (int, float, np.integer, np.floating))
                                         and np.isfinite(band_max) and band_max > 0):
            raise ValueError(f"band_max must be a positive length or None, got {band_max!r}")


@runtime_checkable
class SessionRemesher(Protocol):
    """What :class:`SculptSession` asks of its remesher (:class:`curlsculpt.core.sculpt.remesher.Remesher`).

    ``attach(session)`` when the session starts, ``new_stroke()`` when a
    stroke begins, ``new_frame(budgeted)`` before each frame (whether its
    step has a work budget), ``remesher(session, moved_index)`` after each engaged
    frame (returning ``(splits, collapses, ms_remesh, ms_replay)``), and
    ``stop_reason``: None, or why the stroke must stop.
    """

    stop_reason: str | None

    def attach(self, session) -> None: ...

    def new_stroke(self) -> None: ...

    def new_frame(self, budgeted: bool) -> None: ...

    def __call__(self, session, moved: np.ndarray) -> tuple[int, int, float, float]: ...


class FrameRemesher:
    """A plain function ``fn(session, moved_index)`` as a :class:`SessionRemesher`: it never stops a stroke."""

    stop_reason = None

    def __init__(self, fn):
        if not callable(fn):
            raise TypeError(f"remesher must be callable, got {type(fn).__name__}")
        self.fn = fn

    def attach(self, session) -> None:
        """Nothing to fix when the session starts."""

    def new_stroke(self) -> None:
        """Nothing to forget when a stroke begins."""

    def new_frame(self, budgeted: bool) -> None:
        """No budget to start."""

    def __call__(self, session, moved: np.ndarray) -> tuple[int, int, float, float]:
        return self.fn(session, moved)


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
    falloff, substep_fraction, band_max
        Keywords of :class:`FieldTuning` (see there).
    field : str
        ``"lever"`` (default): the band is R thick straight ahead of the
        tool and widens beside it, where the motion's lever is long, up to
        ``band_max`` (:class:`curlsculpt.core.flow.fields.LeverBand`), so
        that what a tool displaces has room to pass; ``"paper"``: the
        paper's band, R thick everywhere.  With ``"lever"`` a turn that
        carries the tool into itself is left out of the field: all of a
        sphere tool's turn (about its centre, the pivot), and a solid of
        revolution's twist about its axis (the pawn's): such a turn
        displaces nothing, its surface moving within itself (``u·n = 0``),
        but its slip sheared the band into pleats (docs/method.md, "A
        turn into itself").
    mode : str
        ``"paper"`` (default here): the field carries what the tool
        displaces round to its back; ``"carve"``: the field is windowed to
        the tool's leading side (:class:`curlsculpt.core.flow.fields.CarveWindow`),
        it pushes but does not pull, so a drag leaves a groove (docs/method.md,
        "Carve mode").  Either band (``field``) serves either mode.
    remesher : SessionRemesher or callable, optional
        Called after each engaged frame as ``remesher(session, moved_index)``
        and returns ``(splits, collapses, ms_remesh, ms_replay)``: a
        :class:`curlsculpt.core.sculpt.remesher.Remesher`, or any
        :class:`SessionRemesher`; a plain function is wrapped in a
        :class:`FrameRemesher` (the same holds for the ``remesher``
        attribute when it is set later).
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

    def __init__(self, vertices, faces, tool, pose: Pose, R: float = 0.1, remesher=None,
                 check_crossings: bool = False, field: str = constants.DEFAULT_FIELD, mode: str = "paper",
                 **tuning):
        tuning = FieldTuning(**tuning)
        falloff, substep_fraction, band_max = tuning.falloff, tuning.substep_fraction, tuning.band_max
        vertices = as_vertices(vertices, "target vertices")
        faces = as_faces(faces, len(vertices), "target faces")
        require_closed_manifold(vertices, faces, "target")
        R = float(R) if np.isscalar(R) else R
        if not isinstance(R, float) or not np.isfinite(R) or R <= 0:
            raise ValueError(f"field radius R must be a positive finite number, got {R!r}")
        if R > tool.max_band:
            raise ValueError(f"field radius R={R:g} exceeds what the tool's distance grid supports "
                             f"({tool.max_band:g}); rebuild the grid with a larger max_band")
        if not isinstance(pose, Pose):
            raise TypeError(f"pose must be a curlsculpt.core.flow.motion.Pose, got {type(pose).__name__}")
        if field not in constants.FIELDS:
            raise ValueError(f"field must be one of {list(constants.FIELDS)}, got {field!r}")
        if mode not in constants.MODES:
            raise ValueError(f"mode must be one of {list(constants.MODES)}, got {mode!r}")
        if band_max is not None and field == "lever" and band_max > tool.max_band:
            raise ValueError(f"band_max={band_max:g} exceeds what the tool's distance grid supports "
                             f"({tool.max_band:g}); rebuild the grid with a larger max_band")
        self.R = R
        #: The field: ``"lever"`` or ``"paper"`` (see the class docstring),
        #: and the lever band (None for the paper's).
        self.field = field
        self.lever = None
        if field == "lever":
            widest = constants.LEVER_BAND_RATIO * R if band_max is None else float(band_max)
            widest = max(R, min(widest, tool.max_band))
            self.lever = LeverBand(widest, constants.LEVER_SLOPE) if widest > R else None
        #: The tools' signed distances, their poses and their recordings
        #: (tool 0 is the one given here; :meth:`add_tool` adds more).
        self.tools = [tool]
        #: ``"paper"`` or ``"carve"`` (the class docstring) and each tool's carve window (None: paper).
        self.mode = mode
        self.carves = [self._carve_window(tool)]
        self.poses = [pose]
        self.recordings = [Recording()]
        #: The tool the per-tool methods act on (:attr:`tool`, :attr:`pose`,
        #: :meth:`tool_at_pose`, the remesher's band): 0 outside a frame;
        #: during :meth:`step_tools`, the tool whose part of the frame runs.
        self.active = 0
        self._engaged_before = [False]
        # The order of every recorded frame: the tool of each, and the runs
        # of consecutive frames of one tool, [tool, first, stop] in that
        # tool's recording (what replay walks through).
        self._timeline: list[int] = []
        self._runs: list[list[int]] = []
        # A sphere (4,) holding every engaged part's band since the last
        # take_unchecked_region (None: nothing moved since).
        self._unchecked: np.ndarray | None = None
        self.falloff = falloff
        self.substep_fraction = substep_fraction
        #: The most substeps one recorded frame integrates: a step whose motion needs more is played
        #: as several recorded frames along its path, each remeshed before the next, so that the
        #: surface is refined as fast as a fast tool stretches it (``constants.MOST_FRAME_SUBSTEPS``
        #: with the lever field; None, one frame a step whatever its motion, with the paper's, whose
        #: Table 1 and figures time the paper's frames).  Replay follows the recorded frames, so it
        #: stays exact either way.
        self.most_frame_substeps = constants.MOST_FRAME_SUBSTEPS if field == "lever" else None
        #: Point-substeps the last engaged recorded frame advected per substep (a step's work budget
        #: asks it whether a part of :attr:`most_frame_substeps` would overspend).
        self._work_per_substep = 0.0
        self.remesher = remesher
        self.check_crossings = bool(check_crossings)
        self.frame = 0
        #: Point-substeps integrated by :meth:`replay` so far.
        self.replay_work = 0
        #: Why the current stroke was stopped (the remesher's
        #: ``stop_reason``: the triangle cap, or folding faster than
        #: refinement), else None.  Until the next disengaged frame, engaged
        #: frames move the tool as if lifted and deform nothing: the
        #: stroke ends cleanly instead of degrading.  A new stroke clears it.
        self.stroke_stopped: str | None = None
        # Each recording's frame count when the current (or last) stroke began (None before any).
        self._stroke_first: list[int] | None = None
        # The deferred backstop (defer_backstop): the region of the strokes whose end it waits for,
        # the token of the job out (None: none) and the last token given.
        self._backstop_due: np.ndarray | None = None
        # An edit outside the strokes (note_edit) whose crossings, anywhere, the deferred backstop finds.
        self._edit_due = False
        self._open_job: int | None = None
        self._jobs_made = 0
        # Counts the changes of _backstop_due: a RegionCheck is taken back only for the region it was made for.
        self._due_version = 0
        # The region (a ball, or None for the whole mesh) of the job out, and how many more times a
        # backstop's region may be checked again after it changed the mesh (constants.BACKSTOP_RECHECKS).
        self._job_region: np.ndarray | None = None
        self._rechecks_left = constants.BACKSTOP_RECHECKS
        self.mesh = EditableMesh(vertices, faces)
        self.culler = BandCuller(2.0 * self.band_max)
        self.volume_start = self.volume
        if self.remesher is not None:
            self.remesher.attach(self)

    @property
    def remesher(self) -> SessionRemesher | None:
        """The remesher called after each engaged frame (None: no remeshing); see the class docstring."""
        return self._remesher

    @remesher.setter
    def remesher(self, remesher) -> None:
        if remesher is not None and not isinstance(remesher, SessionRemesher):
            remesher = FrameRemesher(remesher)
        self._remesher = remesher

    @property
    def band_max(self) -> float:
        """The widest the band gets (scene units): the lever band's ``band_max``, R for the paper's field."""
        return self.R if self.lever is None else self.lever.reach(self.R)

    def _carve_window(self, tool) -> CarveWindow | None:
        """Carve mode's window for ``tool`` (its ramp from R, its drop its reach down, its floor from its
        bounding radius ``rho``: ``CARVE_FLOOR_RATIO rho`` high, ``sqrt(2 rho floor)`` wide at the bottom);
        None in paper mode."""
        if self.mode != "carve":
            return None
        rho = float(tool.bounding_radius)
        floor = constants.CARVE_FLOOR_RATIO * rho
        return CarveWindow(constants.CARVE_RAMP_RATIO * self.R, constants.CARVE_SIDE_SHARE,
                           carve_drop(tool) + constants.CARVE_DROP_BAND * self.R, constants.CARVE_BLEND_RATIO * self.R,
                           floor, float(np.sqrt(2.0 * rho * floor)) if floor > 0 else 1.0)

    @property
    def lever_args(self) -> tuple[float, float]:
        """The lever band as the flow kernels take it: ``(k^2, R_max^2 - R^2)``, ``(0, 0)`` for the paper's."""
        return lever_kernel_args(self.lever, self.R)

    # ------------------------------------------------------------------
    # The mesh and its edits live in ``self.mesh`` (an :class:`EditableMesh`);
    # the session's own edit methods apply them with the tool at its pose.
    @property
    def tool(self):
        """The active tool's signed distance (tool 0 outside :meth:`step_tools`)."""
        return self.tools[self.active]

    @property
    def pose(self) -> Pose:
        """The active tool's pose (tool 0's outside :meth:`step_tools`)."""
        return self.poses[self.active]

    @pose.setter
    def pose(self, pose: Pose) -> None:
        if not isinstance(pose, Pose):
            raise TypeError(f"pose must be a curlsculpt.core.flow.motion.Pose, got {type(pose).__name__}")
        self.poses[self.active] = pose

    @property
    def recording(self) -> Recording:
        """The active tool's recording (tool 0's outside a frame)."""
        return self.recordings[self.active]

    @property
    def stroke_open(self) -> bool:
        """Whether a stroke is open: some tool's last frame was engaged (its lifted frame ends it)."""
        return any(self._engaged_before)

    @property
    def recorded_frames(self) -> int:
        """Engaged tool-frames recorded so far, all tools together (what undo truncates to)."""
        return len(self._timeline)

    def add_tool(self, tool, pose: Pose) -> int:
        """Add another tool, lifted, at ``pose``; returns its index (tool 0 is the first).

        Several tools act together through :meth:`step_tools`; the field
        they make is the sum of theirs (docs/method.md, "Several tools").
        ``tool`` must support the session's R (``R <= tool.max_band``).
        """
        if not isinstance(pose, Pose):
            raise TypeError(f"pose must be a curlsculpt.core.flow.motion.Pose, got {type(pose).__name__}")
        if not hasattr(tool, "kernel_args") or not hasattr(tool, "max_band"):
            raise TypeError(f"tool must be a SphereSDF or SignedDistanceGrid, got {type(tool).__name__}")
        if self.band_max > tool.max_band:
            raise ValueError(f"the field's band ({self.band_max:g}) exceeds what the new tool's distance grid supports "
                             f"({tool.max_band:g}); rebuild its grid with a larger max_band")
        self.tools.append(tool)
        self.carves.append(self._carve_window(tool))
        self.poses.append(pose)
        self.recordings.append(Recording())
        self._engaged_before.append(False)
        return len(self.tools) - 1

    def truncate_recording(self, n_frames: int) -> None:
        """Forget every recorded tool-frame from ``n_frames`` (a :attr:`recorded_frames` count) on (undo)."""
        n_frames = max(0, int(n_frames))
        if n_frames >= len(self._timeline):
            return
        del self._timeline[n_frames:]
        counts = np.bincount(np.asarray(self._timeline, dtype=np.int64), minlength=len(self.tools))
        for t, rec in enumerate(self.recordings):
            rec.truncate(int(counts[t]))
        self._runs = []
        seen = [0] * len(self.tools)
        for t in self._timeline:
            self._note_run(t, seen[t])
            seen[t] += 1

    def cut_recording(self, n_frames: int) -> list:
        """:meth:`truncate_recording`, returning the tool-frames cut: ``[(tool, FramePlan), ...]`` in the
        order they were recorded, for :meth:`extend_recording` (redo)."""
        n_frames = max(0, int(n_frames))
        counts = np.bincount(np.asarray(self._timeline[:n_frames], dtype=np.int64), minlength=len(self.tools))
        cut, seen = [], [int(c) for c in counts]
        for t in self._timeline[n_frames:]:
            cut.append((t, self.recordings[t].plan(seen[t])))
            seen[t] += 1
        self.truncate_recording(n_frames)
        return cut

    def extend_recording(self, frames) -> None:
        """Record again the tool-frames ``frames`` that :meth:`cut_recording` returned (redo): the
        recording is then bit for bit the one that was cut."""
        for t, plan in frames:
            self._timeline.append(t)
            self._note_run(t, self.recordings[t].append(plan))

    def apply_rows(self, rows) -> None:
        """Put one side of an edit in place (:meth:`EditableMesh.apply_rows`): undo and redo of a stroke
        in proportion to its region.  The next engaged frame checks its start again."""
        self._engaged_before = [False] * len(self.tools)
        self.mesh.apply_rows(rows)

    def _note_run(self, t: int, k: int) -> None:
        """Frame ``k`` of tool ``t``'s recording was recorded next."""
        if self._runs and self._runs[-1][0] == t and self._runs[-1][2] == k:
            self._runs[-1][2] = k + 1
        else:
            self._runs.append([t, k, k + 1])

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
        self._engaged_before = [False] * len(self.tools)   # the next engaged frame checks the start again
        self.drop_backstop()                               # a job out was made on the shape replaced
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

    def _tool_and_pose(self, tool: int | None, pose: Pose | None):
        """(signed distance, pose) of tool index ``tool`` (default: the active one), ``pose`` defaulting to its own."""
        if tool is None:
            tool = self.active
        elif not (isinstance(tool, (int, np.integer)) and 0 <= tool < len(self.tools)):
            raise ValueError(f"tool must be an index below {len(self.tools)}, got {tool!r}")
        pose = self.poses[tool] if pose is None else pose
        if not isinstance(pose, Pose):
            raise TypeError(f"pose must be a curlsculpt.core.flow.motion.Pose, got {type(pose).__name__}")
        return self.tools[tool], pose

    def vertices_inside_tool(self, pose: Pose | None = None, depth: float | None = None,
                             tool: int | None = None) -> np.ndarray:
        """Indices (k,) int64 of the target vertices deeper than ``depth`` inside the tool.

        ``tool`` (an index into :attr:`tools`) defaults to the active one,
        ``pose`` to that tool's current pose, ``depth`` (scene units, >= 0)
        to ``constants.INSIDE_TOLERANCE * R``.
        """
        sdf, pose = self._tool_and_pose(tool, pose)
        depth = constants.INSIDE_TOLERANCE * self.R if depth is None else float(depth)
        if not (np.isfinite(depth) and depth >= 0):
            raise ValueError(f"depth must be a length >= 0, got {depth!r}")
        c = np.ascontiguousarray(pose.position, dtype=np.float64)
        near = _culling_kernels.points_in_ball(self.vertices, c[0], c[1], c[2], sdf.bounding_radius)
        inside = _tool_kernels.points_inside_tool(self.vertices, near, tool_at_pose(sdf, c, pose.rotation))
        if len(inside) == 0 or depth == 0:
            return inside
        d, _ = sdf.evaluate((self.vertices[inside] - pose.position) @ pose.rotation)
        return inside[d < -depth]

    def vertices_in_band(self, pose: Pose | None = None, tool: int | None = None) -> np.ndarray:
        """Indices (k,) int64 of the target vertices where the field acts: ``d < R`` at ``pose``.

        ``d`` is the tool's signed distance (negative inside); ``tool`` (an
        index into :attr:`tools`) defaults to the active one, ``pose`` to its
        current pose.  The window tints them (the contact
        region).  Costs a ball cull over the vertices and one distance
        evaluation per vertex near the tool, in a numba kernel (the same
        spline as ``tool.evaluate``: a frame's contact tint took 130 ms
        through the numpy evaluation at the footprint's peak).
        """
        sdf, pose = self._tool_and_pose(tool, pose)
        c = np.ascontiguousarray(pose.position, dtype=np.float64)
        near = _culling_kernels.points_in_ball(self.vertices, c[0], c[1], c[2], sdf.bounding_radius + self.R)
        if len(near) == 0:
            return near
        return _tool_kernels.points_within_tool(self.vertices, near, self.R,
                                                tool_at_pose(sdf, c, pose.rotation))

    # ------------------------------------------------------------------
    def step(self, pose: Pose, engaged: bool = True, work_budget: int | None = None) -> StepStats:
        """Move tool 0 to ``pose`` over one frame (other tools stay where they are, lifted).

        Engaged, the target follows the field (and is remeshed if a remesher
        is set); disengaged, only the tool moves.

        An engaged frame after the stroke was stopped
        (:attr:`stroke_stopped`) is played disengaged.

        ``work_budget`` (point-substeps of advection, > 0; None: no budget): a
        motion played in parts (:attr:`most_frame_substeps`) stops before the part
        that would overspend it (at the last part's work per substep; the first part
        is always played), with the tool at the last part's end (:attr:`pose`) and
        ``StepStats.reached`` False; the caller steps the rest of the motion next
        (the window does so in its next tick, so that a fast deep stroke's frame
        does not hold the window), and the remesher's own frame budgets
        (``RemeshSettings.replay_budget``, ``split_budget``) apply to such a step only.
        Each part is a recorded frame, remeshed before
        the next, so stopping between two is the same as two steps.  Where the last
        engaged part advected more than the budget in :attr:`most_frame_substeps`
        substeps, the parts are of one substep each (the band is large: a part of the
        usual substeps would overspend on its own).

        Raises :class:`ToolInsideTargetError` (a ValueError), and changes
        nothing, when an engaged frame follows
        a disengaged one (or starts the session) while target vertices lie
        inside the tool (:meth:`vertices_inside_tool`): moved there lifted,
        the tool would drag that material through itself.
        """
        if not isinstance(pose, Pose):
            raise TypeError(f"pose must be a curlsculpt.core.flow.motion.Pose, got {type(pose).__name__}")
        if work_budget is not None and not (isinstance(work_budget, (int, np.integer)) and work_budget > 0):
            raise ValueError(f"work_budget must be a positive integer (point-substeps) or None, got {work_budget!r}")
        return self._frame([(0, pose, bool(engaged))], work_budget)

    def step_tools(self, poses, engaged) -> StepStats:
        """Move every tool over one frame: tool ``t`` to ``poses[t]``, deforming if ``engaged[t]``.

        The field of a frame is the sum of the engaged tools' fields, each
        divergence-free, so the sum is too.  It is integrated by splitting:
        the tools act one after the other within the frame, in index order,
        each with its own substeps (its sweep against R), its own band cull,
        its own recorded frame and the remesher's pass with that tool's band
        (:attr:`active`).  Each part is a volume-keeping map, so their
        composition keeps volume.  Where only one tool's band reaches a
        point, the point moves exactly as it would under that tool alone
        (the other parts leave it bit-for-bit where it is), so on the tool's
        surface there ``V . n = u . n`` holds as for one tool.  Where two
        bands overlap the sum holds neither tool's condition (each adds its
        slip to the other's surface), and the split differs from the exact
        flow of the sum by O(frame step squared): keep tools' bands apart
        where a surface condition matters (docs/method.md, "Several tools").

        Parameters
        ----------
        poses : sequence of Pose, one per tool (:attr:`tools`)
        engaged : sequence of bool, one per tool

        Returns
        -------
        StepStats of the whole frame (sums over the tools' parts).

        Raises :class:`ToolInsideTargetError`, and changes nothing, when a
        tool that engages in this frame starts with target vertices inside it.
        """
        poses, engaged = list(poses), list(engaged)
        if len(poses) != len(self.tools) or len(engaged) != len(self.tools):
            raise ValueError(f"step_tools needs one pose and one engaged flag per tool ({len(self.tools)}), "
                             f"got {len(poses)} poses and {len(engaged)} flags")
        for t, p in enumerate(poses):
            if not isinstance(p, Pose):
                raise TypeError(f"poses[{t}] must be a curlsculpt.core.flow.motion.Pose, got {type(p).__name__}")
        return self._frame([(t, p, bool(e)) for t, (p, e) in enumerate(zip(poses, engaged))])

    def _frame(self, moves, work_budget: int | None = None) -> StepStats:
        """One frame: ``moves`` is a list of (tool index, pose, engaged) in the order they act; a
        ``work_budget`` (one tool only: :meth:`step`) may stop it part way."""
        if not any(e for _, _, e in moves):
            self.stroke_stopped = None         # a frame with every tool lifted ends a stopped stroke
        elif self.stroke_stopped is not None:
            moves = [(t, p, False) for t, p, _ in moves]   # stopped: the tools move on as if lifted
        for t, p, e in moves:
            if e and not self._engaged_before[t]:
                inside = self.vertices_inside_tool(tool=t)
                if len(inside):
                    which = "the tool" if len(self.tools) == 1 else f"tool {t}"
                    raise ToolInsideTargetError(
                        f"{which} is inside the target ({len(inside)} vertices deeper than "
                        f"{constants.INSIDE_TOLERANCE:g} R): lift it clear before engaging")
        if any(e for _, _, e in moves) and self.backstop_due:
            raise RuntimeError("a stroke's deferred backstop is still due: apply_backstop (or drop_backstop) "
                               "before the next engaged frame")
        if any(e for _, _, e in moves) and not any(self._engaged_before) and self.remesher is not None:
            self.remesher.new_stroke()
        if self.remesher is not None:
            self.remesher.new_frame(work_budget is not None)    # its replay and split budgets: this frame's too
        stroke_ends = self._stroke_bounds(moves)
        ms: dict[str, float] = {}
        sums = dict(advected=0, moved=0, substeps=0, advect_work=0, crossings=0, splits=0, collapses=0, resolved=0)
        replay_work = self.replay_work
        any_engaged = False
        reached = True
        try:
            for t, p, e in moves:
                self.active = t
                if e and self.stroke_stopped is not None:
                    e = False                  # an earlier tool's part stopped the stroke
                self._engaged_before[t] = e
                if e:
                    any_engaged = True
                    reached = self._tool_part(t, p, ms, sums, work_budget)
                if reached:
                    self.poses[t] = p
        finally:
            self.active = 0
        if stroke_ends:
            sums["resolved"] += self._resolve_stroke(ms)
        self.frame += 1
        return StepStats(frame=self.frame, engaged=any_engaged, volume=self.volume,
                         drift_pct=self.drift_pct, vertices_advected=sums["advected"],
                         vertices_moved=sums["moved"], substeps=sums["substeps"], tris=len(self.faces),
                         splits=sums["splits"], collapses=sums["collapses"], ms=ms,
                         advect_substeps=sums["advect_work"],
                         replay_substeps=self.replay_work - replay_work, crossings=sums["crossings"],
                         crossings_resolved=sums["resolved"], reached=reached)

    def _displacing_rotation(self, tool, start: np.ndarray, end: np.ndarray) -> np.ndarray:
        """The end rotation of the part of the turn ``start`` -> ``end`` (both (3, 3)) that displaces material.

        With the lever field, a turn into itself moves nothing and is left
        out (the class docstring): all of a sphere's, and a solid of
        revolution's twist about its axis (``tool.revolution_axis``,
        :func:`~curlsculpt.core.flow.motion.without_twist`).  The paper's
        field keeps every turn.
        """
        if self.field != "lever":
            return end
        if tool.kind == constants.TOOL_SPHERE:
            return start
        if tool.revolution_axis is not None and not np.array_equal(start, end):
            return without_twist(start, end, tool.revolution_axis)
        return end

    def _tool_part(self, t: int, pose: Pose, ms: dict, sums: dict, work_budget: int | None = None) -> bool:
        """Tool ``t``'s engaged part of a frame, ending at ``pose``: one recorded frame, or, where the
        motion needs more than :attr:`most_frame_substeps` substeps, several in a row along its path
        (:func:`~curlsculpt.core.flow.motion.motion_parts`), each remeshed before the next.  Whether it
        reached ``pose``: False when ``work_budget`` (point-substeps advected) stopped it before a part
        that would overspend it, the tool then at the last part's end."""
        tool, start = self.tools[t], self.poses[t]
        end = Pose(pose.position, self._displacing_rotation(tool, start.rotation, pose.rotation))
        parts = [end]
        most = self.most_frame_substeps
        if (most is not None and work_budget is not None and most > 1
                and self._work_per_substep * most > work_budget):
            most = 1        # a part of the usual substeps would spend more than the budget: parts of one
        if most is not None:
            parts = motion_parts(start, end, tool.bounding_radius, self.R, most, self.substep_fraction)
        for j, part in enumerate(parts):
            if j and self.stroke_stopped is not None:
                break                          # stopped part way: the tool moves on as if lifted
            # After the first part, stop where the next (at the last part's work per substep) would
            # overspend: the rest is the caller's next step.
            if j and work_budget is not None and sums["advect_work"] + self._work_per_substep * most > work_budget:
                self.poses[t] = start
                return False
            self._recorded_part(t, start, part, pose if j == len(parts) - 1 else part, ms, sums)
            start = part
        self.poses[t] = pose
        return True

    def _recorded_part(self, t: int, start: Pose, end: Pose, pose: Pose, ms: dict, sums: dict) -> None:
        """One recorded frame of tool ``t`` from ``start`` to ``end`` (the displacing part of its motion):
        plan, cull, advect, remesh (the tool at ``pose``), check."""
        def add(key, value):
            ms[key] = ms.get(key, 0.0) + value
        t0 = time.perf_counter()
        tool, rec = self.tools[t], self.recordings[t]
        plan = plan_frame(start, end, tool.bounding_radius, self.R, self.substep_fraction, reach=self.band_max)
        k = rec.append(plan)
        self._timeline.append(t)
        self._note_run(t, k)
        sums["substeps"] += plan.substeps
        t1 = time.perf_counter()
        add("plan", 1e3 * (t1 - t0))
        b = plan.bound
        self._unchecked = b.copy() if self._unchecked is None else enclosing_sphere(self._unchecked, b)
        index = self.culler.cull(self.vertices, b, self.mesh.renumbered)
        t2 = time.perf_counter()
        add("cull", 1e3 * (t2 - t1))
        changed, advect_work = advect_recorded(self.vertices, index, rec, k, k + 1, tool,
                                               field_params(tool, self.R, self.falloff, self.lever, self.carves[t]),
                                               return_work=True)
        add("advect", 1e3 * (time.perf_counter() - t2))
        sums["advect_work"] += advect_work
        self._work_per_substep = advect_work / max(plan.substeps, 1)
        sums["advected"] += len(index)
        moved_index = index[changed]
        moved = len(moved_index)
        sums["moved"] += moved
        t4 = time.perf_counter()
        self.mesh.refresh_volume(moved_index)
        self.culler.note_moved(self.vertices, moved_index)
        add("volume", 1e3 * (time.perf_counter() - t4))
        self.poses[t] = pose
        numbering, n_before = self.mesh.renumbered, len(self.vertices)
        if self.remesher is not None and moved:
            splits, collapses, remesh_ms, replay_ms = self.remesher(self, moved_index)
            sums["splits"] += splits
            sums["collapses"] += collapses
            add("remesh", remesh_ms)
            add("replay", replay_ms)
            self.stroke_stopped = self.remesher.stop_reason
        if self.check_crossings and moved:
            t5 = time.perf_counter()
            if self.mesh.renumbered == numbering:     # no collapse: the moved and the new vertices
                changed = np.concatenate([moved_index, np.arange(n_before, len(self.vertices))])
                pairs = find_crossings(self.vertices, self.faces, self.mesh.faces_around(changed))
            else:
                pairs = self.crossings_in_ball(b)
            sums["crossings"] += len(pairs)
            add("check", 1e3 * (time.perf_counter() - t5))
            if len(pairs) and self.backstop:
                t6 = time.perf_counter()
                sums["resolved"] += self.resolve(pairs)
                add("backstop", 1e3 * (time.perf_counter() - t6))

    def take_unchecked_region(self) -> np.ndarray | None:
        """A sphere (cx, cy, cz, radius) holding every band the engaged frames swept since the last call.

        Returns None if no engaged frame ran since; the next call starts
        afresh.  Every crossing those frames made has a face with a vertex
        in it (as for :meth:`crossings_in_ball`), so a check of the faces
        there, made later on a copy of the mesh, finds them: the window's
        live check runs so, off the frame's path.
        """
        region, self._unchecked = self._unchecked, None
        return region

    def crossings_in_ball(self, bound) -> np.ndarray:
        """Crossing face pairs (p, 2) int64 with a face that has a vertex in ``bound`` = (cx, cy, cz, radius)."""
        cx, cy, cz, radius = bound
        near = _culling_kernels.points_in_ball(self.vertices, cx, cy, cz, radius)
        return find_crossings(self.vertices, self.faces, self.mesh.faces_around(near))

    # ------------------------------------------------------------------
    # The crossing backstop (core/sculpt/backstop.py; docs/remeshing.md, "Crossing backstop").
    #: Whether crossing pairs the session finds are resolved: those of each
    #: checked frame (``check_crossings``) at once, and at the end of every
    #: stroke (the first frame with every tool lifted after engaged ones)
    #: those with a face in the region the stroke swept.  Set it False on a
    #: session to see the engine's own crossings.
    backstop = True
    #: Crossing pairs the backstop resolved in this session so far.
    crossings_resolved = 0
    #: The last :class:`~curlsculpt.core.sculpt.backstop.BackstopResult` (None before any).
    last_backstop: BackstopResult | None = None

    def resolve(self, pairs) -> int:
        """Resolve crossing face pairs now; returns how many were resolved.

        :func:`curlsculpt.core.sculpt.backstop.resolve_crossings` cuts the
        region around ``pairs`` (p, 2) int64 (face ids of :attr:`faces`)
        exactly and keeps the outer surface of the union, with the volume
        kept.  Its result replaces the mesh (a renumbering) when it is a
        closed manifold; a vertex it kept keeps its rest position, one it
        made or moved gets the rest position that replaying through the
        recording maps to where it is (:meth:`unreplay`).  The recording is
        not touched, so undo (:meth:`truncate_recording` and
        :meth:`replace_mesh` with a snapshot taken before the stroke) and
        redo (a fresh session on the shape) are as before.
        """
        pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
        if len(pairs) == 0:
            return 0
        result = resolve_crossings(self.vertices, self.faces, pairs, volume=self.mesh.volume,
                                   origin=self.mesh.origin)
        return self._take_backstop(result)

    def _take_backstop(self, result: BackstopResult, new_rest: np.ndarray | None = None) -> int:
        """Put a backstop's result in place of the mesh (see :meth:`resolve`); returns the pairs it resolved.

        ``new_rest`` (k, 3): the rest positions of :func:`backstop_new_points`
        (``unreplay`` of them), when the caller computed them; None: here.
        """
        self.last_backstop = result
        if not (result.changed and result.manifold):
            return 0
        kept = result.source >= 0
        rest = np.empty_like(result.vertices)
        rest[kept] = self.rest[result.source[kept]]
        if not kept.all():
            if new_rest is None:
                new_rest = self.unreplay(result.vertices[~kept])
            elif np.shape(new_rest) != (int((~kept).sum()), 3):
                raise ValueError(f"new_rest must be ({int((~kept).sum())}, 3), one rest position per vertex "
                                 f"the backstop made or moved, got shape {np.shape(new_rest)}")
            rest[~kept] = new_rest
        self.mesh.replace(result.vertices, result.faces, rest)
        self.crossings_resolved += result.resolved
        return result.resolved

    #: Whether the backstop at a stroke's end is left to the caller, to run
    #: elsewhere while it goes on (the window runs it in a worker process,
    #: app/backstop_worker.py): the stroke's end then only notes its region
    #: (:attr:`backstop_due`); :meth:`backstop_job` checks it and hands out
    #: the job, :meth:`apply_backstop` takes its result.  Until then the
    #: session refuses engaged frames.  The per-frame backstop
    #: (``check_crossings``) is not deferred.
    defer_backstop = False

    @property
    def backstop_due(self) -> bool:
        """Whether a deferred backstop waits: a stroke's region or a noted edit (:meth:`note_edit`) to check,
        or a job out (:attr:`defer_backstop`)."""
        return self._backstop_due is not None or self._edit_due or self._open_job is not None

    def note_edit(self) -> int:
        """Note an edit outside the session's strokes that moved the whole mesh (an effect, put in place
        with :meth:`replace_mesh`): its crossings, anywhere, get the backstop; returns the pairs resolved.

        At once, over the whole mesh; with :attr:`defer_backstop`, in the
        next :meth:`backstop_job`, which then finds the pairs itself
        (``BackstopJob.find_pairs``: the check of a large mesh takes
        seconds) and returns 0 here.  An effect's flow is exact and smooth,
        but its linear triangles can still cross where it folds the surface
        tight (a bend of a pressed slab: 15 to 80 pairs, soak seed 11).
        Nothing when :attr:`backstop` is off.
        """
        if not self.backstop:
            return 0
        if self.defer_backstop:
            self._edit_due = True
            self._rechecks_left = constants.BACKSTOP_RECHECKS
            return 0
        return self.resolve(find_crossings(self.vertices, self.faces))

    def region_check(self) -> RegionCheck | None:
        """The check a deferred stroke-end backstop starts with, to run elsewhere (:attr:`defer_backstop`).

        The faces with a vertex in the region of the strokes ended since:
        their crossing pairs (``find_crossings(vertices, faces, query)``, on
        a copy of the mesh) are what :meth:`backstop_job` would find itself.
        The window runs that check on a thread beside the lifted frames
        (which change nothing it reads) and hands the pairs to
        :meth:`backstop_job`.  None when no stroke's region waits, an edit
        does (:meth:`note_edit`: its job finds its own pairs), or a job is out.
        """
        if self._backstop_due is None or self._edit_due or self._open_job is not None:
            return None
        cx, cy, cz, radius = self._backstop_due
        near = _culling_kernels.points_in_ball(self.vertices, cx, cy, cz, radius)
        return RegionCheck(self._due_version, np.asarray(self.mesh.faces_around(near), dtype=np.int64))

    def backstop_job(self, check: RegionCheck | None = None, pairs=None) -> BackstopJob | None:
        """Check the region of the strokes ended since (:attr:`defer_backstop`) and hand out their backstop.

        Returns None, and nothing is due any more, when the region has no
        crossing pair (or no stroke ended); otherwise a
        :class:`~curlsculpt.core.sculpt.backstop.BackstopJob` on a copy of
        the mesh, open until :meth:`apply_backstop` takes its result or
        :meth:`drop_backstop` (or a :meth:`replace_mesh`) drops it.  A job
        already out is dropped.

        ``check, pairs``: a :meth:`region_check` and the crossing pairs
        (p, 2) int64 of its query, found elsewhere; they stand in for the
        check here while the region they were made for is still the one due
        (otherwise, and for an edit due, they are ignored).
        """
        region, self._backstop_due = self._backstop_due, None
        whole, self._edit_due = self._edit_due, False
        self._open_job = None
        found = check is not None and check.version == self._due_version
        self._due_version += 1
        if whole:                          # an edit of the whole mesh (note_edit): the job finds the pairs
            pairs = np.empty((0, 2), np.int64)
        elif region is None:
            return None
        else:
            if found:
                pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
            else:
                pairs = np.asarray(self.crossings_in_ball(region), dtype=np.int64)
            if len(pairs) == 0:
                return None
        self._jobs_made += 1
        self._open_job = self._jobs_made
        self._job_region = None if whole else region
        return BackstopJob(self.vertices.copy(), self.faces.copy(), pairs, float(self.mesh.volume),
                           np.array(self.mesh.origin, dtype=np.float64), self._jobs_made, find_pairs=whole)

    def apply_backstop(self, job: BackstopJob, result: BackstopResult, new_rest: np.ndarray | None = None) -> int:
        """Take the result of :meth:`backstop_job`'s ``job`` (``run_backstop_job(job)``); returns the pairs resolved.

        As :meth:`resolve` does with its own result.  ``new_rest`` (k, 3):
        :meth:`unreplay` of :func:`backstop_new_points` of ``result``, if the
        caller computed it (in slices, between frames; unreplay of a point
        does not depend on the others); None: computed here.  Raises
        ValueError for a job that is not the one open (dropped, or the mesh
        replaced since).
        """
        if not isinstance(job, BackstopJob) or not isinstance(result, BackstopResult):
            raise TypeError(f"apply_backstop takes a BackstopJob and a BackstopResult, got "
                            f"{type(job).__name__} and {type(result).__name__}")
        if job.token != self._open_job:
            raise ValueError(f"backstop job {job.token} is not the one open ({self._open_job}): "
                             "the mesh changed since it was made")
        self._open_job = None
        resolved = self._take_backstop(result, new_rest)
        if result.changed and result.manifold and self._rechecks_left > 0:
            # Check again what it changed: a pass can leave pairs (or make them beside its region).
            self._rechecks_left -= 1
            due = self._recheck_region(self._job_region, result)
            if due is not None:
                self._backstop_due = due if self._backstop_due is None else enclosing_sphere(self._backstop_due, due)
                self._due_version += 1
        return resolved

    @staticmethod
    def _recheck_region(region: np.ndarray | None, result: BackstopResult) -> np.ndarray | None:
        """The ball (4,) to check again after ``result``: ``region`` (None: none, a job over the whole mesh) and
        every vertex of the faces the result changed; None if both are empty."""
        if len(result.changed_faces) == 0:
            return region
        points = result.vertices[np.unique(result.faces[result.changed_faces])]
        centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
        ball = np.array([*centre, float(np.linalg.norm(points - centre, axis=1).max())])
        return ball if region is None else enclosing_sphere(region, ball)

    def drop_backstop(self) -> None:
        """Forget the deferred backstop: the region due and the job out (its result will be refused)."""
        self._backstop_due = None
        self._due_version += 1
        self._edit_due = False
        self._open_job = None

    def stroke_region(self) -> np.ndarray | None:
        """A sphere (cx, cy, cz, radius) holding every band the current (or last) stroke swept; None before any."""
        first = self._stroke_first
        if first is None:
            return None
        region = None
        for t, rec in enumerate(self.recordings):
            k = first[t] if t < len(first) else 0
            for bound in rec.arrays()[4][min(k, rec.n_frames):]:
                region = bound.copy() if region is None else enclosing_sphere(region, bound)
        return region

    def resolve_stroke(self) -> int:
        """Check the current (or last) stroke's region for crossing pairs and resolve them; returns how many.

        The session does this itself at the end of every stroke (with
        :attr:`backstop`); a caller whose stroke ends engaged may call it.
        """
        region = self.stroke_region()
        if region is None:
            return 0
        resolved = self.resolve(self.crossings_in_ball(region))
        for _ in range(constants.BACKSTOP_RECHECKS):
            result = self.last_backstop
            if not resolved or result is None or not (result.changed and result.manifold):
                break
            region = self._recheck_region(region, result)
            more = self.resolve(self.crossings_in_ball(region))
            if not more:
                break
            resolved += more
        return resolved

    def end_stroke(self) -> int:
        """End the stroke now, as its first lifted frame would; returns the crossing pairs resolved.

        A caller that stops stepping an engaged stroke (the app lifting the
        tool when the engine stopped the stroke, or before it starts a new
        session) calls this, so that the stroke's region still gets the
        backstop (:attr:`backstop`).  0, and nothing done, when no stroke is
        open (every tool's last frame was lifted).
        """
        if not any(self._engaged_before):
            return 0
        self._engaged_before = [False] * len(self.tools)
        self.stroke_stopped = None
        return self._resolve_stroke({})

    def _stroke_bounds(self, moves) -> bool:
        """Note a stroke's first frame (per tool) when it begins; whether the frame of ``moves`` ends one."""
        engaged = any(e for _, _, e in moves)
        if engaged and not any(self._engaged_before):
            self._stroke_first = [rec.n_frames for rec in self.recordings]
        return not engaged and any(self._engaged_before)

    def _resolve_stroke(self, ms: dict) -> int:
        """The end of a stroke: the backstop over its region (timed as ``ms["backstop"]``), or noted when deferred."""
        if not self.backstop:
            return 0
        if self.defer_backstop:
            region = self.stroke_region()
            if region is not None:
                due = self._backstop_due
                self._backstop_due = region if due is None else enclosing_sphere(due, region)
                self._due_version += 1
                self._rechecks_left = constants.BACKSTOP_RECHECKS
            return 0
        t0 = time.perf_counter()
        resolved = self.resolve_stroke()
        ms["backstop"] = ms.get("backstop", 0.0) + 1e3 * (time.perf_counter() - t0)
        return resolved

    def unreplay(self, points, iterations: int = 12, neighbours: int = 4) -> np.ndarray:
        """Rest positions (k, 3) that :meth:`replay` carries to ``points`` (k, 3): its inverse.

        First the points are integrated backwards through the recording:
        every recorded tool-frame in reverse order, each with its poses
        reversed and its velocities negated (the same path lines, time
        reversed).  RK4 backwards is not the exact inverse of RK4 forwards
        (where a frame is one long substep through a strong shear, the
        round trip misses by up to a tenth of R), so Newton's method on
        ``replay(r) = p`` follows from there (the Jacobian of the replay
        by finite differences, each step halved until the miss shrinks)
        until replaying lands within a few ulps of the point.  Where it does
        not get there, it starts again from the rest positions of the
        ``neighbours`` nearest vertices of the mesh, each carried to the
        point by the replay's Jacobian there (a first-order step), and the
        best answer is kept.  A point that still does not get there (the
        replay of a frame of one long substep through a strong shear can
        fold, and there a point may have no preimage: 42 of the 154 points
        the backstop makes or moves after the foot press with the paper
        field) keeps its best rest position and is listed by
        :meth:`off_surface`.  Not counted in :attr:`replay_work`.
        """
        target = np.array(as_vertices(points, "points"), order="C")
        if len(target) == 0:
            return target
        scale = max(1.0, float(np.abs(target).max()))
        tol = 16 * np.finfo(float).eps * scale
        rest, err = self._newton(self._replay_backwards(target), target, iterations, tol)
        todo = np.flatnonzero(err > tol)
        if len(todo) and neighbours > 0 and len(self.vertices):
            from scipy.spatial import cKDTree
            k = min(int(neighbours), len(self.vertices))
            near = cKDTree(self.vertices).query(target[todo], k=k)[1].reshape(len(todo), k)
            for c in range(k):
                if len(todo) == 0:
                    break
                base = self.rest[near[:, c]]
                at, jac = self._replay_jacobian(base)
                start = base.copy()
                ok = np.abs(det3(jac)) > 1e-12
                if ok.any():
                    start[ok] += solve3(jac[ok], (target[todo] - at)[ok])
                r, e = self._newton(start, target[todo], iterations, tol)
                better = e < err[todo]
                rest[todo[better]], err[todo[better]] = r[better], e[better]
                still = err[todo] > tol
                todo, near = todo[still], near[still]
        return rest

    def _replay_jacobian(self, rest: np.ndarray, h: float | None = None):
        """(replayed (k, 3), Jacobian (k, 3, 3)) of the replay at ``rest`` (k, 3), by forward differences."""
        if h is None:
            h = 1e-7 * max(1.0, float(np.abs(rest).max()))
        probe = np.concatenate([rest, rest + [h, 0.0, 0.0], rest + [0.0, h, 0.0], rest + [0.0, 0.0, h]])
        out = self._replayed(probe).reshape(4, len(rest), 3)
        return out[0], np.stack([(out[1 + c] - out[0]) / h for c in range(3)], axis=2)

    def _newton(self, rest: np.ndarray, target: np.ndarray, iterations: int, tol: float):
        """Newton's method on ``replay(r) = target`` from ``rest`` (k, 3); returns (r, miss (k,))."""
        rest = rest.copy()
        miss = self._replayed(rest) - target
        err = np.linalg.norm(miss, axis=1)
        going = np.ones(len(rest), bool)
        for _ in range(iterations):
            todo = np.flatnonzero((err > tol) & going)
            if len(todo) == 0:
                break
            first, before = todo, err[todo].copy()
            r = rest[todo]
            _, jac = self._replay_jacobian(r)
            ok = np.abs(det3(jac)) > 1e-12
            step = np.zeros_like(r)
            if ok.any():
                step[ok] = solve3(jac[ok], -miss[todo][ok])
            frac = np.ones(len(todo))
            improved = False
            for _ in range(8):                       # halve each step until its miss shrinks
                trial = r + frac[:, None] * step
                trial_miss = self._replayed(trial) - target[todo]
                trial_err = np.linalg.norm(trial_miss, axis=1)
                better = trial_err < err[todo]
                improved |= bool(better.any())
                rest[todo[better]] = trial[better]
                miss[todo[better]] = trial_miss[better]
                err[todo[better]] = trial_err[better]
                if better.all():
                    break
                frac[~better] *= 0.5
                todo, r, step, frac = todo[~better], r[~better], step[~better], frac[~better]
            if not improved:
                break
            going[first] = err[first] < 0.99 * before       # a point whose miss stalls is left
        return rest, err

    def _replayed(self, points: np.ndarray) -> np.ndarray:
        """A copy of ``points`` (k, 3) carried through the recording (not counted in :attr:`replay_work`)."""
        pts = np.array(points, dtype=np.float64, order="C")
        self._replay_in_place(pts)
        return pts

    def _replay_backwards(self, points: np.ndarray) -> np.ndarray:
        """``points`` (k, 3) carried back through every recorded tool-frame, last first (a copy)."""
        from curlsculpt.core.flow.motion import FramePlan
        pts = np.array(points, dtype=np.float64, order="C")
        reversed_recordings = []
        for rec in self.recordings:
            back = Recording()
            for k in range(rec.n_frames - 1, -1, -1):
                p = rec.plan(k)
                back.append(FramePlan(p.centres[::-1].copy(), p.rotations[::-1].copy(), -p.velocity, -p.omega,
                                      p.substeps, p.bound))
            reversed_recordings.append(back)
        runs = [[t, self.recordings[t].n_frames - stop, self.recordings[t].n_frames - first]
                for t, first, stop in reversed(self._runs)]
        kept = self.recordings, self._runs, self.replay_work
        self.recordings, self._runs = reversed_recordings, runs
        try:
            self._replay_in_place(pts)
        finally:
            self.recordings, self._runs, self.replay_work = kept
        return pts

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
        self._replay_in_place(pts)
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
        self.replay_work += self._replay_in_place(pts)
        return pts

    def _replay_in_place(self, pts: np.ndarray) -> int:
        """Carry ``pts`` (k, 3) through every recorded tool-frame in the order they were made; returns the work.

        One tool: one kernel call over its whole recording.  Several: one
        call per run of consecutive frames of one tool, the same kernel and
        the same frames as the live advection, so replayed points follow
        bit-identical path lines.
        """
        index = np.arange(len(pts), dtype=np.int64)
        if len(self.tools) == 1:
            rec = self.recordings[0]
            return advect_recorded(pts, index, rec, 0, rec.n_frames, self.tools[0],
                                   field_params(self.tools[0], self.R, self.falloff, self.lever, self.carves[0]),
                                   return_work=True)[1]
        work = 0
        for t, first, stop in self._runs:
            work += advect_recorded(pts, index, self.recordings[t], first, stop, self.tools[t],
                                    field_params(self.tools[t], self.R, self.falloff, self.lever, self.carves[t]),
                                    return_work=True)[1]
        return work
