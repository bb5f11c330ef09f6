"""Strokes played one frame a tick: a ``[(Pose, engaged), ...]`` stroke, or a several-tool scene."""
from __future__ import annotations

from collections import deque
from typing import TYPE_CHECKING, Protocol

from curlsculpt.core.flow.motion import Pose
from curlsculpt.core.sculpt.remesher import Remesher
from curlsculpt.core.sculpt.session import SculptSession, ToolInsideTargetError
from curlsculpt.core.tool.spec import ToolSpec

from .stage import Stage
from .tick_result import TickResult

if TYPE_CHECKING:
    from .field_choice import FieldChoice
    from .history import UndoHistory
    from .input_goals import InputGoals
    from .limit_notices import LimitNotices
    from .live_crossings import LiveCrossings
    from .mirror import Mirror
    from .print_demos import PrintDemos
    from .stroke_backstop import StrokeBackstop
    from .surface_brush import SurfaceBrush
    from .tool_rack import ToolRack


class PlaybackHost(Stage, Protocol):
    """What :class:`Playback` needs of the controller."""

    base_length: float | None
    field_choice: FieldChoice
    reflection: Mirror
    tools: ToolRack
    goals: InputGoals
    brush: SurfaceBrush
    history: UndoHistory
    crossings: LiveCrossings
    backstop: StrokeBackstop
    demos: PrintDemos
    reports: LimitNotices

    def install(self, session: SculptSession, pose: Pose) -> None: ...

    def set_engaged(self, on: bool) -> bool: ...


