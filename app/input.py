"""Keyboard and mouse on the viewport: the keymap's keys, the tool drags.

The viewport keeps the keyboard focus.  Every key of :data:`curlsculpt.app.keymap.KEYMAP`
is bound here: a key is looked up with its Ctrl, Shift and Alt modifiers, then
without Shift (Shift held is fine motion: Shift+Left moves left, slowly).
Every other plain key is swallowed, so VTK's own bindings (q/e quit, w/s
wireframe...) never fire inside the app.  The keys that move the tool are
*timed*: it moves by the time they are held, in scene units per second
(``SculptController.key_down(..., timed=True)``), whatever the frame rate.

The mouse (:data:`curlsculpt.app.keymap.GESTURES`):

* **Sculpt mode** (M), as in Blender's sculpt mode and SculptGL.  The pointer's
  ray is cast onto the target (``curlsculpt.core.geometry.raycast.first_hit``,
  the ray from ``Viewport.mouse_ray``): hovering, the lifted tool follows it,
  ``hover_clearance`` above the surface under the pointer, with the touch ring
  where it will come down.  A left press on the target is the *surface brush*
  (``SculptController.brush_press``): the tool is engaged there and goes in to
  the set depth, a drag strokes along the surface as it was at the press
  (``brush_aim``: rays cast onto the stroke's copy of it), and the release lifts
  it (``brush_release``).  A left press off the target, a right drag and a middle
  drag move the camera (orbit, orbit, pan; a right drag is handed to VTK as a
  left one), the wheel zooms, Ctrl+wheel sets the brush's depth.
* **Either mode**: Ctrl+left drag moves the tool in its horizontal plane (with
  Shift, in depth), Ctrl+right drag turns it, Ctrl+wheel raises and lowers it
  (outside sculpt mode).  Outside sculpt mode the other drags are VTK's camera.

Pointer moves are handled once per pass of the event loop (the latest one):
a ray cast on a 1.3M-triangle target takes 15-30 ms, and the moves of a fast
drag arrive faster than that.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np
from PySide6 import QtCore, QtGui
from PySide6.QtCore import Qt

from curlsculpt.core.flow.motion import rotation_matrix

from curlsculpt.core.geometry.raycast import first_hit

from . import keymap
from .controller import BRUSH_DEPTH_STEP, DIRECTIONS
from .window_core import WindowCore

if TYPE_CHECKING:
    from .panel import Panel

_MODIFIERS = Qt.ControlModifier | Qt.ShiftModifier | Qt.AltModifier

#: The held actions that apply the chosen effect, and their direction.
EFFECT_ACTIONS = {"effect": 1, "effect_reverse": -1}

#: Tool height change per wheel step (120 eighths of a degree), with Ctrl.
WHEEL_DZ = 0.02


def is_held(action: str) -> bool:
    """Whether ``action`` lasts from its key's press to its release (else it runs once)."""
    return action in DIRECTIONS or action in EFFECT_ACTIONS


def key_combination(sequence: str) -> tuple[Qt.Key, Qt.KeyboardModifier]:
    """(key, Ctrl/Shift/Alt modifiers) of a one-key sequence such as ``"Ctrl+Shift+Z"``."""
    seq = QtGui.QKeySequence(sequence)
    if seq.count() != 1 or seq[0].key() == Qt.Key_unknown:
        raise ValueError(f"keymap: {sequence!r} is not a single key sequence")
    return seq[0].key(), seq[0].keyboardModifiers() & _MODIFIERS


def bindings(table) -> tuple[dict, dict]:
    """``{(key, modifiers): action}`` of the presses and ``{key: action}`` of the held releases."""
    press, release = {}, {}
    for row in table:
        for sequence in row.keys:
            combo = key_combination(sequence)
            if combo in press:
                raise ValueError(f"keymap: {sequence} runs both {press[combo]} and {row.action}")
            press[combo] = row.action
            if is_held(row.action):
                release[combo[0]] = row.action
    return press, release


