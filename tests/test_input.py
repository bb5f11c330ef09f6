"""Keyboard and mouse on the viewport (app/input.py), driven as a user would: QTest events on the widget.

Under pytest-xvfb.  The ``window`` fixture's controller runs its keys on a tick clock (a fixed
step a tick); the tests of timed motion give it a fake clock instead.
"""
import numpy as np
import pytest
from PySide6 import QtCore
from PySide6.QtCore import Qt


class FakeClock:
    def __init__(self):
        self.t = 50.0

    def __call__(self):
        return self.t


def widget_point(window, point):
    """The widget pixel (QPoint) where world ``point`` is drawn (the camera's projection at the widget's aspect)."""
    from curlsculpt.app.input import camera_matrix
    plotter = window.viewport.plotter
    w, h = plotter.width(), plotter.height()
    p = camera_matrix(plotter.camera, w / h) @ [*np.asarray(point, float), 1.0]
    x, y = p[:2] / p[3]
    return QtCore.QPoint(round((x + 1.0) * w / 2.0), round(h - 1 - (y + 1.0) * h / 2.0))


def sculpt_mode(window, qtbot):
    """M, and the camera looking down (the layout settled: pixels are computed from it)."""
    qtbot.keyClick(window.viewport.widget, Qt.Key_M)
    assert window.panel.sculpt_mode
    window.viewport.view_preset("top")
    window.sync_view_axes()
    qtbot.wait(50)
    window.viewport.render()


def settle(qtbot, window, ticks=2):
    for _ in range(ticks):
        qtbot.wait(1)                      # the queued pointer move
        window.tick()


def test_hovering_in_sculpt_mode_shows_the_tool_over_the_surface_under_the_pointer(window, qtbot):
    c = window.controller
    sculpt_mode(window, qtbot)
    qtbot.mouseMove(window.viewport.widget, widget_point(window, (0.4, 0.2, 0.0)))
    settle(qtbot, window)
    assert c.pose.position[:2] == pytest.approx([0.4, 0.2], abs=0.01)        # a pixel is about 0.006 here
    assert c.pose.position[2] + c.tool.lowest == pytest.approx(c.hover_clearance, abs=1e-9)
    assert not c.engaged
    vp = window.viewport
    assert vp.cursor_actor is not None and vp.cursor_actor.GetVisibility()    # the touch ring below it


def test_a_left_drag_on_the_target_in_sculpt_mode_strokes_the_surface_brush(window, qtbot, tmp_path):
    """Press engages the tool at the set depth under the pointer, the drag strokes along the slab at
    that depth below its top as it was, the release lifts it; a groove is left along the way."""
    c, w = window.controller, window.viewport.widget
    sculpt_mode(window, qtbot)
    c.set_brush(depth=0.05)
    before = c.session.vertices.copy()
    a, b = np.array([-0.35, 0.0, 0.0]), np.array([0.35, 0.0, 0.0])
    qtbot.mousePress(w, Qt.LeftButton, Qt.NoModifier, widget_point(window, a))
    assert c.brushing
    settle(qtbot, window, 1)
    assert c.engaged
    depths = []
    for s in np.linspace(0.0, 1.0, 25):
        qtbot.mouseMove(w, widget_point(window, a + s * (b - a)))
        settle(qtbot, window, 1)
        assert c.engaged
        if c.brush_stroke.settled:
            depths.append(-(c.pose.position[2] + c.tool.lowest))
    settle(qtbot, window, 30)                        # the tool catches up with the pointer
    assert c.brush_stroke.settled
    depths.append(-(c.pose.position[2] + c.tool.lowest))
    np.testing.assert_allclose(depths, 0.05, atol=0.05 * 0.02)   # the push is the normal, averaged: z on top
    assert c.pose.position[0] == pytest.approx(0.35, abs=0.01)
    window.save_screenshot(tmp_path / "stroke.png")
    qtbot.mouseRelease(w, Qt.LeftButton, Qt.NoModifier, widget_point(window, b))
    assert not c.brushing and not c.engaged
    settle(qtbot, window, 2)
    assert c.pose.position[2] + c.tool.lowest > 0.0             # lifted clear of the surface
    assert len(c.undo_stack) == 1
    v = c.session.vertices
    changed = len(v) != len(before) or not np.array_equal(v, before)
    assert changed
    trail = (np.abs(v[:, 0]) < 0.2) & (np.abs(v[:, 1]) < 0.05) & (v[:, 2] > -0.2)
    assert v[trail, 2].min() < -0.02                            # the surface went down along the trail


def test_a_left_press_off_the_target_orbits_the_camera(window, qtbot):
    c, w = window.controller, window.viewport.widget
    sculpt_mode(window, qtbot)
    window.viewport.reset_camera()
    window.viewport.render()
    cam0 = np.array(window.viewport.plotter.camera.position)
    corner = QtCore.QPoint(3, 3)
    assert window.input.surface_hit(corner.x(), corner.y()) is None          # sky
    qtbot.mousePress(w, Qt.LeftButton, Qt.NoModifier, corner)
    for k in range(1, 6):
        qtbot.mouseMove(w, QtCore.QPoint(3 + 20 * k, 3))
    qtbot.mouseRelease(w, Qt.LeftButton, Qt.NoModifier, QtCore.QPoint(103, 3))
    assert not c.brushing and not c.engaged
    assert np.linalg.norm(np.array(window.viewport.plotter.camera.position) - cam0) > 1e-3


