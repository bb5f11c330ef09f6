"""More than one tool in the window: add one, move either, the parked one never acts (app/tool_actions.py)."""
import numpy as np
import pytest

from curlsculpt.app.viewport import pose_matrix


def press(window, depth=0.08, ticks=200):
    """Engage, press the moving tool ``depth`` below the target's top under it, and lift it."""
    c = window.controller
    top = float(c.session.vertices[:, 2].max())
    hover = c.pose.position[2]
    assert window.controller.set_engaged(True)
    c.set_goal_z(top - depth - c.tool.lowest)
    for _ in range(ticks):
        window.tick()
        if np.allclose(c.pose.position, c.goal.position):
            break
    window.set_engaged(False)
    c.set_goal_z(hover)
    for _ in range(ticks):
        window.tick()
        if np.allclose(c.pose.position, c.goal.position):
            break


def near(vertices, xy, radius):
    return np.linalg.norm(vertices[:, :2] - np.asarray(xy)[None], axis=1) < radius


def test_a_second_tool_moves_while_the_first_stays_parked_and_never_acts(window):
    c, vp = window.controller, window.viewport
    first_tool, first_pose = c.tool, c.pose
    window.trigger("add_tool")
    assert [t for t, _ in c.parked] == [first_tool] and c.parked[0][1] is first_pose
    assert len(vp.parked_actors) == 1
    np.testing.assert_allclose(vp.parked_actors[0].user_matrix, pose_matrix(first_pose))
    reach = c.tool.sdf.bounding_radius + c.band_max                # the band at its widest (the lever band's)
    gap = np.linalg.norm(c.pose.position[:2] - first_pose.position[:2])
    assert gap > 2.0 * reach                                      # side by side, bands apart
    top = float(c.session.vertices[:, 2].max())
    press(window)
    v = c.session.vertices
    assert v[near(v, c.pose.position[:2], reach), 2].min() < top - 0.05     # the moving tool printed
    under_parked = near(v, first_pose.position[:2], reach) & (v[:, 2] > top - 1e-9 - 0.5 * c.R)
    assert under_parked.sum() > 50
    assert np.all(v[under_parked, 2] == top)                      # the parked one did not act: flat, untouched
    second_pose = c.pose
    window.trigger("switch_tool")                                 # move the first again, park the second
    assert c.tool is first_tool and c.pose is first_pose
    assert len(c.parked) == 1 and c.parked[0][1] is second_pose
    np.testing.assert_allclose(vp.parked_actors[0].user_matrix, pose_matrix(second_pose))
    tris = len(c.session.faces)
    press(window)
    v = c.session.vertices
    assert v[near(v, first_pose.position[:2], reach), 2].min() < top - 0.05
    assert len(c.session.faces) >= tris
    window.trigger("undo")                                        # back across the switch: one print left
    assert len(c.session.faces) == tris
    window.trigger("toggle_tool_visible")
    assert not vp.parked_actors[0].GetVisibility()
    window.trigger("toggle_tool_visible")
    window.trigger("remove_parked_tools")
    assert c.parked == [] and vp.parked_actors == []


def test_switching_with_one_tool_says_how_to_add_one(window):
    window.trigger("switch_tool")
    assert "Shift+A" in window.statusBar().currentMessage()


def test_the_scene_takes_at_most_max_tools(window):
    c = window.controller
    for _ in range(c.MAX_TOOLS - 1):
        window.trigger("add_tool")
    assert len(c.parked) == c.MAX_TOOLS - 1
    window.trigger("add_tool")
    assert len(c.parked) == c.MAX_TOOLS - 1
    assert "the most it takes" in window.statusBar().currentMessage()


def test_a_paper_figure_from_the_demos_menu_plays_off_the_gui_thread_and_becomes_the_target(window, qtbot):
    from curlsculpt.core.scene_registry import named_scene
    scene = named_scene("fig9")
    window.menu_actions["figure:fig9"].trigger()              # Demos > The paper's figures > Fig. 9
    assert window._job is not None and window.progress.isVisible()   # waits with a progress bar
    qtbot.waitUntil(lambda: window._job is None, timeout=120_000)
    c = window.controller
    assert c.target_name == "fig9"
    message = window.statusBar().currentMessage()
    assert scene.figure in message and " 0 crossing pairs" in message
    assert len(window.viewport.target_mesh.points) >= len(c.session.vertices)   # shown (crease-split copies)
    assert not window.figure_demo("nosuch")


