"""The window as a desktop app: menus, drops, files, unsaved work, view keys (pytest-qt under Xvfb)."""
import numpy as np
import pytest
import trimesh
from PySide6 import QtCore, QtGui, QtWidgets

from curlsculpt.app import keymap, settings
from curlsculpt.app.controller import R_STEP
from curlsculpt.app.menus import CHECKED, MENUS, TEXTS, entry_text
from curlsculpt.app.window import MainWindow, start_hint


@pytest.fixture
def ball_file(tmp_path):
    path = tmp_path / "ball.ply"
    trimesh.creation.icosphere(subdivisions=2, radius=0.4).export(path)
    return path


def _press(window, frames=6):
    """Engage and push the tool down ``frames`` ticks: the target changes."""
    c = window.controller
    c.set_engaged(True)
    c.key_down("down")
    for _ in range(frames):
        window.tick()
    c.key_up("down")
    c.set_engaged(False)
    window.tick()
    assert c.undo_stack


def _answer(monkeypatch, button):
    asked = []

    def fake(parent, title, text, *args, **kwargs):
        asked.append((title, text))
        return button
    monkeypatch.setattr(QtWidgets.QMessageBox, "question", fake)
    return asked


def test_menu_bar_has_the_sculptor_menus_and_each_entry_shows_its_key(window):
    titles = [a.text() for a in window.menuBar().actions()]
    assert titles == ["&File", "&Edit", "&View", "&Tool", "&Demos", "He&lp"]
    for _, entries in MENUS:
        for name in entries:
            if name is None or name.startswith("@"):
                continue
            assert callable(getattr(window, name)), name
            text = window.menu_actions[name].text()
            assert text == entry_text(name)
            if name not in TEXTS:
                assert text.endswith("\t" + keymap.hint(name))
    for name, prop in CHECKED.items():
        assert isinstance(getattr(window, prop), bool)


def test_view_menu_toggles_follow_the_viewport(window):
    for action, prop in (("toggle_wireframe", "wireframe"), ("toggle_tool_visible", "tool_visible"),
                         ("toggle_band", "band_visible"), ("toggle_antialiasing", "antialiasing")):
        before = getattr(window, prop)
        window.menu_actions[action].trigger()
        assert getattr(window, prop) is (not before)
        window.trigger(action)
        assert getattr(window, prop) is before


def test_a_file_dropped_on_the_window_loads_as_the_target_and_adds_nothing_else(window, ball_file):
    """Regression: pyvistaqt's own drop handler added the dropped file as a ghost actor."""
    assert not window.viewport.widget.acceptDrops() and window.acceptDrops()
    actors = len(window.viewport.plotter.renderer.actors)
    mime = QtCore.QMimeData()
    mime.setUrls([QtCore.QUrl.fromLocalFile(str(ball_file))])
    pos = QtCore.QPointF(10, 10)
    enter = QtGui.QDragEnterEvent(QtCore.QPoint(10, 10), QtCore.Qt.CopyAction, mime, QtCore.Qt.LeftButton,
                                  QtCore.Qt.NoModifier)
    window.dragEnterEvent(enter)
    assert enter.isAccepted()
    drop = QtGui.QDropEvent(pos, QtCore.Qt.CopyAction, mime, QtCore.Qt.LeftButton, QtCore.Qt.NoModifier)
    window.dropEvent(drop)
    assert window.controller.tris == 320 and window.controller.target_name == "ball.ply"
    assert len(window.viewport.plotter.renderer.actors) == actors
    assert settings.recent_files(window.settings)[0] == str(ball_file)


def test_dialogs_open_in_the_last_folder_never_the_working_directory(window, ball_file, tmp_path,
                                                                      monkeypatch):
    monkeypatch.chdir(tmp_path)
    window.settings.remove("last_folder")
    assert settings.last_folder(window.settings) == settings.default_folder() != str(tmp_path)
    assert window.load_target_file(str(ball_file))
    assert settings.last_folder(window.settings) == str(ball_file.parent)
    seen = []
    monkeypatch.setattr(QtWidgets.QFileDialog, "getOpenFileName",
                        lambda parent, title, folder, filt: (seen.append(folder), ("", ""))[1])
    window.load_target_dialog()
    assert seen == [str(ball_file.parent)]


