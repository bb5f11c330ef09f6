"""Keyboard and mouse on the viewport: the keymap's keys, the tool drags.

The viewport keeps the keyboard focus.  Every key of :data:`curlsculpt.app.keymap.KEYMAP`
is bound here: a key is looked up with its Ctrl, Shift and Alt modifiers, then
without Shift (Shift held is fine motion: Shift+Left moves left, slowly).
Every other plain key is swallowed, so VTK's own bindings (q/e quit, w/s
wireframe...) never fire inside the app.  The mouse drags of the tool
(:data:`curlsculpt.app.keymap.GESTURES`) are handled here too; the camera's are VTK's.
"""
from __future__ import annotations

import numpy as np
from PySide6 import QtCore, QtGui
from PySide6.QtCore import Qt

from curlsculpt.core.flow.motion import rotation_matrix

from . import keymap
from .controller import DIRECTIONS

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


class InputHandler(QtCore.QObject):
    """The event filter of the viewport widget of ``main`` (the window)."""

    def __init__(self, main):
        super().__init__(main)
        self.main = main
        self._drag = None
        self._press, self._release = bindings(keymap.KEYMAP)
        self.shortcuts = self._build_shortcuts()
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
        if et == QtCore.QEvent.MouseButtonPress:
            return self._mouse_press(event)
        if et == QtCore.QEvent.MouseMove and self._drag is not None:
            return self._mouse_move(event)
        if et == QtCore.QEvent.MouseButtonRelease and self._drag is not None:
            self._drag = None
            return True
        if et == QtCore.QEvent.Wheel and event.modifiers() & Qt.ControlModifier:
            c = self.main.controller
            c.set_goal_position(c.pose.position + [0.0, 0.0, WHEEL_DZ * c.unit * (event.angleDelta().y() / 120.0)])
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
                c.key_down(action)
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
    def _mouse_press(self, event) -> bool:
        mods = event.modifiers()
        if event.button() not in (Qt.LeftButton, Qt.RightButton):
            return False
        if not (mods & Qt.ControlModifier or self.main.panel.sculpt_mode):
            return False
        pos = event.position()
        if event.button() == Qt.RightButton:
            # A trackball on the tool: sideways turns it about the vertical,
            # up and down tilts it about the camera's horizontal axis.
            self._drag = {"rotate": True, "x": pos.x(), "y": pos.y(),
                          "rotation": self.main.controller.pose.rotation.copy()}
            return True
        depth = bool(mods & Qt.ShiftModifier)
        start = self.main.controller.pose.position.copy()
        self._drag = {"rotate": False, "depth": depth, "y": pos.y(), "start": start,
                      "ppu": self.main.viewport.pixels_per_unit(start)}
        if not depth:
            self._drag_plane(pos.x(), pos.y())
        return True

    def _drag_plane(self, x, y) -> None:
        """Move the tool's goal to the point under the cursor in the drag's horizontal plane."""
        p = self.main.viewport.plane_point(x, y, self._drag["start"][2])
        if p is not None:
            self.main.controller.set_goal_xy(p[0], p[1])

    def _mouse_move(self, event) -> bool:
        pos = event.position()
        if self._drag["rotate"]:
            c = self.main.controller
            per_pixel = np.pi / max(1, self.main.viewport.widget.height())     # half a turn per viewport height
            turn = (pos.x() - self._drag["x"]) * per_pixel
            tilt = (pos.y() - self._drag["y"]) * per_pixel       # drag down: the far side comes up
            rotation = rotation_matrix(c.view_right, tilt) @ rotation_matrix((0.0, 0.0, 1.0), turn) \
                @ self._drag["rotation"]
            c.set_goal_rotation(rotation)
            return True
        if self._drag["depth"]:
            dz = (self._drag["y"] - pos.y()) / self._drag["ppu"]
            self.main.controller.set_goal_z(self._drag["start"][2] + dz)
        else:
            self._drag_plane(pos.x(), pos.y())
        return True
