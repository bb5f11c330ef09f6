"""The GUI under a real X server (pytest-xvfb starts Xvfb; never QT_QPA_PLATFORM=offscreen).

Keys go to the viewport widget, which keeps the keyboard focus.  Motion is a
bounded step per timer tick, so "hold a key for N ticks" is a key press, a
wait until the session has stepped N frames, and a key release.
"""
import re

import numpy as np
import pytest
from PySide6 import QtWidgets
from PySide6.QtCore import Qt

from curlsculpt.app.window import MainWindow


@pytest.fixture
def boxes(monkeypatch):
    """Capture QMessageBox calls instead of opening modal dialogs."""
    seen = []

    def fake(parent, title, text, *args, **kwargs):
        seen.append((title, text))
        return QtWidgets.QMessageBox.Ok
    for name in ("warning", "critical", "information"):
        monkeypatch.setattr(QtWidgets.QMessageBox, name, fake)
    return seen


def hold(qtbot, window, key, frames, timeout=60000):
    """Hold ``key`` on the viewport until the session has stepped ``frames`` more frames."""
    session = window.controller.session
    start = session.frame
    qtbot.keyPress(window.viewport.widget, key)
    try:
        qtbot.waitUntil(lambda: window.controller.session.frame - start >= frames, timeout=timeout)
    finally:
        qtbot.keyRelease(window.viewport.widget, key)


def press_into_target(qtbot, window, frames=8):
    """Space (engage), then hold PageDown: the field band reaches into the slab."""
    qtbot.keyClick(window.viewport.widget, Qt.Key_Space)
    assert window.controller.engaged
    hold(qtbot, window, Qt.Key_PageDown, frames)


def label_number(label):
    m = re.search(r"[-+]?\d+\.\d+", label.text())
    assert m, label.text()
    return float(m.group())


def test_window_opens_with_default_scene(window):
    c = window.controller
    assert c.tool.name == "sphere"
    assert c.target_name == "slab"
    assert c.tris == len(c.session.faces) > 10000
    assert not c.engaged
    # The tool starts clear of the slab's top (z = 0).
    assert c.pose.position[2] + c.tool.lowest > 0
    assert window.panel.tool_combo.currentText() == "sphere"
    assert window.panel.target_combo.currentText() == "slab"
    assert window.timer.isActive()
    assert window.viewport.target_mesh.n_cells == c.tris


def test_viewport_renders_non_black_pixels(window, qtbot):
    qtbot.wait(100)
    img = np.asarray(window.viewport.screenshot())
    assert img.ndim == 3 and img.shape[0] > 100 and img.shape[1] > 100
    assert img.max() > 60, "viewport is black"
    assert img.reshape(-1, img.shape[2]).std(axis=0).max() > 10, "viewport is uniform"
    # Earth-coloured pixels (red > green > blue) are on screen: the slab is drawn.
    rgb = img[..., :3].astype(int)
    earth = (rgb[..., 0] > rgb[..., 1] + 15) & (rgb[..., 1] > rgb[..., 2] + 10)
    assert earth.mean() > 0.05
    # And so is the tool (blue-ish when lifted).
    tool = (rgb[..., 2] > rgb[..., 0] + 40)
    assert tool.sum() > 200
    # QWidget.grab() of the whole window shows the viewport too.
    grab = window.grab().toImage()
    assert not grab.isNull() and grab.width() > 500


def test_space_and_held_key_deform_target(window, qtbot):
    c = window.controller
    before = c.session.vertices.copy()
    z0 = c.pose.position[2]
    press_into_target(qtbot, window)
    assert c.pose.position[2] < z0 - 0.07
    # Bounded speed: no more than 0.01 units a frame.
    assert z0 - c.pose.position[2] <= 0.01 * (c.session.frame + 1e-9) + 1e-12
    v = c.session.vertices
    changed = len(v) != len(before) or not np.array_equal(v, before)
    assert changed, "the target did not deform"
    assert np.abs(v[:, 2]).max() >= 0.0
    assert v[:, 2].min() < -0.01 or v[:, 2].max() > 0.01
    assert abs(c.drift_pct) < 0.5
    qtbot.wait(50)
    assert abs(label_number(window.labels["volume"]) - c.volume) < 1e-5
    assert "drift" in window.labels["drift"].text()
    assert re.search(r"\d", window.labels["tris"].text())
    assert re.search(r"\d", window.labels["engine"].text())
    # The viewport follows the session's mesh.
    src = window.viewport.render_source              # vertices split along the slab's edges
    assert window.viewport.target_mesh.n_points == len(src) and set(src) == set(range(len(c.session.vertices)))
    assert np.allclose(window.viewport.target_mesh.points, c.session.vertices[src])


