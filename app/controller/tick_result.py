"""What one tick of the controller did (:meth:`SculptController.tick`), for the window to draw."""
from __future__ import annotations

from dataclasses import dataclass

from curlsculpt.core.sculpt.session import StepStats


@dataclass
class TickResult:
    """What one tick did, for the window to draw."""

    stats: StepStats | None      # None when the engine was not stepped
    pose_changed: bool
    mesh_changed: bool
    stroke_finished: bool = False