def test_close_with_unsaved_changes_asks(window, monkeypatch, qtbot):
    window.confirm_close = True
    assert not window.unsaved
    _press(window)
    assert window.unsaved
    asked = _answer(monkeypatch, QtWidgets.QMessageBox.Cancel)
    assert not window.close()
    assert window.isVisible() and asked and asked[0][0] == "Unsaved changes"
    _answer(monkeypatch, QtWidgets.QMessageBox.Discard)
    assert window.close()


def test_saving_clears_the_unsaved_mark(window, tmp_path):
    _press(window)
    assert window.unsaved
    assert window.save_result(str(tmp_path / "out.ply"))
    assert not window.unsaved


def test_autosave_is_offered_after_a_crash_and_restores_the_exact_mesh(qtbot, monkeypatch):
    a = MainWindow()
    a.confirm_close = False
    qtbot.addWidget(a)
    _press(a)
    path = settings.autosave_path()
    assert a.autosave() and path.is_file()
    assert not a.autosave()                      # nothing new since
    left_behind = path.read_bytes()
    v, f = a.controller.session.vertices.copy(), a.controller.session.faces.copy()
    a.close()
    assert not path.exists()                     # a normal close leaves nothing to recover
    path.write_bytes(left_behind)                # ... a crash would have
    b = MainWindow()
    b.confirm_close = False
    qtbot.addWidget(b)
    asked = _answer(monkeypatch, QtWidgets.QMessageBox.Yes)
    assert b.offer_recovery()
    assert asked and asked[0][0] == "Recover"
    np.testing.assert_array_equal(b.controller.session.vertices, v)
    np.testing.assert_array_equal(b.controller.session.faces, f)
    assert not path.exists()
    assert not b.offer_recovery()                # offered once


def test_bracket_keys_step_R_and_the_band_follows(window, qtbot):
    c = window.controller
    R = c.R
    box = np.array(window.viewport.band_actor.GetBounds())
    window.trigger("larger_R")
    assert c.R == pytest.approx(R + R_STEP)
    grown = np.array(window.viewport.band_actor.GetBounds())
    np.testing.assert_allclose(grown[1::2] - grown[::2], box[1::2] - box[::2] + 2 * R_STEP, atol=2e-3)
    window.trigger("smaller_R")
    assert c.R == pytest.approx(R)


def test_view_keys_look_along_blenders_axes(window):
    cam = window.viewport.plotter.camera
    for action, direction in (("view_front", (0, 1, 0)), ("view_right", (-1, 0, 0)), ("view_top", (0, 0, -1))):
        window.trigger(action)
        np.testing.assert_allclose(cam.direction, direction, atol=1e-6)
    # the arrow keys follow the camera: "forward" is away from it
    window.trigger("view_front")
    np.testing.assert_allclose(window.controller.view_forward[:2], [0, 1], atol=1e-6)
    window.trigger("view_right")
    np.testing.assert_allclose(window.controller.view_forward[:2], [-1, 0], atol=1e-6)


def test_a_refused_file_that_repairs_is_offered_repair(window, tmp_path, monkeypatch):
    m = trimesh.creation.icosphere(subdivisions=2, radius=0.4)
    faces = m.faces.copy()
    faces[:40] = faces[:40, ::-1]                 # inconsistent winding: a safe repair
    path = tmp_path / "wound.ply"
    trimesh.Trimesh(m.vertices, faces, process=False).export(path)
    monkeypatch.setattr(QtWidgets.QMessageBox, "warning", lambda *a, **k: pytest.fail(f"warned: {a[2]}"))
    asked = _answer(monkeypatch, QtWidgets.QMessageBox.Yes)
    before = path.read_bytes()
    assert window.load_target_file(str(path))
    assert "Repair and load it?" in asked[0][1] and "repair=True" not in asked[0][1]
    assert window.controller.tris == 320 and window.controller.session.volume > 0
    assert path.read_bytes() == before            # the file itself is not changed


def test_an_unrepairable_file_says_why_and_keeps_the_scene(window, tmp_path, monkeypatch):
    path = tmp_path / "sheet.ply"
    m = trimesh.creation.icosphere(subdivisions=4, radius=0.4)
    keep = m.triangles_center[:, 2] < 0.0                  # a bowl: one hole of ~100 edges, too big to fill
    trimesh.Trimesh(m.vertices, m.faces[keep], process=False).export(path)
    errors = []
    monkeypatch.setattr(QtWidgets.QMessageBox, "warning", lambda parent, title, text, *a: errors.append(text))
    monkeypatch.setattr(QtWidgets.QMessageBox, "question", lambda *a, **k: pytest.fail("offered a repair"))
    tris = window.controller.tris
    assert not window.load_target_file(str(path))
    assert errors and str(path) in errors[0] and "repair=True" not in errors[0]
    assert window.controller.tris == tris