class Playback:
    """The :attr:`stroke` playing (frames left; None when none plays) and a several-tool scene's tools."""

    def __init__(self, host: PlaybackHost):
        self._c = host
        #: The frames left of the stroke playing: (Pose, engaged) pairs, or for a several-tool
        #: scene, one such pair per tool; None when none plays.
        self.stroke: deque | None = None
        #: The other tools of a several-tool scene being played (:meth:`play_tool_frames`), acting
        #: with the moving one frame by frame (session tools 1, 2, ...), and their engaged flags in
        #: the last frame; empty otherwise.
        self.scene_tools: list[ToolSpec] = []
        self.scene_engaged: list[bool] = []
        self._progress: list[int] | None = None    # [frames played, frames in all]
        #: Whether the stroke playing is stepped whole each tick, as headless (scene files, the print
        #: demos), or within the window's frame budget, as a live stroke (``play_stroke(..., exact=False)``).
        self.exact = True
        self._scene_stop: str | None = None        # the engine's stop reason last reported in it

    @property
    def playing(self) -> bool:
        return self.stroke is not None

    def play_stroke(self, stroke, exact: bool = True) -> None:
        """Play a ``[(Pose, engaged), ...]`` stroke (``curlsculpt.core.scenes`` format), one frame a tick.

        The tool first travels lifted to the stroke's first pose at the
        bounded speed.  ``exact``: each pose is stepped whole, to the mesh a
        headless run of the stroke makes (a scene file, a demo); False: within
        the window's frame budget, as a stroke of the pointer's or the keys'
        (``SculptController.step_work_budget``; the soak plays its strokes so).
        """
        c = self._c
        stroke = list(stroke)
        if len(stroke) < 2:
            raise ValueError("a stroke needs at least two poses")
        c.goals.held.clear()
        c.set_engaged(False)
        c.goal = stroke[0][0]
        self.stroke = deque(stroke[1:])
        self.exact = bool(exact)

    def stop_stroke(self) -> int:
        """Stop the stroke playing (or held) now: lift the tool, end the demo or scene.

        The session ends its stroke at once (``SculptSession.end_stroke``), so
        the crossing backstop runs over its region even though no lifted
        frame follows; returns the pairs it resolved (counted in
        ``stroke_resolved``).
        """
        c = self._c
        self.stroke = None
        c.brush.stroke = None
        c.goals.catch_up = None
        self.end_scene()
        c.set_engaged(False)
        resolved = c.session.end_stroke()     # deferred: notes the stroke's region ...
        c.backstop.start()                    # ... and the worker takes it
        c.crossings.stroke_resolved += resolved
        c.goal = c.pose
        c.demos.end()
        return resolved

    def play_tool_frames(self, specs, frames, remesher=None) -> None:
        """Play a several-tool stroke (``curlsculpt.core.scenes.play_tool_frames``' format), one frame a tick.

        ``specs``: the tools (ToolSpec, two or more); ``frames[k][t]``: tool
        ``t``'s (Pose, engaged) in frame k, frame 0 the starting poses.  The
        scene replaces the tools: tool 0 moves (``tool``), the others act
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
        c = self._c
        specs, frames = list(specs), [list(f) for f in frames]
        if len(specs) < 2 or not all(isinstance(s, ToolSpec) for s in specs):
            raise TypeError(f"specs must be two or more ToolSpec, got {specs!r}")
        if len(frames) < 2 or any(len(f) != len(specs) for f in frames):
            raise ValueError(f"frames must be at least 2 frames of one (Pose, engaged) pair per tool "
                             f"({len(specs)}), got {len(frames)} frames")
        self.stop_stroke()
        fc = c.field_choice
        if remesher is None and fc.remesh:
            remesher = Remesher(min(s.sdf.spacing for s in specs), band_detail=fc.band_detail,
                                base_length=c.base_length)
        s = c.session
        session = SculptSession(s.vertices, s.faces, specs[0].sdf, frames[0][0][0], R=fc.R,
                                falloff=fc.falloff, remesher=remesher, check_crossings=False, field=fc.field,
                                mode=fc.mode)
        for spec, (pose, _) in zip(specs[1:], frames[0][1:]):
            session.add_tool(spec.sdf, pose)
        c.reflection.on = False
        c.tools.parked.clear()
        c.tool = specs[0]
        c.install(session, frames[0][0][0])
        self.scene_tools = specs[1:]
        self.scene_engaged = [False] * (len(specs) - 1)
        self._progress = [0, len(frames) - 1]
        self._scene_stop = None
        self.stroke = deque(frames[1:])
        c.history.snapshot_pending = True     # one undo step: taken at the first frame that sculpts

    @property
    def scene_progress(self) -> tuple[int, int] | None:
        """(frames played, frames in all) of the several-tool scene playing, None when none is."""
        return None if self._progress is None else tuple(self._progress)

    def scene_tick(self) -> TickResult:
        """One frame of the several-tool scene playing: every tool to its pose of the frame."""
        c = self._c
        frame = self.stroke.popleft()
        poses, flags = [p for p, _ in frame], [bool(e) for _, e in frame]
        engaged = any(flags)
        snapshot = c.history.take_pending(engaged)
        faces_before = c.session.faces
        try:
            stats = c.session.step_tools(poses, flags)
        except ToolInsideTargetError as exc:
            done, total = self._progress
            self.stop_stroke()
            c.notice = f"The scene stopped at frame {done} of {total}: {exc}"
            return TickResult(None, False, False, True)
        mesh_changed = c.history.after_frame(snapshot, stats, engaged, faces_before)
        self._progress[0] += 1
        c.pose = c.goal = poses[0]
        c.engaged = flags[0]
        self.scene_engaged = flags[1:]
        c.last_stats = stats
        stopped = c.session.stroke_stopped
        if stopped is not None and stopped != self._scene_stop:
            c.reports.stop_notice = stopped     # the engine stopped the stroke: the tools go on as if lifted
        self._scene_stop = stopped
        finished = not self.stroke
        if finished:
            self.stroke = None
            self.end_scene(finished=True)
            c.demos.end()
        return TickResult(stats, True, mesh_changed, finished)

    def park_scene_tools(self) -> None:
        """The several-tool scene's other tools parked where they are (they act no more)."""
        c = self._c
        if self.scene_tools:
            c.tools.parked.extend(zip(self.scene_tools, c.session.poses[1:]))
        self.scene_tools, self.scene_engaged, self._progress = [], [], None

    def end_scene(self, finished: bool = False) -> None:
        """End a several-tool scene (played to its end, or stopped): the other tools are parked where
        they are; the moving tool continues alone in a fresh session on the shape reached."""
        if not self.scene_tools:
            return
        c = self._c
        done, total = self._progress
        s = c.session
        self.park_scene_tools()
        self.stroke = None
        c.session = c.new_session(s.vertices, s.faces, c.pose)
        c.engaged = False
        c.history.snapshot_pending = False
        if not finished:
            c.notice = (f"The scene stopped at frame {done} of {total}: the shape is kept, the other "
                        f"tools are parked where they were; undo goes back to the shape before it")