def test_a_right_drag_in_sculpt_mode_orbits_the_camera_and_leaves_the_tool(window, qtbot):
    c, w = window.controller, window.viewport.widget
    sculpt_mode(window, qtbot)
    cam0 = np.array(window.viewport.plotter.camera.position)
    rotation = c.pose.rotation.copy()
    centre = w.rect().center()
    qtbot.mousePress(w, Qt.RightButton, Qt.NoModifier, centre)
    for k in range(1, 6):
        qtbot.mouseMove(w, centre + QtCore.QPoint(15 * k, 0))
    qtbot.mouseRelease(w, Qt.RightButton, Qt.NoModifier, centre + QtCore.QPoint(75, 0))
    settle(qtbot, window)
    cam = np.array(window.viewport.plotter.camera.position)
    focal = np.array(window.viewport.plotter.camera.focal_point)
    assert np.linalg.norm(cam - cam0) > 1e-3
    assert np.linalg.norm(cam - focal) == pytest.approx(np.linalg.norm(cam0 - focal), rel=1e-6)   # orbit, no zoom
    np.testing.assert_array_equal(c.pose.rotation, rotation)
    assert not c.brushing and not c.engaged


def test_brush_depth_normal_and_size_keys_change_the_brush_and_the_readouts(window, qtbot):
    from curlsculpt.app.controller import BRUSH_DEPTH_STEP
    c, w, panel = window.controller, window.viewport.widget, window.panel
    d = c.brush_settings.depth
    qtbot.keyClick(w, Qt.Key_PageDown, Qt.AltModifier)
    assert c.brush_settings.depth == pytest.approx(d + BRUSH_DEPTH_STEP)
    assert panel.depth_spin.value() == pytest.approx(d + BRUSH_DEPTH_STEP)
    assert f"depth {d + BRUSH_DEPTH_STEP:.3f}" in panel.brush_label.text() == panel.brush_status.text()
    qtbot.keyClick(w, Qt.Key_PageUp, Qt.AltModifier)
    assert c.brush_settings.depth == pytest.approx(d)
    assert c.brush_settings.along_normal
    qtbot.keyClick(w, Qt.Key_U)
    assert not c.brush_settings.along_normal and not panel.normal_check.isChecked()
    assert "upright" in panel.brush_status.text()
    radius = c.tool.sdf.radius
    qtbot.keyClick(w, Qt.Key_BracketRight, Qt.AltModifier)
    assert c.tool.sdf.radius == pytest.approx(radius * 1.1, rel=1e-3)
    panel.depth_spin.setValue(0.07)
    assert c.brush_settings.depth == pytest.approx(0.07)
    assert c.pose.position[2] > 0                    # no key moved the tool


def test_ctrl_wheel_in_sculpt_mode_sets_the_brush_depth(window, qtbot):
    from PySide6 import QtGui, QtWidgets
    c, w = window.controller, window.viewport.widget
    sculpt_mode(window, qtbot)
    d, z = c.brush_settings.depth, c.pose.position[2]
    centre = QtCore.QPointF(w.rect().center())
    for _ in range(2):
        event = QtGui.QWheelEvent(centre, w.mapToGlobal(centre), QtCore.QPoint(), QtCore.QPoint(0, 120),
                                  Qt.NoButton, Qt.ControlModifier, Qt.NoScrollPhase, False)
        QtWidgets.QApplication.sendEvent(w, event)
    assert c.brush_settings.depth == pytest.approx(d + 0.01)
    window.tick()
    assert c.pose.position[2] == z


def test_holding_a_key_moves_the_tool_by_the_time_held_at_any_frame_rate(window, qtbot):
    """Issue 24: a key held 4 s moves the tool key_speed x 4 s, whether the window ticks 20 times a
    second or twice (the window's keyboard presses are timed)."""
    c, w = window.controller, window.viewport.widget
    moved = []
    for dt in (0.05, 0.5):
        clock = FakeClock()
        c.clock = clock
        x0 = c.pose.position.copy()
        qtbot.keyPress(w, Qt.Key_Right)
        for _ in range(round(4.0 / dt)):
            clock.t += dt
            c.tick()
        qtbot.keyRelease(w, Qt.Key_Right)
        c.tick()
        moved.append(float(np.linalg.norm(c.pose.position - x0)))
    assert moved == pytest.approx([4.0 * c.key_speed] * 2, abs=1e-9)


def test_the_brush_strokes_in_the_mode_the_panel_chooses(window, qtbot):
    """The panel's Mode is the session's: the brush's stroke runs in it (carve leaves a groove)."""
    c, w, panel = window.controller, window.viewport.widget, window.panel
    assert panel.mode_combo.currentText() == c.mode == c.session.mode
    other = next(m for m in ("carve", "paper") if m != c.mode)
    panel.mode_combo.setCurrentText(other)
    assert c.mode == c.session.mode == other
    panel.mode_combo.setCurrentText("carve")
    assert c.session.mode == "carve"
    sculpt_mode(window, qtbot)
    c.set_brush(depth=0.06)
    a, b = np.array([-0.3, 0.0, 0.0]), np.array([0.3, 0.0, 0.0])
    qtbot.mousePress(w, Qt.LeftButton, Qt.NoModifier, widget_point(window, a))
    for s in np.linspace(0.0, 1.0, 25):
        qtbot.mouseMove(w, widget_point(window, a + s * (b - a)))
        settle(qtbot, window, 1)
    settle(qtbot, window, 20)
    assert c.session.mode == "carve" and c.engaged
    qtbot.mouseRelease(w, Qt.LeftButton, Qt.NoModifier, widget_point(window, b))
    settle(qtbot, window, 3)
    v = c.session.vertices
    middle = (np.linalg.norm(v[:, :2], axis=1) < 0.03) & (v[:, 2] > -0.3)
    assert -v[middle, 2].min() > 0.8 * 0.06                   # a groove along the trail, not filled back in
