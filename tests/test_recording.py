"""File ▸ Record and File ▸ Play (app/recording.py): a recorded window session replays headless to its mesh."""
import numpy as np
import pytest
from PySide6 import QtWidgets

from curlsculpt.core import scene_file as sf


def _hold(window, direction, ticks):
    c = window.controller
    c.key_down(direction)
    for _ in range(ticks):
        window.tick()
    c.key_up(direction)


def _stroke(window, turn=True):
    """Down lifted, press engaged, drag sideways turning, lift: every kind of frame."""
    c = window.controller
    _hold(window, "down", 3)                        # lifted, still clear of the surface
    assert c.set_engaged(True)
    _hold(window, "down", 10)
    _hold(window, "right", 6)
    if turn:
        _hold(window, "turn_left", 3)
    c.set_engaged(False)
    _hold(window, "up", 4)


def _assert_same_mesh(result, session):
    assert len(result["faces"]) == len(session.faces)
    assert np.array_equal(result["faces"], session.faces)
    scale = np.abs(session.vertices).max()
    assert np.abs(result["vertices"] - session.vertices).max() <= 1e-9 * scale


def test_record_and_play_are_in_the_file_menu(window):
    from curlsculpt.app.menus import MENUS
    assert {"record_dialog", "play_scene_dialog"} <= set(dict(MENUS)["&File"])
    assert window.menu_actions["record_dialog"].text() == "Record strokes to a scene file..."


def test_a_recorded_session_replays_headless_to_the_same_mesh(window, tmp_path, monkeypatch):
    path = tmp_path / "mine.toml"
    monkeypatch.setattr(QtWidgets.QFileDialog, "getSaveFileName", lambda *a, **k: (str(path), ""))
    window.menu_actions["record_dialog"].trigger()
    assert window.recording is not None
    assert window.menu_actions["record_dialog"].text().startswith("Stop recording")
    before = len(window.controller.session.faces)
    _stroke(window)
    session = window.controller.session
    assert len(session.faces) > before                    # the stroke sculpted (and remeshed)
    window.menu_actions["record_dialog"].trigger()        # stop: the file is written
    assert window.recording is None and path.is_file()
    scene = sf.load_scene(path)
    assert scene.target == sf.TargetEntry(name="slab")
    tool = scene.tools[0]
    assert tool.name == "sphere" and len(tool.keys) == 27                # the start and 26 steps
    assert any(k.engaged for k in tool.keys) and any(k.axis is not None for k in tool.keys)
    _assert_same_mesh(sf.play_scene(scene), session)


def test_a_recording_of_a_sculpted_shape_writes_the_shape_beside_it(window, tmp_path):
    _stroke(window, turn=False)                            # sculpted before the recording
    path = tmp_path / "second.toml"
    assert window.start_recording(path)
    _hold(window, "up", 10)                               # lifted, clear again, to a fresh place
    _hold(window, "left", 12)
    _stroke(window, turn=False)
    session = window.controller.session
    assert window.stop_recording() == path
    scene = sf.load_scene(path)
    assert scene.target.file == "second.target.ply" and (tmp_path / "second.target.ply").is_file()
    assert scene.field.base_length == window.controller.base_length
    _assert_same_mesh(sf.play_scene(scene), session)


def test_an_undo_ends_the_recording_and_keeps_what_was_recorded(window, tmp_path):
    path = tmp_path / "undone.toml"
    assert window.start_recording(path)
    _stroke(window, turn=False)
    window.undo()
    window.tick()
    assert window.recording is None
    assert "Recording ended (a stroke was undone): 23 frames written" in window.statusBar().currentMessage()
    assert len(sf.load_scene(path).tools[0].keys) == 24


def test_a_change_of_R_ends_the_recording(window, tmp_path):
    assert window.start_recording(tmp_path / "r.toml")
    _hold(window, "down", 2)
    window.set_R(0.15)
    window.tick()
    assert window.recording is None
    assert "Recording ended (the session started again" in window.statusBar().currentMessage()


def test_play_a_scene_file_in_the_window(window, qtbot, monkeypatch):
    path = sf.builtin_scene_path("press")
    monkeypatch.setattr(QtWidgets.QFileDialog, "getOpenFileName", lambda *a, **k: (str(path), ""))
    window.play_scene_dialog()
    c = window.controller
    qtbot.waitUntil(lambda: not window.busy and c.playing, timeout=20000)
    assert c.R == 0.1 and c.falloff == "paper"
    qtbot.waitUntil(lambda: not c.playing, timeout=30000)       # on the window's own timer
    headless = sf.play_scene(sf.load_scene(path))
    _assert_same_mesh(headless, c.session)


def test_play_an_effect_scene_in_the_window(window, qtbot):
    """The effect's flow is exact: the rod's own vertices end where the headless run puts them,
    though the window takes 120 ticks of 1.5 degrees where the file says 60 frames."""
    path = sf.builtin_scene_path("twist")
    assert window.play_scene_file(path)
    c = window.controller
    assert c.applying_effect and c.target_name == "twist"
    qtbot.waitUntil(lambda: window._effects_playing is None, timeout=30000)
    assert not c.applying_effect
    headless = sf.play_scene(sf.load_scene(path))
    n0 = len(sf.scene_target(sf.load_scene(path))[0])
    v = c.session.vertices
    assert np.abs(v[:n0] - headless["vertices"][:n0]).max() <= 1e-9 * np.abs(v).max()
    assert np.abs(v[:n0] - sf.scene_target(sf.load_scene(path))[0]).max() > 0.1       # and it did twist


@pytest.mark.parametrize("text, words", [
    ("format = \"curlsculpt-scene\"\nversion = 3\n", "version: this CurlSculpt reads scene files of version 1"),
    (sf.to_toml(sf.scene_to_dict(sf.builtin_scene("press"))).replace("R = 0.1", "R = -1"),
     "field.R: must be a positive number, got -1"),
    (sf.to_toml(sf.scene_to_dict(sf.builtin_scene("clap"))), "it moves 2 tools at once"),
])
def test_a_bad_scene_file_is_a_dialog_and_the_scene_is_kept(window, tmp_path, monkeypatch, text, words):
    shown = []
    monkeypatch.setattr(QtWidgets.QMessageBox, "warning", lambda parent, title, msg: shown.append((title, msg)))
    path = tmp_path / "bad.toml"
    path.write_text(text)
    c = window.controller
    session, faces = c.session, c.session.faces.copy()
    assert window.play_scene_file(path) is False
    assert len(shown) == 1 and shown[0][0] == "Play scene"
    assert str(path) in shown[0][1] and words in shown[0][1]
    assert c.session is session and np.array_equal(c.session.faces, faces) and not c.playing


def test_closing_the_window_writes_the_recording(window, tmp_path):
    path = tmp_path / "closed.toml"
    assert window.start_recording(path)
    _hold(window, "down", 4)
    window.close()
    assert len(sf.load_scene(path).tools[0].keys) == 5
