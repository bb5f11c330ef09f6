"""CurlSculpt main window: the viewport, the side panel, the status bar and the timer.

All sculpt state lives in the controller (:mod:`curlsculpt.app.controller`, no Qt):
the window runs the actions that the panel (:mod:`curlsculpt.app.panel`) and the keys
and mouse (:mod:`curlsculpt.app.input`, with the shortcuts of :mod:`curlsculpt.app.keymap`) ask
for, steps the controller from a 16 ms timer and shows what it did.
"""
from __future__ import annotations

import gc
import os
import sys
import time
from collections import deque
from typing import NamedTuple

from PySide6 import QtCore, QtGui, QtWidgets
from PySide6.QtCore import Qt

from curlsculpt.core.scene_registry import names as scene_names
from curlsculpt.core.tool.scale import KEPT, ToolScale, fit_tool_file, is_tool_file, target_extent
from curlsculpt.core.tool.spec import ToolSpec, make_tool

from . import keymap, settings
from .brush_actions import BrushActions
from .checker import IntersectionCheck
from .controller import R_MAX, TOOL_BAND, SculptController
from .figure_demos import FigureDemos, FigureResult
from .files import FileActions, LoadTarget
from .input import InputHandler
from .jobs import Job
from .warmup import warm_up
from .menus import build_menus
from .panel import Panel
from .recording import RecordingActions
from .status_bar import ElidingStatusBar
from .tool_actions import ToolActions, tool_for_the_window
from .view_actions import ViewActions
from .viewport import Viewport

TICK_MS = 16
#: The window says the kernels are still compiling when its warm-up (app/warmup.py) runs longer than
#: this (seconds); from a filled cache it takes about 2 s.
WARM_UP_NOTICE_S = 4.0
#: Short enough for the status bar beside its labels at the window's size ("curlsculpt precompile" does it
#: ahead: docs/cli.md).
WARM_UP_NOTICE = "Compiling the sculpting kernels (first start after an install): strokes may wait"

#: A pause longer than this between one render and the next tick that draws makes that tick's
#: frame the first of a new run: its time is its own tick's, not the pause (seconds).
FPS_GAP_S = 0.25
#: The frame-rate label reads "idle" once nothing has been drawn for this long (seconds).
FPS_IDLE_S = 0.5
#: The frame rate counts the frames drawn over this long before the last (seconds).
FPS_WINDOW_S = 1.0

#: The status bar's permanent labels, each with a text as wide as it usually reads: its
#: minimum width, so that the labels keep still as their figures change (and leave the
#: message the rest; they grow for wider texts).
STATUS_LABELS = (("state", "ENGAGED"), ("volume", "volume 0.000000"), ("drift", "drift +0.0000 %"),
                 ("tris", "000,000 tris"), ("crossings", "no crossings"), ("engine", "engine 00.0 ms"),
                 ("fps", "0.0 s per frame"))


def start_hint() -> str:
    """The status line the window opens with: how to engage, move the tool, and find every key.

    Short enough to show whole at the window's default size (1200 x 760);
    narrower, the status bar elides it and shows it whole in a tooltip
    (:class:`curlsculpt.app.status_bar.ElidingStatusBar`).
    """
    return (f"{keymap.key('toggle_engaged')} engages the tool; Ctrl+left drag moves it "
            f"({keymap.key('toggle_sculpt_mode')}: sculpt mode); {keymap.key('show_shortcuts')}: all keys")


def print_demo_message(scene: str, tool: str, depth: float) -> str:
    """The status line while a print demo plays: what it presses, how deep, and that the print stays."""
    return (f"{scene.capitalize()} demo: pressing {tool} {depth:.3f} deep, then lifting it with the "
            "field off (the print stays)")


class FittedTool(NamedTuple):
    """A tool built for the scene, and what the scale check did to it (``curlsculpt.core.tool.scale``)."""

    tool: ToolSpec
    scaled: ToolScale


