"""The side panel of the window: its widgets, and their sync from the controller.

The panel scrolls, so the window fits a short screen (768 px).  Its widgets
never take the keyboard focus (the viewport keeps it), and a wheel over a
chooser or the R slider scrolls the panel instead of changing the setting:
a stray wheel over "Target" would load another target.  Every shortcut a widget
names comes from :mod:`curlsculpt.app.keymap`.
"""
from __future__ import annotations

from contextlib import contextmanager
from typing import TYPE_CHECKING, Protocol

import numpy as np
from PySide6 import QtCore, QtWidgets
from PySide6.QtCore import Qt

from curlsculpt.core.flow.effects import EFFECT_AXES, EFFECT_REGIONS, EFFECTS
from curlsculpt.core.scene_registry import names as scene_names
from curlsculpt.core.tool.library import TOOL_ALIASES, TOOLS, target_names
from curlsculpt.core.tool.spec import tool_size

from . import keymap
from .brush_actions import brush_text
from .controller import BRUSH_DEPTH_MAX, BRUSH_DEPTH_STEP, LAZY_MAX, LAZY_STEP, MODE_NAMES
from .controller import FALLOFF_NAMES, FIELD_NAMES, R_EDGE_FRACTION, R_MAX, R_MIN, R_STEP, R_refusal  # noqa: F401 - re-exported

if TYPE_CHECKING:
    from .controller import SculptController

TOOL_NAMES = ("sphere", "bunny", "foot_left", "foot_right", "fist", "hand", "pawn")


def resizable(name: str) -> bool:
    """Whether the panel's Size rebuilds tool ``name``: the library's tools (a file keeps its own size)."""
    return name == "sphere" or TOOL_ALIASES.get(name, name) in TOOLS
WIDTH = 250
def scale_text(c) -> str:
    """The scene's lengths for the panel: files carry no units, so scene units and the target's size."""
    vertices = c.base[0]
    size = float(np.linalg.norm(np.ptp(vertices, axis=0)))
    unit = "" if c.unit == 1.0 else f", defaults scaled by {c.unit:g}"
    return (f"Lengths in scene units (files carry none{unit}): target {size:.3g} across, "
            f"edges {c.base_length:.3g}; tool grid {float(c.tool.sdf.spacing):.3g}")


@contextmanager
def _quiet(widget):
    """Set ``widget`` from the program without its signals firing."""
    widget.blockSignals(True)
    try:
        yield widget
    finally:
        widget.blockSignals(False)


class PanelWindow(Protocol):
    """What :class:`Panel` needs of the window: the controller, and the actions its widgets call."""

    controller: SculptController

    def statusBar(self) -> QtWidgets.QStatusBar:  # noqa: N802 - Qt API
        """The window's status bar."""

    def _error(self, title: str, text: str) -> None:
        """Say what went wrong."""

    def trigger(self, action: str) -> None:
        """Run the action a button names (``curlsculpt.app.keymap``)."""

    def choose_target(self, name: str) -> None: ...

    def choose_tool(self, name: str, then=None) -> None: ...

    def set_engaged(self, on: bool) -> None: ...

    def set_R(self, R: float) -> None: ...  # noqa: N802 - R is the paper's name

    def set_falloff(self, name: str) -> None: ...

    def set_field_kind(self, name: str) -> None: ...

    def set_mode(self, name: str) -> None: ...

    def set_remesh(self, on: bool) -> None: ...

    def set_band_detail(self, on: bool) -> None: ...

    def set_tool_size(self, size: float) -> None: ...

    def set_brush_depth(self, depth: float) -> None: ...

    def set_brush_lazy(self, radius: float) -> None: ...

    def set_brush_normal(self, on: bool) -> None: ...