def test_mirror_mode_prints_the_mirror_image_across_the_middle_at_the_same_time(window):
    from curlsculpt.core.scenes import surface_height
    from curlsculpt.core.tool.spec import make_tool
    c, vp = window.controller, window.viewport
    window._tool_ready(make_tool("foot"))                       # an asymmetric tool: a left foot
    c.set_field(0.15, "smooth")                                 # the footprint's field (R 0.1 folds: issue 12)
    c.set_goal_xy(c.mirror_x - 0.45, 0.0)
    for _ in range(20):
        window.tick()
    window.trigger("toggle_mirror")
    assert c.mirror and len(c.session.tools) == 2 and vp.mirror_actor is not None
    mirrored = c.mirrored_pose(c.pose)
    np.testing.assert_allclose(vp.mirror_actor.user_matrix, pose_matrix(mirrored))
    assert mirrored.position[0] == pytest.approx(2 * c.mirror_x - c.pose.position[0])
    assert np.linalg.det(mirrored.rotation) == pytest.approx(1.0)
    top = float(c.session.vertices[:, 2].max())
    press(window, depth=0.05)
    v, f = c.session.vertices, c.session.faces
    x = c.pose.position[0]
    for dy in (-0.2, 0.0, 0.2):                                 # heel, arch, ball: printed on both sides alike
        left = surface_height(v, f, x, dy)
        right = surface_height(v, f, 2 * c.mirror_x - x, dy)
        assert left < top - 0.01 and right == pytest.approx(left, abs=0.004)
    assert c.finish_live_check() == 0
    window.trigger("toggle_mirror")
    assert not c.mirror and len(c.session.tools) == 1 and vp.mirror_actor is None


def test_the_mirrored_tool_is_the_mirror_image_of_the_tool():
    from curlsculpt.core.geometry.mesh import signed_volume
    from curlsculpt.core.tool.spec import make_tool, mirrored_tool
    tool = make_tool("foot")
    image = mirrored_tool(tool)
    rng = np.random.default_rng(7)
    p = rng.uniform(-0.3, 0.3, (4000, 3))
    d0, g0 = tool.sdf.evaluate(p * [-1.0, 1.0, 1.0])
    d1, g1 = image.sdf.evaluate(p)
    finite = np.isfinite(d0)
    assert finite.sum() > 3000
    np.testing.assert_allclose(d1[finite], d0[finite], rtol=0, atol=1e-12)
    np.testing.assert_allclose(g1[finite], g0[finite] * [-1.0, 1.0, 1.0], rtol=0, atol=1e-10)
    assert signed_volume(image.vertices, image.faces) == pytest.approx(signed_volume(tool.vertices, tool.faces))
    assert mirrored_tool(make_tool("sphere")).sdf.radius == make_tool("sphere").sdf.radius


def test_in_mirror_mode_both_bands_tint_the_target(window):
    c, vp = window.controller, window.viewport
    c.set_goal_xy(c.mirror_x - 0.5, 0.0)
    for _ in range(20):
        window.tick()
    window.trigger("toggle_mirror")
    top = float(c.session.vertices[:, 2].max())
    c.set_goal_z(top + 0.5 * c.R - c.tool.lowest)               # both bands reach the slab
    window.tick()
    both = np.union1d(c.session.vertices_in_band(), c.session.vertices_in_band(c.mirrored_pose(c.pose), tool=1))
    v = c.session.vertices
    assert (v[both, 0] < c.mirror_x).any() and (v[both, 0] > c.mirror_x).any()
    tinted = np.isin(vp.render_source, both)
    assert vp.contact_count == int(tinted.sum()) > 0


def test_recording_in_mirror_mode_writes_the_tool_and_its_mirror_image(window, tmp_path):
    """The sphere is its own mirror image: both go into the file as spheres (a mesh tool's
    mirror image goes in as ``mirror = "x"``, tests/test_recording.py)."""
    from curlsculpt.core import scene_file as sf
    window.trigger("toggle_mirror")
    assert window.controller.mirror
    c = window.controller
    assert window.start_recording(tmp_path / "m.toml")
    c.key_down("down")
    for _ in range(3):
        window.tick()
    c.key_up("down")
    window.stop_recording()
    assert [t.name for t in sf.load_scene(tmp_path / "m.toml").tools] == ["sphere", "sphere"]


def test_a_tool_built_for_the_window_has_its_carve_drop_ready_before_the_tick_takes_it(monkeypatch):
    """The footprint's first peak tick (169 ms) was the tick that took the built foot: 45 ms of it was carve
    mode's drop (``reach_down``), which a new session computes once per grid.  The building thread now
    computes it, and the session on the tool takes it as it is."""
    from curlsculpt.app.controller import TOOL_BAND, SculptController
    from curlsculpt.app.tool_actions import tool_for_the_window
    from curlsculpt.core.tool.sdf import SignedDistanceGrid
    from curlsculpt.core.tool.spec import make_tool
    foot = make_tool("foot_left", max_band=TOOL_BAND)
    assert foot.sdf._reach_down is None
    assert tool_for_the_window(foot) is foot and foot.sdf._reach_down is not None
    calls = []
    evaluate = SignedDistanceGrid.evaluate
    monkeypatch.setattr(SignedDistanceGrid, "evaluate",
                        lambda self, *a, **k: calls.append(1) or evaluate(self, *a, **k))
    c = SculptController()
    c.set_mode("carve")
    c.set_tool(foot)
    assert c.tool is foot and calls == []                     # the session did not evaluate the grid again