def test_lifted_tool_moves_without_deforming(window, qtbot):
    c = window.controller
    before = c.session.vertices.copy()
    x0 = c.pose.position[0]
    hold(qtbot, window, Qt.Key_Right, 5)
    hold(qtbot, window, Qt.Key_PageDown, 15)   # lowest point goes below the top: still no change
    assert c.pose.position[0] != x0
    assert np.array_equal(c.session.vertices, before)
    assert not c.engaged


def test_engaging_with_the_tool_inside_the_target_is_refused_with_a_message(window, qtbot, boxes):
    c = window.controller
    before = c.session.vertices.copy()
    assert c.pose.position[2] + c.tool.lowest == pytest.approx(1.05 * c.R)    # 0.1575 above the slab
    hold(qtbot, window, Qt.Key_PageDown, 21)   # lifted, the sphere sinks 0.0525 into the slab
    qtbot.keyClick(window.viewport.widget, Qt.Key_Space)
    assert not c.engaged
    assert "inside the target" in window.statusBar().currentMessage()
    qtbot.wait(100)
    assert np.array_equal(c.session.vertices, before) and not boxes
    hold(qtbot, window, Qt.Key_PageUp, 21)     # back clear of the surface: engaging works
    qtbot.keyClick(window.viewport.widget, Qt.Key_Space)
    assert c.engaged


def _normals_follow_the_mesh(window):
    mesh = window.viewport.target_mesh
    normals = mesh.GetPointData().GetNormals()
    if normals is None or normals.GetNumberOfTuples() != mesh.n_points:
        return False
    from vtkmodules.util.numpy_support import vtk_to_numpy

    from curlsculpt.app.viewport import FEATURE_DEG
    from curlsculpt.core.geometry.mesh import crease_split_normals
    c = window.controller
    src, render_faces, expected = crease_split_normals(c.session.vertices, c.session.faces, FEATURE_DEG)
    return (mesh.n_points == len(src) and np.array_equal(mesh.points, c.session.vertices[src])
            and np.array_equal(mesh.regular_faces, render_faces)
            and np.allclose(vtk_to_numpy(normals), expected, atol=1e-12))


def test_viewport_normals_stay_attached_through_remeshing_undo_and_reset(window, qtbot):
    c = window.controller
    assert _normals_follow_the_mesh(window)
    n0 = c.tris
    press_into_target(qtbot, window, frames=12)
    qtbot.wait(50)
    assert c.tris != n0 and _normals_follow_the_mesh(window)     # remeshed: new point count
    window.undo()
    qtbot.wait(50)
    assert _normals_follow_the_mesh(window)
    window.reset()
    qtbot.wait(50)
    assert _normals_follow_the_mesh(window)


def test_undo_restores_vertices_exactly(window, qtbot):
    c = window.controller
    v0, f0 = c.session.vertices.copy(), c.session.faces.copy()
    press_into_target(qtbot, window)
    assert len(c.undo_stack) == 1
    qtbot.keyClick(window.viewport.widget, Qt.Key_Space)        # lift
    hold(qtbot, window, Qt.Key_PageUp, 3)
    qtbot.keyClick(window.viewport.widget, Qt.Key_Z, Qt.ControlModifier)   # Ctrl+Z
    qtbot.wait(30)
    assert not c.undo_stack
    assert np.array_equal(c.session.faces, f0)
    assert np.array_equal(c.session.vertices, v0)
    assert abs(c.drift_pct) < 1e-9
    assert np.array_equal(window.viewport.target_mesh.points, v0[window.viewport.render_source])
    # Sculpting still works after the undo.
    press_into_target(qtbot, window, frames=6)
    assert not np.array_equal(c.session.vertices, v0) or len(c.session.vertices) != len(v0)


