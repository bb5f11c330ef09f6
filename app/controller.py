"""Input -> tool poses -> ``SculptSession.step``: the GUI's controller.

The controller owns the sculpt session and everything that is "state" in the
application (tool, target, field settings, engaged flag, undo stack, a stroke
being played).  It does no rendering and no Qt: the window calls
:meth:`SculptController.tick` from a QTimer and draws what it returns, so the
controller is easy to drive from tests.

Motion is rate limited: the tool moves toward a *goal* pose by at most
``speed`` scene units (and ``max_turn`` radians) per tick, so a big jump of
the goal (a mouse drag, a held key) becomes several engine frames, each of a
size the integrator handles with few substeps.
"""
from __future__ import annotations

import time
import weakref
from collections import deque
from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial.transform import Rotation

from curlsculpt.core import constants
from curlsculpt.core.constants import FALLOFFS
from curlsculpt.core.flow.effects import EFFECT_AXES, EFFECT_REGIONS, EFFECTS, Effect, effect_for
from curlsculpt.core.flow.motion import Pose, rotation_matrix
from curlsculpt.core.geometry.mesh import median_edge_length
from curlsculpt.core.scene_registry import named_scene
from curlsculpt.core.scenes import highest_under, make_target, press_stroke, scene_unit, surface_height
from curlsculpt.core.sculpt.effect_stroke import EffectStroke
from curlsculpt.core.sculpt.region import MeshEdit, apply_rows, mesh_edit
from curlsculpt.core.sculpt.remesher import Remesher
from curlsculpt.core.sculpt.session import SculptSession, StepStats, ToolInsideTargetError
from curlsculpt.core.tool.library import TOOL_ALIASES
from curlsculpt.core.tool.spec import SPHERE_RADIUS, ToolSpec, library_tool_size, make_tool, mirrored_tool

from .brush import BrushSettings, BrushStroke, tool_pose
from .backstop_worker import BackstopRunner
from .live_check import LiveCrossingCheck

#: Names of the held-key directions :meth:`SculptController.key_down` takes.
DIRECTIONS = ("left", "right", "forward", "back", "up", "down", "turn_left", "turn_right",
              "tilt_forward", "tilt_back", "roll_left", "roll_right")

#: The field radius R the window offers (scene units): the R slider's range and step.
R_MIN, R_MAX, R_STEP = 0.02, 0.20, 0.005
#: The band a tool's distance grid is built for (unit 1): the largest R or the
#: lever band's widest, whichever is more (``SculptSession``'s ``band_max``).
TOOL_BAND = max(R_MAX, constants.TOOL_GRID_BAND)
#: The fields the window offers (``SculptSession(field=...)``).
FIELD_NAMES = list(constants.FIELDS)
#: The modes the window offers (``SculptSession(mode=...)``).
MODE_NAMES = list(constants.MODES)

#: Keys move the tool in scene units per second of holding (unit 1), and turn it in radians per
#: second: the same distance on a slab drawn at 15 fps and on a 1.3M-triangle target at 2 fps.
KEY_SPEED = 0.25
KEY_TURN_RATE = float(np.radians(50.0))
#: A key pressed by a script (``key_down`` without ``timed``) moves this many seconds' worth a tick:
#: 0.01 units and 2 degrees, as before, so headless drivers (tests, the soak) stay reproducible.
KEY_TICK_S = 0.04
#: At most this much time counts in one tick (a stall of the window does not fling the tool).
KEY_MAX_DT = 0.5

#: The surface brush's defaults (unit 1; ``curlsculpt.app.brush.BrushSettings``): the depth and its
#: key step and range, and the clearance a hovering tool keeps above the surface (times R).
BRUSH_DEPTH = 0.05
BRUSH_DEPTH_STEP = 0.005
BRUSH_DEPTH_MAX = 0.3
HOVER_CLEARANCE_R = 1.05
#: The lazy-mouse radius's range and step in the panel (unit 1).
LAZY_MAX, LAZY_STEP = 0.2, 0.005

#: R is refused below this fraction of the target's median edge length (as loaded).
R_EDGE_FRACTION = 0.25


def R_refusal(c, R: float) -> str | None:  # noqa: N802 - R is the paper's name
    """Why the field radius ``R`` cannot work in the scene of controller ``c``, or None if it can.

    Two choices cannot work, whatever the units: a band thinner than one
    cell of the tool's distance grid (the distance, hence the field, is
    not resolved inside it), and a band much thinner than the target's
    edges (under ``R_EDGE_FRACTION`` of their median length: the field
    would pull single vertices out of their triangles).
    """
    spacing = float(c.tool.sdf.spacing)
    if R < spacing:
        return (f"R = {R:.3g} is below the tool's distance grid spacing ({spacing:.3g} scene units): the band "
                f"would be thinner than one cell of the grid, which cannot resolve the field in it. Use R of at "
                f"least {spacing:.3g}, or a tool with a finer grid.")
    edge = getattr(c, "base_length", None)
    if edge and R < R_EDGE_FRACTION * edge:
        return (f"R = {R:.3g} is under a quarter of the target's edge length ({edge:.3g} scene units): the band "
                f"would hold single vertices, which the field would pull out of their triangles. Use R of at "
                f"least {R_EDGE_FRACTION * edge:.3g}, or a finer target.")
    return None


#: With remeshing off, the window warns (once each time it is passed) when
#: the volume drift exceeds this many percent.
DRIFT_WARNING_PCT = 0.5

FALLOFF_NAMES = tuple(FALLOFFS)

#: A held effect key turns the fastest-turning point of the target by this
#: much per tick (radians).
EFFECT_TURN_PER_TICK = float(np.radians(1.5))

#: The effect's axis is drawn this many box diagonals of the target either
#: side of its pivot (through the target, out of both ends).
EFFECT_AXIS_HALF_LENGTH = 0.6


@dataclass
class Snapshot:
    """What undo needs to put the target back as it was at an engage start.

    Taken as copies of the mesh (``vertices``, ``faces``, ``rest``) when a
    stroke or effect starts; once the edit is over (the next one starts, or
    undo is asked for) only the region it changed is kept, ``edit``
    (:class:`curlsculpt.core.sculpt.region.MeshEdit`: the rows that differ,
    both sides), and the copies are dropped.  Undo and redo put those rows
    back in place, bit for bit, in proportion to the region.

    ``session`` is a weak reference: undo only asks whether the snapshot
    belongs to the current session, so an old session (each effect stroke
    or field change starts one) is not kept alive by the undo stack.
    ``frames`` holds the recording's frames an undo cut (redo records them
    again in the same session); ``fresh`` marks an edit kept for a session
    started on its shape, whose rest positions are its vertices.
    """

    session: weakref.ref
    vertices: np.ndarray | None
    faces: np.ndarray | None
    rest: np.ndarray | None
    n_frames: int
    edit: MeshEdit | None = None
    frames: list | None = None
    fresh: bool = False

    def finish(self, vertices: np.ndarray, faces: np.ndarray, rest: np.ndarray) -> None:
        """The edit is over and the mesh is now (``vertices``, ``faces``, ``rest``): keep only its region."""
        if self.edit is None:
            self.edit = mesh_edit((self.vertices, self.faces, self.rest), (vertices, faces, rest))
            self.vertices = self.faces = self.rest = None

    def side(self, which: str):
        """The edit's ``"before"`` or ``"after"`` rows (a fresh session's rest positions are its vertices)."""
        rows = getattr(self.edit, which)
        return rows._replace(rest=rows.vertices) if self.fresh else rows


@dataclass
class TickResult:
    """What one tick did, for the window to draw."""

    stats: StepStats | None      # None when the engine was not stepped
    pose_changed: bool
    mesh_changed: bool
    stroke_finished: bool = False