def _make_tool_job(name: str, size: float | None, max_band: float, unit: float = 1.0,
                   extent: float | None = None) -> FittedTool:
    """Build tool ``name`` (on a worker thread); a mesh file built at no given ``size`` is first
    brought to the target's scale when it is more than ten times off (:func:`fit_tool_file`:
    the target's ``unit`` and its longest side ``extent``)."""
    scaled = fit_tool_file(name, unit, extent) if size is None and extent is not None else KEPT
    return FittedTool(tool_for_the_window(make_tool(name, size=size if scaled.size is None else scaled.size,
                                                    max_band=max_band)), scaled)


def _tool_message(tool: ToolSpec, scaled: ToolScale | None) -> str:
    """The status line when a tool is ready: its name, or what the scale check did."""
    if scaled is None or scaled.message is None:
        return f"Tool {tool.name}"
    return f"{scaled.message[0].upper()}{scaled.message[1:]}"


class MainWindow(FileActions, ViewActions, ToolActions, RecordingActions, FigureDemos, BrushActions,
                 QtWidgets.QMainWindow):
    """The CurlSculpt window.  ``self.controller`` holds all sculpt state."""

    def __init__(self, tool: str = "sphere", target: str = "slab", parent=None):
        super().__init__(parent)
        self.setWindowTitle("CurlSculpt")
        self.resize(1200, 760)
        # A tool file is built once the target's scale is known (the scale check).
        self.controller = SculptController(make_tool("sphere" if is_tool_file(tool) else tool, max_band=TOOL_BAND),
                                           target=target)
        scaled = self._first_tool_file(tool) if is_tool_file(tool) else KEPT
        self._job = None            # (future, name, then) of a tool being built
        #: (end, seconds it took) of the frames drawn lately (:attr:`fps`).
        self._frame_times: deque[tuple[float, float]] = deque(maxlen=120)
        self.frames_drawn = 0
        self._closing = False
        self._demo_scene = "footprint"  # the print scene of the stroke playing (or played last)
        # Self-intersection check after each stroke, in a worker process:
        # the shape's version goes up whenever the target changes.
        self._crossings = IntersectionCheck()
        self._shape_version = 0
        self._checked_version = -1
        self._crossing_count: int | None = None     # None after a failed check

        self.settings = settings.app_settings()
        #: Ask before closing with unsaved changes (the tests' windows turn it off).
        self.confirm_close = True
        #: Errors go to stderr instead of a dialog (``curlsculpt gui --screenshot``, scripted runs).
        self.errors_to_stderr = False
        self._saved_shape = 0           # the shape version last saved or loaded
        self._autosaved_shape = 0

        self.viewport = Viewport(self)
        self.panel = Panel(self)
        central = QtWidgets.QWidget(self)
        layout = QtWidgets.QHBoxLayout(central)
        layout.setContentsMargins(4, 4, 4, 4)
        layout.addWidget(self.panel)
        layout.addWidget(self.viewport.widget, 1)
        self.setCentralWidget(central)
        self.setStatusBar(ElidingStatusBar(self))
        self._build_status()
        self.input = InputHandler(self)
        self.menu_actions = build_menus(self)
        # pyvistaqt's own drop handler adds a dropped file as an extra actor
        # that no reset removes; drops go to the window instead.
        self.viewport.widget.setAcceptDrops(False)
        self.setAcceptDrops(True)

        self.viewport.widget.setFocusPolicy(Qt.StrongFocus)
        self.viewport.set_tool(self.controller.tool, self.controller.pose, False)
        self.viewport.set_target(self.controller.session.vertices, self.controller.session.faces)
        self._show_band()
        self._sync_widgets()
        self.sync_view_axes()
        self._dirty = True

        self.timer = QtCore.QTimer(self)
        self.timer.setInterval(TICK_MS)
        self.timer.timeout.connect(self.tick)
        self.timer.start()
        # The first stroke's kernels loaded on a thread now, not in its first frames (app/warmup.py).
        self._warm_up = Job(warm_up)
        self._warm_up_started = time.perf_counter()
        self._warm_up_noticed = False
        self.autosave_timer = QtCore.QTimer(self)
        self.autosave_timer.setInterval(int(settings.AUTOSAVE_S * 1000))
        self.autosave_timer.timeout.connect(self.autosave)
        self.autosave_timer.start()
        self.viewport.widget.setFocus()
        self._status(start_hint() if scaled.message is None else _tool_message(self.controller.tool, scaled),
                     20000)

    def _first_tool_file(self, path: str) -> ToolScale:
        """Build the tool file the window opens with at the target's scale; what the scale check did."""
        c = self.controller
        scaled = fit_tool_file(path, c.unit, target_extent(c.session.vertices))
        c.set_tool(make_tool(path, size=scaled.size, max_band=TOOL_BAND * c.unit))
        return scaled

    def _build_status(self) -> None:
        bar = self.statusBar()
        # Shown while a tool's grid builds or a large file loads (off the GUI thread).
        self.progress = QtWidgets.QProgressBar(bar)
        self.progress.setRange(0, 0)               # busy: the builds report no fraction
        self.progress.setMaximumWidth(160)
        self.progress.setTextVisible(False)
        self.cancel_button = QtWidgets.QPushButton("Cancel", bar)
        self.cancel_button.setToolTip("Stop waiting: the result of the build or load is thrown away")
        self.cancel_button.clicked.connect(self.cancel_job)
        bar.addPermanentWidget(self.progress)
        bar.addPermanentWidget(self.cancel_button)
        self.progress.hide()
        self.cancel_button.hide()
        self.labels = {}
        for key, sample in STATUS_LABELS:
            lab = QtWidgets.QLabel(bar)
            font = lab.font()
            font.setBold(key == "state")                 # ENGAGED is bold
            lab.setMinimumWidth(QtGui.QFontMetrics(font).horizontalAdvance(sample) + 4)
            bar.addPermanentWidget(lab)
            self.labels[key] = lab
        self.labels["crossings"].setToolTip(
            "Triangle pairs of the target that cross each other, checked with exact predicates after "
            "each stroke (the tool lifted).\nThe flow itself never crosses the surface, but pressed much "
            "deeper than R it squeezes the surface into folds thinner than its triangles, whose flat "
            f"faces then cross. {keymap.key('undo')} undoes the stroke.")
        self._update_labels()

    # ================================================================== helpers
    def _error(self, title: str, text: str) -> None:
        if self.errors_to_stderr:              # a scripted run: no dialog waits for a click
            print(f"curlsculpt gui: {title}: {text}", file=sys.stderr)
            return
        QtWidgets.QMessageBox.warning(self, title, text)

    def _status(self, text: str, ms: int = 4000) -> None:
        self.statusBar().showMessage(text, ms)

    def _scene_replaced(self, reset_camera: bool = False, in_place: bool = False) -> None:
        """Show the controller's shape: a new target, or ``in_place`` the same one changed (undo, redo:
        only what changed is prepared and uploaded again)."""
        c = self.controller
        self.viewport.set_tool_pose(c.pose, c.engaged)
        if in_place:
            self.viewport.update_target(c.session.vertices, c.session.faces)
        else:
            self.viewport.set_target(c.session.vertices, c.session.faces, reset_camera=reset_camera)
        self._show_contact()
        self._shape_version += 1
        self._sync_widgets()
        self._dirty = True

    def _sync_widgets(self) -> None:
        self.panel.sync(self.controller)
        self._sync_parked()
        self._sync_mirror()

    def sync_view_axes(self) -> None:
        """Give the controller the camera's horizontal axes (for the arrow keys)."""
        self.controller.set_view_axes(*self.viewport.horizontal_axes())

    def _show_notice(self) -> None:
        self._status(self.controller.notice, 8000)
        self.controller.notice = None

    # ================================================================== actions
    def trigger(self, action: str) -> None:
        """Run the action a shortcut or button names (``curlsculpt.app.keymap``)."""
        getattr(self, action)()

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

    def stop_stroke(self) -> None:
        """Stop a playing stroke and whatever held keys do; the tool is lifted."""
        playing = self.controller.playing
        self.controller.stop_stroke()
        self.controller.release_all()
        self._sync_widgets()
        self._dirty = True
        self._status(f"{self._demo_scene.capitalize()} demo stopped; the tool is lifted" if playing
                     else "Stopped; the tool is lifted", 6000)

    def toggle_sculpt_mode(self) -> None:
        self.panel.sculpt_check.toggle()

    def toggle_band_detail(self) -> None:
        self.panel.detail_check.toggle()

    # ------------------------------------------------------------------ view

    def start_effect(self, direction: int) -> None:
        """Apply the chosen effect (its key held; ``direction`` -1: the other way) until :meth:`stop_effect`."""
        c = self.controller
        if self.busy:
            self._status("Wait for the tool's distance grid to be built")
            return
        if c.playing:
            self._status(f"Wait for the playing stroke to end ({keymap.key('stop_stroke')} stops it)")
            return
        try:
            c.effect_key(direction)
        except ValueError as exc:           # the shape cannot start a session
            self._error("Effect", str(exc))
            return
        self.viewport.set_tool_pose(c.pose, c.engaged)
        self.viewport.show_effect_axis(*c.effect_axis_line())
        self._sync_widgets()
        self._dirty = True
        region = " (upper half)" if c.effect_region == "upper half" else ""
        self._status(f"{c.effect_kind.capitalize()} about {c.effect_axis_name}{region}: "
                     f"release {keymap.key('effect')} to stop")

    def stop_effect(self) -> None:
        c = self.controller
        if self.viewport.axis_actor is not None:
            self.viewport.hide_effect_axis()
            self._dirty = True
        if c.applying_effect:
            c.effect_release()
            self._status(f"{c.effect_kind.capitalize()} done ({keymap.key('undo')} undoes it)")

    def set_R(self, R: float) -> None:  # noqa: N802
        self._set_field("Field radius", self.controller.set_R, R)
        self._show_band()

    def set_falloff(self, name: str) -> None:
        self._set_field("Falloff", self.controller.set_falloff, name)

    def set_field_kind(self, name: str) -> None:
        self._set_field("Band", self.controller.set_field_kind, name)

    def _set_field(self, title: str, setter, value) -> None:
        """A field setting from the panel: a refused value is a message, and the
        panel shows what holds."""
        try:
            setter(value)
        except ValueError as exc:
            self._error(title, str(exc))
        self._sync_widgets()

    def set_remesh(self, on: bool) -> None:
        self.controller.set_remesh(on)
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
        history = self.controller.history
        self._history(history.undo, history.undo_stack, "undo", "Undone")

    def redo(self) -> None:
        history = self.controller.history
        self._history(history.redo, history.redo_stack, "redo", "Redone")

    def _history(self, step, left: list, name: str, done: str) -> None:
        """Undo or redo (``step``, the controller's), and what it did (``left``: the steps still there)."""
        if step():
            self._scene_replaced(in_place=True)
            self._status(f"{done} ({len(left)} more)")
        else:
            self._status(f"Nothing to {name}")

    def choose_target(self, name: str) -> None:
        QtWidgets.QApplication.setOverrideCursor(Qt.WaitCursor)
        try:
            self.controller.set_target(name)
        except Exception as exc:  # noqa: BLE001 - shown to the user, scene kept
            self._error("Target", f"Could not load target {name!r}:\n{exc}")
            self.panel.target_combo.setCurrentText(self.controller.target_name)
            return
        finally:
            QtWidgets.QApplication.restoreOverrideCursor()
        self._saved_shape = self._shape_version + 1        # as loaded: nothing to save yet
        self._scene_replaced(reset_camera=True)
        self._status(f"Target {name}: {self.controller.tris:,} triangles")
        self._follow_unit()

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
        c = self.controller
        if name == "sphere":
            self._tool_ready(make_tool("sphere", size=c.library_size("sphere"), max_band=TOOL_BAND * c.unit), then)
            return
        self._start_job(Job(_make_tool_job, name, c.library_size(name), TOOL_BAND * c.unit, c.unit,
                            target_extent(c.session.vertices)), name, then,
                        f"Building the distance grid of {os.path.basename(name)} "
                        "(first time a few seconds, then cached)...")

    def _start_job(self, job, name, then, message: str) -> None:
        QtWidgets.QApplication.setOverrideCursor(Qt.BusyCursor)
        self.panel.set_building(True)
        self.progress.show()
        self.cancel_button.show()
        self.statusBar().showMessage(message)
        self._job = (job, name, then)

    def _end_job(self) -> None:
        self._job = None
        QtWidgets.QApplication.restoreOverrideCursor()
        self.panel.set_building(False)
        self.progress.hide()
        self.cancel_button.hide()
        self.statusBar().clearMessage()

    def cancel_job(self) -> None:
        """Stop waiting for the tool build or file load running now; its result is dropped."""
        if self._job is None:
            return
        name = self._job[1]
        self._end_job()
        self.panel.tool_combo.setCurrentText(self.controller.tool.name)
        self._status(f"Cancelled: {os.path.basename(str(name))}")

    @property
    def busy(self) -> bool:
        return self._job is not None

    def _poll_job(self) -> None:
        future, name, then = self._job
        if not future.done():
            return
        self._end_job()
        if isinstance(then, (LoadTarget, FigureResult)):
            then(self, future)
            return
        try:
            built = future.result()
        except Exception as exc:  # noqa: BLE001
            self._error("Tool", f"Could not make tool {name!r}:\n{type(exc).__name__}: {exc}")
            self.panel.tool_combo.setCurrentText(self.controller.tool.name)
            return
        if isinstance(built, FittedTool):
            self._tool_ready(built.tool, then, built.scaled)
        else:
            self._tool_ready(built, then)

    def _tool_ready(self, tool, then=None, scaled: ToolScale | None = None) -> None:
        """Use ``tool`` (built); ``scaled``: what the scale check did to a tool file, said in the status bar."""
        try:
            self.controller.set_tool(tool)
        except ValueError as exc:
            self._error("Tool", str(exc))
            self.panel.tool_combo.setCurrentText(self.controller.tool.name)
            return
        self.viewport.set_tool(tool, self.controller.pose, self.controller.engaged)
        self._show_band()
        self._sync_widgets()
        self._dirty = True
        self._status(_tool_message(tool, scaled), 4000 if scaled is None or scaled.message is None else 15000)
        if then is not None:
            then()

    # ------------------------------------------------------------------ demos
    def footprint_demo(self, tool: str | None = None) -> None:
        """Press a foot (or ``tool``) into the target under the tool and lift it, lifted
        (``curlsculpt.core.scenes.FOOTPRINT``; see ``SculptController.start_print``)."""
        self.print_demo("footprint", tool)

    def handprint_demo(self, tool: str | None = None) -> None:
        """Press the open hand (or ``tool``), palm down, into the target and lift it
        (``curlsculpt.core.scenes.HANDPRINT``)."""
        self.print_demo("handprint", tool)

    def print_demo(self, scene: str, tool: str | None = None) -> None:
        """Play a print scene (``curlsculpt.core.scene_registry``, kind ``print``) with its tool (or ``tool``)."""
        # The scene rides with the callback: a second demo asked for while
        # this tool still builds is refused and must not change it.
        tool = tool or self.controller.print_tool(scene)
        self.choose_tool(tool, then=lambda: self._start_print(scene))

    def _start_print(self, scene: str) -> None:
        c = self.controller
        self._demo_scene = scene
        depth = c.start_print(scene)
        self._sync_widgets()
        self._status(print_demo_message(scene, c.tool.name, depth))

    # ------------------------------------------------------------------ files

    # ------------------------------------------------------------------ drops

    # ================================================================== timer
    def tick(self) -> None:
        """One frame: poll background work, step the engine, redraw what changed.

        The live crossing check is held from here to the draw
        (:meth:`LiveCrossingCheck.hold`): it runs while the frame is drawn
        and between frames, never beside the engine.
        """
        if self._closing:
            return
        live = self.controller.live_check
        live.hold()
        try:
            self._tick()
        finally:
            live.release()

    def _tick(self) -> None:
        start = time.perf_counter()
        if self._job is not None:
            self._poll_job()
        if self._warm_up is not None:
            self._poll_warm_up(start)
        self.scene_before_tick()
        result = self._step()
        self.scene_after_tick(result)
        if result is None:
            return
        self._show(result)
        if result.pose_changed or result.mesh_changed:
            self._show_contact()
        self._check_crossings()
        self._report(result)
        if result.stats is not None or result.stroke_finished:
            self._sync_widgets()
        if self._dirty:
            self._dirty = False
            self.controller.live_check.release()
            self.viewport.render()
            self._frame_drawn(start, time.perf_counter())
            self.frames_drawn += 1
        self._update_labels()

    def _poll_warm_up(self, now: float) -> None:
        """Say so while the first stroke's kernels are still loading after ``WARM_UP_NOTICE_S`` (a cache
        left cold: the install did not run ``curlsculpt precompile``, app/precompile.py), and when they are
        in.  Neither replaces a message of the user's own doing: only the start hint, or the notice itself."""
        bar = self.statusBar()
        if self._warm_up.done():
            if self._warm_up_noticed and bar.currentMessage() == WARM_UP_NOTICE:
                self._status(f"Sculpting kernels ready ({now - self._warm_up_started:.0f} s)")
            self._warm_up = None
        elif not self._warm_up_noticed and now - self._warm_up_started > WARM_UP_NOTICE_S:
            self._warm_up_noticed = True
            if bar.currentMessage() in ("", start_hint()):
                self._status(WARM_UP_NOTICE, 0)

    def _step(self):
        """The controller's tick (None after an error, which lifts the tool and is shown)."""
        c = self.controller
        try:
            return c.tick()
        except Exception as exc:  # noqa: BLE001 - never let the timer die
            c.stop_stroke()
            c.release_all()
            self._error("Sculpt step failed", f"{type(exc).__name__}: {exc}")
            self._sync_widgets()
            return None

    def _show(self, result) -> None:
        """Hand what a tick changed to the viewport."""
        c = self.controller
        if result.pose_changed:
            engaged = result.stats.engaged if result.stats else c.engaged
            self.viewport.set_tool_pose(c.pose, engaged)
            if c.mirror:
                self.viewport.set_mirror_pose(c.mirrored_pose(c.pose), engaged)
            self._dirty = True
        if result.mesh_changed:           # the shape as it is: a stroke the engine stopped has its backstop out
            s = c.session_now
            self.viewport.update_target(s.vertices, s.faces)
            self._shape_version += 1
            self._dirty = True
        if self.viewport.axis_actor is not None and not c.applying_effect:
            self.viewport.hide_effect_axis()     # released elsewhere (undo, engage, an error)
            self._dirty = True

    def _report(self, result) -> None:
        """Status messages for a tick: a notice, a finished stroke, a limit reached."""
        if self.controller.notice:
            self._show_notice()
        elif result.stroke_finished:
            self._status(f"{self._demo_scene.capitalize()} done ({keymap.key('undo')} undoes it)")
        for text in self.controller.limit_notices():
            self._status(text, 10000)

    def _check_crossings(self) -> None:
        """Collect a finished self-intersection check; start one once a stroke is over."""
        c = self.controller
        done = self._crossings.poll()
        if done is not None and done[0] == self._shape_version:
            self._checked_version, self._crossing_count = done
            if self._crossing_count:
                self._status(f"The surface crosses itself ({self._crossing_count:,} pairs): "
                             f"{keymap.key('undo')} undoes the stroke", 12000)
            elif self._crossing_count is None:
                self._status("The self-intersection check failed; it is tried again after the next stroke")
        if (not c.engaged and not c.playing and not c.applying_effect and not self._crossings.busy
                and not c.backstop_busy and self._checked_version != self._shape_version):
            self._crossings.submit(self._shape_version, c.session.vertices, c.session.faces)

    @property
    def crossings(self) -> int | None:
        """Crossing triangle pairs of the current shape, None while unknown."""
        return self._crossing_count if self._checked_version == self._shape_version else None

    def _frame_drawn(self, start: float, end: float) -> None:
        """Count a frame drawn by a tick that began at ``start`` and drew at ``end`` (perf_counter seconds).

        The frame took from the previous frame's end when the ticks ran on
        (this tick began within ``FPS_GAP_S`` of it, however long each
        frame took), else from its own tick's start: a frame after an idle
        spell counts its own work, not the spell.
        """
        frames = self._frame_times
        if frames and start - frames[-1][0] < FPS_GAP_S:
            took = end - frames[-1][0]
        else:
            took = end - start
        frames.append((end, max(took, 1e-9)))

    @property
    def fps(self) -> float:
        """Frames drawn per second while frames are being drawn, 0.0 when idle.

        The frames that ended within ``FPS_WINDOW_S`` of the last (the last
        one at least), over the time they took (:meth:`_frame_drawn`): the
        real rate at any speed, 60 fps or one frame in two seconds, and an
        idle spell between frames does not count.  0.0 (the label's "idle")
        once nothing has been drawn for ``FPS_IDLE_S``.

        Regression: frames slower than ``FPS_GAP_S`` read "idle", each one
        taken for the first after a pause, exactly when the rate mattered.
        """
        frames = list(self._frame_times)
        if not frames or time.perf_counter() - frames[-1][0] > FPS_IDLE_S:
            return 0.0
        last = frames[-1][0]
        recent = [took for end, took in frames if last - end < FPS_WINDOW_S] or [frames[-1][1]]
        return len(recent) / sum(recent)

    def fps_text(self) -> str:
        """The frame-rate label: "42 fps", "4.2 fps", "1.9 s per frame", or "idle" when nothing is drawn."""
        fps = self.fps
        if fps <= 0:
            return "idle"
        if fps >= 10:
            return f"{fps:.0f} fps"
        if fps >= 1:
            return f"{fps:.1f} fps"
        return f"{1.0 / fps:.1f} s per frame"

    def _crossings_text(self) -> str:
        busy = self.controller.backstop_status           # the stroke's backstop, in the worker
        if busy:
            return busy
        n = self.crossings
        resolved = self.controller.stroke_resolved         # by the session's backstop, this stroke
        if n is None:
            if resolved:                                # the live count is what the backstop resolved: stale
                return f"{resolved:,} crossings resolved, checking..."
            if self.controller.stroke_crossings:        # the per-frame check, while the stroke goes on
                return f"{self.controller.stroke_crossings:,}+ crossings"
            return "crossings ?" if self._checked_version == self._shape_version else "crossings ..."
        if n == 0:
            return f"{resolved:,} crossings resolved" if resolved else "no crossings"
        return f"{n:,} crossings" + (f" ({resolved:,} resolved)" if resolved else "")

    def _update_labels(self) -> None:
        c = self.controller
        st = c.last_stats
        lab = self.labels
        lab["state"].setText("ENGAGED" if c.engaged else "lifted")
        lab["state"].setStyleSheet("color: #e07020; font-weight: bold;" if c.engaged else "")
        lab["volume"].setText(f"volume {c.volume:.6f}")
        lab["drift"].setText(f"drift {c.drift_pct:+.4f} %")
        lab["tris"].setText(f"{c.tris:,} tris")
        lab["crossings"].setText(self._crossings_text())
        crossed = self.crossings
        if crossed is None:                             # the live count, unless the backstop has resolved it
            crossed = 0 if c.stroke_resolved else c.stroke_crossings
        lab["crossings"].setStyleSheet("color: #d02020; font-weight: bold;" if crossed else "")
        lab["engine"].setText(f"engine {st.engine_ms:.1f} ms" if st is not None else "engine - ms")
        lab["fps"].setText(self.fps_text())

    # ================================================================== unsaved work

    # ================================================================== close
    def closeEvent(self, event):  # noqa: N802 - Qt API
        if not self._closing and not self._confirm_close():
            event.ignore()
            return
        self.stop_recording("the window closed")
        settings.autosave_path().unlink(missing_ok=True)     # a normal end: nothing to recover
        self.autosave_timer.stop()
        self._closing = True
        self.timer.stop()
        self._crossings.cancel()
        if QtWidgets.QApplication.overrideCursor() is not None and self._job is not None:
            QtWidgets.QApplication.restoreOverrideCursor()
        self.viewport.close()
        super().closeEvent(event)


