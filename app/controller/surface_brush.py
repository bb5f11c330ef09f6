"""The surface brush: a press on the target starts a stroke that follows the pointer along the surface.

The stroke itself (:class:`curlsculpt.app.brush.BrushStroke`) is stepped once a tick
here and sets the tool's goal; this part starts, aims and ends it.
"""
from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING, Protocol

import numpy as np

from curlsculpt.core.flow.motion import Pose

from ..brush import BrushSettings, BrushStroke, tool_pose
from .limits import BRUSH_CLEAR_RAISES, BRUSH_DEPTH, BRUSH_DEPTH_MAX, BRUSH_DEPTH_STEP, HOVER_CLEARANCE_R, KEY_MAX_DT
from .stage import Stage

if TYPE_CHECKING:
    from .effect_keys import EffectKeys
    from .input_goals import InputGoals
    from .loaded_target import LoadedTarget
    from .playback import Playback


class BrushHost(Stage, Protocol):
    """What :class:`SurfaceBrush` needs of the controller."""

    R: float
    target: LoadedTarget
    goals: InputGoals
    playback: Playback
    effects: EffectKeys

    def clock(self) -> float: ...

    def set_engaged(self, on: bool) -> bool: ...

    def refuse_while_resolving(self) -> bool: ...


class SurfaceBrush:
    """The brush's :attr:`settings` and the :attr:`stroke` going on (None when none is)."""

    def __init__(self, host: BrushHost):
        self._c = host
        self.settings = BrushSettings(depth=BRUSH_DEPTH)
        #: The stroke going on, None when none is.
        self.stroke: BrushStroke | None = None
        self._pending = False                  # its first tick is the lifted travel to the press
        self._time = 0.0

    @property
    def brushing(self) -> bool:
        """Whether a brush stroke is going on (from :meth:`press` to :meth:`release`)."""
        return self.stroke is not None

    @property
    def hover_clearance(self) -> float:
        """How far the hovering tool's contact point stays clear of the surface: ``HOVER_CLEARANCE_R`` R
        (the band just out of reach, as a new scene starts; engaging there moves nothing)."""
        return HOVER_CLEARANCE_R * self._c.R

    def set(self, **changes) -> BrushSettings:
        """Change the brush's settings (``depth``, ``along_normal``, ``lazy_radius``...; see
        ``curlsculpt.app.brush.BrushSettings``); returns them.  The depth is kept within 0 and
        ``BRUSH_DEPTH_MAX`` times the unit.  A stroke going on takes them at once: a new depth
        is gone to at the press speed.  Raises ValueError or TypeError (changing nothing) for
        a bad value."""
        if "depth" in changes:
            d = changes["depth"]
            if isinstance(d, (int, float, np.floating)) and np.isfinite(d):
                changes["depth"] = float(min(max(d, 0.0), BRUSH_DEPTH_MAX * self._c.target.unit))
        self.settings = replace(self.settings, **changes)
        if self.stroke is not None:
            self.stroke.set_settings(self.settings)
        return self.settings

    def step_depth(self, sign: int) -> float:
        """The brush's depth one step (``BRUSH_DEPTH_STEP`` times the unit) deeper (+1) or shallower (-1)."""
        step = BRUSH_DEPTH_STEP * self._c.target.unit
        depth = round((self.settings.depth + sign * step) / step) * step
        return self.set(depth=depth).depth

    def hover_pose(self, hit) -> Pose:
        """The lifted tool over ``hit`` (a ``RayHit``): its contact point ``hover_clearance`` above the surface,
        or higher where the target beside would be inside it there (:meth:`clear_offset`), as a press
        there would start."""
        c = self._c
        offset = self.clear_offset(hit.point, hit.normal, c.pose.rotation, -self.hover_clearance)
        return tool_pose(hit.point, hit.normal, offset, c.tool, c.pose.rotation, self.settings.along_normal)

    def hover(self, hit) -> bool:
        """Show the lifted tool over ``hit``, where a press there would start (at the next tick).

        Nothing moves while the tool is engaged (a key stroke), a stroke or a scene plays, an effect
        is held or a brush stroke goes on; returns whether the tool was moved.
        """
        c = self._c
        if hit is None or c.engaged or c.playback.playing or c.effects.applying or self.stroke is not None:
            return False
        c.goals.set_goal_position(self.hover_pose(hit).position)
        return True

    def press(self, hit, eye) -> bool:
        """Start a brush stroke at ``hit`` (the pointer's ray met the target there; ``eye``: where it started).

        A tool engaged elsewhere is lifted first (its stroke ends there): the new stroke starts
        here, the tool travelling to it lifted, so a press far away never drags the target
        along.  The first tick moves the tool, lifted, over the press (``hover_clearance``
        above it); then it is engaged and goes in to the depth at the press speed, and follows
        the pointer along the surface as it is now (:class:`curlsculpt.app.brush.BrushStroke`).
        Returns False (and sets the notice) while a stroke or scene plays, an effect is held or the last
        stroke's backstop runs in the worker.
        """
        c = self._c
        if c.playback.playing or c.effects.applying or c.playback.scene_tools:
            c.notice = "Wait for the playing stroke to end (Esc stops it)" if not c.effects.applying else None
            return False
        if c.refuse_while_resolving():
            return False
        c.stop_stroke()
        c.goals.release_keys()
        self.stroke = BrushStroke(c.session.vertices, c.session.faces, hit, eye, self.settings,
                                  c.tool, c.pose.rotation, start_offset=-self.hover_clearance)
        self.stroke.offset = self.clear_offset(self.stroke.point, self.stroke.normal, self.stroke.rotation,
                                               self.stroke.offset)
        self._pending = True
        self._time = c.clock()
        return True

    def clear_offset(self, point, normal, rotation, offset: float) -> float:
        """``offset`` (the tool's contact point that far below ``point`` along the push direction; negative:
        above), raised until no target vertex lies inside the tool there.

        A press beside the walls of an earlier groove (carve mode's side ridges) put the hovering tool
        into them, and engaging was refused ("the tool is inside the target"). Blender's and SculptGL's
        brushes start wherever the pointer is; so the start is raised along the push direction by the
        deepest vertex inside the tool and the hover clearance, at most ``BRUSH_CLEAR_RAISES`` times
        (more than that, and the engage is refused as before: the notice says why).  The tool then
        comes down to the depth at the press speed, engaged, pressing into what is beside it.
        """
        c = self._c
        s = c.session_now        # the shape as it is: a hover must not wait for a backstop (a press has waited)
        for _ in range(BRUSH_CLEAR_RAISES):
            pose = tool_pose(point, normal, offset, c.tool, rotation, self.settings.along_normal)
            inside = s.vertices_inside_tool(pose)
            if len(inside) == 0:
                break
            d, _ = c.tool.sdf.evaluate((s.vertices[inside] - pose.position) @ pose.rotation)
            offset -= float(-d.min()) + max(self.hover_clearance, 0.0)
        return offset

    def aim(self, origin, direction):
        """Aim the brush stroke going on along a pointer ray (a drag); the hit on its surface, or None."""
        if self.stroke is None:
            return None
        return self.stroke.aim(origin, direction)

    def release(self) -> bool:
        """End the brush stroke: the tool is lifted where it is (the print stays) and rises, lifted,
        over the brush point at the next tick.  False if no stroke was going on."""
        c = self._c
        brush = self.stroke
        if brush is None:
            return False
        self.stroke = None
        c.set_engaged(False)
        c.goals.set_goal_position(tool_pose(brush.point, brush.normal, -self.hover_clearance, c.tool,
                                            brush.rotation, brush.settings.along_normal).position)
        return True

    def goal(self) -> bool:
        """Set the goal from the brush stroke for this tick; True when this tick is its lifted travel."""
        c = self._c
        brush = self.stroke
        if brush is None or c.playback.playing:
            return False
        now = c.clock()
        dt = min(max(now - self._time, 0.0), KEY_MAX_DT)
        self._time = now
        travel = self._pending
        self._pending = False
        pose = brush.pose() if travel else brush.advance(dt)
        c.goal = Pose(pose.position, c.goal.rotation)
        c.goals.pointer_goal = True
        return travel