def test_switch_falloff_and_radius(window, qtbot):
    c = window.controller
    window.panel.falloff_combo.setCurrentText("smooth")
    assert c.falloff == "smooth" and c.session.falloff == "smooth"
    R = c.R
    window.panel.r_slider.setValue(window.panel.r_slider.value() + 6)        # +0.03
    assert c.R == pytest.approx(R + 0.03)
    assert c.session.R == pytest.approx(R + 0.03)
    assert window.panel.r_label.text() == f"{R + 0.03:.2f}-{3 * (R + 0.03):.2f}"   # the lever band: up to 3 R beside
    press_into_target(qtbot, window, frames=8)
    assert abs(c.drift_pct) < 0.5
    window.panel.remesh_check.setChecked(False)
    assert c.session.remesher is None
    tris = c.tris
    hold(qtbot, window, Qt.Key_Right, 5)
    assert c.tris == tris                                          # no remeshing: topology fixed
    window.panel.remesh_check.setChecked(True)
    assert c.session.remesher is not None


def test_the_band_chooser_switches_between_the_lever_band_and_the_papers(window, qtbot):
    """The panel's Band: lever (default; R shown with the band's widest) or the paper's band of one R."""
    c = window.controller
    assert c.field == "lever" and c.session.field == "lever"
    assert window.panel.field_combo.currentText() == "lever"
    assert window.panel.r_label.text() == f"{c.R:.3g}-{c.session.band_max:.2g}"
    assert "paper" in window.panel.field_combo.toolTip() and "lever" in window.panel.field_combo.toolTip()
    window.panel.field_combo.setCurrentText("paper")
    assert c.field == "paper" and c.session.field == "paper" and c.session.lever is None
    assert window.panel.r_label.text() == f"{c.R:.3g}"
    press_into_target(qtbot, window, frames=6)
    assert c.session.recorded_frames > 0 and abs(c.drift_pct) < 0.5
    window.panel.field_combo.setCurrentText("lever")
    assert c.session.field == "lever" and c.session.lever is not None


def test_save_writes_file(window, qtbot, tmp_path, monkeypatch, boxes):
    from curlsculpt.core.geometry.io import load_mesh
    press_into_target(qtbot, window, frames=6)
    out = tmp_path / "result"
    monkeypatch.setattr(QtWidgets.QFileDialog, "getSaveFileName",
                        lambda *a, **k: (str(out), "OBJ (*.obj)"))
    window.panel.buttons["save"].click()
    written = tmp_path / "result.obj"
    assert written.exists() and written.stat().st_size > 0
    v, f = load_mesh(written)
    assert len(f) == window.controller.tris
    assert np.allclose(v[f].mean(axis=1), window.controller.session.vertices[window.controller.session.faces].mean(axis=1), atol=1e-5)
    assert not boxes
    # A bad destination is a message box, not a traceback.
    monkeypatch.setattr(QtWidgets.QFileDialog, "getSaveFileName",
                        lambda *a, **k: (str(tmp_path / "missing-dir" / "x.ply"), "PLY (*.ply)"))
    window.panel.buttons["save"].click()
    assert boxes and boxes[-1][0] == "Save result"


def test_corrupt_load_shows_message_and_keeps_target(window, qtbot, tmp_path, monkeypatch, boxes):
    c = window.controller
    bad = tmp_path / "corrupt.obj"
    bad.write_text("v 0 0 0\nv 1 0 0\nthis is not obj\nf 1 2 99\n")
    session, vertices = c.session, c.session.vertices.copy()
    monkeypatch.setattr(QtWidgets.QFileDialog, "getOpenFileName",
                        lambda *a, **k: (str(bad), "Meshes (*.obj *.ply *.stl *.off)"))
    window.panel.buttons["load"].click()
    assert len(boxes) == 1
    assert boxes[0][0] == "Load target"
    assert "corrupt.obj" in boxes[0][1]
    assert c.session is session
    assert np.array_equal(c.session.vertices, vertices)
    assert c.target_name == "slab"
    # A good file loads.
    from curlsculpt.core.geometry.io import save_mesh
    from curlsculpt.core.geometry.shapes import earth_slab
    good = tmp_path / "small.ply"
    save_mesh(good, *earth_slab(12))
    monkeypatch.setattr(QtWidgets.QFileDialog, "getOpenFileName", lambda *a, **k: (str(good), ""))
    window.panel.buttons["load"].click()
    assert len(boxes) == 1
    assert c.target_name == "small.ply"
    assert window.viewport.target_mesh.n_cells == c.tris


