"""The tools in the scene: the one moving, swapped for another, and the others parked beside it."""
from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np

from curlsculpt.core.flow.motion import Pose
from curlsculpt.core.sculpt.session import SculptSession
from curlsculpt.core.tool.spec import ToolSpec

from .limits import MAX_TOOLS
from .stage import Stage

if TYPE_CHECKING:
    from .input_goals import InputGoals
    from .loaded_target import LoadedTarget


class RackHost(Stage, Protocol):
    """What :class:`ToolRack` needs of the controller."""

    R: float
    band_max: float
    target: LoadedTarget
    goals: InputGoals

    def install(self, session: SculptSession, pose: Pose) -> None: ...


class ToolRack:
    """Swaps the moving tool, and keeps the :attr:`parked` ones (lifted, never deforming)."""

    def __init__(self, host: RackHost):
        self._c = host
        #: The other tools in the scene, parked where they were left (lifted,
        #: never deforming): (ToolSpec, Pose) pairs, next to move first.
        self.parked: list[tuple[ToolSpec, Pose]] = []
        #: A mesh tool swapped for the sphere when the unit changed, for the window to rebuild at the new scale.
        self.to_rebuild: str | None = None

    def _take(self, tool: ToolSpec, pose: Pose) -> None:
        """Move ``tool`` from ``pose`` from now on, in a fresh session on the current shape."""
        c = self._c
        session = c.new_session(c.session.vertices, c.session.faces, pose, tool=tool)
        c.tool = tool
        c.install(session, pose)

    def _check_band(self, tool: ToolSpec) -> None:
        R = self._c.R
        if tool.sdf.max_band < R:
            raise ValueError(f"tool {tool.name!r} supports R up to {tool.sdf.max_band:g}, "
                             f"the field radius is {R:g}")

    def set_tool(self, tool: ToolSpec) -> None:
        """Swap the tool (keeps the deformed target, lifts the tool above it)."""
        self._check_band(tool)
        self._take(tool, self._c.target.start_pose(tool=tool, xy=self._c.pose.position[:2]))

    def add_tool(self, tool: ToolSpec | None = None) -> None:
        """Put another tool in the scene beside this one and move it from now on.

        The tool moving now is parked where it is (lifted: a parked tool
        never deforms the target) and stays in the scene
        (:attr:`parked`); the new one (``tool``, or the same kind) hovers
        clear of the target to the camera's right of the parked one, their
        bands 10 % apart.  :meth:`switch_tool` moves the next one.  Raises
        ValueError with ``MAX_TOOLS`` tools in the scene.
        """
        c = self._c
        tool = c.tool if tool is None else tool
        if 1 + len(self.parked) >= MAX_TOOLS:
            raise ValueError(f"the scene has {MAX_TOOLS} tools, the most it takes")
        self._check_band(tool)
        width = 1.1 * (float(tool.sdf.bounding_radius + c.tool.sdf.bounding_radius)
                       + 2.0 * c.band_max)                    # bands apart (the lever band at its widest)
        right = c.goals.view_right
        xy = c.pose.position[:2] + width * right[:2] / max(np.linalg.norm(right[:2]), 1e-12)
        self.parked.append((c.tool, c.pose))
        self._take(tool, c.target.start_pose(tool=tool, xy=c.target.clamp(np.array([*xy, 0.0]))[:2]))

    def switch_tool(self) -> bool:
        """Park the moving tool where it is and move the next parked one; False if there is none.

        The target keeps its shape; the next tool takes over at its parked
        pose (a fresh session continues from the current shape, as after a
        change of R; undo still goes back across the switch).
        """
        if not self.parked:
            return False
        c = self._c
        c.stop_stroke()
        self.parked.append((c.tool, c.pose))
        tool, pose = self.parked.pop(0)
        self._take(tool, pose)
        return True

    def remove_parked_tools(self) -> int:
        """Take every parked tool out of the scene; returns how many there were."""
        n = len(self.parked)
        self.parked.clear()
        return n