class _Clock:
    """A perf_counter the test moves: the window's frame times without timing anything."""

    def __init__(self):
        self.now = 1000.0

    def perf_counter(self):
        return self.now


def _slow_frames(window, monkeypatch, seconds):
    """The window's clock made the test's, and every render ``seconds`` long."""
    import types
    clock = _Clock()
    monkeypatch.setattr("curlsculpt.app.window.time", types.SimpleNamespace(perf_counter=clock.perf_counter))
    render = window.viewport.render

    def slow_render():
        render()
        clock.now += seconds
    monkeypatch.setattr(window.viewport, "render", slow_render)
    window._frame_times.clear()
    return clock


def test_fps_counts_only_the_frames_since_the_last_pause(window, monkeypatch):
    """Regression: after an idle spell the label read 2-8 fps while the real rate was 15-17."""
    clock = _slow_frames(window, monkeypatch, 0.0)
    for i in range(10):                                # 16 fps, then a 4 s pause
        window._frame_drawn(clock.now, clock.now + 0.0625)
        clock.now += 0.0625
    clock.now += 4.0
    for i in range(9):                                 # 16 fps since, for half a second
        window._frame_drawn(clock.now, clock.now + 0.0625)
        clock.now += 0.0625
    assert window.fps == pytest.approx(16.0)


@pytest.mark.parametrize("seconds, first, steady", [(1.9, "1.9 s per frame", "1.9 s per frame"),
                                                   (0.7, "1.4 fps", "1.4 fps"), (0.3, "3.3 fps", "3.2 fps"),
                                                   (0.05, "20 fps", "16 fps")])
def test_fps_label_shows_the_real_rate_of_frames_slower_than_a_quarter_second(window, monkeypatch, seconds,
                                                                              first, steady):
    """Regression: the fps label read "idle" whenever frames were slower than about 0.25 s, exactly
    when the rate mattered; it reads idle only when nothing is drawn.  Each frame here takes
    ``seconds`` to draw and the timer's next tick comes 16 ms after it."""
    clock = _slow_frames(window, monkeypatch, seconds)
    c = window.controller
    c.key_down("left")                                  # the tool moves: every tick draws a frame
    texts = []
    for frame in range(4):
        window.tick()
        texts.append(window.labels["fps"].text())
        clock.now += 0.016                              # the timer's next tick
    assert texts[0] == first                            # the first frame after idle: its own time
    assert texts[-1] == steady                          # then from one frame's end to the next
    assert "idle" not in texts
    c.key_up("left")
    c.goal = c.pose                                     # nothing moves any more: no frame drawn
    for _ in range(40):
        window.tick()
        clock.now += 0.016
    assert window.labels["fps"].text() == "idle"


def test_esc_stops_a_demo_with_a_message_and_its_settings_back(window, monkeypatch):
    errors = []
    monkeypatch.setattr(QtWidgets.QMessageBox, "warning", lambda parent, title, text, *a: errors.append(text))
    c = window.controller
    settings_before = (c.R, c.falloff, c.band_detail)
    window.footprint_demo(tool="sphere")
    for _ in range(200):                 # ticks by hand: this test must not wait on the timer
        if c.engaged or not c.playing:
            break
        window.tick()
    assert c.playing and c.engaged and not errors
    assert (c.R, c.band_detail) != settings_before[::2]
    window.trigger("stop_stroke")
    assert not c.playing and not c.engaged
    assert "stopped" in window.statusBar().currentMessage()
    assert (c.R, c.falloff, c.band_detail) == settings_before


