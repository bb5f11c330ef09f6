"""CurlSculpt main window: the viewport, the side panel, the status bar and the timer.

All sculpt state lives in the controller (:mod:`curlsculpt.app.controller`, no Qt):
the window runs the actions that the panel (:mod:`curlsculpt.app.panel`) and the keys
and mouse (:mod:`curlsculpt.app.input`, with the shortcuts of :mod:`curlsculpt.app.keymap`) ask
for, steps the controller from a 16 ms timer and shows what it did.
"""
from __future__ import annotations

import os
import sys
import threading
import time
from collections import deque

from PySide6 import QtCore, QtWidgets
from PySide6.QtCore import Qt

from curlsculpt.core.geometry.io import save_mesh
from curlsculpt.core.tool.spec import make_tool

from . import keymap
from .checker import IntersectionCheck
from .controller import R_MAX, SculptController
from .input import InputHandler
from .panel import Panel
from .viewport import Viewport

TICK_MS = 16

#: The status bar's permanent labels and their minimum widths (pixels).
STATUS_LABELS = (("state", 70), ("volume", 130), ("drift", 130), ("tris", 110),
                 ("crossings", 120), ("engine", 120), ("fps", 70))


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
        self._closing = False
        self._demo_scene = "footprint"  # the print scene of the stroke playing (or played last)
        # Self-intersection check after each stroke, in a worker process:
        # the shape's version goes up whenever the target changes.
        self._crossings = IntersectionCheck()
        self._shape_version = 0
        self._checked_version = -1
        self._crossing_count: int | None = None     # None after a failed check

        self.viewport = Viewport(self)
        self.panel = Panel(self)
        central = QtWidgets.QWidget(self)
        layout = QtWidgets.QHBoxLayout(central)
        layout.setContentsMargins(4, 4, 4, 4)
        layout.addWidget(self.panel)
        layout.addWidget(self.viewport.widget, 1)
        self.setCentralWidget(central)
        self._build_status()
        self.input = InputHandler(self)

        self.viewport.widget.setFocusPolicy(Qt.StrongFocus)
        self.viewport.set_tool(self.controller.tool, self.controller.pose, False)
        self.viewport.set_target(self.controller.session.vertices, self.controller.session.faces)
        self.sync_view_axes()
        self._dirty = True

        self.timer = QtCore.QTimer(self)
        self.timer.setInterval(TICK_MS)
        self.timer.timeout.connect(self.tick)
        self.timer.start()
        self.viewport.widget.setFocus()

    def _build_status(self) -> None:
        bar = self.statusBar()
        self.labels = {}
        for key, width in STATUS_LABELS:
            lab = QtWidgets.QLabel(bar)
            lab.setMinimumWidth(width)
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
        self.panel.sync(self.controller)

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
        self.controller.stop_stroke()
        self.controller.release_all()
        self._sync_widgets()
        self._dirty = True

    def toggle_sculpt_mode(self) -> None:
        self.panel.sculpt_check.toggle()

    def toggle_band_detail(self) -> None:
        self.panel.detail_check.toggle()

    def reset_camera(self) -> None:
        self.viewport.reset_camera()
        self._dirty = True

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

    def set_R(self, R: float) -> None:
        self._set_field("Field radius", self.controller.set_R, R)

    def set_falloff(self, name: str) -> None:
        self._set_field("Falloff", self.controller.set_falloff, name)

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
        self._history("undo", "Undone")

    def redo(self) -> None:
        self._history("redo", "Redone")

    def _history(self, step: str, done: str) -> None:
        """The controller's ``undo`` or ``redo`` (``step``), and what it did."""
        c = self.controller
        if getattr(c, step)():
            self._scene_replaced()
            self._status(f"{done} ({len(getattr(c, step + '_stack'))} more)")
        else:
            self._status(f"Nothing to {step}")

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
        self.panel.set_building(True)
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
        self.panel.set_building(False)
        self.statusBar().clearMessage()
        try:
            tool = future.result()
        except Exception as exc:  # noqa: BLE001
            self._error("Tool", f"Could not make tool {name!r}:\n{type(exc).__name__}: {exc}")
            self.panel.tool_combo.setCurrentText(self.controller.tool.name)
            return
        self._tool_ready(tool, then)

    def _tool_ready(self, tool, then=None) -> None:
        try:
            self.controller.set_tool(tool)
        except ValueError as exc:
            self._error("Tool", str(exc))
            self.panel.tool_combo.setCurrentText(self.controller.tool.name)
            return
        self.viewport.set_tool(tool, self.controller.pose, self.controller.engaged)
        self._sync_widgets()
        self._dirty = True
        self._status(f"Tool {tool.name}")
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
        """Play a print scene of ``curlsculpt.core.scenes.PRINT_SCENES`` with its tool (or ``tool``)."""
        # The scene rides with the callback: a second demo asked for while
        # this tool still builds is refused and must not change it.
        tool = tool or self.controller.print_tool(scene)
        self.choose_tool(tool, then=lambda: self._start_print(scene))

    def _start_print(self, scene: str) -> None:
        c = self.controller
        self._demo_scene = scene
        depth = c.start_print(scene)
        self._sync_widgets()
        self._status(f"{scene.capitalize()} demo: pressing {c.tool.name} {depth:.3f} deep, "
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
        result = self._step()
        if result is None:
            return
        self._show(result)
        self._check_crossings()
        self._report(result)
        if result.stats is not None or result.stroke_finished:
            self._sync_widgets()
        if self._dirty:
            self._dirty = False
            self.viewport.render()
            self._render_times.append(time.perf_counter())
        self._update_labels()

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
            self.viewport.set_tool_pose(c.pose, result.stats.engaged if result.stats else c.engaged)
            self._dirty = True
        if result.mesh_changed:
            self.viewport.update_target(c.session.vertices, c.session.faces)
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

    def _crossings_text(self) -> str:
        n = self.crossings
        if n is None:
            if self.controller.stroke_crossings:        # the per-frame check, while the stroke goes on
                return f"{self.controller.stroke_crossings:,}+ crossings"
            return "crossings ?" if self._checked_version == self._shape_version else "crossings ..."
        return "no crossings" if n == 0 else f"{n:,} crossings"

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
        crossed = self.crossings if self.crossings is not None else self.controller.stroke_crossings
        lab["crossings"].setStyleSheet("color: #d02020; font-weight: bold;" if crossed else "")
        lab["engine"].setText(f"engine {st.engine_ms:.1f} ms" if st is not None else "engine - ms")
        fps = self.fps
        lab["fps"].setText(f"{fps:.0f} fps" if fps > 0 else "idle")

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
