"""File ▸ Record and File ▸ Play (app/recording.py): a recorded window session replays headless to its mesh."""
import numpy as np
import pytest
from PySide6 import QtWidgets

from curlsculpt.core import constants
from curlsculpt.core import scene_file as sf
from curlsculpt.core.scene_registry import builtin_scene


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
    window.set_R(0.12)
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


# The bad files are written when the test runs, not at collection: the clap's file form builds its
# fists, whose tool grids (and a cold clone's compile of the grid kernels) cost every worker 19 s before
# its first test.
@pytest.mark.parametrize("make_text, words", [
    (lambda: "format = \"curlsculpt-scene\"\nversion = 5\n", "version: this CurlSculpt reads scene files of version 1"),
    (lambda: sf.to_toml(sf.scene_to_dict(builtin_scene("press"))).replace("R = 0.1", "R = -1"),
     "field.R: must be a positive number, got -1"),
    (lambda: sf.to_toml(sf.scene_to_dict(builtin_scene("clap"))).replace("[-1.2575000000000003, 0.0, 0.0]",
                                                                            "[-1.2575000000000003, 0.0]", 1),
     "tools[0].keys[0].position: must be 3 finite numbers"),
], ids=["version", "radius", "position"])
def test_a_bad_scene_file_is_a_dialog_and_the_scene_is_kept(window, tmp_path, monkeypatch, make_text, words):
    text = make_text()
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