def test_gui_play_screenshot_writes_an_image_of_target_and_tool(tmp_path):
    """``curlsculpt gui --scene footprint --tool sphere --play --screenshot F`` plays the demo, writes F and exits 0.

    Regression (limit beyond the end): a frame limit the demo never reaches
    kept the scripted run waiting forever after the demo had played.  The
    run without a limit ends by the same test (the demo has played), so one
    run, with the limit, shows both (a second run took 14 s of the suite).
    """
    limit = ["--exit-after-frames", "100000"]
    import subprocess
    import sys

    from PIL import Image
    out = tmp_path / "shot.png"
    run = subprocess.run([sys.executable, "-m", "curlsculpt.app.cli", "gui", "--scene", "footprint", "--tool",
                          "sphere", "--play", "--screenshot", str(out), *limit], capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 0, run.stderr
    rgb = np.asarray(Image.open(out).convert("RGB")).astype(int)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    earth = (r > g + 25) & (g > b + 15)               # the brown slab
    tool = (b > r + 40) & (b > 150)                  # the pale blue tool, lifted
    assert earth.mean() > 0.05 and tool.mean() > 0.002, (earth.mean(), tool.mean())


def test_a_large_file_loads_off_the_gui_thread_with_a_progress_bar(window, ball_file, qtbot):
    assert window.load_target_file(str(ball_file), background=True)
    assert window.busy and window.progress.isVisible() and window.cancel_button.isVisible()
    qtbot.waitUntil(lambda: window.tick() or not window.busy, timeout=30000)
    assert window.controller.tris == 320 and window.controller.target_name == "ball.ply"
    assert not window.progress.isVisible() and not window.cancel_button.isVisible()
    assert QtWidgets.QApplication.overrideCursor() is None


def test_cancel_drops_a_load_and_keeps_the_scene(window, ball_file, qtbot):
    tris = window.controller.tris
    assert window.load_target_file(str(ball_file), background=True)
    job = window._job[0]
    window.cancel_job()
    assert not window.busy and not window.progress.isVisible()
    assert "Cancelled" in window.statusBar().currentMessage()
    qtbot.waitUntil(job.done, timeout=30000)
    for _ in range(3):
        window.tick()
    assert window.controller.tris == tris
    assert QtWidgets.QApplication.overrideCursor() is None


def test_window_bench_pointer_drag_ends_with_the_tool_at_the_pointer(window):
    from curlsculpt.app.studies.window_bench import DRAG_LENGTH, pointer_lag
    app = QtWidgets.QApplication.instance()
    start = window.controller.pose.position[0]
    row = pointer_lag(app, window)
    assert window.controller.pose.position[0] == pytest.approx(start + DRAG_LENGTH)
    assert row["lag_s"] >= 0 and row["fps"] > 0 and row["tris"] >= 16654
    assert window.controller.undo_stack                     # the engaged drag sculpted the slab


def test_the_target_is_tinted_where_the_field_acts_and_follows_the_band(window):
    c, vp = window.controller, window.viewport
    assert vp.contact_count == 0                              # hovering 1.05 R above: nothing in reach
    top = float(c.session.vertices[:, 2].max())
    c.set_goal_z(top + 0.5 * c.R - c.tool.lowest)             # lowest point half R above the top
    window.tick()
    inside = c.session.vertices_in_band()
    assert len(inside) > 0 and vp.contact_count > 0
    tinted = vp.target_mesh.point_data["Contact"]
    from curlsculpt.app.viewport import CONTACT, EARTH
    expected = np.where(np.isin(vp.render_source, inside)[:, None], np.round(255 * np.array(CONTACT)),
                        np.round(255 * np.array(EARTH)))
    np.testing.assert_array_equal(tinted, expected)
    window.trigger("toggle_band")                             # no band shown: no tint
    assert vp.contact_count == 0
    window.trigger("toggle_band")
    assert vp.contact_count > 0


def test_a_target_in_millimetres_scales_the_tool_R_and_the_band(window, tmp_path):
    from curlsculpt.core.geometry.io import save_mesh
    from curlsculpt.core.geometry.shapes import earth_slab
    v, f = earth_slab()
    path = tmp_path / "slab_mm.ply"
    save_mesh(path, v * 1e-3, f)
    from curlsculpt.app.controller import FieldSettings
    c = window.controller
    R = FieldSettings().R * 1e-3                       # the default R (0.15 at unit 1), in millimetres' units
    assert window.load_target_file(str(path))
    assert c.unit == 1e-3 and c.R == pytest.approx(R) and c.tool.sdf.radius == pytest.approx(3e-4)
    assert window.panel.slider_R() == pytest.approx(c.R)
    box = np.array(window.viewport.band_actor.GetBounds())
    np.testing.assert_allclose(box[1::2] - box[::2], 2 * (3e-4 + R), rtol=1e-3)
    window.trigger("larger_R")
    assert c.R == pytest.approx(R + c.R_range[2]) and c.R_range[2] == pytest.approx(5e-6)
    assert f"{R + 5e-6:.3g}" in window.panel.r_label.text()


def test_the_window_opens_with_a_hint_of_how_to_sculpt(window):
    """Regression: left drag orbits, and nothing said that Ctrl (or sculpt mode) moves the tool."""
    text = window.statusBar().currentMessage()
    assert text == start_hint()
    for action in ("toggle_engaged", "toggle_sculpt_mode", "show_shortcuts"):
        assert keymap.key(action) in text
    assert "Ctrl+left drag" in text


@pytest.fixture
def sized_window(qtbot):
    """A window of the size asked for (the default one: as it opens), shown."""
    def make(size=None):
        w = MainWindow()
        w.confirm_close = False
        qtbot.addWidget(w)
        if size is not None:
            w.resize(*size)
        w.show()
        qtbot.waitExposed(w)
        qtbot.waitUntil(lambda: w.statusBar().message_rect().width() > 0)
        return w
    return make


def _tooltip_of(bar, monkeypatch):
    """The tooltip the status bar shows over its message (None: none)."""
    tips = []
    monkeypatch.setattr(QtWidgets.QToolTip, "showText", lambda pos, text, *a: tips.append(text))
    point = QtCore.QPoint(20, bar.height() // 2)
    assert bar.event(QtGui.QHelpEvent(QtCore.QEvent.ToolTip, point, bar.mapToGlobal(point)))
    return tips[-1] if tips else None


def _lines_fit(bar):
    room = bar.message_rect()
    lines = bar.shown_lines()
    assert 1 <= len(lines) <= 2
    assert all(bar.fontMetrics().horizontalAdvance(line) <= room.width() for line in lines)
    assert len(lines) * bar.fontMetrics().lineSpacing() <= room.height()
    assert room.right() < min(w.x() for w in bar._permanent if w.isVisible())     # left of every label
    return lines


def test_start_hint_is_not_cut_at_the_default_size_and_is_elided_with_a_tooltip_at_1024x700(sized_window,
                                                                                          monkeypatch):
    """Regression: the start hint was cut off at the window's own default size ("...(M: sculpt mod")."""
    w = sized_window()
    assert (w.width(), w.height()) == (1200, 760)
    bar = w.statusBar()
    _lines_fit(bar)
    assert bar.message_fits() and bar.shown_message() == bar.currentMessage() == start_hint()
    assert _tooltip_of(bar, monkeypatch) is None                             # nothing hidden to show
    w.close()
    small = sized_window((1024, 700))
    bar = small.statusBar()
    _lines_fit(bar)
    if not bar.message_fits():                                               # cut: "…" and the whole in a tooltip
        shown = bar.shown_message()
        assert shown.endswith("\u2026") and start_hint().startswith(shown[:-1].rstrip())
        assert _tooltip_of(bar, monkeypatch) == start_hint()
    long = " ".join([start_hint()] * 4)                                      # longer than two lines at any size
    small._status(long)
    lines = _lines_fit(bar)
    assert len(lines) == 2 and lines[1].endswith("\u2026") and long.startswith(lines[0])
    assert _tooltip_of(bar, monkeypatch) == long


def test_the_touch_cursor_lies_on_the_surface_below_the_lifted_tool_and_gives_way_to_the_tint(window):
    c, vp = window.controller, window.viewport
    c.set_goal_xy(0.3, -0.2)
    window.tick()
    assert vp.cursor_actor is not None and vp.cursor_actor.GetVisibility()
    m = np.asarray(vp.cursor_actor.user_matrix)
    x, y = c.pose.position[:2]
    v = c.session.vertices
    below = (v[:, 0] - x) ** 2 + (v[:, 1] - y) ** 2 <= (0.5 * c.R) ** 2
    np.testing.assert_allclose(m[:2, 3], [x, y])
    assert m[2, 3] == pytest.approx(v[below, 2].max(), abs=1e-2 * c.R)      # on the slab's top
    assert m[0, 0] == pytest.approx(c.R)                                   # the ring is R wide
    top = float(v[:, 2].max())
    c.set_goal_z(top + 0.5 * c.R - c.tool.lowest)                          # the band reaches the slab
    window.tick()
    assert vp.contact_count > 0 and not vp.cursor_actor.GetVisibility()
    c.set_goal_z(top + 3 * c.R - c.tool.lowest)                            # lifted clear again
    window.tick()
    assert vp.cursor_actor.GetVisibility()
    window.trigger("toggle_tool_visible")                                  # hidden with the tool
    assert not vp.cursor_actor.GetVisibility()


def test_alt_h_does_not_open_help_menu(window, qtbot):
    """Regression: the "&Help" mnemonic took Alt+H (the keymap's show / hide the tool): the Help
    menu opened, the tool stayed, and the focus stayed in the menu bar, so the next keys did nothing."""
    window.activateWindow()
    qtbot.waitUntil(lambda: QtWidgets.QApplication.activeWindow() is window)
    assert window.tool_visible
    qtbot.keyClick(window.viewport.widget, QtCore.Qt.Key_H, QtCore.Qt.AltModifier)
    qtbot.wait(50)
    assert QtWidgets.QApplication.activePopupWidget() is None
    assert not window.tool_visible                        # the keymap's action ran
    assert QtWidgets.QApplication.focusWidget() is window.viewport.widget
    qtbot.keyClick(window.viewport.widget, QtCore.Qt.Key_H, QtCore.Qt.AltModifier)
    assert window.tool_visible


def test_no_menu_mnemonic_is_a_key_of_the_keymap(window):
    """Every mnemonic of the menu bar, at any depth, against every key of the keymap."""
    from curlsculpt.app.menus import mnemonic_clashes
    assert mnemonic_clashes(window.menuBar()) == []
    mnemonics = [QtGui.QKeySequence.mnemonic(a.text()).toString() for a in window.menuBar().actions()]
    assert mnemonics == ["Alt+F", "Alt+E", "Alt+V", "Alt+T", "Alt+D", "Alt+L"]
    # The check finds a clash where there is one: the old Help title against Alt+H.
    bar = QtWidgets.QMenuBar()
    bar.addMenu("&Help")
    assert mnemonic_clashes(bar) == [("&Help", "Alt+H")]


def test_no_button_or_group_mnemonic_in_the_window_is_a_key_of_the_keymap(window):
    """The panel's buttons, check boxes and group titles take Alt+letter the same way a menu does."""
    keys = {QtGui.QKeySequence(k).toString() for row in keymap.KEYMAP for k in row.keys}
    widgets = window.findChildren(QtWidgets.QAbstractButton) + window.findChildren(QtWidgets.QGroupBox)
    assert len(widgets) > 10
    taken = [(w.text() if hasattr(w, "text") else w.title()) for w in widgets]
    clashes = [t for t in taken if QtGui.QKeySequence.mnemonic(t).toString() in keys - {""}]
    assert clashes == []


def test_focus_returns_to_the_viewport_when_a_menu_closes(window, qtbot):
    """A menu opened from the keyboard (Help's Alt+L) and closed with Esc leaves the keys to the viewport."""
    window.activateWindow()
    qtbot.waitUntil(lambda: QtWidgets.QApplication.activeWindow() is window)
    qtbot.keyClick(window.viewport.widget, QtCore.Qt.Key_L, QtCore.Qt.AltModifier)
    qtbot.waitUntil(lambda: QtWidgets.QApplication.activePopupWidget() is not None)
    popup = QtWidgets.QApplication.activePopupWidget()
    assert popup.title() == "He&lp"
    qtbot.keyClick(popup, QtCore.Qt.Key_Escape)
    qtbot.waitUntil(lambda: QtWidgets.QApplication.activePopupWidget() is None)
    qtbot.waitUntil(lambda: QtWidgets.QApplication.focusWidget() is window.viewport.widget)
    visible = window.tool_visible
    qtbot.keyClick(window.viewport.widget, QtCore.Qt.Key_H, QtCore.Qt.AltModifier)   # the keys work again
    assert window.tool_visible is (not visible)


def test_footprint_demo_message_says_lifting_once(window):
    """Regression: the demo's status read "... 0.080 deep, lifting it lifted" (the lifted tool and
    the lift said twice)."""
    from curlsculpt.core.scenes import FOOTPRINT
    window.print_demo("footprint", tool="sphere")
    text = window.statusBar().currentMessage()
    assert text == (f"Footprint demo: pressing sphere {FOOTPRINT['depth']:.3f} deep, then lifting it "
                    "with the field off (the print stays)")
    assert text.count("lift") == 1
    window.stop_stroke()


def test_a_file_of_random_bytes_opened_in_the_window_is_not_a_mesh_file_never_utf16_text(window, tmp_path,
                                                                                         monkeypatch):
    """Regression: the window described a file of random bytes as UTF-16/32 text."""
    path = tmp_path / "noise.ply"
    path.write_bytes(np.random.default_rng(5).integers(0, 256, 20_000, dtype=np.uint8).tobytes())
    errors = []
    monkeypatch.setattr(QtWidgets.QMessageBox, "warning", lambda parent, title, text, *a: errors.append(text))
    monkeypatch.setattr(QtWidgets.QMessageBox, "question", lambda *a, **k: pytest.fail("offered a repair"))
    tris = window.controller.tris
    assert not window.load_target_file(str(path))
    assert len(errors) == 1 and f"{path}: not a mesh file this app can read: it holds binary data" in errors[0]
    assert "UTF" not in errors[0]
    assert window.controller.tris == tris


def test_tool_scale_mismatch_a_tool_file_loaded_in_the_window_is_brought_to_the_targets_scale(window, tmp_path,
                                                                                             qtbot):
    """Regression: a tool file 127 units across (a scan in millimetres) was used at that size on
    the unit slab, and nothing said so."""
    from curlsculpt.core.tool.spec import tool_size
    path = tmp_path / "scan_mm.ply"
    trimesh.creation.icosphere(subdivisions=3, radius=63.5).export(path)
    window.load_tool_file(str(path))
    # Minutes with a cold numba cache: the window's warm-up (app/warmup.py) holds numba's
    # compiler lock while it compiles the flow, and the grid build waits for it.
    qtbot.waitUntil(lambda: not window.busy, timeout=600000)
    window.tick()
    c = window.controller
    assert c.tool.name == "scan_mm"
    assert tool_size(c.tool) == pytest.approx(0.6)
    text = window.statusBar().currentMessage()
    assert text.startswith("Tool scan_mm scaled by 0.004724 to 0.6 across: its file is 127 across, 212 times "
                           "larger than a tool for this target")
    assert c.pose.position[2] + c.tool.lowest > 0                  # hovering over the slab, ready to press


def test_tool_scale_mismatch_the_window_opened_with_a_tool_file_brings_it_to_the_targets_scale(qtbot, tmp_path):
    from curlsculpt.core.tool.spec import tool_size
    path = tmp_path / "scan_mm.ply"
    trimesh.creation.icosphere(subdivisions=3, radius=63.5).export(path)
    w = MainWindow(tool=str(path))
    w.confirm_close = False
    qtbot.addWidget(w)
    assert tool_size(w.controller.tool) == pytest.approx(0.6)
    assert w.statusBar().currentMessage().startswith("Tool scan_mm scaled by 0.004724 to 0.6")


class _RunningJob:
    """A warm-up job still running (a cold kernel cache), until ``finished`` is set."""

    def __init__(self):
        self.finished = False

    def done(self):
        return self.finished


def test_a_cold_kernel_cache_is_said_in_the_status_bar_while_the_warm_up_compiles(window):
    """A fresh install that did not run ``curlsculpt precompile`` compiles the kernels at the first
    stroke: the window says so once its warm-up has run ``WARM_UP_NOTICE_S``, and again when it is done."""
    import time
    from curlsculpt.app.window import WARM_UP_NOTICE_S
    job = _RunningJob()
    window._warm_up, window._warm_up_noticed = job, False
    window._warm_up_started = time.perf_counter()
    window.tick()
    assert "Compiling the sculpting kernels" not in window.statusBar().currentMessage()
    window._warm_up_started = time.perf_counter() - WARM_UP_NOTICE_S - 1.0
    window.tick()
    assert "Compiling the sculpting kernels" in window.statusBar().currentMessage()
    job.finished = True
    window.tick()
    assert "Sculpting kernels ready" in window.statusBar().currentMessage()
    assert window._warm_up is None
    window.tick()                                   # nothing more is said
    assert "Sculpting kernels ready" in window.statusBar().currentMessage()
