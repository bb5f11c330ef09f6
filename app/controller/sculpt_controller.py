"""Input -> tool poses -> ``SculptSession.step``: the GUI's controller, composed of parts.

The controller owns the sculpt session and everything that is "state" in the
application.  It does no rendering and no Qt: the window calls
:meth:`SculptController.tick` from a QTimer and draws what it returns, so the
controller is easy to drive from tests.

It holds what every part shares (the :attr:`~SculptController.session`, the moving
:attr:`~SculptController.tool`, its :attr:`~SculptController.pose` and
:attr:`~SculptController.goal`, the engaged flag, the notice for the user) and one part
per job, each in its own module, each declaring what it needs of the controller in a
``typing.Protocol`` beside it:

=================  =====================  ===========================================
attribute          module                 job
=================  =====================  ===========================================
``target``         ``loaded_target``      loading a target, its unit, start poses
``tools``          ``tool_rack``          swapping the tool, parked tools
``reflection``     ``mirror``             mirror mode
``field_choice``   ``field_choice``       R, falloff, field, mode, remeshing; sessions
``goals``          ``input_goals``        held keys, the pointer, the bounded step
``brush``          ``surface_brush``      the surface brush
``effects``        ``effect_keys``        global effects while a key is held
``playback``       ``playback``           strokes and several-tool scenes played
``demos``          ``print_demos``        print demos
``history``        ``history``            undo and redo
``crossings``      ``live_crossings``     the live crossing count
``backstop``       ``stroke_backstop``    the stroke-end backstop in a worker
``reports``        ``limit_notices``      messages for the limits reached
=================  =====================  ===========================================

The controller's own methods are the tick (which part acts this tick), engaging, and
what resets every part at once; the rest of its interface forwards to the parts (the
table at the end of the class), so ``c.undo()`` is ``c.history.undo()``.
"""
from __future__ import annotations

import time
from dataclasses import replace
from operator import attrgetter

import numpy as np

from curlsculpt.core import constants
from curlsculpt.core.flow.motion import Pose
from curlsculpt.core.sculpt.session import SculptSession, StepStats, ToolInsideTargetError
from curlsculpt.core.tool.spec import ToolSpec, make_tool

from .effect_keys import EffectKeys
from .field_choice import FieldChoice, FieldSettings
from .history import UndoHistory
from .input_goals import InputGoals
from .limit_notices import LimitNotices
from .limits import KEY_TICK_S, MAX_TOOLS, RESOLVE_WAIT_S
from .live_crossings import LiveCrossings
from .loaded_target import LoadedTarget
from .mirror import Mirror
from .playback import Playback
from .print_demos import PrintDemos
from .stroke_backstop import StrokeBackstop
from .surface_brush import SurfaceBrush
from .tick_result import TickResult
from .tool_rack import ToolRack


class _Forward:
    """A name of the controller's interface that one of its parts owns: ``_Forward("history", "undo")``
    reads ``controller.history.undo``; ``settable`` ones are written there too."""

    def __init__(self, part: str, name: str, settable: bool = False):
        self.part, self.name, self.settable = part, name, settable
        self._get = attrgetter(f"{part}.{name}")
        self.__doc__ = f"``{part}.{name}``"

    def __get__(self, obj, owner=None):
        return self if obj is None else self._get(obj)

    def __set__(self, obj, value) -> None:
        if not self.settable:
            raise AttributeError(f"{self.part}.{self.name} is not set through the controller")
        setattr(attrgetter(self.part)(obj), self.name, value)


def _same(a: Pose, b: Pose) -> bool:
    return np.array_equal(a.position, b.position) and np.array_equal(a.rotation, b.rotation)


