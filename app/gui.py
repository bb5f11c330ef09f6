"""CurlSculpt main window: viewport, side panel, status bar, timer.

Keys (the viewport has the focus; panel widgets never take it):

    Space               engage / lift the tool (field on / off)
    Arrow keys          move the tool in the horizontal plane (camera relative)
    PageUp / W          move the tool up        PageDown / S   move it down
    Q / E               rotate the tool about z
    Shift (held)        fine motion (a quarter of the speed)
    Ctrl+Z              undo the last engaged stroke (or effect)
    Ctrl+Shift+Z, Ctrl+Y  redo
    Ctrl+R              reset the scene         F / H  footprint / handprint demo
    M                   toggle Sculpt mode      Home  reset the camera
    D                   toggle fine detail under the tool
    T (held)            apply the chosen effect (twist / bend / rotate); Shift+T the other way
    Esc                 stop a playing stroke, lift the tool

Mouse: left drag orbits, middle drag pans, wheel / right drag zooms (VTK's
trackball camera).  Ctrl + left drag, or left drag in Sculpt mode, moves the
tool in its horizontal plane; add Shift to move it in depth instead.
Ctrl + wheel moves the tool up / down.
"""
from __future__ import annotations

import os
import sys
import threading
import time
from collections import deque

import numpy as np
from PySide6 import QtCore, QtGui, QtWidgets
from PySide6.QtCore import Qt

from curlsculpt.core.flow.effects import EFFECT_AXES, EFFECT_REGIONS, EFFECTS
from curlsculpt.core.tool.spec import make_tool

from .checker import IntersectionCheck
from .controller import FALLOFF_NAMES, SculptController, target_names
from .viewport import Viewport

TOOL_NAMES = ("sphere", "bunny", "foot_left", "foot_right", "fist", "hand", "pawn")
_DEMO_BUTTONS = ("demo", "hand_demo")      # disabled while a tool's grid is built
R_MIN, R_MAX, R_STEP = 0.02, 0.20, 0.005
TICK_MS = 16

_MOVE_KEYS = {
    Qt.Key_Left: "left", Qt.Key_Right: "right", Qt.Key_Up: "forward", Qt.Key_Down: "back",
    Qt.Key_PageUp: "up", Qt.Key_W: "up", Qt.Key_PageDown: "down", Qt.Key_S: "down",
    Qt.Key_Q: "turn_left", Qt.Key_E: "turn_right",
}


class _Job:
    """``fn(*args)`` on a daemon thread (an SDF build must not hold up quitting)."""

    def __init__(self, fn, *args):
        self._result = self._error = None
        self._done = threading.Event()
        threading.Thread(target=self._run, args=(fn, args), daemon=True,
                         name="curlsculpt-job").start()

    def _run(self, fn, args):
        try:
            self._result = fn(*args)
        except BaseException as exc:  # noqa: BLE001 - handed to the GUI thread
            self._error = exc
        self._done.set()

    def done(self) -> bool:
        return self._done.is_set()

    def result(self):
        if self._error is not None:
            raise self._error
        return self._result


def _make_tool_job(name: str, max_band: float):
    return make_tool(name, max_band=max_band)


