"""The target: loading it (by name or as arrays), its unit, and where a tool starts over it.

A target in other units scales the scene: R, the key speed, the brush and the tool follow
:attr:`LoadedTarget.unit` (``curlsculpt.core.scenes.scene_unit`` of the target as loaded).
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np

from curlsculpt.core.flow.motion import Pose
from curlsculpt.core.geometry.mesh import bounding_box, highest_vertex_below, median_edge_length
from curlsculpt.core.scenes import make_target, scene_unit
from curlsculpt.core.sculpt.session import SculptSession
from curlsculpt.core.tool.spec import SPHERE_RADIUS, ToolSpec, library_tool_size, make_tool

from ..brush import UP, lowest_along
from .limits import TOOL_BAND
from .stage import Stage

if TYPE_CHECKING:
    from .field_choice import FieldChoice
    from .history import UndoHistory
    from .input_goals import InputGoals
    from .mirror import Mirror
    from .surface_brush import SurfaceBrush
    from .tool_rack import ToolRack


class TargetHost(Stage, Protocol):
    """What :class:`LoadedTarget` needs of the controller."""

    R: float
    session_now: SculptSession
    field_choice: FieldChoice
    reflection: Mirror
    goals: InputGoals
    brush: SurfaceBrush
    tools: ToolRack
    history: UndoHistory

    def install(self, session: SculptSession, pose: Pose) -> None: ...


class LoadedTarget:
    """The target as loaded (:attr:`base`, its :attr:`name`, :attr:`unit` and edge length)."""

    def __init__(self, host: TargetHost):
        self._c = host
        #: The scene's unit (``curlsculpt.core.scenes.scene_unit`` of the target
        #: as loaded): R, its range, the tool's library size and the key speed
        #: are stated for unit 1 and scaled by it.
        self.unit = 1.0
        #: Median edge length of the target as loaded: the base of every
        #: session's split length (see :meth:`set`).
        self.base_length: float | None = None
        #: Whether the last engaged goal was held up by the floor (:meth:`clamp`).
        self.floored = False
        #: The lowest z of the target as loaded: the floor's base (a press bulges the current one down).
        self.bottom = 0.0
        self.name: str | None = None
        #: (vertices, faces) of the target as loaded (:meth:`reset` goes back to it).
        self.base: tuple | None = None
        #: Its volume as loaded: the origin of the drift figure.
        self.volume_origin = 1.0

    def start_pose(self, vertices=None, tool: ToolSpec | None = None, xy=(0.0, 0.0), R=None) -> Pose:
        """Tool pose hovering just clear of the target's top (lowest point 1.05 R above)."""
        c = self._c
        tool = c.tool if tool is None else tool
        R = c.R if R is None else R
        v = c.session.vertices if vertices is None else vertices
        top = float(np.max(v[:, 2]))
        return Pose([xy[0], xy[1], top + 1.05 * R - tool.lowest])

    def set(self, target, name: str | None = None) -> None:
        """Load a target by name, or from ``(vertices, faces)``; starts a fresh session.

        Raises ValueError/OSError (and leaves the current scene untouched) if
        the target cannot be loaded or is not a closed manifold mesh.
        """
        c = self._c
        if isinstance(target, str):
            vertices, faces, _ = make_target(target)
            name = target if name is None else name
        else:
            vertices, faces = target
            name = "mesh" if name is None else name
        vertices = np.ascontiguousarray(vertices, dtype=np.float64)
        faces = np.ascontiguousarray(faces, dtype=np.int64)
        unit = scene_unit(vertices)
        R, tool = c.R, c.tool
        if unit != self.unit:                   # a target in other units: the scene scales with it
            R = c.R * unit / self.unit
            tool = make_tool("sphere", size=SPHERE_RADIUS * unit, max_band=TOOL_BAND * unit)
        centre = 0.5 * (vertices.min(axis=0) + vertices.max(axis=0))
        pose = self.start_pose(vertices, tool=tool, xy=centre[:2], R=R)
        mirror_x, c.reflection.x = c.reflection.x, float(centre[0])     # the mirror plane: the target's middle
        # Every session on this target splits at the same length: a ratio of
        # the target's tessellation as loaded, not of whatever a later
        # session starts from (a refined print would shrink it).
        try:
            session = c.field_choice.new_session(vertices, faces, pose, R=R, tool=tool,
                                                 new_target=True)   # validates first
        except BaseException:
            c.reflection.x = mirror_x
            raise
        if unit != self.unit:
            self._rescale(unit, tool)
        self.base_length = median_edge_length(session.rest, session.faces)
        self.name = name
        self.base = (vertices.copy(), faces.copy())
        self.bottom = float(bounding_box(vertices)[0][2])
        c.install(session, pose)
        c.history.clear()
        self.volume_origin = session.volume_start

    def _rescale(self, unit: float, sphere: ToolSpec) -> None:
        """Take the scene's new ``unit`` (a target in other units was loaded).

        R and the key speed scale with it.  The tool is rebuilt at its
        library size times the unit when it is a library tool that is quick
        to build (the sphere); a mesh tool is replaced by the sphere at that
        scale, and ``tool_to_rebuild`` names it so the window can build
        it again at the new scale off the GUI thread (``make_tool(name,
        size=library_size(name, unit), max_band=TOOL_BAND * unit)``).
        """
        c = self._c
        ratio = unit / self.unit
        c.field_choice.R *= ratio
        c.goals.speed *= ratio
        c.goals.key_speed *= ratio
        c.brush.settings = c.brush.settings.scaled(ratio)
        old = c.tool
        self.unit = unit
        c.tool = sphere
        c.tools.to_rebuild = None if old.name == "sphere" else old.name
        c.tools.parked.clear()                  # built for the old unit

    def reset(self) -> None:
        """Back to the target as loaded, tool over it, undo history cleared."""
        self.set(self.base, name=self.name)

    def library_size(self, name: str) -> float | None:
        """The size to build library tool ``name`` at in this scene (None: a file keeps its own)."""
        return library_tool_size(name, self.unit)

    @property
    def floor(self) -> float:
        """The lowest z that keys and the pointer take an engaged tool's lowest point to: R above the
        target's bottom as loaded (:meth:`clamp`)."""
        return self.bottom + self._c.R

    def clamp(self, p: np.ndarray, rotation: np.ndarray | None = None) -> np.ndarray:
        """(3,) ``p`` kept within one unit of the target's box; engaged, with the goal's ``rotation``
        (3, 3), also no lower than puts the tool's lowest point R above the target's bottom as loaded
        (the layer squeezed under a press bulges the bottom itself down: the floor would sink with it).

        The floor: holding PageDown for 3 s took the sphere 0.75 down, through the 0.5-thick slab and
        out of its underside, and the drag after it folded the surface (a fold stop, drift -0.11 %).
        The field cannot squeeze the layer under a tool thinner than nothing; a press that leaves R/2
        under it keeps its volume (0.0046 %), so key and pointer motion stop the tool at R
        (``floored``, with a notice).  A goal already lower is not raised, and scripted strokes
        (scenes, the soak) are not clamped at all: they play what they say.

        Reads the shape as it is (``session_now``): every pointer move and every tick a key is held
        clamps the goal, and ``session`` would wait for a stroke's backstop out in the worker (a key
        held after a fold stop froze the window for 46 s)."""
        c = self._c
        lo, hi = bounding_box(c.session_now.vertices)
        q = np.clip(p, lo - self.unit, hi + self.unit)
        floored = False
        if rotation is not None and c.engaged:
            floor = min(self.floor - lowest_along(c.tool, rotation, UP), c.pose.position[2])
            if q[2] < floor:
                q[2] = floor
                floored = True
        if floored and not self.floored:
            c.notice = ("The tool stops R above the target's bottom: the field cannot squeeze the layer "
                        "under it thinner (lift it to go on)")
        self.floored = floored
        return q

    def touch_point(self) -> np.ndarray | None:
        """(3,) the target's highest point straight below the tool's pivot, None if none lies below.

        The highest vertex within ``R / 2`` (horizontally) of the pivot, at
        or below the tool's lowest point: where a tool lowered straight down
        comes to the surface (the window's touch cursor).
        """
        c = self._c
        v = c.session_now.vertices          # the shape drawn (a backstop out changes it later)
        x, y, z = c.pose.position
        k = highest_vertex_below(v, x, y, 0.5 * c.R, z)
        return None if k < 0 else np.array([x, y, v[k, 2]])
