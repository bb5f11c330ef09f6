"""The window's view actions: camera presets, what is drawn (edges, tool, band, contact, FXAA), R steps, help.

:class:`ViewActions` is a mixin of :class:`curlsculpt.app.window.MainWindow`.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np
from PySide6 import QtWidgets
from PySide6.QtCore import Qt

from . import keymap
from .controller import R_refusal
from .window_core import WindowCore

if TYPE_CHECKING:
    from .panel import Panel


class ViewWindow(WindowCore, Protocol):
    """What :class:`ViewActions` needs of the window it is mixed into."""

    panel: Panel

    def set_R(self, R: float) -> None:  # noqa: N802 - R is the paper's name
        """Take the field radius R (the panel's R)."""

    def sync_view_axes(self) -> None:
        """Give the controller the camera's horizontal axes (for the arrow keys)."""


class ViewActions:
    """What the viewport shows and how (a mixin of the main window; what it needs of the window:
    :class:`ViewWindow`)."""

    def reset_camera(self) -> None:
        self.viewport.reset_camera()
        self.sync_view_axes()
        self._dirty = True

    def _view(self, name: str) -> None:
        self.viewport.view_preset(name)
        self.sync_view_axes()
        self._dirty = True
        self._status(f"View from the {name}")

    def view_front(self) -> None:
        self._view("front")

    def view_right(self) -> None:
        self._view("right")

    def view_top(self) -> None:
        self._view("top")

    @property
    def wireframe(self) -> bool:
        return self.viewport.wireframe

    @property
    def tool_visible(self) -> bool:
        return self.viewport.tool_visible

    @property
    def band_visible(self) -> bool:
        return self.viewport.band_visible

    @property
    def sculpt_mode(self) -> bool:
        return self.panel.sculpt_mode

    @property
    def band_detail(self) -> bool:
        return self.controller.band_detail

    def toggle_wireframe(self) -> None:
        self.viewport.set_wireframe(not self.viewport.wireframe)
        self._dirty = True
        self._status("Triangle edges shown" if self.viewport.wireframe else "Triangle edges hidden")

    @property
    def antialiasing(self) -> bool:
        return self.viewport.antialiasing

    def toggle_antialiasing(self) -> None:
        self.viewport.set_antialiasing(not self.viewport.antialiasing)
        self._dirty = True
        self._status("Anti-aliasing (FXAA) on: smoother edges, a slower frame without a GPU"
                     if self.viewport.antialiasing else "Anti-aliasing off")

    def toggle_tool_visible(self) -> None:
        self.viewport.set_tool_visible(not self.viewport.tool_visible)
        self._show_contact()
        self._dirty = True
        self._status("Tool shown" if self.viewport.tool_visible
                     else f"Tool hidden ({keymap.key('toggle_tool_visible')} shows it)")

    def toggle_band(self) -> None:
        self.viewport.show_band(not self.viewport.band_visible)
        self._show_contact()
        self._dirty = True
        self._status(f"Field band (R = {self.controller.R:.3f}) shown" if self.viewport.band_visible
                     else "Field band hidden")

    def _show_contact(self) -> None:
        """Tint the target where the field would act now (with the band shown and the tool visible),
        and put the touch cursor below the tool while nothing is in reach."""
        vp = self.viewport
        c = self.controller
        s = c.session_now                  # a tint of the shape drawn: no need to wait for a backstop out
        index = s.vertices_in_band() if vp.band_visible and vp.tool_visible else np.empty(0, np.int64)
        if len(s.tools) > 1 and vp.band_visible and vp.tool_visible:       # mirror mode: both bands
            index = np.union1d(index, s.vertices_in_band(c.mirrored_pose(c.pose), tool=1))
        if len(index) or vp.contact_count:
            vp.set_contact(index)
            self._dirty = True
        below = c.touch_point() if vp.tool_visible and not len(index) else None
        if below is not None or (vp.cursor_actor is not None and vp.cursor_actor.GetVisibility()):
            vp.set_cursor(below, c.R)
            self._dirty = True

    def _show_band(self) -> None:
        """Draw the band of the current tool and R (after either changed), and its contact region."""
        self.viewport.set_band(self.controller.tool, self.controller.R)
        self._show_contact()
        self._dirty = True

    def smaller_R(self) -> None:  # noqa: N802 - R is the paper's name
        self._step_R(-1)

    def larger_R(self) -> None:  # noqa: N802
        self._step_R(+1)

    def _step_R(self, sign: int) -> None:  # noqa: N802
        lo, hi, step = self.controller.R_range
        R = min(max(self.controller.R + sign * step, lo), hi)
        if abs(R - self.controller.R) > 1e-9 * step:
            R = float(f"{round(R / step) * step:.6g}")
            why = R_refusal(self.controller, R)
            if why is not None:                  # a key step: said in the status bar, not a dialog
                self._status(why, 10000)
                return
            self.set_R(R)
        self._status(f"Field radius R = {self.controller.R:.3g}")

    def show_shortcuts(self) -> None:
        box = QtWidgets.QMessageBox(self)
        box.setWindowTitle("Keys and mouse")
        box.setTextFormat(Qt.RichText)
        box.setText(keymap.help_html())
        box.open()

    def about(self) -> None:
        QtWidgets.QMessageBox.about(
            self, "About CurlSculpt",
            "CurlSculpt: sculpting by a rigid tool moving through a curl (divergence-free) vector field, "
            "after Zeng et al. 2012. The target keeps its volume; the status bar shows the volume, its "
            "drift and crossing triangles.")
