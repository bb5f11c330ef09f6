"""The window's surface-brush actions: depth, push direction, lazy mouse and the tool's size, on keys and in the panel.

:class:`BrushActions` is a mixin of :class:`curlsculpt.app.window.MainWindow`; the brush itself is the
controller's (``SculptController.brush_press`` ...) and its geometry :mod:`curlsculpt.app.brush`.
"""
from __future__ import annotations

from typing import Protocol

from curlsculpt.core.tool.spec import tool_size

from . import keymap
from .window_core import WindowCore

#: Alt+[ and Alt+] scale the tool by this factor.
TOOL_SIZE_STEP = 1.1


def brush_text(c) -> str:
    """The depth readout of controller ``c``: ``"depth 0.050 (normal)"``, and while a stroke presses in,
    where the tool is now: ``"depth 0.021 -> 0.050 (upright)"``."""
    s = c.brush_settings
    way = "normal" if s.along_normal else "upright"
    stroke = c.brush_stroke
    if stroke is not None and not stroke.settled:
        return f"depth {max(stroke.offset, 0.0):.3f} -> {s.depth:.3f} ({way})"
    return f"depth {s.depth:.3f} ({way})"


class BrushWindow(WindowCore, Protocol):
    """What :class:`BrushActions` needs of the window it is mixed into."""

    def _set_field(self, title: str, setter, value) -> None:
        """``setter(value)`` (a field setting of the controller), with ``title``'s dialog if it refuses."""

    def set_tool_size(self, size: float) -> None:
        """Rebuild the library tool at ``size`` scene units."""


class BrushActions:
    """The brush's settings from keys and the panel (a mixin of the main window; what it needs of the
    window: :class:`BrushWindow`)."""

    def brush_deeper(self) -> None:
        self._brush_depth_step(+1)

    def brush_shallower(self) -> None:
        self._brush_depth_step(-1)

    def _brush_depth_step(self, sign: int) -> None:
        self.controller.step_brush_depth(sign)
        self._brush_changed()

    def set_brush_depth(self, depth: float) -> None:
        """The panel's Depth (scene units; kept within 0 and the largest depth)."""
        self._set_brush("Brush depth", depth=depth)

    def set_brush_lazy(self, radius: float) -> None:
        """The panel's Lazy radius (scene units, 0: off)."""
        self._set_brush("Lazy radius", lazy_radius=radius)

    def _set_brush(self, title: str, **change) -> None:
        """One of the brush's settings from the panel (``title``'s dialog says why a value is refused)."""
        try:
            self.controller.set_brush(**change)
        except (TypeError, ValueError) as exc:
            self._error(title, str(exc))
        self._brush_changed()

    def set_brush_normal(self, on: bool) -> None:
        self.controller.set_brush(along_normal=bool(on))
        self._brush_changed()

    def toggle_brush_normal(self) -> None:
        self.set_brush_normal(not self.controller.brush_settings.along_normal)

    def set_mode(self, name: str) -> None:
        """The panel's Mode: carve or the paper's (a fresh session from the shape; the brush uses it)."""
        self._set_field("Mode", self.controller.set_mode, name)
        self._status("Carve mode: the field pushes, never pulls; a drag leaves a groove" if self.controller.mode
                     == "carve" else "Paper mode: the paper's field, which flows round the tool")

    def smaller_tool(self) -> None:
        self._step_tool_size(1.0 / TOOL_SIZE_STEP)

    def larger_tool(self) -> None:
        self._step_tool_size(TOOL_SIZE_STEP)

    def _step_tool_size(self, factor: float) -> None:
        size = tool_size(self.controller.tool) * factor
        self.set_tool_size(float(f"{size:.4g}"))

    def _brush_changed(self) -> None:
        self._sync_widgets()
        c = self.controller
        s = c.brush_settings
        way = ("along the surface normal" if s.along_normal else "straight down, the tool upright")
        self._status(f"Brush {brush_text(c)}: pushed {way}; size {tool_size(c.tool):.3g}, R {c.R:.3g} "
                     f"({keymap.hint('brush_deeper')} / {keymap.hint('brush_shallower')} depth, "
                     f"{keymap.hint('toggle_brush_normal')} normal / upright)")