def freeze_startup_objects() -> None:
    """Leave the objects made at start-up (Qt, VTK and pyvista wrappers, some 300,000) out of Python's cyclic GC.

    They live as long as the window, and a full collection walks every
    tracked object: at this count one takes tens of milliseconds, a frame
    dropped at a random moment of a stroke.  ``gc.freeze`` moves them to a
    permanent generation; what the session makes later is collected as
    usual.
    """
    gc.collect()
    gc.freeze()


def main(args=None) -> int:
    """Start the GUI: the default scene, or the one ``args`` names (``curlsculpt gui``).

    ``args`` may carry ``tool``, ``target``, ``scene``, ``play``,
    ``screenshot`` and ``exit_after_frames`` (see :func:`curlsculpt.app.cli.build_parser`);
    with ``screenshot`` or ``exit_after_frames`` the run is scripted: it
    writes the screenshot after the last frame (after the played scene
    ends, or after that many frames drawn) and exits 0.
    """
    if os.environ.get("QT_QPA_PLATFORM") == "offscreen":
        print("curlsculpt: QT_QPA_PLATFORM=offscreen renders an empty viewport; "
              "use a display or xvfb-run", file=sys.stderr)
    opt = {k: getattr(args, k, None) for k in ("tool", "target", "scene", "play", "screenshot",
                                                "exit_after_frames")}
    scripted = bool(opt["screenshot"] or opt["exit_after_frames"])
    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication(sys.argv[:1])
    app.setApplicationName("CurlSculpt")
    try:
        window = MainWindow(tool=opt["tool"] or "sphere", target=opt["target"] or "slab")
    except Exception as exc:  # noqa: BLE001
        if scripted:
            print(f"curlsculpt gui: could not start: {exc}", file=sys.stderr)
            return 1
        QtWidgets.QMessageBox.critical(None, "CurlSculpt", f"Could not start:\n{type(exc).__name__}: {exc}")
        return 1
    window.show()
    window.viewport.widget.setFocus()
    freeze_startup_objects()
    # A scene that is not a demo is a scene file (curlsculpt.app.cli.cmd_gui has checked it exists).
    scene_file = opt["scene"] if opt["scene"] and opt["scene"] not in scene_names("print") else None
    if scripted:
        window.confirm_close = False
        window.errors_to_stderr = True
    elif not scene_file:
        window.offer_recovery()
    if scene_file:
        if not window.play_scene_file(scene_file) and scripted:
            window.close()
            return 2
    elif opt["scene"]:
        if opt["play"]:
            window.print_demo(opt["scene"], tool=opt["tool"])
        else:
            window.choose_tool(opt["tool"] or window.controller.print_tool(opt["scene"]))
    if scripted:
        outcome = {"rc": 0}
        limit = opt["exit_after_frames"]
        start = window.frames_drawn if scene_file else 0     # a scene file's limit counts its own frames

        def finished() -> bool:
            c = window.controller
            drawn = window.frames_drawn - start
            if scene_file:      # at the limit (a screenshot mid-play), or when the file has played
                going = window.busy or c.playing or c.applying_effect or window._effects_playing is not None
                return (limit is not None and drawn >= limit) or not going
            if opt["scene"] and opt["play"]:     # at the limit (mid-play), or when the demo has played
                # (a demo that draws fewer frames than the limit ends with it, not never)
                return (limit is not None and drawn >= limit) or not (c.playing or window.busy)
            if limit is not None and drawn < limit:
                return False
            return limit is not None or drawn > 0

        def check():
            if not finished():
                return
            watch.stop()
            window.tick()
            if opt["screenshot"] and not window.save_screenshot(opt["screenshot"]):
                outcome["rc"] = 1
            window.close()
            app.quit()
        watch = QtCore.QTimer(window)
        watch.setInterval(50)
        watch.timeout.connect(check)
        watch.start()
        app.exec()
        return outcome["rc"]
    return int(app.exec())


if __name__ == "__main__":
    sys.exit(main())
