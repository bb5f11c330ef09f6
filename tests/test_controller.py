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


def _fast_deep_drag(budget):
    """The default controller after a sphere pressed 0.25 deep in 3 frames and dragged 0.3 in 3 more
    (steps of several parts), with ``step_work_budget = budget``; (controller, ticks, poses stepped)."""
    import numpy as np

    from curlsculpt.core.scenes import drag_stroke
    from controller_ticks import tick_until_done
    c = SculptController()
    c.step_work_budget = budget
    top = float(c.session.vertices[:, 2].max())
    stroke = drag_stroke(c.tool, 0.1, 0.25, 0.3, 6, lift_frames=2)
    stroke = [(p.moved((0.0, 0.0, top)), e) for p, e in stroke]
    c.play_stroke(stroke, exact=False)
    ticks, stepped = 0, []
    while c.playing:
        c.tick()
        ticks += 1
        stepped.append(c.pose.position.copy())
    tick_until_done(c)
    c.stop_stroke()
    return c, ticks, np.array(stepped), stroke


def test_a_tick_plays_a_fast_step_only_up_to_its_work_budget_and_the_stroke_still_ends_where_it_says():
    import numpy as np

    from curlsculpt.core.geometry.mesh import closed_manifold_problems
    whole, ticks_whole, _, stroke = _fast_deep_drag(None)
    c, ticks, stepped, _ = _fast_deep_drag(1)
    assert ticks > ticks_whole                                  # the budget split steps over ticks
    np.testing.assert_array_equal(c.pose.position, stroke[-1][0].position)
    # every stroke pose is reached, in order, and the tool never goes past the next one
    reached = [np.flatnonzero(np.all(stepped == p.position, axis=1)) for p, _ in stroke[1:]]
    assert all(len(r) for r in reached) and all(a[0] < b[0] for a, b in zip(reached, reached[1:]))
    assert closed_manifold_problems(c.session.vertices, c.session.faces) == []
    assert abs(c.drift_pct - whole.drift_pct) < 2e-3


def test_a_stroke_played_exact_is_stepped_whole_whatever_the_budget():
    """Scene files and the print demos play exact (as headless): a work budget does not split their steps."""
    import numpy as np
    c0, ticks0, _, _ = _fast_deep_drag(None)
    c = SculptController()
    c.step_work_budget = 1
    top = float(c.session.vertices[:, 2].max())
    from curlsculpt.core.scenes import drag_stroke
    stroke = drag_stroke(c.tool, 0.1, 0.25, 0.3, 6, lift_frames=2)
    c.play_stroke([(p.moved((0.0, 0.0, top)), e) for p, e in stroke])
    ticks = 0
    while c.playing:
        c.tick()
        ticks += 1
    assert ticks == ticks0
    np.testing.assert_array_equal(c.session.vertices, c0.session.vertices)