def test_tool_and_target_choosers(window, qtbot, boxes):
    c = window.controller
    window.choose_target("sphere")
    assert c.target_name == "sphere" and not boxes
    assert c.pose.position[2] + c.tool.lowest > c.session.vertices[:, 2].max()
    window.choose_target("no-such-target")
    assert boxes and c.target_name == "sphere"
    n = len(boxes)
    window.choose_tool("no-such-tool")                      # built on the worker thread
    qtbot.waitUntil(lambda: not window.busy, timeout=10000)
    assert len(boxes) == n + 1 and "no-such-tool" in boxes[-1][1]
    assert c.tool.name == "sphere"
    assert window.panel.tool_combo.isEnabled()


def test_footprint_demo_presses_and_lifts(window, qtbot, boxes):
    c = window.controller
    before = c.session.vertices.copy()
    settings = (c.R, c.falloff, c.band_detail)
    window.footprint_demo(tool="sphere")    # the button presses foot_left (an SDF build)
    assert c.playing
    from curlsculpt.core.scenes import FOOTPRINT
    assert (c.R, c.falloff) == (FOOTPRINT["R"], FOOTPRINT["falloff"])        # the scene that does not fold
    assert c.band_detail and window.panel.detail_check.isChecked()           # toes print
    qtbot.waitUntil(lambda: not c.playing, timeout=60000)
    assert not boxes
    assert not c.engaged
    assert len(c.session.vertices) != len(before) or not np.array_equal(c.session.vertices, before)
    assert c.session.vertices[:, 2].min() < -0.05            # a print below the top
    assert c.pose.position[2] + c.tool.lowest > 0            # lifted clear again
    assert abs(c.drift_pct) < 1.0
    assert len(c.undo_stack) == 1
    # The demo's settings (R 0.15, smooth falloff, fine detail) are put back afterwards.
    assert (c.R, c.falloff, c.band_detail) == settings
    assert not window.panel.detail_check.isChecked() and not c.session.remesher.band_detail
    assert window.panel.falloff_combo.currentText() == settings[1]
    assert abs(window.panel.slider_R() - settings[0]) < 1e-9
    window.undo()
    assert np.array_equal(c.session.vertices, before)


def test_d_key_toggles_fine_detail_under_the_tool(window, qtbot):
    c = window.controller
    was = c.band_detail
    qtbot.keyClick(window.viewport.widget, Qt.Key_D)
    assert c.band_detail is not was and c.session.remesher.band_detail is not was
    assert c.session.remesher.base_length > 0
    qtbot.keyClick(window.viewport.widget, Qt.Key_D)
    assert c.band_detail is was and window.panel.detail_check.isChecked() is was


def test_mouse_drag_moves_tool(window, qtbot):
    c = window.controller
    vp = window.viewport.widget
    x0 = c.pose.position.copy()
    centre = vp.rect().center()
    qtbot.mousePress(vp, Qt.LeftButton, Qt.ControlModifier, centre)
    target = centre + type(centre)(120, 0)
    qtbot.mouseMove(vp, target)
    qtbot.mouseRelease(vp, Qt.LeftButton, Qt.ControlModifier, target)
    qtbot.waitUntil(lambda: np.linalg.norm(c.pose.position - x0) > 0.05, timeout=5000)
    assert c.pose.position[2] == pytest.approx(x0[2])         # horizontal plane
    assert not c.engaged


