"""The window's actions for more than one tool: add one, move the next, remove the others, mirror.

:class:`ToolActions` is a mixin of :class:`curlsculpt.app.window.MainWindow`.
One tool moves at a time (the pointer and the keys drive it); the others
are parked where they were left, drawn grey, and do not act on the target
(:attr:`curlsculpt.app.controller.SculptController.parked`).  Several tools
acting at once are the headless scenes' (``curlsculpt run walk``,
``curlsculpt run clap``).
"""
from __future__ import annotations

import math
from functools import partial
from typing import Protocol

from curlsculpt.core.flow.fields import carve_drop
from curlsculpt.core.tool.spec import ToolSpec, make_tool, tool_size

from . import keymap
from .controller import TOOL_BAND
from .jobs import Job
from .panel import resizable
from .window_core import JobWindow


def tool_for_the_window(tool: ToolSpec) -> ToolSpec:
    """``tool``, with what a new session on it computes once per grid already computed (on the building
    thread): carve mode's drop (``SignedDistanceGrid.reach_down``, kept by the grid), 45 ms for the foot
    that the tick taking the tool spent before (docs/benchmarks.md, "The footprint's first peak")."""
    carve_drop(tool.sdf)
    return tool


def _build_tool(name: str, size: float, max_band: float) -> ToolSpec:
    """:func:`make_tool` on the building thread, ready for the window (:func:`tool_for_the_window`)."""
    return tool_for_the_window(make_tool(name, size=size, max_band=max_band))


class ToolWindow(JobWindow, Protocol):
    """What :class:`ToolActions` needs of the window it is mixed into."""

    def _show_notice(self) -> None:
        """Show the controller's notice (an action it refused) and clear it."""

    def _tool_ready(self, tool, then=None, scaled=None) -> None:
        """Take ``tool`` (built), say so, and run ``then``."""


class ToolActions:
    """Add a tool, switch to the next, remove the parked ones, mirror mode (a mixin of the main window;
    what it needs of the window: :class:`ToolWindow`)."""

    #: The parked tools drawn now (what :meth:`_sync_parked` compares the controller's with).
    _parked_shown: list = []

    @property
    def mirror(self) -> bool:
        return self.controller.mirror

    def toggle_mirror(self) -> None:
        """Mirror mode on / off: the tool's mirror image across the target's middle acts with it."""
        c = self.controller
        c.set_mirror(not c.mirror)
        self._sync_widgets()
        if c.notice:                              # refused: the mirror image would start in the target
            self._show_notice()
        elif c.mirror:
            self._status(f"Mirror on: the tool's mirror image across x = {c.mirror_x:.3g} sculpts with it "
                         f"({keymap.key('toggle_mirror')} turns it off)")
        else:
            self._status("Mirror off")

    def _sync_mirror(self) -> None:
        """Show the tools that act with the moving one, at their poses: the mirror image in mirror mode,
        or the other tools of a several-tool scene playing (``SculptController.scene_tools``; the
        first in the mirror image's place, the rest beside it), each coloured by its engaged flag."""
        c, vp = self.controller, self.viewport
        others = list(zip(c.scene_tools, c.session_now.poses[1:], c.scene_engaged))
        want = others[0][0] if others else (c.mirror_tool() if c.mirror else None)
        if want is not vp.mirror_shown:
            vp.set_mirror_tool(want)
            self._dirty = True
        if others:
            vp.set_mirror_pose(others[0][1], others[0][2])
            vp.set_tool_pose(c.pose, c.engaged)        # its own flag (the frame's is any tool's)
            self._dirty = True
        elif want is not None:
            vp.set_mirror_pose(c.mirrored_pose(c.pose), c.engaged)
        if vp.set_scene_tools(others[1:]):             # the scene's third tool on
            self._dirty = True

    def set_tool_size(self, size: float) -> None:
        """Rebuild the library tool at ``size`` scene units (the panel's Size; a mesh tool on a worker thread)."""
        c = self.controller
        name = c.tool.name
        if not resizable(name):
            self._status(f"{name} is a mesh file: it keeps its own size")
            return
        if not (isinstance(size, (int, float)) and math.isfinite(size) and size > 0):
            self._error("Tool size", f"The tool's size must be a positive length, got {size!r}")
            self._sync_widgets()
            return
        if abs(size - tool_size(c.tool)) <= 1e-9 * size:
            return
        if self._job is not None:
            self._status("Still busy with the previous build or load...")
            self._sync_widgets()
            return
        if name == "sphere":
            self._tool_ready(make_tool("sphere", size=size, max_band=TOOL_BAND * c.unit))
            return
        self._start_job(Job(partial(_build_tool, name, size, TOOL_BAND * c.unit)), name, None,
                        f"Building the distance grid of {name} at size {size:.4g}...")

    def _sync_parked(self) -> None:
        """Redraw the parked tools if they changed (added, switched, cleared by a change of unit)."""
        key = [(id(tool), pose.position.tobytes(), pose.rotation.tobytes()) for tool, pose in self.controller.parked]
        if key != self._parked_shown:
            self.viewport.set_parked_tools(self.controller.parked)
            self._parked_shown = key
            self._dirty = True

    def _show_tools(self) -> None:
        c = self.controller
        self.viewport.set_tool(c.tool, c.pose, c.engaged)
        self._show_band()
        self._sync_widgets()
        self._dirty = True

    def add_tool(self) -> None:
        """Another tool of the current kind beside this one; it moves from now on."""
        try:
            self.controller.add_tool()
        except ValueError as exc:
            self._status(f"No tool added: {exc}")
            return
        self._show_tools()
        n = 1 + len(self.controller.parked)
        self._status(f"{n} tools: the new one moves, the others stay where they are "
                     f"({keymap.key('switch_tool')} moves the next)")

    def switch_tool(self) -> None:
        """Park the moving tool and move the next one."""
        if not self.controller.switch_tool():
            self._status(f"There is only one tool: {keymap.key('add_tool')} adds another")
            return
        self._show_tools()
        self._status(f"Moving the next tool ({self.controller.tool.name}); the other stays where it is")

    def remove_parked_tools(self) -> None:
        """Take the parked tools out of the scene (the moving one stays)."""
        n = self.controller.remove_parked_tools()
        self._sync_parked()
        self._status(f"Removed {n} parked tool{'s' if n != 1 else ''}" if n else "No parked tools to remove")