class SculptController:
    """Tool/target/session state driven by key, mouse and timer input.

    Parameters
    ----------
    tool : ToolSpec, optional (the 0.3 sphere)
    target : str, the built-in target name (``slab`` by default)
    settings : FieldSettings, optional: R, falloff, field, mode, remeshing (the defaults by default)
    speed : float, largest tool translation per tick (scene units)
    max_turn : float, largest tool rotation per tick (radians)
    undo_depth : int, most undo (and redo) steps kept
    clock : callable returning seconds (default ``time.perf_counter``): the clock of the timed
        keys and of the surface brush (tests pass a fake one)
    """

    MAX_TOOLS = MAX_TOOLS

    def __init__(self, tool: ToolSpec | None = None, target: str = "slab", settings: FieldSettings | None = None,
                 speed: float = 0.01, max_turn: float = np.radians(2.0), undo_depth: int = 32, clock=None):
        settings = FieldSettings() if settings is None else settings
        if not isinstance(settings, FieldSettings):
            raise TypeError(f"settings must be a FieldSettings, got {settings!r}")
        self.tool = tool if tool is not None else make_tool("sphere")
        self.clock = time.perf_counter if clock is None else clock
        if not callable(self.clock):
            raise TypeError(f"clock must be a callable returning seconds, got {clock!r}")
        #: Ticks so far (:meth:`tick_clock` counts them).
        self.ticks = 0
        self.engaged = False
        self.last_stats: StepStats | None = None
        #: A message for the user (set when an action was refused); the
        #: window shows it and sets it back to None.
        self.notice: str | None = None
        self.target = LoadedTarget(self)
        self.tools = ToolRack(self)
        self.reflection = Mirror(self)
        self.field_choice = FieldChoice(self, settings)
        self.goals = InputGoals(self, speed, max_turn)
        self.brush = SurfaceBrush(self)
        self.effects = EffectKeys(self)
        self.playback = Playback(self)
        self.demos = PrintDemos(self)
        self.history = UndoHistory(self, undo_depth)
        self.crossings = LiveCrossings(self)
        self.backstop = StrokeBackstop(self)
        #: Tool-frames after which an ended stroke's session is rebased: a fresh one on the shape (:meth:`_bound_history`;
        #: ``constants.REPLAY_HISTORY_FRAMES``); None: never (a scene file being recorded needs its session).
        self.replay_history_frames: int | None = constants.REPLAY_HISTORY_FRAMES
        #: What one tick's engaged frame may advect (point-substeps, ``constants.WINDOW_STEP_BUDGET``): a motion
        #: played in parts stops after the part that spends it and goes on in the next tick
        #: (``SculptSession.step``'s ``work_budget``; one tool only).  None: every step in one tick.
        self.step_work_budget: int | None = constants.WINDOW_STEP_BUDGET
        self._step_left = False        # a stroke's pose the last tick's frame stopped short of (its budget)
        #: How many stroke-end backstops ran too long and were given up, their strokes undone (:meth:`give_up_backstop`).
        self.backstops_given_up = 0
        #: How many times the rest shape was rebased on the current one (:meth:`_bound_history`).
        self.history_rebases = 0
        self.reports = LimitNotices(self)
        self.target.set(target)

    # ------------------------------------------------------------------ the session
    @property
    def session(self) -> SculptSession:
        """The target's session.  While a stroke's backstop runs in the worker this waits for it
        (what it gives is the shape every action must act on), as for a stroke's region being checked on the
        thread; :meth:`tick` does not wait."""
        if self.backstop.checking:
            self.backstop.take_check(wait=True, timeout=self.backstop.time_left())
            if self.backstop.checking:            # its check still running when its time is up: given up
                self.give_up_backstop()
        if self.backstop.busy:
            self.backstop.land(wait=True, timeout=self.backstop.time_left())
            if self.backstop.busy:                # still running when its time is up: given up, as in tick
                self.give_up_backstop()
        if self.backstop.too_many:                # more pairs than a job resolves in time
            self.give_up_backstop()
        return self._session

    @session.setter
    def session(self, session: SculptSession) -> None:
        self._session = session

    @property
    def session_now(self) -> SculptSession:
        """The session as it is, without waiting for a backstop out: for what a tick reads (the poses,
        the volume and triangles shown), which the backstop's result does not change or changes later."""
        return self._session

    def new_session(self, vertices, faces, pose: Pose, tool: ToolSpec | None = None) -> SculptSession:
        """A session on ``vertices, faces`` with the field in force (``FieldChoice.new_session``)."""
        return self.field_choice.new_session(vertices, faces, pose, tool=tool)

    def install(self, session: SculptSession, pose: Pose) -> None:
        """Start ``session`` with the tool at ``pose``: lifted, no stroke, key, brush or effect going on."""
        self.playback.park_scene_tools()
        self.session = session
        self.crossings.clear()
        self.pose = pose
        self.goal = pose
        self.engaged = False
        self.history.snapshot_pending = False
        self.playback.stroke = None
        self.brush.stroke = None
        self.goals.release_keys()
        self.last_stats = None
        self.effects.release()

    def stop_input(self) -> None:
        """Stop every input going on (effect, stroke, brush, keys, scene) and lift the tool (undo, redo)."""
        self.effects.release()
        self.playback.stroke = None
        self.brush.stroke = None
        self.goals.timed.clear()
        self.playback.end_scene()
        self.goals.held.clear()
        self.engaged = False
        self.history.snapshot_pending = False

    # ------------------------------------------------------------------ engaging
    def set_engaged(self, on: bool) -> bool:
        """Engage or lift the tool; returns whether it is engaged now.

        Engaging is refused while target vertices lie inside the tool (moved
        there lifted): the field would drag that material through the tool
        (``SculptSession.step`` raises for it).  ``self.notice`` then says
        what to do.
        """
        on = bool(on)
        if self.playback.scene_tools:        # a several-tool scene playing sets each frame's flags itself
            return self.engaged
        if on and not self.engaged and self.refuse_while_resolving():
            return False
        if on:
            self.effects.finish()              # an effect held ends, with its backstop (waited for below)
        if on and not self.engaged:
            session = self.session
            inside = session.vertices_inside_tool(self.pose)
            if len(session.tools) > 1 and not len(inside):
                inside = session.vertices_inside_tool(self.reflection.pose(self.pose), tool=1)
            if len(inside):
                self.notice = (f"The tool is inside the target ({len(inside):,} vertices): "
                               "raise it clear of the surface before engaging")
                return False
            self.history.snapshot_pending = True   # taken at the first engaged frame
        self.engaged = on
        return self.engaged

    def refuse_while_resolving(self) -> bool:
        """True, with a notice, while a stroke's backstop (its region's check on the thread, then its job in
        the worker) still runs after a short wait (``RESOLVE_WAIT_S``): an action that must act on the
        shape it gives (engaging, a brush press, an effect key) waited for it through :attr:`session` on
        the GUI thread, up to ``give_up_s`` (60 s).
        A backstop of a few pairs lands within the wait and the action goes on as before; a long one is
        left running, the tick holds the tool still meanwhile, the camera and menus go on, and undo takes
        the stroke back at once (:meth:`undo`)."""
        b = self.backstop
        deadline = time.perf_counter() + RESOLVE_WAIT_S
        if b.checking:                          # the stroke's region checked on the thread, then its job
            b.take_check(wait=True, timeout=RESOLVE_WAIT_S)
        if b.busy and not b.runner.done():
            b.land(wait=True, timeout=max(0.0, min(deadline - time.perf_counter(), b.time_left())))
        if b.checking or (b.busy and not b.runner.done()):
            what = f"{b.runner.pairs:,} crossing pairs" if b.busy and b.runner.pairs else "crossings"
            self.notice = f"Still resolving the last stroke's {what}: wait, or Ctrl+Z undoes it"
            return True
        return False

    def toggle_engaged(self) -> bool:
        self.set_engaged(not self.engaged)
        return self.engaged

    def tick_clock(self) -> float:
        """A clock that runs ``KEY_TICK_S`` a tick: as :attr:`clock`, timed keys then move a fixed step a
        tick, as a script's keys do (the GUI tests use it, so that their holds mean the same on any machine)."""
        return self.ticks * KEY_TICK_S

    # ------------------------------------------------------------------ timer
    def tick(self) -> TickResult:
        """One timer tick (:meth:`_tick`), unless a stroke's backstop runs in the worker: then the
        tool holds still, and the tick that its result lands in says the mesh changed.  While a
        stroke's region is checked on the thread (``StrokeBackstop.checking``) lifted frames go on;
        a frame that would change the mesh waits, the tool held, as for the worker."""
        # The give-up undoes the stroke: the tick says the mesh changed, or the window keeps drawing it.
        gave_up = self.backstop.overdue and self.give_up_backstop()
        landed = self.backstop.land() > 0 or gave_up or self.backstop.landed_unseen
        self.backstop.landed_unseen = False    # a result taken in outside a tick (an action waited) is drawn now
        self.backstop.take_check()
        if self.backstop.busy or (self.backstop.checking and not self._next_frame_lifted()):
            return TickResult(None, False, landed, False)
        result = self._tick()
        self.backstop.start()
        self._bound_history()
        return replace(result, mesh_changed=True) if landed else result

    def give_up_backstop(self) -> bool:
        """Stop a stroke's backstop that runs too long (``StrokeBackstop.give_up_s``) and undo its stroke: the
        shape before it, clean, comes back, and a notice says why.  The stroke is not offered for redo (it
        left the crossings the backstop could not resolve in time).  False if no backstop was out."""
        if not self.backstop.active:
            return False
        checking, too_many = self.backstop.checking, self.backstop.too_many
        pairs, _ = self._stop_backstop_and_undo()
        self.backstops_given_up += 1
        if too_many:
            self.notice = (f"The stroke folded the surface into {too_many:,} or more crossing pairs, too many to "
                           f"resolve in {self.backstop.give_up_s:.0f} s: it was undone. Press less deep, or raise R")
        elif checking:
            self.notice = (f"The stroke folded the surface so much that checking it for crossings took over "
                           f"{self.backstop.give_up_s:.0f} s: it was undone. Press less deep, or raise R")
        else:
            self.notice = (f"The stroke folded the surface into {pairs:,} crossing pairs, too many to resolve "
                           f"in {self.backstop.give_up_s:.0f} s: it was undone. Press less deep, or raise R")
        return True

    def _stop_backstop_and_undo(self) -> tuple[int, bool]:
        """Stop the stroke's backstop out and undo its stroke, which leaves the redo history (it is the shape
        with the crossings); (the pairs the job had, whether there was a step to undo)."""
        pairs = self.backstop.runner.pairs
        self.backstop.cancel()
        undone = self.history.undo()
        if undone:
            self.history.redo_stack.pop()
        return pairs, undone

    def _bound_history(self) -> None:
        """Rebase the rest shape on the current one (a fresh session on it, :meth:`restart_session`) once a
        stroke has ended with :attr:`replay_history_frames` tool-frames or more recorded and nothing is open:
        no stroke, backstop, effect, scene or brush stroke.  The shape, the undo steps (an earlier session's)
        and the settings stay; new vertices are replayed exactly through the motion since."""
        limit, s = self.replay_history_frames, self._session
        if (limit is None or s.recorded_frames < limit or s.stroke_open or s.backstop_due or self.backstop.active
                or self.playing or self.effects.applying or self.playback.scene_tools
                or self.brush.stroke is not None):
            return
        self.restart_session()
        self.history_rebases += 1

    def _next_frame_lifted(self) -> bool:
        """Whether the next tick's frame surely changes nothing of the mesh: the tool moved lifted (no effect,
        scene, brush stroke or engaged frame due)."""
        if self.effects.applying or self.playback.scene_tools or self.brush.stroke is not None:
            return False
        stroke = self.playback.stroke
        if stroke is not None:        # a stroke's poses are stepped as given; travel to the next is lifted
            return not (_same(self.pose, self.goal) and stroke[0][1])
        return not self.engaged

    def _tick(self) -> TickResult:
        """One timer tick: move the tool one bounded step and step the engine
        (or, while an effect key is held, apply the effect one tick on).

        During a brush stroke the brush sets the goal (``SurfaceBrush.goal``): its first tick is
        the lifted travel to the press, after which the tool is engaged.
        """
        self.ticks += 1
        self.crossings.update()
        if self.effects.applying:
            return self.effects.tick()
        if self.playback.stroke is not None and self.playback.scene_tools:
            return self.playback.scene_tick()
        travel = self.brush.goal()
        result = self._tool_tick()
        if travel and self.brush.stroke is not None and not self.set_engaged(True):
            self.brush.stroke = None            # refused (the tool would start inside): the notice says why
        return result

    def _tool_tick(self) -> TickResult:
        """The tool one step toward its goal (a stroke's next pose, the keys', the pointer's), and the engine."""
        playback, goals = self.playback, self.goals
        finished = False
        if self._step_left and playback.stroke is not None:
            # The last frame stopped short of the stroke's pose (its work budget): the rest of it, engaged.
            pose, engaged = self.goal, True
        elif playback.stroke is not None and _same(self.pose, self.goal):
            pose, engaged = playback.stroke.popleft()
            if self.set_engaged(engaged) != engaged:
                self.stop_stroke()          # the stroke would start inside the target
                return TickResult(None, False, False, False)
            self.goal = pose
            if not playback.stroke:
                playback.stroke = None
                finished = True
                self.engaged = False
        else:
            if goals.timed:
                goals.timed_motion()
            elif playback.stroke is None and goals.held and self.brush.stroke is None:
                goals.nudge_goal(goals.held)
            pose = goals.approach(self.pose, self.goal)
            engaged = self.engaged if playback.stroke is None else False
        if _same(pose, self.pose):
            return TickResult(None, False, False, finished)
        # A lifted frame changes nothing a stroke-end check on the thread reads: it need not wait for it.
        session = self.session if engaged else self.session_now
        snapshot = self.history.take_pending(engaged)
        faces_before = session.faces
        # A stroke played exact (a scene file, a demo) is stepped whole, as headless, and so is a
        # stroke's last pose: a stroke ends where its last pose says.
        exact = finished or (playback.stroke is not None and playback.exact)
        budget = None if exact else self.step_work_budget
        self._step_left = False
        try:
            stats = self.reflection.step(session, pose, engaged, budget)
        except ToolInsideTargetError:
            # Engaged while a new session began (R or falloff changed) with the
            # tool in the target: lift it, as set_engaged would have refused.
            self.stop_stroke()
            self.notice = ("The tool is inside the target: raise it clear of the surface "
                           "before engaging")
            return TickResult(None, False, False, finished)
        mesh_changed = self.history.after_frame(snapshot, stats, engaged, faces_before)
        if stats.reached:
            self.pose = pose
        else:                          # the budget stopped the frame part way: the rest next tick
            self.pose = session.pose
            self._step_left = playback.stroke is not None
        self.last_stats = stats
        if session.stroke_stopped is not None and (self.engaged or self.playback.stroke is not None):
            # The engine ended the stroke (triangle cap, or folding faster
            # than refinement): lift the tool so it stays a clean stop.
            self.reports.stop_notice = session.stroke_stopped
            finished = finished or self.playback.stroke is not None
            mesh_changed |= self.stop_stroke() > 0          # the backstop over the stopped stroke's region
        if finished:
            self.demos.end()
        return TickResult(stats, True, mesh_changed, finished)

    # ------------------------------------------------------------------ figures
    @property
    def volume(self) -> float:
        return float(self._session.volume)

    @property
    def drift_pct(self) -> float:
        """Volume change since the target was loaded, percent."""
        return 100.0 * (self._session.volume - self.target.volume_origin) / self.target.volume_origin

    @property
    def tris(self) -> int:
        return int(len(self._session.faces))

    @property
    def band_max(self) -> float:
        """The band's widest (scene units): the session's (``SculptSession.band_max``; R for the paper field)."""
        return self._session.band_max

    # ------------------------------------------------------------------ forwarded to the parts
    # the target (loaded_target.py)
    set_target = _Forward("target", "set")
    reset = _Forward("target", "reset")
    start_pose = _Forward("target", "start_pose")
    touch_point = _Forward("target", "touch_point")
    library_size = _Forward("target", "library_size")
    unit = _Forward("target", "unit")
    base_length = _Forward("target", "base_length", settable=True)
    target_name = _Forward("target", "name")
    base = _Forward("target", "base")
    volume_origin = _Forward("target", "volume_origin")
    # the tools (tool_rack.py)
    set_tool = _Forward("tools", "set_tool")
    add_tool = _Forward("tools", "add_tool")
    switch_tool = _Forward("tools", "switch_tool")
    remove_parked_tools = _Forward("tools", "remove_parked_tools")
    parked = _Forward("tools", "parked")
    tool_to_rebuild = _Forward("tools", "to_rebuild", settable=True)
    # mirror mode (mirror.py)
    mirror = _Forward("reflection", "on")
    mirror_x = _Forward("reflection", "x")
    mirror_tool = _Forward("reflection", "tool")
    mirrored_pose = _Forward("reflection", "pose")
    set_mirror = _Forward("reflection", "set")
    # the field (field_choice.py)
    R = _Forward("field_choice", "R")
    falloff = _Forward("field_choice", "falloff")
    field = _Forward("field_choice", "field")
    mode = _Forward("field_choice", "mode")
    remesh = _Forward("field_choice", "remesh")
    band_detail = _Forward("field_choice", "band_detail")
    R_range = _Forward("field_choice", "R_range")
    set_R = _Forward("field_choice", "set_R")
    set_falloff = _Forward("field_choice", "set_falloff")
    set_mode = _Forward("field_choice", "set_mode")
    set_field_kind = _Forward("field_choice", "set_field_kind")
    set_field = _Forward("field_choice", "set_field")
    set_remesh = _Forward("field_choice", "set_remesh")
    set_band_detail = _Forward("field_choice", "set_band_detail")
    restart_session = _Forward("field_choice", "restart")
    # the goal's inputs (input_goals.py)
    key_down = _Forward("goals", "key_down")
    key_up = _Forward("goals", "key_up")
    release_all = _Forward("goals", "release_all")
    set_view_axes = _Forward("goals", "set_view_axes")
    set_goal_position = _Forward("goals", "set_goal_position")
    set_goal_rotation = _Forward("goals", "set_goal_rotation")
    set_goal_xy = _Forward("goals", "set_goal_xy")
    set_goal_z = _Forward("goals", "set_goal_z")
    speed = _Forward("goals", "speed", settable=True)
    max_turn = _Forward("goals", "max_turn", settable=True)
    key_speed = _Forward("goals", "key_speed", settable=True)
    key_turn_rate = _Forward("goals", "key_turn_rate", settable=True)
    fine = _Forward("goals", "fine", settable=True)
    held = _Forward("goals", "held")
    view_forward = _Forward("goals", "view_forward")
    view_right = _Forward("goals", "view_right")
    # the surface brush (surface_brush.py)
    brush_settings = _Forward("brush", "settings")
    brushing = _Forward("brush", "brushing")
    brush_stroke = _Forward("brush", "stroke")
    hover_clearance = _Forward("brush", "hover_clearance")
    set_brush = _Forward("brush", "set")
    step_brush_depth = _Forward("brush", "step_depth")
    hover_pose = _Forward("brush", "hover_pose")
    brush_hover = _Forward("brush", "hover")
    brush_press = _Forward("brush", "press")
    brush_aim = _Forward("brush", "aim")
    brush_release = _Forward("brush", "release")
    # effects (effect_keys.py)
    effect_kind = _Forward("effects", "kind")
    effect_axis = _Forward("effects", "axis")
    effect_region = _Forward("effects", "region")
    set_effect = _Forward("effects", "set")
    make_effect = _Forward("effects", "make")
    effect_key = _Forward("effects", "key")
    effect_release = _Forward("effects", "finish")
    applying_effect = _Forward("effects", "applying")
    effect_stroke = _Forward("effects", "stroke")
    current_effect = _Forward("effects", "current")
    effect_axis_name = _Forward("effects", "axis_name")
    effect_axis_line = _Forward("effects", "axis_line")
    # strokes and scenes played (playback.py)
    play_stroke = _Forward("playback", "play_stroke")
    playing = _Forward("playback", "playing")
    stop_stroke = _Forward("playback", "stop_stroke")
    play_tool_frames = _Forward("playback", "play_tool_frames")
    scene_progress = _Forward("playback", "scene_progress")
    scene_tools = _Forward("playback", "scene_tools")
    scene_engaged = _Forward("playback", "scene_engaged")
    # print demos (print_demos.py)
    print_tool = _Forward("demos", "print_tool")
    press_site = _Forward("demos", "press_site")
    start_print = _Forward("demos", "start_print")
    # undo and redo (history.py)

    def undo(self) -> bool:
        """Put the target back as it was before the last stroke or effect (``UndoHistory.undo``); False if
        there is none.  While a stroke's backstop runs in the worker, or its region's check on the thread
        still runs after a short wait (``RESOLVE_WAIT_S``), undo stops it and takes that stroke back at once
        instead of waiting for it (either can run for minutes); that stroke is not offered for redo."""
        if self.backstop.checking:               # a short check lands (its job may then go out); a long one is stopped
            self.backstop.take_check(wait=True, timeout=RESOLVE_WAIT_S)
        if self.backstop.checking or (self.backstop.busy and not self.backstop.runner.done()):
            checking = self.backstop.checking
            pairs, undone = self._stop_backstop_and_undo()
            if not undone:
                return False
            what = "check for crossings" if checking else f"backstop ({pairs:,} crossing pairs)"
            self.notice = f"Undo stopped the stroke's {what} and took the stroke back; it cannot be redone"
            return True
        return self.history.undo()

    redo = _Forward("history", "redo")
    undo_stack = _Forward("history", "undo_stack")
    redo_stack = _Forward("history", "redo_stack")
    undo_depth = _Forward("history", "depth")
    # the live crossing count (live_crossings.py)
    stroke_crossings = _Forward("crossings", "stroke_crossings", settable=True)
    stroke_resolved = _Forward("crossings", "stroke_resolved", settable=True)
    live_check = _Forward("crossings", "check")
    update_live_check = _Forward("crossings", "update")
    finish_live_check = _Forward("crossings", "finish")
    # the stroke-end backstop (stroke_backstop.py)
    backstop_runner = _Forward("backstop", "runner", settable=True)
    backstop_busy = _Forward("backstop", "active")
    backstop_status = _Forward("backstop", "status")
    longest_backstop_s = _Forward("backstop", "longest_s", settable=True)
    # limit notices (limit_notices.py)
    limit_notices = _Forward("reports", "take")