# ---------------------------------------------------------------- several tools
def _two_presses(tmp_path, frames=12):
    """A small scene of two spheres pressing the coarse slab side by side, the second a little later."""
    R, radius = 0.1, 0.2
    hover, low = radius + 1.05 * R, radius - 0.06

    def press(x, start, turn=None):
        axis, degrees = (None, 0.0) if turn is None else ((0.0, 0.0, 1.0), turn)
        return [sf.Key(0, (x, 0.0, hover)), sf.Key(start, (x, 0.0, hover)),
                sf.Key(start + frames // 2, (x, 0.0, low), True, axis, degrees),
                sf.Key(start + frames, (x, 0.0, hover), False, axis, degrees)]
    tools = [sf.ToolEntry(press(-0.5, 1), name="sphere", size=radius),
             sf.ToolEntry(press(0.5, 4, turn=30.0), name="sphere", size=radius)]
    scene = sf.Scene(sf.TargetEntry(slab=sf.Slab(20)), tools, field=sf.FieldSettings(R=R), name="two presses",
                     origin="target_top")
    return sf.save_scene(scene, tmp_path / "two.toml")


def _start_playing(window, qtbot, path):
    c = window.controller
    assert window.play_scene_file(path)
    qtbot.waitUntil(lambda: not window.busy and c.playing, timeout=20000)
    return c


def test_a_scene_of_two_tools_plays_in_the_window_to_the_headless_mesh(window, qtbot, tmp_path):
    path = _two_presses(tmp_path)
    c = _start_playing(window, qtbot, path)
    target = sf.scene_target(sf.load_scene(path))
    assert len(c.scene_tools) == 1 and len(c.session.tools) == 2 and c.scene_progress[1] == 16
    assert window.viewport.mirror_shown is c.scene_tools[0]          # the second tool is drawn
    assert "Playing two presses: 2 tools, 16 frames" in window.statusBar().currentMessage()
    seen = set()
    while c.playing:                                      # on the window's own timer
        qtbot.wait(5)
        seen.add((c.engaged, tuple(c.scene_engaged)))
    assert {(True, (False,)), (True, (True,)), (False, (True,))} <= seen      # each alone, and both at once
    headless = sf.play_scene(sf.load_scene(path))
    assert len(headless["faces"]) > len(target[1])        # the presses remeshed
    diff = np.abs(headless["vertices"] - c.session.vertices).max()
    print(f"two presses: window {len(c.session.faces)} triangles, headless {len(headless['faces'])}, "
          f"max vertex difference {diff:.3g}")
    _assert_same_mesh(headless, c.session)
    # The other tool is parked where it ended; the moving one goes on alone.
    assert c.scene_tools == [] and len(c.session.tools) == 1 and len(c.parked) == 1
    assert np.array_equal(c.parked[0][1].position, headless["session"].poses[1].position)
    assert window.viewport.mirror_shown is None and len(window.viewport.parked_actors) == 1
    window.tick()
    assert "two presses done" in window.statusBar().currentMessage().lower()
    # One undo step: the target as it was before the play.
    window.undo()
    assert np.array_equal(c.session.faces, target[1]) and np.array_equal(c.session.vertices, target[0])


def test_esc_stops_a_scene_of_two_tools_and_undo_takes_it_back(window, qtbot, tmp_path):
    path = _two_presses(tmp_path, frames=40)
    c = _start_playing(window, qtbot, path)
    target = sf.scene_target(sf.load_scene(path))
    qtbot.waitUntil(lambda: c.scene_progress[0] >= 12, timeout=20000)
    faces = len(c.session.faces)
    assert faces > len(target[1])
    window.stop_stroke()                                  # Esc
    assert not c.playing and c.scene_progress is None and c.scene_tools == [] and not c.engaged
    assert len(c.session.tools) == 1 and len(c.parked) == 1 and len(c.session.faces) == faces
    window.tick()
    assert "The scene stopped at frame" in window.statusBar().currentMessage()
    for _ in range(5):                                    # the tool moves on alone, lifted
        window.tick()
    window.undo()
    assert np.array_equal(c.session.vertices, target[0]) and np.array_equal(c.session.faces, target[1])


def test_the_shipped_clap_builds_both_fists_and_starts_playing(window, qtbot):
    c = _start_playing(window, qtbot, sf.builtin_scene_path("clap"))
    assert len(c.scene_tools) == 1 and c.tool is c.scene_tools[0]     # one fist built, used twice
    assert c.R == 0.15 and c.falloff == "smooth" and c.band_detail
    window.stop_stroke()
    assert len(c.parked) == 1


def _record_in_mirror_mode(window, path):
    """A stroke recorded to ``path`` in mirror mode, off the middle: (the window's session, the file's scene)."""
    c = window.controller
    c.set_goal_position(c.pose.position - (0.6, 0.0, 0.0))
    window.tick()
    window.toggle_mirror()
    assert c.mirror
    assert window.start_recording(path)
    _stroke(window)
    session = c.session
    assert len(session.tools) == 2
    assert window.stop_recording() == path
    return session, sf.load_scene(path)


def test_a_mirror_mode_session_records_both_tools_and_replays_headless(window, tmp_path):
    c = window.controller
    session, scene = _record_in_mirror_mode(window, tmp_path / "mirrored.toml")
    assert [t.name for t in scene.tools] == ["sphere", "sphere"] and len(scene.tools[1].keys) == 27
    assert scene.tools[1].keys[5].position[0] == 2 * c.mirror_x - scene.tools[0].keys[5].position[0]
    result = sf.play_scene(scene)
    print(f"mirror recording: window {len(session.faces)} triangles, headless {len(result['faces'])}, "
          f"max vertex difference {np.abs(result['vertices'] - session.vertices).max():.3g}")
    _assert_same_mesh(result, session)


def test_a_mirror_mode_session_with_a_mesh_tool_records_its_mirror_image_and_replays_headless(window, qtbot,
                                                                                               tmp_path):
    """The mirror image is written as the tool with ``mirror = "x"`` (version 2): built with the
    window's ``mirrored_tool``, the reflected grid, so the replay is the window's mesh."""
    from curlsculpt.app.controller import TOOL_BAND
    from curlsculpt.core.tool.spec import make_tool
    c = window.controller
    # built as the window builds a library tool (tool_actions.py): the grid the clap's fists share
    window._tool_ready(make_tool("fist", size=c.library_size("fist"), max_band=TOOL_BAND * c.unit))
    assert c.tool.name == "fist" and c.tool.vertices is not None
    path = tmp_path / "fists.toml"
    session, scene = _record_in_mirror_mode(window, path)
    assert [(t.name, t.mirror) for t in scene.tools] == [("fist", None), ("fist", "x")]
    assert scene.tools[1].size == scene.tools[0].size and scene.tools[1].max_band == scene.tools[0].max_band
    assert len(scene.tools[1].keys) == 27 and "version = 4" in path.read_text()     # mirrored, lever band, carve mode
    assert scene.tools[1].keys[5].position[0] == 2 * c.mirror_x - scene.tools[0].keys[5].position[0]
    image = sf.scene_tool(scene, 1)
    assert np.array_equal(image.sdf.coeffs, c.mirror_tool().sdf.coeffs)
    assert np.array_equal(image.sdf.origin, c.mirror_tool().sdf.origin)
    result = sf.play_scene(scene)
    diff = np.abs(result["vertices"] - session.vertices).max() if len(result["faces"]) == len(session.faces) else None
    print(f"mirror recording, fist: window {len(session.faces)} triangles, headless {len(result['faces'])}, "
          f"max vertex difference {diff}")
    assert len(session.faces) > len(sf.scene_target(scene)[1])        # both fists sculpted (and remeshed)
    _assert_same_mesh(result, session)
    # Played back in the window: the fist and its mirror image, two tools built (not one).
    c = _start_playing(window, qtbot, path)
    assert not c.mirror and len(c.scene_tools) == 1 and c.scene_tools[0] is not c.tool
    assert np.array_equal(c.scene_tools[0].sdf.coeffs, image.sdf.coeffs)
    qtbot.waitUntil(lambda: not c.playing, timeout=60000)
    _assert_same_mesh(result, c.session)


def test_stopping_a_recording_with_zero_frames_writes_no_unloadable_file(window, tmp_path):
    """The bug: a recording stopped before any frame wrote a file of one key a tool, which load_scene
    refuses (a tool needs 2 keys).  Now nothing is written and the status bar says why."""
    path = tmp_path / "empty.toml"
    assert window.start_recording(path)
    assert window.stop_recording() is None
    assert window.recording is None and not path.exists() and list(tmp_path.iterdir()) == []
    assert "no frames were recorded, so empty.toml was not written" in window.statusBar().currentMessage()
    assert window.menu_actions["record_dialog"].text() == "Record strokes to a scene file..."
    # Ended by itself before a frame (a change of R): the same, with the reason.
    assert window.start_recording(path)
    window.set_R(0.12)
    window.tick()
    assert window.recording is None and not path.exists()
    message = window.statusBar().currentMessage()
    assert "Recording ended (the session started again" in message and "no frames were recorded" in message
    # One frame is a file that loads.
    assert window.start_recording(path)
    _hold(window, "down", 1)
    assert window.stop_recording() == path and len(sf.load_scene(path).tools[0].keys) == 2


def test_gui_scene_file_plays_it_and_writes_a_screenshot(tmp_path):
    """``curlsculpt gui --scene FILE --screenshot F`` plays the scene file to its end, writes F, exits 0."""
    import subprocess
    import sys

    from PIL import Image
    path, out = _two_presses(tmp_path), tmp_path / "end.png"
    cmd = [sys.executable, "-m", "curlsculpt.app.cli", "gui", "--scene"]
    run = subprocess.run(cmd + [str(path), "--screenshot", str(out)], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    rgb = np.asarray(Image.open(out).convert("RGB")).astype(int)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    assert ((r > g + 25) & (g > b + 15)).mean() > 0.05                    # the brown slab
    assert ((b > r + 40) & (b > 150)).mean() > 0.002                      # the pale blue tool, lifted
    bad = subprocess.run(cmd + ["nothing"], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "a scene file (NAME.toml)" in bad.stderr


def test_a_recording_keeps_its_session_past_the_replay_history_bound(window, tmp_path):
    """The controller rebases a long recording on a fresh session once a stroke ends
    (``replay_history_frames``); a scene file being recorded plays that session's frames, so the rebase
    waits until the recording stops, and two strokes longer than the bound record and replay whole."""
    c = window.controller
    c.replay_history_frames = 8
    path = tmp_path / "long.toml"
    assert window.start_recording(path)
    assert c.replay_history_frames is None
    _stroke(window, turn=False)
    _hold(window, "left", 12)
    _stroke(window, turn=False)
    assert c.history_rebases == 0 and c.session.recorded_frames > 8 and window.recording is not None
    session = c.session
    assert window.stop_recording() == path
    _assert_same_mesh(sf.play_scene(sf.load_scene(path)), session)
    assert c.replay_history_frames == constants.REPLAY_HISTORY_FRAMES