class SculptController:
    """Tool/target/session state driven by key, mouse and timer input.

    Parameters
    ----------
    tool : ToolSpec, optional (the 0.3 sphere)
    target : str, the built-in target name (``slab`` by default)
    R : float, field band radius
    falloff : ``"paper"`` or ``"smooth"``
    field : ``"lever"`` (the band widens where the motion's lever is long) or ``"paper"``
    mode : ``"carve"`` (the field pushes, never pulls: a drag leaves a groove) or ``"paper"``
        (the paper's field, which flows round the tool and fills the trail back in)
    remesh : bool, adaptive remeshing after each engaged frame
    band_detail : bool, refine under the tool down to its SDF spacing (with remesh)
    speed : float, largest tool translation per tick (scene units)
    max_turn : float, largest tool rotation per tick (radians)
    clock : callable returning seconds (default ``time.perf_counter``): the clock of the timed
        keys and of the surface brush (tests pass a fake one)
    """

    def __init__(self, tool: ToolSpec | None = None, target: str = "slab", R: float = 0.1,
                 falloff: str = "paper", remesh: bool = True, band_detail: bool = False,
                 speed: float = 0.01, field: str = constants.DEFAULT_FIELD,
                 max_turn: float = np.radians(2.0), undo_depth: int = 32, clock=None,
                 mode: str = constants.DEFAULT_MODE):
        self.tool = tool if tool is not None else make_tool("sphere")
        #: The scene's unit (``curlsculpt.core.scenes.scene_unit`` of the target
        #: as loaded): R, its range, the tool's library size and the key speed
        #: are stated for unit 1 and scaled by it.
        self.unit = 1.0
        #: A mesh tool swapped for the sphere when the unit changed, for the window to rebuild at the new scale.
        self.tool_to_rebuild: str | None = None
        self.R = float(R)
        self.falloff = falloff
        if field not in constants.FIELDS:
            raise ValueError(f"field must be one of {FIELD_NAMES}, got {field!r}")
        self.field = field
        if mode not in constants.MODES:
            raise ValueError(f"mode must be one of {list(constants.MODES)}, got {mode!r}")
        self.mode = mode
        self.remesh = bool(remesh)
        self.band_detail = bool(band_detail)
        self.speed = float(speed)
        self._pointer_goal = False      # the goal came from a mouse drag (followed at once)
        #: (R, falloff, band_detail) before the demo playing now, put back after it.
        self._demo_settings: tuple | None = None
        self.max_turn = float(max_turn)
        #: Timed keys (``key_down(..., timed=True)``, the window's keyboard): units and radians per second.
        self.key_speed = KEY_SPEED
        self.key_turn_rate = KEY_TURN_RATE
        self.clock = time.perf_counter if clock is None else clock
        if not callable(self.clock):
            raise TypeError(f"clock must be a callable returning seconds, got {clock!r}")
        #: Ticks so far (:meth:`tick_clock` counts them).
        self.ticks = 0
        self._timed: set[str] = set()          # the held keys that move by the time held
        self._key_time = 0.0                   # the clock when their motion was last counted
        #: The surface brush (``curlsculpt.app.brush``): its settings, the stroke going on (None
        #: when none is), and whether its first tick is the lifted travel to the press.
        self.brush_settings = BrushSettings(depth=BRUSH_DEPTH)
        self._brush: BrushStroke | None = None
        self._brush_pending = False
        self._brush_time = 0.0
        #: The clock at the last tick of a press's travel (``set_goal_position(..., press=True)``), else None.
        self._catch_up: float | None = None
        self.undo_depth = int(undo_depth)
        self.engaged = False
        self.fine = False                      # slow motion (Shift held)
        self.held: set[str] = set()
        self.view_forward = np.array([0.0, 1.0, 0.0])   # set by the viewport's camera
        self.view_right = np.array([1.0, 0.0, 0.0])
        self.undo_stack: list[Snapshot] = []
        #: Shapes undone, for :meth:`redo`; a new stroke or effect clears it.
        self.redo_stack: list[Snapshot] = []
        self._snapshot_pending = False
        self._stroke: deque | None = None
        self._stroke_started = False
        self.last_stats: StepStats | None = None
        #: A message for the user (set when an action was refused); the
        #: window shows it and sets it back to None.
        self.notice: str | None = None
        #: Median edge length of the target as loaded: the base of every
        #: session's split length (see ``set_target``).
        self.base_length: float | None = None
        #: The global effect T applies (``curlsculpt.core.flow.effects``), its axis and region.
        self.effect_kind = "twist"
        self.effect_axis = "auto"
        self.effect_region = "whole"
        self._effect: EffectStroke | None = None
        self._effect_dir = 0
        self._effect_snapshot: Snapshot | None = None
        # The effect's triangle cap last reported, and a stroke stop to report, by limit_notices.
        self._cap_reported = None
        self._stop_notice: str | None = None
        self._drift_reported = False
        #: The most crossing triangle pairs one frame of the current stroke
        #: left, by the session's per-frame check (``SculptSession``'s
        #: ``check_crossings``); 0 when a stroke begins and after undo, redo,
        #: reset or load.  Live feedback: the exact check of the whole
        #: target after the stroke is the window's second opinion.  Counted
        #: off the frame's path by :attr:`live_check` (a few frames behind).
        self.stroke_crossings = 0
        #: Crossing pairs the session's backstop resolved in the current (or
        #: last) stroke (``StepStats.crossings_resolved``; the status bar says
        #: "3 crossings resolved"); 0 with :attr:`stroke_crossings`.
        self.stroke_resolved = 0
        self.live_check = LiveCrossingCheck()
        #: The backstop at a stroke's end, run in a worker process (app/backstop_worker.py; the
        #: sessions defer it): while it runs the tool holds still, and :attr:`session` waits for it.
        self.backstop_runner = BackstopRunner()
        #: Seconds the longest stroke-end backstop took, from its stroke's end to its landing.
        self.longest_backstop_s = 0.0
        self._backstop_started = 0.0
        self._check_generation = 0
        #: The other tools in the scene, parked where they were left (lifted,
        #: never deforming): (ToolSpec, Pose) pairs, next to move first.
        self.parked: list[tuple[ToolSpec, Pose]] = []
        #: Mirror mode (:meth:`set_mirror`): a mirror image of the tool moves
        #: with it across the plane x = :attr:`mirror_x`, both acting at once.
        self.mirror = False
        self.mirror_x = 0.0
        self._mirrored: tuple | None = None        # (tool, its mirror image) last made
        #: The other tools of a several-tool scene being played (:meth:`play_tool_frames`), acting
        #: with the moving one frame by frame (session tools 1, 2, ...), and their engaged flags in
        #: the last frame; empty otherwise.
        self.scene_tools: list[ToolSpec] = []
        self.scene_engaged: list[bool] = []
        self._scene_progress: list[int] | None = None    # [frames played, frames in all]
        self._scene_stop: str | None = None              # the engine's stop reason last reported in it
        self.set_target(target)

    # ------------------------------------------------------------------ scene
    def _new_session(self, vertices, faces, pose: Pose, R=None, falloff=None, tool=None, field=None,
                     new_target: bool = False, mode=None) -> SculptSession:
        """A session on ``vertices, faces``; its remesher splits at the loaded
        target's length, or, for a ``new_target``, at one taken from this mesh."""
        tool = self.tool if tool is None else tool
        session = SculptSession(vertices, faces, tool.sdf, pose,
                                R=self.R if R is None else R,
                                falloff=self.falloff if falloff is None else falloff,
                                remesher=self._remesher(tool, None if new_target else self.base_length),
                                check_crossings=False,      # checked live, off the frame's path
                                field=self.field if field is None else field,
                                mode=self.mode if mode is None else mode)
        session.defer_backstop = True       # run in the worker process (see session)
        if self.mirror:
            session.add_tool(self.mirror_tool(tool).sdf, self.mirrored_pose(pose))
        return session

    # ------------------------------------------------------------------ mirror
    def mirror_tool(self, tool: ToolSpec | None = None) -> ToolSpec:
        """The mirror image of ``tool`` (default: the moving one), made once per tool."""
        tool = self.tool if tool is None else tool
        if self._mirrored is None or self._mirrored[0] is not tool:
            self._mirrored = (tool, mirrored_tool(tool))
        return self._mirrored[1]

    def mirrored_pose(self, pose: Pose) -> Pose:
        """``pose`` reflected across the plane x = :attr:`mirror_x`, as the mirror image takes it.

        With ``S`` the reflection of x, the mirrored tool (the tool's shape
        reflected in its own frame) sits at ``S (c - m) + m`` turned by
        ``S Q S``, a proper rotation: every point of the tool lands on the
        reflection of where it was.
        """
        flip = np.diag([-1.0, 1.0, 1.0])
        c = pose.position.copy()
        c[0] = 2.0 * self.mirror_x - c[0]
        return Pose(c, flip @ pose.rotation @ flip)

    def set_mirror(self, on: bool) -> bool:
        """Mirror mode on or off; returns whether it is on.

        On, the session carries two tools: the one the user moves and its
        mirror image (:meth:`mirror_tool`) across the plane x =
        :attr:`mirror_x` through the middle of the target as loaded, both
        engaged together: the field is the sum of theirs
        (``SculptSession.step_tools``; where their bands overlap, at the
        plane, neither tool's surface condition holds, docs/method.md).
        The shape is kept (a fresh session continues from it); refused,
        with a notice, while the mirror image would start inside the target.
        """
        on = bool(on)
        if on == self.mirror:
            return self.mirror
        self.stop_stroke()
        self.mirror = on
        try:
            session = self._new_session(self.session.vertices, self.session.faces, self.pose)
            if on:
                inside = session.vertices_inside_tool(tool=1)
                if len(inside):
                    raise ValueError(f"the mirror image of the tool would start inside the target "
                                     f"({len(inside):,} vertices): lift the tool first")
        except ValueError as exc:
            self.mirror = not on
            self.notice = f"Mirror not turned on: {exc}"
            return self.mirror
        self.session = session
        self._clear_stroke_crossings()
        self.last_stats = None
        return self.mirror

    def _step_session(self, pose: Pose, engaged: bool) -> StepStats:
        """One frame of the session: the tool, and in mirror mode its mirror image with it."""
        if len(self.session.tools) > 1:
            return self.session.step_tools([pose, self.mirrored_pose(pose)], [engaged, engaged])
        return self.session.step(pose, engaged=engaged)

    def start_pose(self, vertices=None, tool: ToolSpec | None = None, xy=(0.0, 0.0), R=None) -> Pose:
        """Tool pose hovering just clear of the target's top (lowest point 1.05 R above)."""
        tool = self.tool if tool is None else tool
        R = self.R if R is None else R
        v = self.session.vertices if vertices is None else vertices
        top = float(np.max(v[:, 2]))
        return Pose([xy[0], xy[1], top + 1.05 * R - tool.lowest])

    def set_target(self, target, name: str | None = None) -> None:
        """Load a target by name, or from ``(vertices, faces)``; starts a fresh session.

        Raises ValueError/OSError (and leaves the current scene untouched) if
        the target cannot be loaded or is not a closed manifold mesh.
        """
        if isinstance(target, str):
            vertices, faces, _ = make_target(target)
            name = target if name is None else name
        else:
            vertices, faces = target
            name = "mesh" if name is None else name
        vertices = np.ascontiguousarray(vertices, dtype=np.float64)
        faces = np.ascontiguousarray(faces, dtype=np.int64)
        unit = scene_unit(vertices)
        R, tool = self.R, self.tool
        if unit != self.unit:                   # a target in other units: the scene scales with it
            R = self.R * unit / self.unit
            tool = make_tool("sphere", size=SPHERE_RADIUS * unit, max_band=TOOL_BAND * unit)
        centre = 0.5 * (vertices.min(axis=0) + vertices.max(axis=0))
        pose = self.start_pose(vertices, tool=tool, xy=centre[:2], R=R)
        mirror_x, self.mirror_x = self.mirror_x, float(centre[0])     # the mirror plane: the target's middle
        # Every session on this target splits at the same length: a ratio of
        # the target's tessellation as loaded, not of whatever a later
        # session starts from (a refined print would shrink it).
        try:
            session = self._new_session(vertices, faces, pose, R=R, tool=tool, new_target=True)   # validates first
        except BaseException:
            self.mirror_x = mirror_x
            raise
        if unit != self.unit:
            self._rescale(unit, tool)
        self.base_length = median_edge_length(session.rest, session.faces)
        self.target_name = name
        self.base = (vertices.copy(), faces.copy())
        self._install(session, pose)
        self.undo_stack.clear()
        self.redo_stack.clear()
        self.volume_origin = session.volume_start

    def _rescale(self, unit: float, sphere: ToolSpec) -> None:
        """Take the scene's new ``unit`` (a target in other units was loaded).

        R and the key speed scale with it.  The tool is rebuilt at its
        library size times the unit when it is a library tool that is quick
        to build (the sphere); a mesh tool is replaced by the sphere at that
        scale, and :attr:`tool_to_rebuild` names it so the window can build
        it again at the new scale off the GUI thread (``make_tool(name,
        size=library_size(name, unit), max_band=TOOL_BAND * unit)``).
        """
        ratio = unit / self.unit
        self.R *= ratio
        self.speed *= ratio
        self.key_speed *= ratio
        self.brush_settings = self.brush_settings.scaled(ratio)
        old = self.tool
        self.unit = unit
        self.tool = sphere
        self.tool_to_rebuild = None if old.name == "sphere" else old.name
        self.parked.clear()                  # built for the old unit

    @property
    def R_range(self) -> tuple[float, float, float]:  # noqa: N802 - R is the paper's name
        """(smallest, largest, step) of R in this scene's units (``R_MIN``, ``R_MAX``, ``R_STEP`` times the unit)."""
        return R_MIN * self.unit, R_MAX * self.unit, R_STEP * self.unit

    def library_size(self, name: str) -> float | None:
        """The size to build library tool ``name`` at in this scene (None: a file keeps its own)."""
        return library_tool_size(name, self.unit)

    def _install(self, session: SculptSession, pose: Pose) -> None:
        self._park_scene_tools()
        self.session = session
        self._clear_stroke_crossings()
        self.pose = pose
        self.goal = pose
        self.engaged = False
        self._snapshot_pending = False
        self._stroke = None
        self._brush = None
        self.held.clear()
        self._timed.clear()
        self.last_stats = None
        self.effect_release()

    def reset(self) -> None:
        """Back to the target as loaded, tool over it, undo history cleared."""
        self.set_target(self.base, name=self.target_name)

    def set_tool(self, tool: ToolSpec) -> None:
        """Swap the tool (keeps the deformed target, lifts the tool above it)."""
        if tool.sdf.max_band < self.R:
            raise ValueError(f"tool {tool.name!r} supports R up to {tool.sdf.max_band:g}, "
                             f"the field radius is {self.R:g}")
        pose = self.start_pose(tool=tool, xy=self.pose.position[:2])
        session = self._new_session(self.session.vertices, self.session.faces, pose, tool=tool)
        self.tool = tool
        self._install(session, pose)

    def touch_point(self) -> np.ndarray | None:
        """(3,) the target's highest point straight below the tool's pivot, None if none lies below.

        The highest vertex within ``R / 2`` (horizontally) of the pivot, at
        or below the tool's lowest point: where a tool lowered straight down
        comes to the surface (the window's touch cursor).
        """
        v = self._session.vertices          # the shape drawn (a backstop out changes it later)
        x, y, z = self.pose.position
        near = (v[:, 0] - x) ** 2 + (v[:, 1] - y) ** 2 <= (0.5 * self.R) ** 2
        near &= v[:, 2] <= z
        if not near.any():
            return None
        k = np.flatnonzero(near)[np.argmax(v[near, 2])]
        return np.array([x, y, v[k, 2]])

    # ------------------------------------------------------------ more tools
    #: At most this many tools in the scene, the one moving included.
    MAX_TOOLS = 4

    def add_tool(self, tool: ToolSpec | None = None) -> None:
        """Put another tool in the scene beside this one and move it from now on.

        The tool moving now is parked where it is (lifted: a parked tool
        never deforms the target) and stays in the scene
        (:attr:`parked`); the new one (``tool``, or the same kind) hovers
        clear of the target to the camera's right of the parked one, their
        bands 10 % apart.  :meth:`switch_tool` moves the next one.  Raises
        ValueError with ``MAX_TOOLS`` tools in the scene.
        """
        tool = self.tool if tool is None else tool
        if 1 + len(self.parked) >= self.MAX_TOOLS:
            raise ValueError(f"the scene has {self.MAX_TOOLS} tools, the most it takes")
        if tool.sdf.max_band < self.R:
            raise ValueError(f"tool {tool.name!r} supports R up to {tool.sdf.max_band:g}, "
                             f"the field radius is {self.R:g}")
        width = 1.1 * (float(tool.sdf.bounding_radius + self.tool.sdf.bounding_radius)
                       + 2.0 * self.band_max)                    # bands apart (the lever band at its widest)
        xy = self.pose.position[:2] + width * self.view_right[:2] / max(np.linalg.norm(self.view_right[:2]), 1e-12)
        self.parked.append((self.tool, self.pose))
        pose = self.start_pose(tool=tool, xy=self._clamp(np.array([*xy, 0.0]))[:2])
        session = self._new_session(self.session.vertices, self.session.faces, pose, tool=tool)
        self.tool = tool
        self._install(session, pose)

    def switch_tool(self) -> bool:
        """Park the moving tool where it is and move the next parked one; False if there is none.

        The target keeps its shape; the next tool takes over at its parked
        pose (a fresh session continues from the current shape, as after a
        change of R; undo still goes back across the switch).
        """
        if not self.parked:
            return False
        self.stop_stroke()
        self.parked.append((self.tool, self.pose))
        tool, pose = self.parked.pop(0)
        session = self._new_session(self.session.vertices, self.session.faces, pose, tool=tool)
        self.tool = tool
        self._install(session, pose)
        return True

    def remove_parked_tools(self) -> int:
        """Take every parked tool out of the scene; returns how many there were."""
        n = len(self.parked)
        self.parked.clear()
        return n

    def restart_session(self) -> None:
        """Continue from the current shape in a fresh session (its rest shape the current one; nothing moves).

        A recording (``curlsculpt.app.recording``) starts so, to be replayed from that shape.
        """
        self._restart()

    def _restart(self, **kw) -> None:
        """Continue from the current shape with new field settings (a fresh session).

        The recorded motion is only valid for the R and falloff it was
        recorded with, so changing either starts a new session whose rest
        shape is the current one.  Undo snapshots of earlier sessions stay
        valid.
        """
        self._end_scene()                     # a several-tool scene plays in its own session only
        s = self.session
        session = self._new_session(s.vertices, s.faces, self.pose, **kw)
        self.R = session.R
        self.falloff = session.falloff
        self.field = session.field
        self.mode = session.mode
        self.session = session
        self._snapshot_pending = self.engaged
        self.last_stats = None

    def set_R(self, R: float) -> None:
        self.set_field(R, self.falloff)

    def set_falloff(self, falloff: str) -> None:
        self.set_field(self.R, falloff)

    @property
    def band_max(self) -> float:
        """The band's widest (scene units): the session's (``SculptSession.band_max``; R for the paper field)."""
        return self._session.band_max

    def set_mode(self, mode: str) -> None:
        """The session's mode: ``"carve"`` or ``"paper"`` (a fresh session from the current shape); the brush
        and every stroke from now on use it."""
        if mode not in constants.MODES:
            raise ValueError(f"mode must be one of {list(constants.MODES)}, got {mode!r}")
        if mode != self.mode:
            self._restart(mode=mode)

    def set_field_kind(self, field: str) -> None:
        """The session's field: ``"lever"`` or ``"paper"`` (a fresh session from the current shape)."""
        if field not in constants.FIELDS:
            raise ValueError(f"field must be one of {FIELD_NAMES}, got {field!r}")
        if field != self.field:
            self._restart(field=field)

    def set_field(self, R: float, falloff: str, check: bool = True) -> None:
        """Set R and the falloff together (one restart at most).

        Raises ValueError with the reason for an R that cannot work in this
        scene (:func:`R_refusal`), and changes nothing.  ``check=False`` is
        for the demos: their R is the scene's own, and putting back the R
        the user had before a demo needs no second judgement.
        """
        if falloff not in FALLOFF_NAMES:
            raise ValueError(f"falloff must be one of {FALLOFF_NAMES}, got {falloff!r}")
        R = float(R)
        if R != self.R and check:
            why = R_refusal(self, R)
            if why is not None:
                raise ValueError(why)
        if R != self.R or falloff != self.falloff:
            self._restart(R=R, falloff=falloff)

    def _remesher(self, tool: ToolSpec, base_length: float | None) -> Remesher | None:
        """None with remeshing off; ``base_length`` None: taken from the session's mesh."""
        if not self.remesh:
            return None
        return Remesher(tool.sdf.spacing, band_detail=self.band_detail, base_length=base_length)

    def _set_remesher(self) -> None:
        remesher = self._remesher(self.tool, self.base_length)
        if remesher is not None:
            remesher.attach(self.session)
        self.session.remesher = remesher

    def set_remesh(self, on: bool) -> None:
        self.remesh = bool(on)
        self._set_remesher()

    def set_band_detail(self, on: bool) -> None:
        """Refine under the tool down to its SDF spacing (fine prints, more triangles)."""
        self.band_detail = bool(on)
        self._set_remesher()

    # ------------------------------------------------------------------ input
    def set_engaged(self, on: bool) -> bool:
        """Engage or lift the tool; returns whether it is engaged now.

        Engaging is refused while target vertices lie inside the tool (moved
        there lifted): the field would drag that material through the tool
        (``SculptSession.step`` raises for it).  ``self.notice`` then says
        what to do.
        """
        on = bool(on)
        if self.scene_tools:                 # a several-tool scene playing sets each frame's flags itself
            return self.engaged
        if on:
            self.effect_release()
        if on and not self.engaged:
            inside = self.session.vertices_inside_tool(self.pose)
            if len(self.session.tools) > 1 and not len(inside):
                inside = self.session.vertices_inside_tool(self.mirrored_pose(self.pose), tool=1)
            if len(inside):
                self.notice = (f"The tool is inside the target ({len(inside):,} vertices): "
                               "raise it clear of the surface before engaging")
                return False
            self._snapshot_pending = True   # taken at the first engaged frame
        self.engaged = on
        return self.engaged

    def toggle_engaged(self) -> bool:
        self.set_engaged(not self.engaged)
        return self.engaged

    def key_down(self, direction: str, timed: bool = False) -> None:
        """Start moving the tool while the key is held (until :meth:`key_up`).

        ``timed`` (the window's keyboard): the tool moves :attr:`key_speed` scene units (and
        turns :attr:`key_turn_rate` radians) per second held, on :attr:`clock`, whatever the
        frame rate: from the press to the release, counted at each tick and at the release
        (at most ``KEY_MAX_DT`` seconds a tick).  Otherwise (scripts, the soak, tests) the press
        moves the goal one step at once and each tick one more (``speed``, ``max_turn``: what
        ``KEY_TICK_S`` of holding moves), so a headless run is the same on any machine.
        """
        if direction not in DIRECTIONS:
            raise ValueError(f"unknown direction {direction!r}")
        if timed:
            if not self._timed:
                self._key_time = self.clock()
            self._timed.add(direction)
            self.held.add(direction)
            return
        self.held.add(direction)
        self._nudge_goal({direction})

    def key_up(self, direction: str) -> None:
        if direction in self._timed:
            self._timed_motion()                 # the time from the last tick to the release counts too
            self._timed.discard(direction)
        self.held.discard(direction)

    def release_all(self) -> None:
        """Forget every held key (motion and effect)."""
        self.held.clear()
        self._timed.clear()
        self.effect_release()

    def tick_clock(self) -> float:
        """A clock that runs ``KEY_TICK_S`` a tick: as :attr:`clock`, timed keys then move a fixed step a
        tick, as a script's keys do (the GUI tests use it, so that their holds mean the same on any machine)."""
        return self.ticks * KEY_TICK_S

    def _timed_motion(self) -> None:
        """Move the goal by what the timed keys held since their motion was last counted."""
        now = self.clock()
        dt = min(max(now - self._key_time, 0.0), KEY_MAX_DT)
        self._key_time = now
        if self._timed and self._stroke is None and self._brush is None:
            fine = 0.25 if self.fine else 1.0
            self._nudge_goal(self.held, step=self.key_speed * fine * dt, angle=self.key_turn_rate * fine * dt)

    def set_view_axes(self, forward, right) -> None:
        """Horizontal unit vectors of the camera, for camera-relative arrow keys."""
        self.view_forward = np.asarray(forward, dtype=np.float64)
        self.view_right = np.asarray(right, dtype=np.float64)

    def set_goal_position(self, position, press: bool = False) -> None:
        """Move the goal (mouse drags): the tool is there at the next tick, however far.

        A long move in one frame costs the engine more substeps
        (:func:`curlsculpt.core.flow.motion.plan_frame` bounds each by a
        fraction of R), not a lag behind the pointer: the pointer-to-tool
        lag is one tick at any frame rate.

        ``press``: the goal of a mouse press (a click).  Engaged, and more
        than R from the tool, the tool *travels* there, engaged, at the
        brush's ``max_speed`` per second of :attr:`clock` (the moves of the
        drag after it go on updating the goal), and follows at once again
        once it has caught up: a click far away never drags the target 1.4
        units in one tick.
        """
        p = np.asarray(position, dtype=np.float64)
        if p.shape != (3,) or not np.isfinite(p).all():
            return
        self.goal = Pose(self._clamp(p), self.goal.rotation)
        self._pointer_goal = True
        if press and self.engaged and float(np.linalg.norm(self.goal.position - self.pose.position)) > self.R:
            self._catch_up = self.clock()

    def set_goal_rotation(self, rotation) -> None:
        """Turn the goal to ``rotation`` (3, 3), a right-drag trackball on the tool: reached at the next tick."""
        q = np.asarray(rotation, dtype=np.float64)
        if q.shape != (3, 3) or not np.isfinite(q).all():
            return
        u, _, vt = np.linalg.svd(q)                    # exactly orthonormal
        self.goal = Pose(self.goal.position, u @ vt)
        self._pointer_goal = True

    def set_goal_xy(self, x: float, y: float) -> None:
        """Move the goal in its horizontal plane (a drag of the tool)."""
        self.set_goal_position([x, y, self.goal.position[2]])

    def set_goal_z(self, z: float) -> None:
        """Move the goal to height ``z`` (a drag of the tool in depth)."""
        g = self.goal.position
        self.set_goal_position([g[0], g[1], z])

    # ------------------------------------------------------------------ surface brush
    @property
    def brushing(self) -> bool:
        """Whether a brush stroke is going on (from :meth:`brush_press` to :meth:`brush_release`)."""
        return self._brush is not None

    @property
    def brush_stroke(self) -> BrushStroke | None:
        """The brush stroke going on, None when none is."""
        return self._brush

    @property
    def hover_clearance(self) -> float:
        """How far the hovering tool's contact point stays clear of the surface: ``HOVER_CLEARANCE_R`` R
        (the band just out of reach, as a new scene starts; engaging there moves nothing)."""
        return HOVER_CLEARANCE_R * self.R

    def set_brush(self, **changes) -> BrushSettings:
        """Change the brush's settings (``depth``, ``along_normal``, ``lazy_radius``...; see
        ``curlsculpt.app.brush.BrushSettings``); returns them.  The depth is kept within 0 and
        ``BRUSH_DEPTH_MAX`` times the unit.  A stroke going on takes them at once: a new depth
        is gone to at the press speed.  Raises ValueError or TypeError (changing nothing) for
        a bad value."""
        if "depth" in changes:
            d = changes["depth"]
            if isinstance(d, (int, float, np.floating)) and np.isfinite(d):
                changes["depth"] = float(min(max(d, 0.0), BRUSH_DEPTH_MAX * self.unit))
        self.brush_settings = replace(self.brush_settings, **changes)
        if self._brush is not None:
            self._brush.set_settings(self.brush_settings)
        return self.brush_settings

    def step_brush_depth(self, sign: int) -> float:
        """The brush's depth one step (``BRUSH_DEPTH_STEP`` times the unit) deeper (+1) or shallower (-1)."""
        step = BRUSH_DEPTH_STEP * self.unit
        depth = round((self.brush_settings.depth + sign * step) / step) * step
        return self.set_brush(depth=depth).depth

    def hover_pose(self, hit) -> Pose:
        """The lifted tool over ``hit`` (a ``RayHit``): its contact point ``hover_clearance`` above the surface."""
        return tool_pose(hit.point, hit.normal, -self.hover_clearance, self.tool, self.pose.rotation,
                         self.brush_settings.along_normal)

    def brush_hover(self, hit) -> bool:
        """Show the lifted tool over ``hit``, where a press there would start (at the next tick).

        Nothing moves while the tool is engaged (a key stroke), a stroke or a scene plays, an effect
        is held or a brush stroke goes on; returns whether the tool was moved.
        """
        if hit is None or self.engaged or self._stroke is not None or self._effect_dir or self._brush is not None:
            return False
        self.set_goal_position(self.hover_pose(hit).position)
        return True

    def brush_press(self, hit, eye) -> bool:
        """Start a brush stroke at ``hit`` (the pointer's ray met the target there; ``eye``: where it started).

        A tool engaged elsewhere is lifted first (its stroke ends there): the new stroke starts
        here, the tool travelling to it lifted, so a press far away never drags the target
        along.  The first tick moves the tool, lifted, over the press (``hover_clearance``
        above it); then it is engaged and goes in to the depth at the press speed, and follows
        the pointer along the surface as it is now (:class:`curlsculpt.app.brush.BrushStroke`).
        Returns False (and sets :attr:`notice`) while a stroke or scene plays or an effect is held.
        """
        if self._stroke is not None or self._effect_dir or self.scene_tools:
            self.notice = "Wait for the playing stroke to end (Esc stops it)" if not self._effect_dir else None
            return False
        self.stop_stroke()
        self.held.clear()
        self._timed.clear()
        self._brush = BrushStroke(self.session.vertices, self.session.faces, hit, eye, self.brush_settings,
                                  self.tool, self.pose.rotation, start_offset=-self.hover_clearance)
        self._brush_pending = True
        self._brush_time = self.clock()
        return True

    def brush_aim(self, origin, direction):
        """Aim the brush stroke going on along a pointer ray (a drag); the hit on its surface, or None."""
        if self._brush is None:
            return None
        return self._brush.aim(origin, direction)

    def brush_release(self) -> bool:
        """End the brush stroke: the tool is lifted where it is (the print stays) and rises, lifted,
        over the brush point at the next tick.  False if no stroke was going on."""
        brush = self._brush
        if brush is None:
            return False
        self._brush = None
        self.set_engaged(False)
        self.set_goal_position(tool_pose(brush.point, brush.normal, -self.hover_clearance, self.tool,
                                         brush.rotation, brush.settings.along_normal).position)
        return True

    def _brush_goal(self) -> bool:
        """Set the goal from the brush stroke for this tick; True when this tick is its lifted travel."""
        brush = self._brush
        if brush is None or self._stroke is not None:
            return False
        now = self.clock()
        dt = min(max(now - self._brush_time, 0.0), KEY_MAX_DT)
        self._brush_time = now
        travel = self._brush_pending
        self._brush_pending = False
        pose = brush.pose() if travel else brush.advance(dt)
        self.goal = Pose(pose.position, self.goal.rotation)
        self._pointer_goal = True
        return travel

    def _clamp(self, p):
        v = self.session.vertices
        lo, hi = v.min(axis=0) - self.unit, v.max(axis=0) + self.unit
        return np.clip(p, lo, hi)

    def _nudge_goal(self, directions, step: float | None = None, angle: float | None = None) -> None:
        """Move the goal from the pose by ``step`` (and turn it by ``angle``) in the held ``directions``.

        None: one tick's bounded step (``speed``, ``max_turn``, a quarter with Shift), which the
        tool then approaches at that speed; a given step (timed keys) is reached at the next tick.
        """
        timed = step is not None
        if step is None:
            step = self.speed * (0.25 if self.fine else 1.0)
        offset = np.zeros(3)
        turn = tilt = roll = 0.0
        for d in directions:
            if d == "left":
                offset -= self.view_right
            elif d == "right":
                offset += self.view_right
            elif d == "forward":
                offset += self.view_forward
            elif d == "back":
                offset -= self.view_forward
            elif d == "up":
                offset[2] += 1.0
            elif d == "down":
                offset[2] -= 1.0
            elif d == "turn_left":
                turn += 1.0
            elif d == "turn_right":
                turn -= 1.0
            elif d == "tilt_forward":
                tilt += 1.0
            elif d == "tilt_back":
                tilt -= 1.0
            elif d == "roll_left":
                roll -= 1.0
            elif d == "roll_right":
                roll += 1.0
        n = np.linalg.norm(offset)
        # Keys move the goal relative to where the tool is now, so releasing
        # a key stops the tool at once.
        position = self.pose.position + (offset / n * step if n > 0 else 0.0)
        rotation = self.pose.rotation
        if angle is None:
            angle = self.max_turn * (0.25 if self.fine else 1.0)
        # Turn about the vertical, tilt about the camera's horizontal right
        # axis (the far side goes down), roll about its forward axis: all
        # about the tool's pivot, in world axes, so a key does the same
        # whatever the tool's orientation.
        for amount, axis in ((turn, (0.0, 0.0, 1.0)), (tilt, -self.view_right), (roll, self.view_forward)):
            if amount:
                rotation = rotation_matrix(axis, np.sign(amount) * angle) @ rotation
        self.goal = Pose(self._clamp(position), rotation)
        self._pointer_goal = timed

    # ------------------------------------------------------------------ effects
    def set_effect(self, kind: str | None = None, axis: str | None = None, region: str | None = None) -> None:
        """Choose what :meth:`effect_key` applies (``curlsculpt.core.flow.effects``): kind, axis, region."""
        if kind is not None and kind not in EFFECTS:
            raise ValueError(f"effect must be one of {EFFECTS}, got {kind!r}")
        if axis is not None and axis not in EFFECT_AXES:
            raise ValueError(f"effect axis must be one of {EFFECT_AXES}, got {axis!r}")
        if region is not None and region not in EFFECT_REGIONS:
            raise ValueError(f"effect region must be one of {EFFECT_REGIONS}, got {region!r}")
        self.effect_release()
        self.effect_kind = kind or self.effect_kind
        self.effect_axis = axis or self.effect_axis
        self.effect_region = region or self.effect_region

    def make_effect(self, vertices=None) -> Effect:
        """The chosen effect sized to ``vertices`` (the current target by default).

        Its rate turns the target's fastest point by ``EFFECT_TURN_PER_TICK``
        per tick (time is counted in ticks); see ``curlsculpt.core.flow.effects.effect_for``.
        """
        v = self.session.vertices if vertices is None else vertices
        return effect_for(v, self.effect_kind, self.effect_axis, self.effect_region, EFFECT_TURN_PER_TICK)

    def effect_key(self, direction: int) -> None:
        """Start applying the chosen effect (``direction`` +1 or -1) until :meth:`effect_release`.

        Each press is one undoable stroke.  The tool is lifted first; the
        stroke continues from a fresh session on the current shape, since
        the tool's recorded motion does not describe the effect.
        """
        if direction not in (1, -1):
            raise ValueError(f"direction must be +1 or -1, got {direction!r}")
        if self._effect_dir:
            self._effect_dir = direction
            return
        s = self.session
        effect = self.make_effect(s.vertices)        # raises (changing nothing) if it cannot act
        self.stop_stroke()
        self.held.clear()
        self._effect_snapshot = self._snapshot()     # pushed at the first tick: a tap changes nothing
        remesher = s.remesher
        split = remesher.split_length() if remesher is not None and remesher.base_length else None
        self.session = self._new_session(s.vertices, s.faces, self.pose)
        self._effect = EffectStroke(s.vertices, s.faces, effect, split_length=split,
                                    max_triangles=remesher.max_triangles if remesher is not None else 2_000_000)
        self._effect_dir = direction

    def effect_release(self) -> None:
        """Stop applying the effect (the shape stays)."""
        self._effect_dir = 0
        self._effect = None
        self._effect_snapshot = None

    @property
    def applying_effect(self) -> bool:
        return self._effect_dir != 0

    @property
    def effect_stroke(self) -> EffectStroke | None:
        """The effect stroke being applied (None when no effect key is held)."""
        return self._effect

    @property
    def current_effect(self) -> Effect | None:
        """The effect being applied (None when no effect key is held)."""
        return self._effect.effect if self._effect is not None else None

    @property
    def effect_axis_name(self) -> str | None:
        """``x``, ``y`` or ``z``: the axis of the effect being applied (None when none is)."""
        effect = self.current_effect
        return None if effect is None else "xyz"[int(np.argmax(np.abs(effect.axis)))]

    def effect_axis_line(self) -> tuple[np.ndarray, np.ndarray, float] | None:
        """(pivot, unit axis, half length) of the axis to draw for the effect being
        applied (``EFFECT_AXIS_HALF_LENGTH`` box diagonals), or None."""
        effect = self.current_effect
        if effect is None:
            return None
        v = self.session.vertices
        diagonal = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))
        return effect.pivot, effect.axis, EFFECT_AXIS_HALF_LENGTH * diagonal

    def _effect_tick(self) -> TickResult:
        t0 = time.perf_counter()
        if self._effect_snapshot is not None:
            self._push_snapshot(self._effect_snapshot)
            self._effect_snapshot = None
        st = self._effect
        splits = st.advance(float(self._effect_dir))
        s = self.session
        s.replace_mesh(st.vertices, st.faces, st.vertices)
        ms = 1e3 * (time.perf_counter() - t0)
        self.last_stats = StepStats(frame=s.frame, engaged=False, volume=s.volume, drift_pct=s.drift_pct,
                                    vertices_advected=len(st.vertices), vertices_moved=len(st.vertices),
                                    substeps=0, tris=len(st.faces), splits=splits, ms={"effect": ms})
        return TickResult(self.last_stats, False, True, False)

    # ------------------------------------------------------------------ strokes
    def play_stroke(self, stroke) -> None:
        """Play a ``[(Pose, engaged), ...]`` stroke (``curlsculpt.core.scenes`` format), one frame a tick.

        The tool first travels lifted to the stroke's first pose at the
        bounded speed.
        """
        stroke = list(stroke)
        if len(stroke) < 2:
            raise ValueError("a stroke needs at least two poses")
        self.held.clear()
        self.set_engaged(False)
        self.goal = stroke[0][0]
        self._stroke = deque(stroke[1:])
        self._stroke_started = False

    @property
    def playing(self) -> bool:
        return self._stroke is not None

    def stop_stroke(self) -> int:
        """Stop the stroke playing (or held) now: lift the tool, end the demo or scene.

        The session ends its stroke at once (``SculptSession.end_stroke``), so
        the crossing backstop runs over its region even though no lifted
        frame follows; returns the pairs it resolved (counted in
        :attr:`stroke_resolved`).
        """
        self._stroke = None
        self._brush = None
        self._catch_up = None
        self._end_scene()
        self.set_engaged(False)
        resolved = self.session.end_stroke()     # deferred: notes the stroke's region ...
        self._start_backstop()                   # ... and the worker takes it
        self.stroke_resolved += resolved
        self.goal = self.pose
        self._end_demo()
        return resolved

    # ------------------------------------------------------------ several tools played
    def play_tool_frames(self, specs, frames, remesher=None) -> None:
        """Play a several-tool stroke (``curlsculpt.core.scenes.play_tool_frames``' format), one frame a tick.

        ``specs``: the tools (ToolSpec, two or more); ``frames[k][t]``: tool
        ``t``'s (Pose, engaged) in frame k, frame 0 the starting poses.  The
        scene replaces the tools: tool 0 moves (:attr:`tool`), the others act
        with it (:attr:`scene_tools`), all from their frame-0 poses at once,
        in a fresh session on the current shape with the current R and
        falloff and ``remesher`` (None: the window's, at the finest tool's
        grid spacing), as the headless scenes play it: each tick is one
        ``SculptSession.step_tools`` frame.  The parked tools leave the
        scene; mirror mode goes off.  The whole play is one undo step.  When
        it ends (or :meth:`stop_stroke`), the other tools stay parked where
        they are and the moving one continues alone in a fresh session.
        Raises TypeError or ValueError (changing nothing) for tools or frames
        that do not fit each other, ValueError for a tool that does not
        support R (a stroke playing is stopped first).
        """
        specs, frames = list(specs), [list(f) for f in frames]
        if len(specs) < 2 or not all(isinstance(s, ToolSpec) for s in specs):
            raise TypeError(f"specs must be two or more ToolSpec, got {specs!r}")
        if len(frames) < 2 or any(len(f) != len(specs) for f in frames):
            raise ValueError(f"frames must be at least 2 frames of one (Pose, engaged) pair per tool "
                             f"({len(specs)}), got {len(frames)} frames")
        self.stop_stroke()
        if remesher is None and self.remesh:
            remesher = Remesher(min(s.sdf.spacing for s in specs), band_detail=self.band_detail,
                                base_length=self.base_length)
        s = self.session
        session = SculptSession(s.vertices, s.faces, specs[0].sdf, frames[0][0][0], R=self.R,
                                falloff=self.falloff, remesher=remesher, check_crossings=False, field=self.field,
                                mode=self.mode)
        for spec, (pose, _) in zip(specs[1:], frames[0][1:]):
            session.add_tool(spec.sdf, pose)
        self.mirror = False
        self.parked.clear()
        self.tool = specs[0]
        self._install(session, frames[0][0][0])
        self.scene_tools = specs[1:]
        self.scene_engaged = [False] * (len(specs) - 1)
        self._scene_progress = [0, len(frames) - 1]
        self._scene_stop = None
        self._stroke = deque(frames[1:])
        self._snapshot_pending = True          # one undo step: taken at the first frame that sculpts

    @property
    def scene_progress(self) -> tuple[int, int] | None:
        """(frames played, frames in all) of the several-tool scene playing, None when none is."""
        return None if self._scene_progress is None else tuple(self._scene_progress)

    def _scene_tick(self) -> TickResult:
        """One frame of the several-tool scene playing: every tool to its pose of the frame."""
        frame = self._stroke.popleft()
        poses, flags = [p for p, _ in frame], [bool(e) for _, e in frame]
        engaged = any(flags)
        snapshot = self._snapshot() if engaged and self._snapshot_pending else None
        faces_before = self.session.faces
        try:
            stats = self.session.step_tools(poses, flags)
        except ToolInsideTargetError as exc:
            done, total = self._scene_progress
            self.stop_stroke()
            self.notice = f"The scene stopped at frame {done} of {total}: {exc}"
            return TickResult(None, False, False, True)
        mesh_changed = engaged and (stats.vertices_moved > 0 or self.session.faces is not faces_before)
        mesh_changed |= stats.crossings_resolved > 0         # the backstop at a stroke's end (lifted)
        self.stroke_resolved += stats.crossings_resolved
        if snapshot is not None and mesh_changed:
            self._push_snapshot(snapshot)
            self._snapshot_pending = False
        self._scene_progress[0] += 1
        self.pose = self.goal = poses[0]
        self.engaged = flags[0]
        self.scene_engaged = flags[1:]
        self.last_stats = stats
        stopped = self.session.stroke_stopped
        if stopped is not None and stopped != self._scene_stop:
            self._stop_notice = stopped     # the engine stopped the stroke: the tools go on as if lifted
        self._scene_stop = stopped
        finished = not self._stroke
        if finished:
            self._stroke = None
            self._end_scene(finished=True)
            self._end_demo()
        return TickResult(stats, True, mesh_changed, finished)

    def _park_scene_tools(self) -> None:
        """The several-tool scene's other tools parked where they are (they act no more)."""
        if self.scene_tools:
            self.parked.extend(zip(self.scene_tools, self.session.poses[1:]))
        self.scene_tools, self.scene_engaged, self._scene_progress = [], [], None

    def _end_scene(self, finished: bool = False) -> None:
        """End a several-tool scene (played to its end, or stopped): the other tools are parked where
        they are; the moving tool continues alone in a fresh session on the shape reached."""
        if not self.scene_tools:
            return
        done, total = self._scene_progress
        s = self.session
        self._park_scene_tools()
        self._stroke = None
        self.session = self._new_session(s.vertices, s.faces, self.pose)
        self.engaged = False
        self._snapshot_pending = False
        if not finished:
            self.notice = (f"The scene stopped at frame {done} of {total}: the shape is kept, the other "
                           f"tools are parked where they were; undo goes back to the shape before it")

    # ------------------------------------------------------------------ prints
    def print_tool(self, scene: str) -> str:
        """The tool a print scene (``curlsculpt.core.scene_registry``, kind ``print``) presses: the current
        one when it is of the scene's kind (either foot for ``foot``), else the scene's."""
        kind = named_scene(scene).settings["tool"]
        name = self.tool.name
        if name == kind or name.startswith(kind + "_"):
            return name
        return TOOL_ALIASES.get(kind, kind)

    def press_site(self) -> tuple[float, float, float]:
        """(x, y, top): where a press goes down and the height of the surface there.

        Under the tool; where the tool is not over the target, the middle
        of the target's box; where no face lies over that either, ``top``
        is the target's highest vertex.
        """
        v, f = self.session.vertices, self.session.faces
        x, y = self.pose.position[:2]
        top = surface_height(v, f, x, y)
        if not np.isfinite(top):
            x, y = 0.5 * (v.min(axis=0)[:2] + v.max(axis=0)[:2])
            top = surface_height(v, f, x, y)
            if not np.isfinite(top):
                top = float(v[:, 2].max())
        return x, y, top

    def start_print(self, scene: str) -> float:
        """Play the press of a print scene (``curlsculpt.core.scene_registry``, kind ``print``) at :meth:`press_site`
        with the current tool, lifting it after; returns the press depth.

        Fine detail under the tool goes on where the scene asks for it and
        remeshing is on, so the toes print, and the field takes the scene's
        R and falloff: with R = 0.1, the paper falloff and a third of the
        foot's height, the toe tips fold the slab (docs/app.md, "The
        footprint demo").  The press starts clear of whatever rises under the
        tool (an earlier print's rim).
        """
        settings = dict(named_scene(scene).settings)
        settings["R"] *= self.unit              # the scene's lengths are stated for unit 1
        settings["depth"] *= self.unit
        if self._demo_settings is None:
            self._demo_settings = (self.R, self.falloff, self.band_detail)
        if settings.get("band_detail") and self.remesh and not self.band_detail:
            self.set_band_detail(True)
        x, y, top = self.press_site()
        self.set_field(settings["R"], settings["falloff"], check=False)
        rim = max(0.0, highest_under(self.session.vertices, x, y, self.tool.sdf.bounding_radius) - top)
        # The tool keeps the orientation the user gave it (a heel-first step,
        # a rolled hand): the press starts clear of its lowest point as turned.
        rotation = self.pose.rotation
        turned = self.tool if self.tool.vertices is None else replace(
            self.tool, lowest=float((self.tool.vertices @ rotation.T)[:, 2].min()))
        stroke = press_stroke(turned, self.R, settings["depth"], settings["frames"], xy=(x, y), rim=rim)
        stroke = [(Pose(p.position + (0.0, 0.0, top), rotation), e) for p, e in stroke]
        # Then rise, lifted, two bounding radii and R more: seen from above at
        # an angle, the tool no longer hides its print.
        last = stroke[-1][0]
        rise = 2.0 * self.tool.sdf.bounding_radius + self.R
        stroke.append((Pose(last.position + (0.0, 0.0, rise), rotation), False))
        self.play_stroke(stroke)
        return settings["depth"]

    def _end_demo(self) -> None:
        """Put back the R, falloff and fine-detail settings a demo changed (at its end or on Esc)."""
        if self._demo_settings is None:
            return
        (R, falloff, detail), self._demo_settings = self._demo_settings, None
        if detail != self.band_detail:
            self.set_band_detail(detail)
        self.set_field(R, falloff, check=False)

    # ------------------------------------------------------------------ undo
    def _snapshot(self) -> Snapshot:
        """The current shape, copied (a stroke or effect starts from it)."""
        s = self.session
        return Snapshot(weakref.ref(s), s.vertices.copy(), s.faces.copy(), s.rest.copy(), s.recorded_frames)

    def _push_snapshot(self, snapshot: Snapshot, new_edit: bool = True) -> None:
        """Keep ``snapshot`` for undo; a ``new_edit`` (a stroke or effect starting) drops the redo history.

        The edit before it is over: it keeps only its region from now on
        (what changed between its copies and ``snapshot``'s).
        """
        self._clear_stroke_crossings()
        if self.undo_stack and snapshot.edit is None:
            self.undo_stack[-1].finish(snapshot.vertices, snapshot.faces, snapshot.rest)
        self.undo_stack.append(snapshot)
        del self.undo_stack[:-self.undo_depth]
        if new_edit:
            self.redo_stack.clear()

    def _stop_input(self) -> None:
        self.effect_release()
        self._stroke = None
        self._brush = None
        self._timed.clear()
        self._end_scene()
        self.held.clear()
        self.engaged = False
        self._snapshot_pending = False

    def undo(self) -> bool:
        """Put the target back as it was when the last engaged stroke began.

        Within the same session the recording is cut back (its frames kept
        for redo) and the rows the stroke changed are put back in place
        (``SculptSession.apply_rows``): the cost follows the stroke's region,
        not the mesh.  A snapshot from an earlier session (R, falloff or tool
        changed since) becomes a fresh session on the snapshot's shape.
        Returns False if there is nothing to undo.
        """
        if not self.undo_stack:
            return False
        snap = self.undo_stack.pop()
        self._stop_input()
        s = self.session
        snap.finish(s.vertices, s.faces, s.rest)
        if snap.session() is s:
            snap.frames = s.cut_recording(snap.n_frames)
            s.apply_rows(snap.side("before"))
            self._session_restored(s)
        else:
            vertices, faces, _ = apply_rows(snap.edit.before, s.vertices, s.faces, s.rest)
            self.session = self._new_session(vertices, faces, self.pose)
            snap.frames = None
        self.redo_stack.append(snap)
        del self.redo_stack[:-self.undo_depth]
        self.goal = self.pose
        self.last_stats = None
        self._clear_stroke_crossings()
        return True

    def _session_restored(self, s: SculptSession) -> None:
        """After undo or redo in place: the tools where they are now, no stroke open."""
        s.pose = self.pose
        if len(s.tools) > 1:
            s.poses[1] = self.mirrored_pose(self.pose)
        s.stroke_stopped = None
        if s.remesher is not None:
            s.remesher.new_stroke()

    def redo(self) -> bool:
        """Put back the shape the last :meth:`undo` took away; False if there is none.

        In the session it was undone in, the stroke's rows are put back and
        its recording's frames recorded again, so the session goes on as if
        it had never been undone; otherwise the shape continues in a fresh
        session.  Undo can take it away again.
        """
        if not self.redo_stack:
            return False
        snap = self.redo_stack.pop()
        self._stop_input()
        s = self.session
        if snap.session() is s and snap.frames is not None and s.recorded_frames == snap.n_frames:
            s.apply_rows(snap.side("after"))
            s.extend_recording(snap.frames)
            snap.frames = None
            self._session_restored(s)
        else:
            vertices, faces, _ = apply_rows(snap.edit.after, s.vertices, s.faces, s.rest)
            self.session = self._new_session(vertices, faces, self.pose)
            snap = Snapshot(weakref.ref(self.session), None, None, None, 0, snap.edit, fresh=True)
        self._push_snapshot(snap, new_edit=False)
        self.goal = self.pose
        self.last_stats = None
        return True

    # ------------------------------------------------------------------ timer
    def _approach(self, current: Pose, goal: Pose) -> Pose:
        step = self.speed * (0.25 if self.fine else 1.0) if self._stroke is None else self.speed
        if self._pointer_goal and self._stroke is None:
            step = np.inf                      # follow the pointer at once (see set_goal_position)
            if self._catch_up is not None:     # ... but after a press far away, travel there
                now = self.clock()
                step = self.brush_settings.max_speed * min(max(now - self._catch_up, 0.0), KEY_MAX_DT)
                self._catch_up = now
                if step >= float(np.linalg.norm(goal.position - current.position)) or not self.engaged:
                    self._catch_up = None
                    step = np.inf
        d = goal.position - current.position
        n = float(np.linalg.norm(d))
        position = goal.position if n <= step else current.position + d * (step / n)
        rel = goal.rotation @ current.rotation.T
        rotvec = Rotation.from_matrix(rel).as_rotvec()
        angle = float(np.linalg.norm(rotvec))
        if angle <= self.max_turn or step == np.inf:
            rotation = goal.rotation
        else:
            rotation = Rotation.from_rotvec(rotvec * (self.max_turn / angle)).as_matrix() @ current.rotation
            u, _, vt = np.linalg.svd(rotation)   # keep it exactly orthonormal
            rotation = u @ vt
        return Pose(position, rotation)

    @staticmethod
    def _same(a: Pose, b: Pose) -> bool:
        return np.array_equal(a.position, b.position) and np.array_equal(a.rotation, b.rotation)

    # ------------------------------------------------------------ live check
    def _clear_stroke_crossings(self) -> None:
        """A new stroke, an undo, a new session: the figure starts at 0, checks still running are stale."""
        self.stroke_crossings = 0
        self.stroke_resolved = 0
        self._check_generation += 1

    def update_live_check(self) -> None:
        """Take a finished live check's count and start the next on the region swept since (called each tick)."""
        done = self.live_check.poll()
        if done is not None and done[0] == self._check_generation and done[1] is not None:
            self.stroke_crossings = max(self.stroke_crossings, done[1])
        if not self.live_check.busy:
            region = self.session.take_unchecked_region()
            if region is not None:
                self.live_check.submit(self._check_generation, self.session.vertices, self.session.faces, region)

    def finish_live_check(self) -> int:
        """Wait for the live check to cover every frame so far; returns :attr:`stroke_crossings` (tests, scripts)."""
        for _ in range(3):        # the check running, the one on what is left, and its result
            self.live_check.wait()
            self.update_live_check()
        return self.stroke_crossings

    # ------------------------------------------------------------------ the backstop in the worker
    @property
    def session(self) -> SculptSession:
        """The target's session.  While a stroke's backstop runs in the worker this waits for it
        (what it gives is the shape every action must act on); :meth:`tick` does not wait."""
        if self.backstop_busy:
            self._land_backstop(wait=True)
        return self._session

    @session.setter
    def session(self, session: SculptSession) -> None:
        self._session = session

    @property
    def session_now(self) -> SculptSession:
        """The session as it is, without waiting for a backstop out: for what a tick reads (the poses,
        the volume and triangles shown), which the backstop's result does not change or changes later."""
        return self._session

    @property
    def backstop_busy(self) -> bool:
        """Whether a stroke's backstop is running in the worker (the tool holds still meanwhile)."""
        return self.backstop_runner.busy

    @property
    def backstop_status(self) -> str | None:
        """What the status bar says while the backstop runs ("resolving 416 crossings..."); None otherwise."""
        n = self.backstop_runner.pairs
        if not n:
            return None
        return f"resolving {n:,} crossing{'s' if n != 1 else ''}..."

    def _start_backstop(self) -> None:
        """Hand a stroke's due backstop (its pairs found here) to the worker; nothing if none is due or no pair."""
        s = self._session
        if not s.backstop_due or self.backstop_busy:
            return
        job = s.backstop_job()
        if job is not None:
            self._backstop_started = time.perf_counter()
            self.backstop_runner.submit(job, s)

    def _land_backstop(self, wait: bool = False) -> int:
        """Take the worker's result into the session once it has come (with ``wait``, wait for it); the pairs resolved."""
        done = self.backstop_runner.take(wait=wait)
        if done is None:
            return 0
        job, result, new_rest = done
        self.longest_backstop_s = max(self.longest_backstop_s, time.perf_counter() - self._backstop_started)
        try:
            resolved = self._session.apply_backstop(job, result, new_rest)
        except ValueError:                      # the shape changed since (a new session): nothing to take
            return 0
        self.stroke_resolved += resolved
        return resolved

    def tick(self) -> TickResult:
        """One timer tick (:meth:`_tick`), unless a stroke's backstop runs in the worker: then the
        tool holds still, and the tick that its result lands in says the mesh changed."""
        landed = self._land_backstop() > 0
        if self.backstop_busy:
            return TickResult(None, False, False, False)
        result = self._tick()
        self._start_backstop()
        return replace(result, mesh_changed=True) if landed else result

    def _tick(self) -> TickResult:
        """One timer tick: move the tool one bounded step and step the engine
        (or, while an effect key is held, apply the effect one tick on).

        During a brush stroke the brush sets the goal (:meth:`_brush_goal`): its first tick is
        the lifted travel to the press, after which the tool is engaged.
        """
        self.ticks += 1
        self.update_live_check()
        if self._effect_dir:
            return self._effect_tick()
        if self._stroke is not None and self.scene_tools:
            return self._scene_tick()
        travel = self._brush_goal()
        result = self._tool_tick()
        if travel and self._brush is not None and not self.set_engaged(True):
            self._brush = None                  # refused (the tool would start inside): the notice says why
        return result

    def _tool_tick(self) -> TickResult:
        """The tool one step toward its goal (a stroke's next pose, the keys', the pointer's), and the engine."""
        finished = False
        engaged = self.engaged
        if self._stroke is not None and self._same(self.pose, self.goal):
            pose, engaged = self._stroke.popleft()
            if self.set_engaged(engaged) != engaged:
                self.stop_stroke()          # the stroke would start inside the target
                return TickResult(None, False, False, False)
            self.goal = pose
            if not self._stroke:
                self._stroke = None
                finished = True
                self.engaged = False
        else:
            if self._timed:
                self._timed_motion()
            elif self._stroke is None and self.held and self._brush is None:
                self._nudge_goal(self.held)
            pose = self._approach(self.pose, self.goal)
            engaged = self.engaged if self._stroke is None else False
        if self._same(pose, self.pose):
            return TickResult(None, False, False, finished)
        snapshot = self._snapshot() if engaged and self._snapshot_pending else None
        faces_before = self.session.faces
        try:
            stats = self._step_session(pose, engaged)
        except ToolInsideTargetError:
            # Engaged while a new session began (R or falloff changed) with the
            # tool in the target: lift it, as set_engaged would have refused.
            self.stop_stroke()
            self.notice = ("The tool is inside the target: raise it clear of the surface "
                           "before engaging")
            return TickResult(None, False, False, finished)
        mesh_changed = engaged and (stats.vertices_moved > 0 or self.session.faces is not faces_before)
        mesh_changed |= stats.crossings_resolved > 0         # the backstop at a stroke's end (lifted)
        self.stroke_resolved += stats.crossings_resolved
        if snapshot is not None and mesh_changed:
            # An undo step (and the end of the redo history) only once the
            # stroke changed the target: moving engaged in the air is no edit.
            self._push_snapshot(snapshot)
            self._snapshot_pending = False
        self.pose = pose
        self.last_stats = stats
        if self.session.stroke_stopped is not None and (self.engaged or self._stroke is not None):
            # The engine ended the stroke (triangle cap, or folding faster
            # than refinement): lift the tool so it stays a clean stop.
            self._stop_notice = self.session.stroke_stopped
            finished = finished or self._stroke is not None
            mesh_changed |= self.stop_stroke() > 0          # the backstop over the stopped stroke's region
        if finished:
            self._end_demo()
        return TickResult(stats, True, mesh_changed, finished)

    def limit_notices(self) -> list[str]:
        """Messages for the limits reached since the last call: a triangle cap of the
        effect, a stroke the engine stopped (the remesher's triangle cap, or
        folding faster than refinement), drift with remeshing off (each once)."""
        notices = []
        effect = self._effect
        if effect is not None and effect.capped and effect is not self._cap_reported:
            self._cap_reported = effect
            notices.append(f"{effect.max_triangles:,} triangles reached: the effect no longer splits edges")
        if self._stop_notice:
            reason, self._stop_notice = self._stop_notice, None
            notices.append(reason[0].upper() + reason[1:])
        drifting = not self.remesh and abs(self.drift_pct) > DRIFT_WARNING_PCT
        if drifting and not self._drift_reported:
            notices.append(f"Volume drift {self.drift_pct:+.2f} % with remeshing off: stretched triangles no "
                           "longer follow the volume-preserving flow; turn Adaptive remeshing on, or Undo")
        self._drift_reported = drifting
        return notices

    # ------------------------------------------------------------------ figures
    @property
    def volume(self) -> float:
        return float(self._session.volume)

    @property
    def drift_pct(self) -> float:
        """Volume change since the target was loaded, percent."""
        return 100.0 * (self._session.volume - self.volume_origin) / self.volume_origin

    @property
    def tris(self) -> int:
        return int(len(self._session.faces))


__all__ = ["MODE_NAMES", "BRUSH_DEPTH", "BRUSH_DEPTH_MAX", "BRUSH_DEPTH_STEP", "HOVER_CLEARANCE_R", "KEY_MAX_DT", "KEY_SPEED",
           "KEY_TICK_S", "KEY_TURN_RATE", "DRIFT_WARNING_PCT", "FIELD_NAMES", "TOOL_BAND", "R_MAX", "R_MIN", "R_STEP", "SculptController", "Snapshot", "TickResult", "DIRECTIONS", "FALLOFF_NAMES",
           "EFFECT_TURN_PER_TICK"]