class MainWindow(QtWidgets.QMainWindow):
    """The CurlSculpt window.  ``self.controller`` holds all sculpt state."""

    def __init__(self, tool: str = "sphere", target: str = "slab", parent=None):
        super().__init__(parent)
        self.setWindowTitle("CurlSculpt")
        self.resize(1200, 760)
        self.controller = SculptController(make_tool(tool, max_band=R_MAX), target=target)
        self._job = None            # (future, name, then) of a tool being built
        self._render_times: deque[float] = deque(maxlen=60)
        self._drag = None
        self._closing = False
        self._cap_reported = None       # the remesher whose triangle cap was reported
        self._stop_reported = None      # the remeshing stop (its reason) last reported
        self._demo_scene = "footprint"  # the print scene of the stroke playing (or played last)
        # Self-intersection check after each stroke, in a worker process:
        # the shape's version goes up whenever the target changes.
        self._crossings = IntersectionCheck()
        self._shape_version = 0
        self._checked_version = -1
        self._crossing_count: int | None = None     # None after a failed check

        self.viewport = Viewport(self)
        self._build_panel()
        central = QtWidgets.QWidget(self)
        layout = QtWidgets.QHBoxLayout(central)
        layout.setContentsMargins(4, 4, 4, 4)
        # The panel scrolls, so the window fits a short screen (768 px).
        self.panel_scroll = QtWidgets.QScrollArea(central)
        self.panel_scroll.setWidget(self.panel)
        self.panel_scroll.setWidgetResizable(True)
        self.panel_scroll.setHorizontalScrollBarPolicy(Qt.ScrollBarAlwaysOff)
        self.panel_scroll.setFrameShape(QtWidgets.QFrame.NoFrame)
        self.panel_scroll.setFocusPolicy(Qt.NoFocus)
        self.panel_scroll.setFixedWidth(self.panel.width()
                                        + self.panel_scroll.verticalScrollBar().sizeHint().width())
        # A wheel over a combo or the R slider scrolls the panel instead of
        # changing it: a stray wheel over "Target" loaded another target.
        for w in self.panel.findChildren(QtWidgets.QComboBox) + self.panel.findChildren(QtWidgets.QSlider):
            w.installEventFilter(self)
        layout.addWidget(self.panel_scroll)
        layout.addWidget(self.viewport.widget, 1)
        self.setCentralWidget(central)
        self._build_status()
        self._build_shortcuts()

        self.viewport.widget.installEventFilter(self)
        self.viewport.widget.setFocusPolicy(Qt.StrongFocus)
        self.viewport.set_tool(self.controller.tool, self.controller.pose, False)
        self.viewport.set_target(self.controller.session.vertices, self.controller.session.faces)
        self._sync_view_axes()
        self._dirty = True

        self.timer = QtCore.QTimer(self)
        self.timer.setInterval(TICK_MS)
        self.timer.timeout.connect(self.tick)
        self.timer.start()
        self.viewport.widget.setFocus()

    # ================================================================== panel
    def _build_panel(self) -> None:
        self.panel = QtWidgets.QWidget(self)
        self.panel.setFixedWidth(250)
        v = QtWidgets.QVBoxLayout(self.panel)
        v.setContentsMargins(6, 6, 6, 6)

        scene = QtWidgets.QGroupBox("Scene", self.panel)
        form = QtWidgets.QFormLayout(scene)
        self.tool_combo = QtWidgets.QComboBox(scene)
        self.tool_combo.addItems(TOOL_NAMES)
        self.tool_combo.setToolTip("Tool (deforming object). Mesh tools build a distance grid "
                                   "the first time (a few seconds, cached on disk).")
        self.tool_combo.activated.connect(lambda i: self.choose_tool(self.tool_combo.itemText(i)))
        form.addRow("Tool", self.tool_combo)
        self.target_combo = QtWidgets.QComboBox(scene)
        self.target_combo.addItems(target_names())
        self.target_combo.setToolTip("Target (the object being sculpted)")
        self.target_combo.activated.connect(lambda i: self.choose_target(self.target_combo.itemText(i)))
        form.addRow("Target", self.target_combo)
        v.addWidget(scene)

        field = QtWidgets.QGroupBox("Field", self.panel)
        form = QtWidgets.QFormLayout(field)
        row = QtWidgets.QHBoxLayout()
        self.r_slider = QtWidgets.QSlider(Qt.Horizontal, field)
        self.r_slider.setRange(0, round((R_MAX - R_MIN) / R_STEP))
        self.r_slider.setToolTip("Field band radius R (scene units): how far from the tool "
                                 "surface the target is dragged along")
        self.r_label = QtWidgets.QLabel(field)
        self.r_label.setMinimumWidth(42)
        row.addWidget(self.r_slider, 1)
        row.addWidget(self.r_label)
        form.addRow("R", row)
        self._set_r_slider(self.controller.R)
        self.r_slider.valueChanged.connect(self._r_moved)
        self.r_slider.sliderReleased.connect(self._r_released)
        self.falloff_combo = QtWidgets.QComboBox(field)
        self.falloff_combo.addItems(FALLOFF_NAMES)
        self.falloff_combo.setToolTip("paper: w = (1 - d/R)^2;  smooth: C2 Wendland profile")
        self.falloff_combo.currentTextChanged.connect(self.set_falloff)
        form.addRow("Falloff", self.falloff_combo)
        self.remesh_check = QtWidgets.QCheckBox("Adaptive remeshing", field)
        self.remesh_check.setChecked(self.controller.remesh)
        self.remesh_check.setToolTip("Split stretched edges / collapse short ones after each engaged frame")
        self.remesh_check.toggled.connect(self.set_remesh)
        form.addRow(self.remesh_check)
        self.detail_check = QtWidgets.QCheckBox("Fine detail under the tool", field)
        self.detail_check.setChecked(self.controller.band_detail)
        self.detail_check.setToolTip("Refine the target inside the tool's band down to the tool's own "
                                     "resolution, so small features (toes) print; more triangles (D)")
        self.detail_check.toggled.connect(self.set_band_detail)
        form.addRow(self.detail_check)
        v.addWidget(field)

        sculpt = QtWidgets.QGroupBox("Sculpt", self.panel)
        sv = QtWidgets.QVBoxLayout(sculpt)
        self.engaged_check = QtWidgets.QCheckBox("Engaged, field on (Space)", sculpt)
        self.engaged_check.setToolTip("Space: engage / lift the tool. Lifted, it moves without deforming.")
        self.engaged_check.toggled.connect(self.set_engaged)
        sv.addWidget(self.engaged_check)
        self.sculpt_check = QtWidgets.QCheckBox("Sculpt mode (M)", sculpt)
        self.sculpt_check.setToolTip("M: in Sculpt mode a left drag moves the tool in its horizontal "
                                     "plane (Shift + drag: depth); otherwise use Ctrl + left drag")
        sv.addWidget(self.sculpt_check)
        v.addWidget(sculpt)

        effects = QtWidgets.QGroupBox("Effect (hold T)", self.panel)
        form = QtWidgets.QFormLayout(effects)
        def combo(label, items, tip, choose):
            box = QtWidgets.QComboBox(effects)
            box.addItems(items)
            box.setToolTip(tip)
            box.currentTextChanged.connect(lambda t: self.controller.set_effect(**{choose: t}))
            form.addRow(label, box)
            return box
        self.effect_combo = combo(
            "Effect", EFFECTS, "Global effect (paper section 3.3) while T is held, Shift+T the "
            "other way: twist turns each slice by its height along the axis, bend (the Tai Chi swirl) "
            "by the square of its distance from the centre, rotate turns the region rigidly. "
            "Volume-preserving.", "kind")
        self.axis_combo = combo("Axis", EFFECT_AXES, "Axis of the effect, through the centre of the "
                                "target's bounding box (auto: its longest side)", "axis")
        self.region_combo = combo("Region", EFFECT_REGIONS, "whole: the whole target; upper half: only "
                                  "beyond the centre along the axis, fading out below it", "region")
        v.addWidget(effects)

        grid = QtWidgets.QGridLayout()
        self.buttons = {}
        specs = [
            ("undo", "Undo", "Undo the last engaged stroke or effect (Ctrl+Z)", self.undo),
            ("redo", "Redo", "Redo what Undo took back (Ctrl+Shift+Z or Ctrl+Y)", self.redo),
            ("demo", "Footprint demo", "Press a foot into the target and lift it (F)", self.footprint_demo),
            ("hand_demo", "Handprint demo", "Press an open hand, palm down, into the target and lift it (H)",
             self.handprint_demo),
            ("load", "Load target...", "Load a closed mesh (OBJ, PLY, STL, OFF) as the target (Ctrl+O)",
             self.load_target_dialog),
            ("save", "Save result...", "Save the sculpted target as OBJ, PLY or STL (Ctrl+S)",
             self.save_dialog),
        ]
        for i, (key, text, tip, slot) in enumerate(specs):
            b = QtWidgets.QPushButton(text, self.panel)
            b.setToolTip(tip)
            b.clicked.connect(slot)
            self.buttons[key] = b
            if key in _DEMO_BUTTONS:
                grid.addWidget(b, 1, i - 2)
            elif key in ("load", "save"):
                grid.addWidget(b, 2, i - 4)
            else:
                grid.addWidget(b, 0, i)
        reset = QtWidgets.QPushButton("Reset", self.panel)
        reset.setToolTip("Reset the scene to the target as loaded (Ctrl+R)")
        reset.clicked.connect(self.reset)
        self.buttons["reset"] = reset
        grid.addWidget(reset, 3, 0, 1, 2)
        v.addLayout(grid)

        help_text = QtWidgets.QLabel(
            "<b>Keys</b> (viewport)<br>"
            "Space: engage / lift<br>"
            "Arrows: move in x / y<br>"
            "PgUp/W, PgDn/S: up / down<br>"
            "Q / E: rotate about z<br>"
            "Shift: fine motion<br>"
            "Ctrl+Z undo, Ctrl+Shift+Z redo<br>"
            "Ctrl+R reset<br>"
            "F / H: footprint / handprint demo<br>"
            "T (hold): effect, Shift+T: reverse<br>"
            "M: sculpt mode<br>"
            "D: fine detail under the tool<br>"
            "Home: reset camera, Esc: stop<br><br>"
            "<b>Mouse</b><br>"
            "Left drag: orbit, middle: pan,<br>wheel / right: zoom<br>"
            "Ctrl+left drag: move tool<br>"
            "Ctrl+Shift+left drag: depth<br>"
            "Ctrl+wheel: tool up / down", self.panel)
        help_text.setWordWrap(True)
        help_text.setTextFormat(Qt.RichText)
        v.addWidget(help_text)
        v.addStretch(1)

        # The viewport keeps the keyboard focus: panel widgets work with the mouse.
        for w in self.panel.findChildren(QtWidgets.QWidget):
            w.setFocusPolicy(Qt.NoFocus)

    def _build_status(self) -> None:
        bar = self.statusBar()
        self.labels = {}
        for key, width in (("state", 70), ("volume", 130), ("drift", 130), ("tris", 110),
                           ("crossings", 120), ("engine", 120), ("fps", 70)):
            lab = QtWidgets.QLabel(bar)
            lab.setMinimumWidth(width)
            if key == "crossings":
                lab.setToolTip("Triangle pairs of the target that cross each other, checked with exact "
                               "predicates after each stroke (the tool lifted).\nThe flow itself never "
                               "crosses the surface, but pressed much deeper than R it squeezes the "
                               "surface into folds thinner than its triangles, whose flat faces then "
                               "cross. Ctrl+Z undoes the stroke.")
            bar.addPermanentWidget(lab)
            self.labels[key] = lab
        self._update_labels()

    def _build_shortcuts(self) -> None:
        def sc(seq, slot):
            s = QtGui.QShortcut(QtGui.QKeySequence(seq), self)
            s.setContext(Qt.WindowShortcut)
            s.setAutoRepeat(False)         # a held Ctrl+Z is one undo, as in the key fallback
            s.activated.connect(slot)
            return s
        self.shortcuts = [sc("Ctrl+Z", self.undo), sc("Ctrl+Shift+Z", self.redo), sc("Ctrl+Y", self.redo),
                          sc("Ctrl+R", self.reset),
                          sc("Ctrl+O", self.load_target_dialog), sc("Ctrl+S", self.save_dialog)]

    # ================================================================== helpers
    def _error(self, title: str, text: str) -> None:
        QtWidgets.QMessageBox.warning(self, title, text)

    def _status(self, text: str, ms: int = 4000) -> None:
        self.statusBar().showMessage(text, ms)

    def _scene_replaced(self, reset_camera: bool = False) -> None:
        c = self.controller
        self.viewport.set_tool_pose(c.pose, c.engaged)
        self.viewport.set_target(c.session.vertices, c.session.faces, reset_camera=reset_camera)
        self._shape_version += 1
        self._sync_widgets()
        self._dirty = True

    def _sync_widgets(self) -> None:
        c = self.controller
        for w, value in ((self.engaged_check, c.engaged), (self.detail_check, c.band_detail)):
            if w.isChecked() != value:
                w.blockSignals(True)
                w.setChecked(value)
                w.blockSignals(False)
        self.falloff_combo.blockSignals(True)
        self.falloff_combo.setCurrentText(c.falloff)
        self.falloff_combo.blockSignals(False)
        self.r_slider.blockSignals(True)
        self._set_r_slider(c.R)
        self.r_slider.blockSignals(False)
        self.tool_combo.setCurrentText(c.tool.name)
        if self.target_combo.findText(c.target_name) < 0:
            self.target_combo.addItem(c.target_name)      # a loaded file
        self.target_combo.setCurrentText(c.target_name)

    def _set_r_slider(self, R: float) -> None:
        self.r_slider.setValue(round((R - R_MIN) / R_STEP))
        self.r_label.setText(f"{R:.3f}")

    def _slider_R(self) -> float:
        return round(R_MIN + self.r_slider.value() * R_STEP, 6)

    def _sync_view_axes(self) -> None:
        self.controller.set_view_axes(*self.viewport.horizontal_axes())

    # ================================================================== actions
    def set_engaged(self, on: bool) -> None:
        self.controller.set_engaged(on)
        self.viewport.set_tool_pose(self.controller.pose, self.controller.engaged)
        self._sync_widgets()
        self._dirty = True

    def toggle_engaged(self) -> None:
        self.set_engaged(not self.controller.engaged)
        if self.controller.notice:
            self._show_notice()
            return
        self._status("Engaged: moving the tool deforms the target" if self.controller.engaged
                     else "Lifted: the tool moves without deforming")

    def start_effect(self, direction: int) -> None:
        """Apply the chosen effect (T held; ``direction`` -1 with Shift) until :meth:`stop_effect`."""
        c = self.controller
        if self.busy:
            self._status("Wait for the tool's distance grid to be built")
            return
        if c.playing:
            self._status("Wait for the playing stroke to end (Esc stops it)")
            return
        try:
            c.effect_key(direction)
        except ValueError as exc:           # the shape cannot start a session
            self._error("Effect", str(exc))
            return
        self.viewport.set_tool_pose(c.pose, c.engaged)
        effect = c.current_effect
        v = c.session.vertices
        self.viewport.show_effect_axis(effect.pivot, effect.axis,
                                       0.6 * float(np.linalg.norm(v.max(axis=0) - v.min(axis=0))))
        self._sync_widgets()
        self._dirty = True
        self._status(f"{c.effect_kind.capitalize()} about {self._effect_axis_name()}"
                     f"{' (upper half)' if c.effect_region == 'upper half' else ''}: release T to stop")

    def stop_effect(self) -> None:
        c = self.controller
        if self.viewport.axis_actor is not None:
            self.viewport.hide_effect_axis()
            self._dirty = True
        if c.applying_effect:
            c.effect_release()
            self._status(f"{c.effect_kind.capitalize()} done (Ctrl+Z undoes it)")

    def _effect_axis_name(self) -> str:
        c = self.controller
        if c.effect_axis != "auto":
            return c.effect_axis
        v = c.session.vertices
        return "xyz"[int(np.argmax(v.max(axis=0) - v.min(axis=0)))]

    def _show_notice(self) -> None:
        self._status(self.controller.notice, 8000)
        self.controller.notice = None

    def set_R(self, R: float) -> None:
        try:
            self.controller.set_R(R)
        except ValueError as exc:
            self._error("Field radius", str(exc))
        self._sync_widgets()

    def _r_moved(self, _value) -> None:
        self.r_label.setText(f"{self._slider_R():.3f}")
        if not self.r_slider.isSliderDown():   # keyboard / click on the groove / programmatic
            self.set_R(self._slider_R())

    def _r_released(self) -> None:
        self.set_R(self._slider_R())

    def set_falloff(self, name: str) -> None:
        try:
            self.controller.set_falloff(name)
        except ValueError as exc:
            self._error("Falloff", str(exc))
        self._sync_widgets()

    def set_remesh(self, on: bool) -> None:
        self.controller.set_remesh(on)
        self.detail_check.setEnabled(bool(on))
        self._status("Remeshing on" if on else "Remeshing off")

    def set_band_detail(self, on: bool) -> None:
        self.controller.set_band_detail(on)
        self._status("Fine detail under the tool on" if on else "Fine detail under the tool off")

    def reset(self) -> None:
        try:
            self.controller.reset()
        except (ValueError, OSError) as exc:
            self._error("Reset", str(exc))
        self._scene_replaced()
        self._status("Scene reset")

    def undo(self) -> None:
        if self.controller.undo():
            self._scene_replaced()
            self._status(f"Undone ({len(self.controller.undo_stack)} more)")
        else:
            self._status("Nothing to undo")

    def redo(self) -> None:
        if self.controller.redo():
            self._scene_replaced()
            self._status(f"Redone ({len(self.controller.redo_stack)} more)")
        else:
            self._status("Nothing to redo")

    def choose_target(self, name: str) -> None:
        QtWidgets.QApplication.setOverrideCursor(Qt.WaitCursor)
        try:
            self.controller.set_target(name)
        except Exception as exc:  # noqa: BLE001 - shown to the user, scene kept
            self._error("Target", f"Could not load target {name!r}:\n{exc}")
            self.target_combo.setCurrentText(self.controller.target_name)
            return
        finally:
            QtWidgets.QApplication.restoreOverrideCursor()
        self._scene_replaced(reset_camera=True)
        self._status(f"Target {name}: {self.controller.tris:,} triangles")

    # ------------------------------------------------------------------ tools
    def choose_tool(self, name: str, then=None) -> None:
        """Switch tool; mesh tools are built on a worker thread (busy cursor meanwhile)."""
        if self._job is not None:
            self._status("Still building the previous tool...")
            return
        if name == self.controller.tool.name:
            if then is not None:
                then()
            return
        if name == "sphere":
            self._tool_ready(make_tool("sphere", max_band=R_MAX), then)
            return
        QtWidgets.QApplication.setOverrideCursor(Qt.BusyCursor)
        self.tool_combo.setEnabled(False)
        for key in _DEMO_BUTTONS:
            self.buttons[key].setEnabled(False)
        self.statusBar().showMessage(f"Building the distance grid of {name} "
                                     "(first time a few seconds, then cached)...")
        self._job = (_Job(_make_tool_job, name, R_MAX), name, then)

    @property
    def busy(self) -> bool:
        return self._job is not None

    def _poll_job(self) -> None:
        future, name, then = self._job
        if not future.done():
            return
        self._job = None
        QtWidgets.QApplication.restoreOverrideCursor()
        self.tool_combo.setEnabled(True)
        for key in _DEMO_BUTTONS:
            self.buttons[key].setEnabled(True)
        self.statusBar().clearMessage()
        try:
            tool = future.result()
        except Exception as exc:  # noqa: BLE001
            self._error("Tool", f"Could not make tool {name!r}:\n{type(exc).__name__}: {exc}")
            self.tool_combo.setCurrentText(self.controller.tool.name)
            return
        self._tool_ready(tool, then)

    def _tool_ready(self, tool, then=None) -> None:
        try:
            self.controller.set_tool(tool)
        except ValueError as exc:
            self._error("Tool", str(exc))
            self.tool_combo.setCurrentText(self.controller.tool.name)
            return
        self.viewport.set_tool(tool, self.controller.pose, self.controller.engaged)
        self._sync_widgets()
        self._dirty = True
        self._status(f"Tool {tool.name}")
        if then is not None:
            then()

    def footprint_demo(self, tool: str | None = None) -> None:
        """Press a foot (or ``tool``) into the target under the tool and lift it, lifted.

        Turns fine detail under the tool on (when remeshing is on), so the
        toes print, and switches the field to the footprint scene's R and
        falloff (``curlsculpt.core.scenes.FOOTPRINT``).
        """
        name = tool or (self.controller.tool.name
                        if self.controller.tool.name in ("foot_left", "foot_right") else "foot_left")
        self._print_demo("footprint", name)

    def handprint_demo(self, tool: str | None = None) -> None:
        """Press the open hand (or ``tool``), palm down, into the target and lift it
        (``curlsculpt.core.scenes.HANDPRINT``; fine detail on, as for the footprint)."""
        self._print_demo("handprint", tool or "hand")

    def _print_demo(self, scene: str, tool: str) -> None:
        # The scene rides with the callback: a second demo asked for while
        # this tool still builds is refused and must not change it.
        self.choose_tool(tool, then=lambda: self._start_press(scene))

    def _start_press(self, scene: str) -> None:
        from curlsculpt.core.scenes import PRINT_SCENES, highest_under, press_stroke, surface_height
        settings = PRINT_SCENES[scene]
        self._demo_scene = scene
        if self.controller.remesh and not self.controller.band_detail:
            self.detail_check.setChecked(True)
        c = self.controller
        x, y = c.pose.position[:2]
        top = surface_height(c.session.vertices, c.session.faces, x, y)
        if not np.isfinite(top):
            x, y = 0.5 * (c.session.vertices.min(axis=0)[:2] + c.session.vertices.max(axis=0)[:2])
            top = surface_height(c.session.vertices, c.session.faces, x, y)
            if not np.isfinite(top):
                top = float(c.session.vertices[:, 2].max())
        # The print scene's field and depth (curlsculpt.core.scenes.FOOTPRINT, HANDPRINT):
        # with R = 0.1, the paper falloff and a third of the foot's height,
        # the toe tips fold the slab (92,299 intersecting pairs measured).
        c.set_field(settings["R"], settings["falloff"])
        depth = settings["depth"]
        # Start clear of whatever rises under the tool (an earlier print's rim).
        rim = max(0.0, highest_under(c.session.vertices, x, y, c.tool.sdf.bounding_radius) - top)
        stroke = press_stroke(c.tool, c.R, depth, settings["frames"], xy=(x, y), rim=rim)
        stroke = [(p.moved((0.0, 0.0, top)), e) for p, e in stroke]
        c.play_stroke(stroke)
        self._status(f"{self._demo_scene.capitalize()} demo: pressing {c.tool.name} {depth:.3f} deep, "
                     "lifting it lifted")

    # ------------------------------------------------------------------ files
    def load_target_dialog(self) -> None:
        path, _ = QtWidgets.QFileDialog.getOpenFileName(
            self, "Load target", os.getcwd(), "Meshes (*.obj *.ply *.stl *.off);;All files (*)")
        if path:
            self.load_target_file(path)

    def load_target_file(self, path: str) -> bool:
        QtWidgets.QApplication.setOverrideCursor(Qt.WaitCursor)
        try:
            self.controller.set_target(path, name=os.path.basename(path))
        except (ValueError, OSError, TypeError) as exc:
            QtWidgets.QApplication.restoreOverrideCursor()
            self._error("Load target", f"Could not use {path} as a target:\n{exc}")
            return False
        QtWidgets.QApplication.restoreOverrideCursor()
        self._scene_replaced(reset_camera=True)
        self._status(f"Loaded {path}: {self.controller.tris:,} triangles")
        return True

    def save_dialog(self) -> None:
        path, selected = QtWidgets.QFileDialog.getSaveFileName(
            self, "Save result", os.path.join(os.getcwd(), "sculpt.ply"),
            "PLY (*.ply);;OBJ (*.obj);;STL (*.stl)")
        if not path:
            return
        if not os.path.splitext(path)[1]:
            ext = {"OBJ": ".obj", "STL": ".stl"}.get((selected or "PLY")[:3], ".ply")
            path += ext
        self.save_result(path)

    def save_result(self, path: str) -> bool:
        from curlsculpt.core.geometry.io import save_mesh
        s = self.controller.session
        try:
            written = save_mesh(path, s.vertices, s.faces)
        except (ValueError, OSError, TypeError) as exc:
            self._error("Save result", f"Could not save {path}:\n{exc}")
            return False
        self._status(f"Saved {written} ({len(s.faces):,} triangles)")
        return True

    # ================================================================== timer
    def tick(self) -> None:
        """One frame: poll background work, step the engine, redraw what changed."""
        if self._closing:
            return
        if self._job is not None:
            self._poll_job()
        c = self.controller
        try:
            result = c.tick()
        except Exception as exc:  # noqa: BLE001 - never let the timer die
            c.stop_stroke()
            c.release_all()
            self._error("Sculpt step failed", f"{type(exc).__name__}: {exc}")
            self._sync_widgets()
            return
        if result.pose_changed:
            self.viewport.set_tool_pose(c.pose, result.stats.engaged if result.stats else c.engaged)
            self._dirty = True
        if result.mesh_changed:
            self.viewport.update_target(c.session.vertices, c.session.faces)
            self._shape_version += 1
            self._dirty = True
        if self.viewport.axis_actor is not None and not c.applying_effect:
            self.viewport.hide_effect_axis()     # released elsewhere (undo, engage, an error)
            self._dirty = True
        self._check_crossings()
        if c.notice:
            self._show_notice()
        elif result.stroke_finished:
            self._status(f"{self._demo_scene.capitalize()} done (Ctrl+Z undoes it)")
        remesher = c.session.remesher
        effect = c.effect_stroke
        if effect is not None and effect.capped and effect is not self._cap_reported:
            self._cap_reported = effect
            self._status(f"{effect.max_triangles:,} triangles reached: the effect no longer splits edges", 10000)
        if remesher is not None and remesher.capped and remesher is not self._cap_reported:
            self._cap_reported = remesher
            self._status(f"{remesher.max_triangles:,} triangles reached: edges are no longer split "
                         "(Reset or Undo to go on refining)", 10000)
        if remesher is not None and remesher.stopped_reason and remesher.stopped_reason is not self._stop_reported:
            self._stop_reported = remesher.stopped_reason
            self._status(remesher.stopped_reason[0].upper() + remesher.stopped_reason[1:]
                         + " (Undo or Reset to remesh again)", 10000)
        if result.stats is not None or result.stroke_finished:
            self._sync_widgets()
        if self._dirty:
            self._dirty = False
            self.viewport.render()
            self._render_times.append(time.perf_counter())
        self._update_labels()

    def _check_crossings(self) -> None:
        """Collect a finished self-intersection check; start one once a stroke is over."""
        c = self.controller
        done = self._crossings.poll()
        if done is not None and done[0] == self._shape_version:
            self._checked_version, self._crossing_count = done
            if self._crossing_count:
                self._status(f"The surface crosses itself ({self._crossing_count:,} pairs): "
                             "Ctrl+Z undoes the stroke", 12000)
            elif self._crossing_count is None:
                self._status("The self-intersection check failed; it is tried again after the next stroke")
        if (not c.engaged and not c.playing and not c.applying_effect and not self._crossings.busy
                and self._checked_version != self._shape_version):
            self._crossings.submit(self._shape_version, c.session.vertices, c.session.faces)

    @property
    def crossings(self) -> int | None:
        """Crossing triangle pairs of the current shape, None while unknown."""
        return self._crossing_count if self._checked_version == self._shape_version else None

    @property
    def fps(self) -> float:
        t = self._render_times
        if len(t) < 2 or time.perf_counter() - t[-1] > 0.5:
            return 0.0
        return (len(t) - 1) / (t[-1] - t[0])

    def _update_labels(self) -> None:
        c = self.controller
        st = c.last_stats
        lab = self.labels
        lab["state"].setText("ENGAGED" if c.engaged else "lifted")
        lab["state"].setStyleSheet("color: #e07020; font-weight: bold;" if c.engaged else "")
        lab["volume"].setText(f"volume {c.volume:.6f}")
        lab["drift"].setText(f"drift {c.drift_pct:+.4f} %")
        lab["tris"].setText(f"{c.tris:,} tris")
        n = self.crossings
        failed = n is None and self._checked_version == self._shape_version
        lab["crossings"].setText("crossings ?" if failed else "crossings ..." if n is None else
                                 ("no crossings" if n == 0 else f"{n:,} crossings"))
        lab["crossings"].setStyleSheet("color: #d02020; font-weight: bold;" if n else "")
        lab["engine"].setText(f"engine {st.engine_ms:.1f} ms" if st is not None else "engine - ms")
        fps = self.fps
        lab["fps"].setText(f"{fps:.0f} fps" if fps > 0 else "idle")

    # ================================================================== input
    def eventFilter(self, obj, event):  # noqa: N802 - Qt API
        if event.type() == QtCore.QEvent.Wheel and isinstance(obj, (QtWidgets.QComboBox, QtWidgets.QSlider)):
            bar = self.panel_scroll.verticalScrollBar()
            bar.setValue(bar.value() - event.angleDelta().y() // 2)
            return True
        if obj is self.viewport.widget:
            et = event.type()
            if et == QtCore.QEvent.KeyPress:
                return self._key_press(event)
            if et == QtCore.QEvent.KeyRelease:
                return self._key_release(event)
            if et == QtCore.QEvent.FocusOut:
                # The key releases go elsewhere now: stop what held keys do.
                self.stop_effect()
                self.controller.release_all()
                return False
            if et == QtCore.QEvent.MouseButtonPress:
                return self._mouse_press(event)
            if et == QtCore.QEvent.MouseMove and self._drag is not None:
                return self._mouse_move(event)
            if et == QtCore.QEvent.MouseButtonRelease and self._drag is not None:
                self._drag = None
                return True
            if et == QtCore.QEvent.Wheel and event.modifiers() & Qt.ControlModifier:
                steps = event.angleDelta().y() / 120.0
                c = self.controller
                c.set_goal_position(c.pose.position + [0.0, 0.0, 0.02 * steps])
                return True
            if et == QtCore.QEvent.MouseButtonRelease or et == QtCore.QEvent.MouseButtonDblClick:
                return False
        return super().eventFilter(obj, event)

    def _key_press(self, event) -> bool:
        key, mods = event.key(), event.modifiers()
        c = self.controller
        c.fine = bool(mods & Qt.ShiftModifier)
        if mods & Qt.ControlModifier:
            # Normally the window's QShortcuts take these before a key press is
            # delivered; this is the fallback when the window is not active
            # (no window manager, e.g. under bare Xvfb).
            action = {Qt.Key_Z: self.redo if mods & Qt.ShiftModifier else self.undo, Qt.Key_Y: self.redo,
                      Qt.Key_R: self.reset, Qt.Key_O: self.load_target_dialog,
                      Qt.Key_S: self.save_dialog}.get(key)
            if action is not None and not event.isAutoRepeat():
                action()
            return action is not None
        if event.isAutoRepeat():
            return True       # held keys are tracked from the first press to the release
        if key == Qt.Key_Space:
            self.toggle_engaged()
        elif key in _MOVE_KEYS:
            if not c.playing:
                self._sync_view_axes()
                c.key_down(_MOVE_KEYS[key])
        elif key == Qt.Key_Escape:
            c.stop_stroke()
            c.release_all()
            self._sync_widgets()
            self._dirty = True
        elif key == Qt.Key_F:
            self.footprint_demo()
        elif key == Qt.Key_H:
            self.handprint_demo()
        elif key == Qt.Key_T:
            self.start_effect(-1 if mods & Qt.ShiftModifier else 1)
        elif key == Qt.Key_M:
            self.sculpt_check.toggle()
        elif key == Qt.Key_D:
            self.detail_check.toggle()
        elif key == Qt.Key_Home:
            self.viewport.reset_camera()
            self._dirty = True
        # Every other key is swallowed too: VTK's own bindings (q/e quit,
        # w/s wireframe...) must not fire inside the app.
        return True

    def _key_release(self, event) -> bool:
        if event.isAutoRepeat():
            return True
        self.controller.fine = bool(event.modifiers() & Qt.ShiftModifier)
        key = event.key()
        if key in _MOVE_KEYS:
            self.controller.key_up(_MOVE_KEYS[key])
        elif key == Qt.Key_T:
            self.stop_effect()
        return True

    def _mouse_press(self, event) -> bool:
        if event.button() != Qt.LeftButton:
            return False
        mods = event.modifiers()
        if not (mods & Qt.ControlModifier or self.sculpt_check.isChecked()):
            return False
        pos = event.position()
        c = self.controller
        depth = bool(mods & Qt.ShiftModifier)
        start = c.pose.position.copy()
        self._drag = {"depth": depth, "y": pos.y(), "start": start,
                      "ppu": self.viewport.pixels_per_unit(start)}
        if not depth:
            self._drag_plane(pos.x(), pos.y())
        return True

    def _drag_plane(self, x, y) -> None:
        c = self.controller
        z = self._drag["start"][2]
        p = self.viewport.plane_point(x, y, z)
        if p is not None:
            c.set_goal_position([p[0], p[1], c.goal.position[2]])

    def _mouse_move(self, event) -> bool:
        pos = event.position()
        c = self.controller
        if self._drag["depth"]:
            dz = (self._drag["y"] - pos.y()) / self._drag["ppu"]
            g = c.goal.position
            c.set_goal_position([g[0], g[1], self._drag["start"][2] + dz])
        else:
            self._drag_plane(pos.x(), pos.y())
        return True

    # ================================================================== close
    def closeEvent(self, event):  # noqa: N802 - Qt API
        self._closing = True
        self.timer.stop()
        self._crossings.cancel()
        if QtWidgets.QApplication.overrideCursor() is not None and self._job is not None:
            QtWidgets.QApplication.restoreOverrideCursor()
        self.viewport.close()
        super().closeEvent(event)


def main(args=None) -> int:
    """Start the GUI on the default scene (sphere tool over the earth slab)."""
    if os.environ.get("QT_QPA_PLATFORM") == "offscreen":
        print("curlsculpt: QT_QPA_PLATFORM=offscreen renders an empty viewport; "
              "use a display or xvfb-run", file=sys.stderr)
    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication(sys.argv[:1])
    app.setApplicationName("CurlSculpt")
    try:
        window = MainWindow()
    except Exception as exc:  # noqa: BLE001
        QtWidgets.QMessageBox.critical(None, "CurlSculpt", f"Could not start:\n{type(exc).__name__}: {exc}")
        return 1
    window.show()
    window.viewport.widget.setFocus()
    return int(app.exec())


if __name__ == "__main__":
    sys.exit(main())
