"""More than one tool in the window: add one, move either, the parked one never acts (app/tool_actions.py)."""
import numpy as np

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
    reach = c.tool.sdf.bounding_radius + c.R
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
    from curlsculpt.core.paper import PAPER_SCENES
    scene = PAPER_SCENES["fig9"]
    window.menu_actions["figure:fig9"].trigger()              # Demos > The paper's figures > Fig. 9
    assert window._job is not None and window.progress.isVisible()   # waits with a progress bar
    qtbot.waitUntil(lambda: window._job is None, timeout=120_000)
    c = window.controller
    assert c.target_name == "fig9"
    message = window.statusBar().currentMessage()
    assert scene.figure in message and " 0 crossing pairs" in message
    assert len(window.viewport.target_mesh.points) >= len(c.session.vertices)   # shown (crease-split copies)
    assert not window.figure_demo("nosuch")
