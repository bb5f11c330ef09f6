"""What every part of the controller may read of it: the state the parts share.

The controller (:class:`curlsculpt.app.controller.SculptController`) holds the session, the
moving tool, its pose and goal, the engaged flag, the notice for the user and the last
frame's figures, and every part may read and set them.  Each part declares the rest of
what it needs (other parts, actions) in its own protocol, built on :class:`Stage`.
"""
from __future__ import annotations

from typing import Protocol

from curlsculpt.core.flow.motion import Pose
from curlsculpt.core.sculpt.session import SculptSession, StepStats
from curlsculpt.core.tool.spec import ToolSpec


class Stage(Protocol):
    """The state the controller's parts share."""

    #: The moving tool, its pose now and the pose it is going to.
    tool: ToolSpec
    pose: Pose
    goal: Pose
    #: Whether the tool deforms the target as it moves.
    engaged: bool
    #: A message for the user (an action refused), which the window shows and clears.
    notice: str | None
    #: What the last engine frame did (None after a change that started no frame).
    last_stats: StepStats | None
    #: The target's session (waits for a stroke-end backstop running in the worker or being checked).
    session: SculptSession
    #: The session as it is, without waiting (for what a tick reads).
    session_now: SculptSession

    def new_session(self, vertices, faces, pose: Pose, tool: ToolSpec | None = None) -> SculptSession:
        """A session on ``vertices, faces`` with the field in force."""

    def stop_stroke(self) -> int:
        """Stop whatever plays or is held, lift the tool; the crossing pairs the backstop resolved."""