def test_ctrl_right_drag_turns_the_tool_about_a_horizontal_axis(window, qtbot):
    c = window.controller
    vp = window.viewport.widget
    position = c.pose.position.copy()
    centre = vp.rect().center()
    qtbot.mousePress(vp, Qt.RightButton, Qt.ControlModifier, centre)
    end = centre + type(centre)(0, vp.height() // 6)           # down a sixth of the view: 30 degrees
    qtbot.mouseMove(vp, end)
    qtbot.mouseRelease(vp, Qt.RightButton, Qt.ControlModifier, end)
    for _ in range(3):
        window.tick()
    up = c.pose.rotation @ [0.0, 0.0, 1.0]
    tilt = np.degrees(np.arccos(up[2]))
    assert tilt == pytest.approx(180.0 * (vp.height() // 6) / vp.height(), abs=1.0)
    assert abs(up @ c.view_right) < 1e-9                      # about the camera's horizontal axis
    assert up @ c.view_forward < 0                            # drag down: the far side comes up
    np.testing.assert_array_equal(c.pose.position, position)  # turned about its pivot
    assert not c.engaged


def test_reset_clears_history(window, qtbot):
    c = window.controller
    v0 = c.session.vertices.copy()
    press_into_target(qtbot, window, frames=6)
    qtbot.keyClick(window.viewport.widget, Qt.Key_R, Qt.ControlModifier)
    qtbot.wait(30)
    assert np.array_equal(c.session.vertices, v0)
    assert not c.undo_stack and not c.engaged


def test_triangle_cap_is_reported_in_the_status_bar(window, qtbot):
    c = window.controller
    c.session.remesher.max_triangles = len(c.session.faces)     # the first split would cross it
    tris = len(c.session.faces)
    c.set_engaged(True)
    c.key_down("down")
    for _ in range(200):                          # ticks by hand: this test must not wait on the timer
        window.tick()
        if c.session.remesher.capped:
            break
    c.key_up("down")
    c.set_engaged(False)
    window.tick()
    assert c.session.remesher.capped
    assert "triangles reached" in window.statusBar().currentMessage()
    assert len(c.session.faces) <= tris           # capped before any split
    window.reset()
    assert not c.session.remesher.capped


def test_crossings_are_checked_after_each_change_and_reported(window, qtbot):
    """The status bar says "no crossings" for the clean slab, and reports a
    target whose surface crosses itself (a vertex pushed through the far
    side) with a message; the check runs in a worker process.  The
    predicates tick the window themselves: once an earlier test has quit
    the application's event loop, ``qtbot.wait`` no longer runs timers."""
    from curlsculpt.core.geometry.shapes import earth_slab

    def checked():
        window.tick()
        return window.crossings is not None
    qtbot.waitUntil(checked, timeout=60000)
    assert window.crossings == 0
    assert window.labels["crossings"].text() == "no crossings"
    v, f = earth_slab(8, size=2.0, thickness=0.5)
    top = int(np.argmin(np.linalg.norm(v, axis=1)))
    v = v.copy()
    v[top, 2] = -1.0
    window.controller.set_target((v, f), name="crossed")
    window._scene_replaced(reset_camera=True)
    assert window.crossings is None                   # the new shape is not checked yet
    qtbot.waitUntil(checked, timeout=60000)
    n = window.crossings
    assert n > 0
    assert window.labels["crossings"].text() == f"{n:,} crossings"
    assert "crosses itself" in window.statusBar().currentMessage()


def test_handprint_demo_presses_the_open_hand_and_lifts(window, qtbot, boxes):
    from curlsculpt.core.scenes import HANDPRINT
    c = window.controller
    before = c.session.vertices.copy()
    window.viewport.widget.setFocus()
    settings = (c.R, c.falloff, c.band_detail)
    qtbot.keyClick(window.viewport.widget, Qt.Key_H)          # the H shortcut
    qtbot.waitUntil(lambda: c.tool.name == "hand" and not window.busy, timeout=60000)
    assert c.playing and (c.R, c.falloff) == (HANDPRINT["R"], HANDPRINT["falloff"]) and c.band_detail
    qtbot.waitUntil(lambda: not c.playing, timeout=120000)
    assert not boxes and not c.engaged
    assert (c.R, c.falloff, c.band_detail) == settings           # the demo's settings put back
    assert c.session.vertices[:, 2].min() < -0.5 * HANDPRINT["depth"]      # a print below the top
    assert abs(c.drift_pct) < 0.05
    assert "Handprint done" in window.statusBar().currentMessage()
    window.undo()
    assert np.array_equal(c.session.vertices, before)


def test_holding_t_twists_the_rod_and_undo_restores_it(window, qtbot, boxes):
    c = window.controller
    window.choose_target("rod")
    before = c.session.vertices.copy()
    window.panel.effect_combo.setCurrentText("twist")
    window.panel.axis_combo.setCurrentText("auto")
    assert (c.effect_kind, c.effect_axis) == ("twist", "auto")
    window.viewport.widget.setFocus()
    qtbot.keyPress(window.viewport.widget, Qt.Key_T)
    renders = window.viewport.renders
    assert c.applying_effect and "Twist about x" in window.statusBar().currentMessage()
    assert window.viewport.axis_actor is not None                    # the axis is drawn while T is held
    np.testing.assert_allclose(window.viewport.axis_actor.bounds[2:], [0, 0, 0, 0], atol=1e-12)   # along x
    qtbot.waitUntil(lambda: c.last_stats is not None and len(c.session.faces) > 0
                    and np.abs(c.session.vertices[:len(before)] - before).max() > 0.1, timeout=30000)
    qtbot.waitUntil(lambda: window.viewport.renders >= renders + 3, timeout=10000)   # drawn while held
    qtbot.keyRelease(window.viewport.widget, Qt.Key_T)
    assert not c.applying_effect and "Twist done" in window.statusBar().currentMessage()
    assert window.viewport.axis_actor is None
    assert not boxes
    assert abs(c.drift_pct) < 0.05
    qtbot.waitUntil(lambda: window.labels["tris"].text() == f"{c.tris:,} tris", timeout=5000)
    qtbot.waitUntil(lambda: window.crossings is not None, timeout=60000)
    assert window.crossings == 0
    twisted = c.session.vertices.copy()
    window.undo()
    np.testing.assert_array_equal(c.session.vertices, before)
    qtbot.keyClick(window.viewport.widget, Qt.Key_Z, Qt.ControlModifier | Qt.ShiftModifier)   # redo
    np.testing.assert_array_equal(c.session.vertices, twisted)
    assert "Redone" in window.statusBar().currentMessage()
    np.testing.assert_array_equal(window.viewport.target_mesh.points, twisted[window.viewport.render_source])


def test_losing_focus_stops_a_held_effect_and_held_motion(window, qtbot):
    """Regression guard: a key released while another widget has the focus
    never reaches the viewport, so a held T (or arrow) would go on for good."""
    c = window.controller
    window.viewport.widget.setFocus()
    qtbot.keyPress(window.viewport.widget, Qt.Key_T)
    qtbot.keyPress(window.viewport.widget, Qt.Key_Right)
    assert c.applying_effect and c.held
    # Under Xvfb without a window manager the window is never active, so
    # the focus change is delivered as the event itself.
    from PySide6 import QtCore, QtGui
    QtWidgets.QApplication.sendEvent(window.viewport.widget, QtGui.QFocusEvent(QtCore.QEvent.FocusOut))
    assert not c.applying_effect and not c.held


def test_a_demo_asked_for_while_the_tool_builds_does_not_change_the_playing_one(window, qtbot, boxes, monkeypatch):
    """Regression: F then H at once pressed the foot at the handprint's depth
    and called it a handprint (the scene was set before the refusal)."""
    import curlsculpt.app.controller.print_demos
    from curlsculpt.core.scenes import FOOTPRINT
    seen = []
    real = curlsculpt.app.controller.print_demos.press_stroke

    def spy(tool, R, depth, frames, **kw):
        seen.append((tool.name, R, depth))
        return real(tool, R, depth, frames, **kw)
    monkeypatch.setattr(curlsculpt.app.controller.print_demos, "press_stroke", spy)
    c = window.controller
    window.footprint_demo()
    assert window.busy                                   # foot_left's grid is being built
    window.handprint_demo()                              # refused: still building
    qtbot.waitUntil(lambda: not window.busy and c.playing, timeout=60000)
    assert seen == [("foot_left", FOOTPRINT["R"], FOOTPRINT["depth"])]
    qtbot.waitUntil(lambda: not c.playing, timeout=120000)
    assert "Footprint done" in window.statusBar().currentMessage()
    assert not boxes


def test_a_wheel_over_the_panel_scrolls_it_and_changes_no_setting(window, qtbot):
    """Regression (review): with the panel scrolling, a wheel over the Target
    combo loaded another target (and cleared the undo history)."""
    from PySide6 import QtCore, QtGui
    c = window.controller
    bar = window.panel.verticalScrollBar()
    assert bar.maximum() > 0                                  # the 760x520 window is shorter than the panel
    before = (c.target_name, c.tool.name, c.R, c.falloff, c.effect_kind)
    panel = window.panel
    for w in (panel.target_combo, panel.tool_combo, panel.r_slider, panel.falloff_combo, panel.effect_combo):
        bar.setValue(0)
        centre = QtCore.QPointF(w.rect().center())
        event = QtGui.QWheelEvent(centre, w.mapToGlobal(centre), QtCore.QPoint(), QtCore.QPoint(0, -120),
                                  Qt.NoButton, Qt.NoModifier, Qt.NoScrollPhase, False)
        QtWidgets.QApplication.sendEvent(w, event)
        assert bar.value() > 0
    assert (c.target_name, c.tool.name, c.R, c.falloff, c.effect_kind) == before
    assert not window.busy


def _names_key(text, sequence):
    """Whether ``text`` names the key ``sequence`` (as a whole: F1 is not F10, T is not Shift+T)."""
    return re.search(rf"(?<![\w+]){re.escape(sequence)}(?![\w+])", text) is not None


def _texts(widget):
    """What a widget shows of itself: its tooltip, text or title."""
    texts = [widget.toolTip()]
    if isinstance(widget, (QtWidgets.QLabel, QtWidgets.QAbstractButton)):
        texts.append(widget.text())
    if isinstance(widget, QtWidgets.QGroupBox):
        texts.append(widget.title())
    return " ".join(texts)


def test_tooltips_and_help_take_their_keys_from_the_keymap(qtbot, monkeypatch):
    """Every shortcut the panel and the status bar name comes from ``curlsculpt.app.keymap.KEYMAP``:
    with other keys in the table, they name those, and none of the keys it had before."""
    from curlsculpt.app import keymap
    original = keymap.KEYMAP
    spare = iter([f"Alt+F{i}" for i in range(1, 36)] + [f"Shift+Alt+F{i}" for i in range(1, 36)])
    swapped = tuple(row._replace(keys=tuple(next(spare) for _ in row.keys)) for row in original)
    for table in (original, swapped):
        monkeypatch.setattr(keymap, "KEYMAP", table)
        w = MainWindow()
        qtbot.addWidget(w)
        assert {action for _, action in w.panel.hints} >= {"undo", "redo", "reset", "toggle_engaged", "effect"}
        for widget, action in w.panel.hints:
            assert all(_names_key(_texts(widget), k) for k in keymap.entry(action).keys), (action, _texts(widget))
        assert _names_key(w.labels["crossings"].toolTip(), keymap.key("undo"))
        shown = " ".join(_texts(widget) for widget in w.findChildren(QtWidgets.QWidget))
        assert all(_names_key(shown, k) for row in table for k in row.keys)        # the help text
        w.close()
    # (digit keys are left out: the window shows figures such as "R 0.1")
    stale = [k for row in original for k in row.keys if not k.isdigit() and _names_key(shown, k)]
    assert not stale, f"named outside the keymap: {stale}"


def test_every_keymap_entry_is_bound(window, qtbot, monkeypatch):
    """Each key of ``curlsculpt.app.keymap.KEYMAP`` runs its action when pressed on the viewport
    (the held ones until the release), and each Ctrl key is a QShortcut of the window too."""
    from curlsculpt.app import keymap
    from curlsculpt.app.controller import DIRECTIONS
    from curlsculpt.app.input import EFFECT_ACTIONS, key_combination
    calls = []
    for row in keymap.KEYMAP:
        if row.action not in DIRECTIONS and row.action not in EFFECT_ACTIONS:
            monkeypatch.setattr(window, row.action, lambda a=row.action: calls.append(a))
    monkeypatch.setattr(window, "start_effect", lambda d: calls.append(("effect", d)))
    monkeypatch.setattr(window, "stop_effect", lambda: calls.append("stop effect"))
    c, vp = window.controller, window.viewport.widget
    for row in keymap.KEYMAP:
        for sequence in row.keys:
            key, mods = key_combination(sequence)
            calls.clear()
            qtbot.keyPress(vp, key, mods)
            held = set(c.held)
            qtbot.keyRelease(vp, key, mods)
            if row.action in DIRECTIONS:
                assert held == {row.action} and not c.held and not calls, sequence
            elif row.action in EFFECT_ACTIONS:
                assert calls == [("effect", EFFECT_ACTIONS[row.action]), "stop effect"], sequence
            else:
                assert calls == [row.action], sequence
    shortcuts = {s.key().toString(): s for s in window.input.shortcuts}
    assert sorted(shortcuts) == sorted(k for row in keymap.KEYMAP for k in row.keys if k.startswith("Ctrl+"))
    for row in keymap.KEYMAP:
        for sequence in set(row.keys) & set(shortcuts):
            calls.clear()
            shortcuts[sequence].activated.emit()
            assert calls == [row.action], sequence


def test_shift_is_fine_motion_unless_the_keymap_binds_it(window):
    look = window.input.action_for
    assert look(Qt.Key_Left, Qt.ShiftModifier) == look(Qt.Key_Left, Qt.KeypadModifier) == "left"
    assert (look(Qt.Key_T, Qt.NoModifier), look(Qt.Key_T, Qt.ShiftModifier)) == ("effect", "effect_reverse")
    assert (look(Qt.Key_Z, Qt.ControlModifier), look(Qt.Key_Z, Qt.ControlModifier | Qt.ShiftModifier)) \
        == ("undo", "redo")
    assert look(Qt.Key_S, Qt.ControlModifier | Qt.ShiftModifier) == "save_dialog"
    assert look(Qt.Key_Left, Qt.ControlModifier) is None and look(Qt.Key_G, Qt.NoModifier) is None


def test_every_print_scene_has_a_demo_button_and_a_key(window):
    from curlsculpt.app import keymap
    from curlsculpt.core.scene_registry import names
    for scene in names("print"):
        assert callable(getattr(window, f"{scene}_demo")) and keymap.hint(f"{scene}_demo")
        button = window.panel.buttons[scene]
        assert button.text() == f"{scene.capitalize()} demo" and button in window.panel.demo_buttons


def test_main_runs_event_loop(tmp_path):
    """``curlsculpt.app.window.main`` opens the window on the default scene and runs the event loop.

    In a process of its own: once an application's event loop has been
    quit, no timer fires again in that process, which would stall every
    later test that waits on the window's timer.
    """
    import os
    import subprocess
    import sys
    code = """
import sys
from PySide6 import QtWidgets
from PySide6.QtCore import QTimer
app = QtWidgets.QApplication(sys.argv[:1])
from curlsculpt.app import window as window_module
import time
seen = {}
start = time.monotonic()
def quit_soon():
    # Once the window has drawn a frame (or after a minute): the window takes seconds to open
    # on a loaded machine, and a fixed 1.5 s came before its first tick.
    wins = [w for w in app.topLevelWidgets() if isinstance(w, window_module.MainWindow) and w.isVisible()]
    if (not wins or wins[0].frames_drawn == 0) and time.monotonic() - start < 60:
        return
    watch.stop()
    seen["windows"] = len(wins)
    seen["tool"] = wins[0].controller.tool.name if wins else None
    seen["ticks"] = wins[0].frames_drawn if wins else 0
    for w in wins:
        w.confirm_close = False
        w.close()
    app.quit()
watch = QTimer()
watch.setInterval(100)
watch.timeout.connect(quit_soon)
watch.start()
rc = window_module.main([])
print(rc, seen["windows"], seen["tool"], seen["ticks"] > 0)
"""
    env = dict(os.environ, XDG_CONFIG_HOME=str(tmp_path / "config"), XDG_DATA_HOME=str(tmp_path / "data"))
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env)
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ["0", "1", "sphere", "True"], (run.stdout, run.stderr)


def test_crossings_label_shows_the_live_count_until_the_exact_check_answers(window):
    window.controller.stroke_crossings = 7
    window._shape_version += 1                          # a new shape, not checked yet
    window._update_labels()
    assert window.labels["crossings"].text() == "7+ crossings"
    assert "d02020" in window.labels["crossings"].styleSheet()


def test_crossings_label_drops_the_live_count_once_the_backstop_resolved_it(window):
    """Regression: after a stroke whose backstop had resolved every pair, the label still read
    "1,397+ crossings" in red for the 6 s the exact check of the 56,682-triangle shape took."""
    c = window.controller
    c.stroke_crossings = 1397
    c.crossings.stroke_resolved = 10313
    window._shape_version += 1                          # the resolved shape, not checked yet
    window._update_labels()
    assert window.labels["crossings"].text() == "10,313 crossings resolved, checking..."
    assert "d02020" not in window.labels["crossings"].styleSheet()