class Panel(QtWidgets.QScrollArea):
    """Scene, field, sculpt and effect settings, the action buttons and the key help.

    ``main`` is the window: the widgets call its actions (``main.set_R``,
    ``main.trigger("undo")``...; what it needs of it: :class:`PanelWindow`).  ``hints``
    lists each widget that names a shortcut with the action whose keys it names.
    """

    def __init__(self, main: PanelWindow):
        super().__init__(main)
        self.main = main
        self.hints: list[tuple[QtWidgets.QWidget, str]] = []
        self.buttons: dict[str, QtWidgets.QPushButton] = {}
        body = QtWidgets.QWidget(self)
        body.setFixedWidth(WIDTH)
        v = QtWidgets.QVBoxLayout(body)
        v.setContentsMargins(6, 6, 6, 6)
        for build in (self._scene_group, self._field_group, self._sculpt_group, self._effect_group):
            v.addWidget(build(body))
        v.addLayout(self._button_grid(body))
        v.addWidget(self._help_label(body))
        v.addStretch(1)
        for w in body.findChildren(QtWidgets.QWidget):
            w.setFocusPolicy(Qt.NoFocus)
        self.setWidget(body)
        self.setWidgetResizable(True)
        self.setHorizontalScrollBarPolicy(Qt.ScrollBarAlwaysOff)
        self.setFrameShape(QtWidgets.QFrame.NoFrame)
        self.setFocusPolicy(Qt.NoFocus)
        self.setFixedWidth(WIDTH + self.verticalScrollBar().sizeHint().width())
        for w in (body.findChildren(QtWidgets.QComboBox) + body.findChildren(QtWidgets.QSlider)
                  + body.findChildren(QtWidgets.QAbstractSpinBox)):
            w.installEventFilter(self)

    # ------------------------------------------------------------------ builders
    def _hinted(self, widget, *actions: str):
        self.hints.extend((widget, action) for action in actions)
        return widget

    def _combo(self, parent, items, tip: str, slot) -> QtWidgets.QComboBox:
        box = QtWidgets.QComboBox(parent)
        box.addItems(items)
        box.setToolTip(tip)
        if slot is not None:
            box.currentTextChanged.connect(slot)
        return box

    def _check(self, parent, text: str, tip: str, checked: bool, slot=None) -> QtWidgets.QCheckBox:
        box = QtWidgets.QCheckBox(text, parent)
        box.setChecked(checked)
        box.setToolTip(tip)
        if slot is not None:
            box.toggled.connect(slot)
        return box

    def _scene_group(self, parent) -> QtWidgets.QGroupBox:
        group = QtWidgets.QGroupBox("Scene", parent)
        form = QtWidgets.QFormLayout(group)
        self.tool_combo = self._combo(group, TOOL_NAMES, "Tool (deforming object). Mesh tools build a "
                                      "distance grid the first time (a few seconds, cached on disk).", None)
        self.tool_combo.activated.connect(lambda i: self.main.choose_tool(self.tool_combo.itemText(i)))
        form.addRow("Tool", self.tool_combo)
        self.size_spin = QtWidgets.QDoubleSpinBox(group)
        self.size_spin.setDecimals(4)
        self.size_spin.setRange(1e-6, 1e6)
        self.size_spin.setKeyboardTracking(False)
        self.size_spin.setToolTip("The tool's size in scene units: the sphere's radius, a mesh tool's longest "
                                  "side. A library tool starts at its library size scaled to the target; a new "
                                  "size rebuilds it (a mesh tool's grid on a worker thread).")
        self.size_spin.editingFinished.connect(lambda: self.main.set_tool_size(self.size_spin.value()))
        form.addRow("Size", self.size_spin)
        self.target_combo = self._combo(group, target_names(), "Target (the object being sculpted)", None)
        self.target_combo.activated.connect(lambda i: self.main.choose_target(self.target_combo.itemText(i)))
        form.addRow("Target", self.target_combo)
        return group

    def _field_group(self, parent) -> QtWidgets.QGroupBox:
        c = self.main.controller
        group = QtWidgets.QGroupBox("Field", parent)
        form = QtWidgets.QFormLayout(group)
        self.scale_label = QtWidgets.QLabel(group)
        self.scale_label.setWordWrap(True)
        self.scale_label.setToolTip("Every length here (R, the tool's size, the press depth) is in the "
                                    "target file's own units; a target far from the default slab's size "
                                    "scales the defaults by a power of ten")
        self._scale_of = None
        self._sized = (None, 0.0)          # (tool, its size): see _size_of
        self._show_scale(c)
        form.addRow(self.scale_label)
        row = QtWidgets.QHBoxLayout()
        self.r_slider = QtWidgets.QSlider(Qt.Horizontal, group)
        self.r_slider.setRange(0, round((R_MAX - R_MIN) / R_STEP))
        self.r_slider.setToolTip("Field band radius R (scene units, those of the target file): how far "
                                 "from the tool surface the target is dragged along straight ahead of "
                                 "the tool; with the lever field the band widens beside the tool, up to "
                                 "the second figure (3 R, at most what the tool's grid holds); refused, "
                                 "with the reason, below the tool's grid spacing or a quarter of the "
                                 "target's edges")
        self.r_label = QtWidgets.QLabel(group)
        self.r_label.setMinimumWidth(72)
        row.addWidget(self.r_slider, 1)
        row.addWidget(self.r_label)
        form.addRow("R", row)
        self.show_R(c.R)
        self.r_slider.valueChanged.connect(self._r_moved)
        self.r_slider.sliderReleased.connect(lambda: self._apply_R(self.slider_R()))
        self.falloff_combo = self._combo(group, FALLOFF_NAMES, "paper: w = (1 - d/R)^2;  smooth: C2 "
                                         "Wendland profile", self.main.set_falloff)
        form.addRow("Falloff", self.falloff_combo)
        self.field_combo = self._combo(group, FIELD_NAMES, "lever: the band is R thick ahead of the tool and "
                                       "widens beside it, where the displaced material slips past (up to 3 R), "
                                       "so strokes do not fold; paper: Zeng et al.'s band, R thick everywhere",
                                       None)
        self.field_combo.setCurrentText(c.field)
        self.field_combo.currentTextChanged.connect(self.main.set_field_kind)
        form.addRow("Band", self.field_combo)
        self.mode_combo = self._combo(group, MODE_NAMES, "carve: the field pushes the target ahead of the tool "
                                      "and never pulls it back behind, so a drag leaves a groove with the "
                                      "displaced material in its side ridges, and a tool lifted engaged leaves "
                                      "its print; paper: Zeng et al.'s field, which flows from the tool's front "
                                      "round to its back (the trail fills back in)", None)
        self.mode_combo.setCurrentText(c.mode)
        self.mode_combo.currentTextChanged.connect(self.main.set_mode)
        form.addRow("Mode", self.mode_combo)
        self.remesh_check = self._check(group, "Adaptive remeshing", "Split stretched edges / collapse short "
                                        "ones after each engaged frame", c.remesh, self._remesh_toggled)
        form.addRow(self.remesh_check)
        self.detail_check = self._hinted(self._check(
            group, "Fine detail under the tool", "Refine the target inside the tool's band down to the "
            "tool's own resolution, so small features (toes) print; more triangles "
            f"({keymap.hint('toggle_band_detail')})", c.band_detail, self.main.set_band_detail),
            "toggle_band_detail")
        form.addRow(self.detail_check)
        return group

    def _sculpt_group(self, parent) -> QtWidgets.QGroupBox:
        group = QtWidgets.QGroupBox("Sculpt", parent)
        sv = QtWidgets.QVBoxLayout(group)
        engage, sculpt = keymap.hint("toggle_engaged"), keymap.hint("toggle_sculpt_mode")
        self.engaged_check = self._hinted(self._check(
            group, f"Engaged, field on ({engage})", f"{engage}: engage / lift the tool. Lifted, it moves "
            "without deforming.", False, self.main.set_engaged), "toggle_engaged")
        sv.addWidget(self.engaged_check)
        self.sculpt_check = self._hinted(self._check(
            group, f"Sculpt mode ({sculpt})", f"{sculpt}: in Sculpt mode a left drag on the target is the "
            "surface brush (the press engages the tool at the set depth under the pointer, the drag strokes "
            "along the surface, the release lifts it); off the target, and with a right drag, the camera "
            "orbits. Ctrl + left drag moves the tool in its horizontal plane in either mode", False),
            "toggle_sculpt_mode")
        sv.addWidget(self.sculpt_check)
        sv.addLayout(self._brush_form(group))
        return group

    def _brush_form(self, group) -> QtWidgets.QFormLayout:
        """The surface brush's depth, push direction and lazy mouse, and the depth readout."""
        form = QtWidgets.QFormLayout()
        deeper, shallower = keymap.hint("brush_deeper"), keymap.hint("brush_shallower")
        self.depth_spin = self._hinted(self._spin(
            group, 3, f"How far the surface brush presses the tool below the surface under the pointer, in "
            f"scene units ({deeper} deeper, {shallower} shallower; Ctrl+wheel in sculpt mode). A stroke "
            "keeps this depth below the surface as it was when the stroke began", self.main.set_brush_depth),
            "brush_deeper", "brush_shallower")
        form.addRow("Depth", self.depth_spin)
        self.lazy_spin = self._spin(group, 3, "Lazy mouse (stroke spacing): the brush moves only once the "
                                    "pointer is this far ahead, and trails it by as much, so a shaky hand "
                                    "makes a smooth stroke (scene units; 0: off)", self.main.set_brush_lazy)
        form.addRow("Lazy radius", self.lazy_spin)
        normal = keymap.hint("toggle_brush_normal")
        self.normal_check = self._hinted(self._check(
            group, f"Along the surface normal ({normal})", f"{normal}: the brush pushes the tool along the "
            "surface normal under the pointer (averaged along the stroke); off, straight down with the tool "
            "upright", True, self.main.set_brush_normal), "toggle_brush_normal")
        form.addRow(self.normal_check)
        self.brush_label = QtWidgets.QLabel(group)
        self.brush_label.setToolTip("The surface brush's depth and push direction; while a stroke presses in, "
                                    "how deep the tool is now")
        form.addRow(self.brush_label)
        self._status_tip = self.brush_label.toolTip() + f" ({deeper} / {shallower}, {normal})"
        self._brush_status = None
        return form

    @property
    def brush_status(self) -> QtWidgets.QLabel:
        """The depth readout in the window's status bar (made there at the first sync: the window
        builds its status bar after the panel)."""
        bar = self.main.statusBar()
        if self._brush_status is None or self._brush_status.parent() is not bar:
            self._brush_status = QtWidgets.QLabel(bar)
            self._brush_status.setMinimumWidth(150)
            self._brush_status.setToolTip(self._status_tip)
            self._brush_status.setText(self.brush_label.text())
            bar.addPermanentWidget(self._brush_status)
        return self._brush_status

    def _spin(self, parent, decimals: int, tip: str, slot) -> QtWidgets.QDoubleSpinBox:
        box = QtWidgets.QDoubleSpinBox(parent)
        box.setDecimals(decimals)
        box.setKeyboardTracking(False)
        box.setToolTip(tip)
        box.valueChanged.connect(slot)
        return box

    def _effect_group(self, parent) -> QtWidgets.QGroupBox:
        hold, reverse = keymap.hint("effect"), keymap.hint("effect_reverse")
        group = self._hinted(QtWidgets.QGroupBox(f"Effect (hold {hold})", parent), "effect")
        form = QtWidgets.QFormLayout(group)

        def chooser(label, items, tip, choose):
            box = self._combo(group, items, tip, lambda t: self.main.controller.set_effect(**{choose: t}))
            form.addRow(label, box)
            return box
        self.effect_combo = self._hinted(chooser(
            "Effect", EFFECTS, f"Global effect (paper section 3.3) while {hold} is held, {reverse} the "
            "other way: twist turns each slice by its height along the axis, bend (the Tai Chi swirl) "
            "by the square of its distance from the centre, rotate turns the region rigidly. "
            "Volume-preserving.", "kind"), "effect", "effect_reverse")
        self.axis_combo = chooser("Axis", EFFECT_AXES, "Axis of the effect, through the centre of the "
                                  "target's bounding box (auto: its longest side)", "axis")
        self.region_combo = chooser("Region", EFFECT_REGIONS, "whole: the whole target; upper half: only "
                                    "beyond the centre along the axis, fading out below it", "region")
        return group

    def _button(self, parent, name: str, text: str, action: str) -> QtWidgets.QPushButton:
        b = self._hinted(QtWidgets.QPushButton(text, parent), action)
        b.setToolTip(keymap.tooltip(action))
        b.clicked.connect(lambda: self.main.trigger(action))
        self.buttons[name] = b
        return b

    def _button_grid(self, parent) -> QtWidgets.QGridLayout:
        rows = [[("undo", "Undo", "undo"), ("redo", "Redo", "redo")],
                [(scene, f"{scene.capitalize()} demo", f"{scene}_demo") for scene in scene_names("print")],
                [("load", "Load target...", "load_target_dialog"), ("save", "Save result...", "save_dialog")]]
        grid = QtWidgets.QGridLayout()
        for r, row in enumerate(rows):
            for col, spec in enumerate(row):
                grid.addWidget(self._button(parent, *spec), r, col)
        grid.addWidget(self._button(parent, "reset", "Reset", "reset"), len(rows), 0, 1, 2)
        return grid

    def _help_label(self, parent) -> QtWidgets.QLabel:
        label = QtWidgets.QLabel(keymap.help_html(), parent)
        label.setWordWrap(True)
        label.setTextFormat(Qt.RichText)
        return label

    # ------------------------------------------------------------------ events
    def _r_moved(self, _value) -> None:
        self.r_label.setText(f"{self.slider_R():.3g}")
        if not self.r_slider.isSliderDown():   # keyboard / click on the groove / programmatic
            self._apply_R(self.slider_R())

    def _apply_R(self, R: float) -> None:  # noqa: N802
        """Set R from the slider, or refuse it with the reason (:func:`R_refusal`) and show R as it was."""
        c = self.main.controller
        why = R_refusal(c, R)
        if why is None:
            self.main.set_R(R)
            return
        with _quiet(self.r_slider):
            self.show_R(c.R)
        self.main._error("Field radius", why)        # the controller would refuse it too

    def _remesh_toggled(self, on: bool) -> None:
        self.main.set_remesh(on)
        self.detail_check.setEnabled(bool(on))

    def eventFilter(self, obj, event):  # noqa: N802 - Qt API
        """A wheel over a chooser, the R slider or a number field scrolls the panel instead."""
        if event.type() == QtCore.QEvent.Wheel and isinstance(obj, (QtWidgets.QComboBox, QtWidgets.QSlider,
                                                                    QtWidgets.QAbstractSpinBox)):
            bar = self.verticalScrollBar()
            bar.setValue(bar.value() - event.angleDelta().y() // 2)
            return True
        return super().eventFilter(obj, event)

    # ------------------------------------------------------------------ state
    @property
    def demo_buttons(self) -> list[QtWidgets.QPushButton]:
        return [self.buttons[scene] for scene in scene_names("print")]

    @property
    def sculpt_mode(self) -> bool:
        """Sculpt mode: a left drag moves the tool (not the camera)."""
        return self.sculpt_check.isChecked()

    def slider_R(self) -> float:
        """The R the slider shows, in the scene's units (``SculptController.R_range``)."""
        lo, _, step = self.main.controller.R_range
        return float(f"{lo + self.r_slider.value() * step:.6g}")

    def show_R(self, R: float) -> None:
        c = self.main.controller
        lo, _, step = c.R_range
        self.r_slider.setValue(round((R - lo) / step))
        widest = c.band_max
        self.r_label.setText(f"{R:.3g}" if widest <= R else f"{R:.3g}-{widest:.2g}")

    def _show_scale(self, c) -> None:
        """The scale line (:func:`scale_text`), recomputed only when the target, the tool or the unit changed."""
        key = (id(c.base), float(c.tool.sdf.spacing), c.unit)
        if self._scale_of != key:
            self._scale_of = key
            self.scale_label.setText(scale_text(c))

    def _sync_brush(self, c) -> None:
        """The brush's widgets and readouts from controller ``c`` (ranges in its units)."""
        s = c.brush_settings
        for spin, value, top, step in ((self.depth_spin, s.depth, BRUSH_DEPTH_MAX, BRUSH_DEPTH_STEP),
                                       (self.lazy_spin, s.lazy_radius, LAZY_MAX, LAZY_STEP)):
            with _quiet(spin):
                spin.setDecimals(max(3, 3 - int(np.floor(np.log10(c.unit)))))
                spin.setRange(0.0, top * c.unit)
                spin.setSingleStep(step * c.unit)
                spin.setValue(value)
        if self.normal_check.isChecked() != s.along_normal:
            with _quiet(self.normal_check):
                self.normal_check.setChecked(s.along_normal)
        text = brush_text(c)
        if self.brush_label.text() != text or self.brush_status.text() != text:
            self.brush_label.setText(text)
            self.brush_status.setText(text)

    def set_building(self, on: bool) -> None:
        """While a tool's grid is built: no other tool, no demo (it would switch tools)."""
        for w in [self.tool_combo, self.size_spin, *self.demo_buttons]:
            w.setEnabled(not on)

    def _size_of(self, tool) -> float:
        """:func:`tool_size` of ``tool``, kept for the tool last asked about (sync runs every frame,
        and the size is a pass over the tool's vertices: 1.5 ms for the subdivided foot)."""
        if self._sized[0] is not tool:
            self._sized = (tool, tool_size(tool))
        return self._sized[1]

    def sync(self, c) -> None:
        """Show the state of the controller ``c`` (no widget signals fire)."""
        for w, value in ((self.engaged_check, c.engaged), (self.detail_check, c.band_detail)):
            if w.isChecked() != value:
                with _quiet(w):
                    w.setChecked(value)
        with _quiet(self.falloff_combo):
            self.falloff_combo.setCurrentText(c.falloff)
        with _quiet(self.field_combo):
            self.field_combo.setCurrentText(c.field)
        with _quiet(self.mode_combo):
            self.mode_combo.setCurrentText(c.mode)
        with _quiet(self.r_slider):
            self.show_R(c.R)
        self._sync_brush(c)
        self._show_scale(c)
        self.tool_combo.setCurrentText(c.tool.name)
        with _quiet(self.size_spin):
            self.size_spin.setSingleStep(0.01 * c.unit)
            self.size_spin.setValue(self._size_of(c.tool))
        self.size_spin.setEnabled(resizable(c.tool.name))
        if self.target_combo.findText(c.target_name) < 0:
            self.target_combo.addItem(c.target_name)      # a loaded file
        self.target_combo.setCurrentText(c.target_name)
