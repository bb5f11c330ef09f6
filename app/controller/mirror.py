"""Mirror mode: a mirror image of the tool moves with it across the plane x = :attr:`Mirror.x`."""
from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np

from curlsculpt.core.flow.motion import Pose
from curlsculpt.core.sculpt.session import SculptSession, StepStats
from curlsculpt.core.tool.spec import ToolSpec, mirrored_tool

from .stage import Stage

if TYPE_CHECKING:
    from .live_crossings import LiveCrossings


class MirrorHost(Stage, Protocol):
    """What :class:`Mirror` needs of the controller."""

    crossings: LiveCrossings


class Mirror:
    """Whether mirror mode is :attr:`on`, the plane x = :attr:`x`, and the mirror image of the tool."""

    def __init__(self, host: MirrorHost):
        self._c = host
        #: Mirror mode (:meth:`set`): a mirror image of the tool moves
        #: with it across the plane x = :attr:`x`, both acting at once.
        self.on = False
        self.x = 0.0
        self._made: tuple | None = None        # (tool, its mirror image) last made

    def tool(self, tool: ToolSpec | None = None) -> ToolSpec:
        """The mirror image of ``tool`` (default: the moving one), made once per tool."""
        tool = self._c.tool if tool is None else tool
        if self._made is None or self._made[0] is not tool:
            self._made = (tool, mirrored_tool(tool))
        return self._made[1]

    def pose(self, pose: Pose) -> Pose:
        """``pose`` reflected across the plane x = :attr:`x`, as the mirror image takes it.

        With ``S`` the reflection of x, the mirrored tool (the tool's shape
        reflected in its own frame) sits at ``S (c - m) + m`` turned by
        ``S Q S``, a proper rotation: every point of the tool lands on the
        reflection of where it was.
        """
        flip = np.diag([-1.0, 1.0, 1.0])
        c = pose.position.copy()
        c[0] = 2.0 * self.x - c[0]
        return Pose(c, flip @ pose.rotation @ flip)

    def set(self, on: bool) -> bool:
        """Mirror mode on or off; returns whether it is on.

        On, the session carries two tools: the one the user moves and its
        mirror image (:meth:`tool`) across the plane x = :attr:`x` through
        the middle of the target as loaded, both engaged together: the
        field is the sum of theirs (``SculptSession.step_tools``; where
        their bands overlap, at the plane, neither tool's surface condition
        holds, docs/method.md).  The shape is kept (a fresh session
        continues from it); refused, with a notice, while the mirror image
        would start inside the target.
        """
        c = self._c
        on = bool(on)
        if on == self.on:
            return self.on
        c.stop_stroke()
        self.on = on
        try:
            session = c.new_session(c.session.vertices, c.session.faces, c.pose)
            if on:
                inside = session.vertices_inside_tool(tool=1)
                if len(inside):
                    raise ValueError(f"the mirror image of the tool would start inside the target "
                                     f"({len(inside):,} vertices): lift the tool first")
        except ValueError as exc:
            self.on = not on
            c.notice = f"Mirror not turned on: {exc}"
            return self.on
        c.session = session
        c.crossings.clear()
        c.last_stats = None
        return self.on

    def step(self, session: SculptSession, pose: Pose, engaged: bool, work_budget: int | None = None) -> StepStats:
        """One frame of ``session``: the tool, and in mirror mode its mirror image with it (whole: the
        ``work_budget`` of :meth:`SculptSession.step` is for one tool)."""
        if len(session.tools) > 1:
            return session.step_tools([pose, self.pose(pose)], [engaged, engaged])
        return session.step(pose, engaged=engaged, work_budget=work_budget)