def camera_matrix(camera, aspect: float) -> np.ndarray:
    """(4, 4) float64: world to normalised device coordinates (x, y, z in [-1, 1]) of a VTK ``camera``
    drawn at ``aspect`` (width / height)."""
    m = camera.GetCompositeProjectionTransformMatrix(aspect, -1.0, 1.0)
    return np.array([[m.GetElement(i, j) for j in range(4)] for i in range(4)])


class InputWindow(WindowCore, Protocol):
    """What :class:`InputHandler` needs of the window."""

    panel: Panel

    @property
    def busy(self) -> bool:
        """Whether a tool build or file load is running."""

    def trigger(self, action: str) -> None:
        """Run the action a shortcut names (``curlsculpt.app.keymap``)."""

    def start_effect(self, direction: int) -> None:
        """Hold the effect key (+1 or -1)."""

    def stop_effect(self) -> None:
        """Release the effect key."""

    def sync_view_axes(self) -> None:
        """Give the controller the camera's horizontal axes (for the arrow keys)."""

    def _show_notice(self) -> None:
        """Show the controller's notice (an action it refused) and clear it."""

    def _brush_changed(self) -> None:
        """Show the brush's settings as they are now."""


class InputHandler(QtCore.QObject):
    """The event filter of the viewport widget of ``main`` (the window; what it needs of it:
    :class:`InputWindow`)."""

    def __init__(self, main: InputWindow):
        super().__init__(main)
        self.main = main
        self._drag = None
        self._press, self._release = bindings(keymap.KEYMAP)
        self.shortcuts = self._build_shortcuts()
        self._pointer = None            # (x, y) of the latest pointer move not yet handled
        self._pointer_queued = False
        self._forwarding = False        # a right drag being handed to VTK as a left one
        main.viewport.widget.setMouseTracking(True)     # moves without a button: the brush hovers
        main.viewport.widget.installEventFilter(self)

    def _build_shortcuts(self) -> list[QtGui.QShortcut]:
        """The window's QShortcuts: one for each Ctrl key of the keymap, so that
        it works wherever the focus is in the window."""
        shortcuts = []
        for (key, mods), action in self._press.items():
            if not mods & Qt.ControlModifier or is_held(action):
                continue
            s = QtGui.QShortcut(QtGui.QKeySequence(QtCore.QKeyCombination(mods, key)), self.main)
            s.setContext(Qt.WindowShortcut)
            s.setAutoRepeat(False)         # a held Ctrl+Z is one undo, as in the key fallback
            s.activated.connect(lambda action=action: self.main.trigger(action))
            shortcuts.append(s)
        return shortcuts

    def action_for(self, key, modifiers) -> str | None:
        """The action a press of ``key`` runs with ``modifiers`` held (None: unbound)."""
        mods = modifiers & _MODIFIERS
        action = self._press.get((key, mods))
        if action is None and mods & Qt.ShiftModifier:
            action = self._press.get((key, mods & ~Qt.ShiftModifier))
        return action

    def eventFilter(self, obj, event):  # noqa: N802 - Qt API
        if obj is not self.main.viewport.widget:
            return False
        et = event.type()
        if et == QtCore.QEvent.KeyPress:
            return self._key_press(event)
        if et == QtCore.QEvent.KeyRelease:
            return self._key_release(event)
        if et == QtCore.QEvent.FocusOut:
            # The key releases go elsewhere now: stop what held keys do.
            self.main.stop_effect()
            self.main.controller.release_all()
            return False
        if self._forwarding:
            return False
        if et == QtCore.QEvent.MouseButtonPress:
            return self._mouse_press(event)
        if et == QtCore.QEvent.MouseMove:
            if self._drag is not None:
                return self._mouse_move(event)
            if self.main.panel.sculpt_mode and event.buttons() == Qt.NoButton:
                self._queue_pointer(event.position())         # hovering: the tool follows
            return False
        if et == QtCore.QEvent.MouseButtonRelease and self._drag is not None:
            return self._mouse_release(event)
        if et == QtCore.QEvent.Wheel and event.modifiers() & Qt.ControlModifier:
            notches = event.angleDelta().y() / 120.0
            c = self.main.controller
            if self.main.panel.sculpt_mode:            # a depth step a notch (a touchpad's part notch, a part)
                c.set_brush(depth=c.brush_settings.depth + notches * BRUSH_DEPTH_STEP * c.unit)
                self.main._brush_changed()
                return True
            c.set_goal_position(c.pose.position + [0.0, 0.0, WHEEL_DZ * c.unit * notches])
            return True
        return False

    # ------------------------------------------------------------------ keys
    def _key_press(self, event) -> bool:
        mods = event.modifiers()
        self.main.controller.fine = bool(mods & Qt.ShiftModifier)
        action = self.action_for(event.key(), mods)
        if action is None:
            # Ctrl combinations the app does not use go on to VTK.
            return not bool(mods & Qt.ControlModifier)
        if not event.isAutoRepeat():    # held keys are tracked from the first press to the release
            # The window's QShortcuts normally take the Ctrl keys before a key
            # press is delivered; this is the fallback when the window is not
            # active (no window manager, e.g. under bare Xvfb).
            self._start(action)
        return True

    def _start(self, action: str) -> None:
        main, c = self.main, self.main.controller
        if action in DIRECTIONS:
            if not c.playing:
                main.sync_view_axes()
                c.key_down(action, timed=True)
        elif action in EFFECT_ACTIONS:
            main.start_effect(EFFECT_ACTIONS[action])
        else:
            main.trigger(action)

    def _key_release(self, event) -> bool:
        if event.isAutoRepeat():
            return True
        self.main.controller.fine = bool(event.modifiers() & Qt.ShiftModifier)
        action = self._release.get(event.key())
        if action in DIRECTIONS:
            self.main.controller.key_up(action)
        elif action in EFFECT_ACTIONS:
            self.main.stop_effect()
        return True

    # ------------------------------------------------------------------ mouse
    def pointer_ray(self, x: float, y: float) -> tuple[np.ndarray, np.ndarray]:
        """(origin, unit direction) of the pointer's ray at widget pixel (x, y), from the camera's near plane.

        Made from the camera's own projection at the widget's aspect ratio (:func:`camera_matrix`),
        not from the renderer's display-to-world state, which VTK's own event handling can leave at
        another aspect between two renders.
        """
        plotter = self.main.viewport.plotter
        w, h = max(plotter.width(), 1), max(plotter.height(), 1)
        inverse = np.linalg.inv(camera_matrix(plotter.camera, w / h))
        ndc = (2.0 * x / w - 1.0, 2.0 * (h - 1 - y) / h - 1.0)
        ends = []
        for z in (-1.0, 1.0):
            p = inverse @ [ndc[0], ndc[1], z, 1.0]
            ends.append(p[:3] / p[3])
        d = ends[1] - ends[0]
        return ends[0], d / max(float(np.linalg.norm(d)), 1e-300)

    def surface_hit(self, x: float, y: float):
        """Where the pointer's ray at (x, y) first meets the target as it is now (a ``RayHit``), or None."""
        s = self.main.controller.session_now      # the shape drawn (hovering does not wait for a backstop out)
        origin, direction = self.pointer_ray(x, y)
        return first_hit(s.vertices, s.faces, origin, direction)

    def _mouse_press(self, event) -> bool:
        mods = event.modifiers()
        button = event.button()
        sculpt = self.main.panel.sculpt_mode
        if button not in (Qt.LeftButton, Qt.RightButton):
            return False
        pos = event.position()
        if not mods & Qt.ControlModifier:
            if not sculpt:
                return False                            # the camera (VTK's trackball)
            if button == Qt.RightButton:
                return self._forward(event, Qt.LeftButton)      # sculpt mode: a right drag orbits
            return self._brush_press(pos)
        if button == Qt.RightButton:
            # A trackball on the tool: sideways turns it about the vertical,
            # up and down tilts it about the camera's horizontal axis.
            self._drag = {"kind": "rotate", "x": pos.x(), "y": pos.y(),
                          "rotation": self.main.controller.pose.rotation.copy()}
            return True
        depth = bool(mods & Qt.ShiftModifier)
        start = self.main.controller.pose.position.copy()
        self._drag = {"kind": "depth" if depth else "plane", "y": pos.y(), "start": start,
                      "ppu": self.main.viewport.pixels_per_unit(start)}
        if not depth:
            self._drag_plane(pos.x(), pos.y(), press=True)
        return True

    def _brush_press(self, pos) -> bool:
        """A left press in sculpt mode: the brush on the target, the camera off it."""
        main, c = self.main, self.main.controller
        if main.busy or c.playing or c.applying_effect:
            return False
        hit = self.surface_hit(pos.x(), pos.y())
        if hit is None:
            return False                                # off the target: VTK orbits
        origin, _ = self.pointer_ray(pos.x(), pos.y())
        if not c.brush_press(hit, origin):
            if c.notice:
                main._show_notice()
            return True
        self._drag = {"kind": "brush"}
        main._sync_widgets()
        return True

    def _forward(self, event, button) -> bool:
        """Hand ``event`` to the viewport (VTK) as a press, move or release of ``button``."""
        buttons = Qt.NoButton if event.type() == QtCore.QEvent.MouseButtonRelease else button
        copy = QtGui.QMouseEvent(event.type(), event.position(), event.globalPosition(), button, buttons,
                                 event.modifiers())
        self._forwarding = True
        try:
            QtCore.QCoreApplication.sendEvent(self.main.viewport.widget, copy)
        finally:
            self._forwarding = False
        self._drag = {"kind": "forward", "button": button} if event.type() != QtCore.QEvent.MouseButtonRelease \
            else None
        return True

    def _drag_plane(self, x, y, press: bool = False) -> None:
        """Move the tool's goal to the point under the cursor in the drag's horizontal plane."""
        p = self.main.viewport.plane_point(x, y, self._drag["start"][2])
        if p is not None:
            c = self.main.controller
            c.set_goal_position([p[0], p[1], c.goal.position[2]], press=press)

    def _mouse_move(self, event) -> bool:
        pos = event.position()
        kind = self._drag["kind"]
        if kind == "forward":
            return self._forward(event, self._drag["button"])
        if kind == "brush":
            self._queue_pointer(pos)
            return True
        if kind == "rotate":
            c = self.main.controller
            per_pixel = np.pi / max(1, self.main.viewport.widget.height())     # half a turn per viewport height
            turn = (pos.x() - self._drag["x"]) * per_pixel
            tilt = (pos.y() - self._drag["y"]) * per_pixel       # drag down: the far side comes up
            rotation = rotation_matrix(c.view_right, tilt) @ rotation_matrix((0.0, 0.0, 1.0), turn) \
                @ self._drag["rotation"]
            c.set_goal_rotation(rotation)
            return True
        if kind == "depth":
            dz = (self._drag["y"] - pos.y()) / self._drag["ppu"]
            self.main.controller.set_goal_z(self._drag["start"][2] + dz)
        else:
            self._drag_plane(pos.x(), pos.y())
        return True

    def _mouse_release(self, event) -> bool:
        kind = self._drag["kind"]
        if kind == "forward":
            return self._forward(event, self._drag["button"])
        self._drag = None
        if kind == "brush":
            self._handle_pointer()                      # the last move counts
            self.main.controller.brush_release()
            self.main._sync_widgets()
        return True

    def _queue_pointer(self, pos) -> None:
        """Keep the latest pointer position; it is handled once the event loop has no more events queued."""
        self._pointer = (pos.x(), pos.y())
        if not self._pointer_queued:
            self._pointer_queued = True
            QtCore.QTimer.singleShot(0, self._handle_pointer)

    def _handle_pointer(self) -> None:
        """The latest pointer move: aim the brush stroke going on, or show the lifted tool over the surface."""
        self._pointer_queued = False
        if self._pointer is None:
            return
        (x, y), self._pointer = self._pointer, None
        c = self.main.controller
        if c.brushing:
            c.brush_aim(*self.pointer_ray(x, y))
        elif self.main.panel.sculpt_mode and not self.main.busy:
            c.brush_hover(self.surface_hit(x, y))
