"""The controller itself (app/controller/sculpt_controller.py) without a window: engaging and the
sessions it starts.  Each of its parts has a test file of its own, test_controller_<part>.py."""
from curlsculpt.app.controller import SculptController


def test_engaging_inside_the_target_is_refused_with_a_notice():
    c = SculptController()
    top = float(c.session.vertices[:, 2].max())
    c.pose = c.goal = c.pose.moved((0.0, 0.0, top - (c.pose.position[2] + c.tool.lowest) - 0.05))
    assert not c.set_engaged(True)
    assert not c.engaged and "inside the target" in c.notice
    c.pose = c.goal = c.start_pose()
    assert c.set_engaged(True) and c.engaged


def test_a_new_session_starting_engaged_inside_the_target_lifts_the_tool_with_a_notice():
    c = SculptController()
    top = float(c.session.vertices[:, 2].max())
    assert c.set_engaged(True)
    # Engaged with the tool in the target (which the field itself never lets
    # happen), then a new session: its first frame finds the tool inside.
    c.pose = c.pose.moved((0.0, 0.0, top - (c.pose.position[2] + c.tool.lowest) - 0.05))
    c.goal = c.pose.moved((0.0, 0.0, -0.01))
    c.set_R(0.12)
    before = c.session.vertices.copy()
    result = c.tick()
    assert result.stats is None and not c.engaged
    assert "inside the target" in c.notice
    assert (c.session.vertices == before).all()
    assert c.undo_stack == []                 # the refused frame left no snapshot behind
