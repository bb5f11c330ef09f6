"""The controller's input goals (app/controller/input_goals.py): keys, drags and clicks, by the time held."""
import numpy as np
import pytest

from curlsculpt.app.controller import SculptController

from controller_ticks import FakeClock, brush_controller as _brush_controller


def test_goal_moves_in_its_plane_or_in_depth():
    c = SculptController()
    z = c.goal.position[2]
    c.set_goal_xy(0.2, -0.1)
    np.testing.assert_array_equal(c.goal.position, [0.2, -0.1, z])
    c.set_goal_z(z + 0.05)
    np.testing.assert_array_equal(c.goal.position, [0.2, -0.1, z + 0.05])


def test_tilt_and_roll_keys_turn_the_tool_about_horizontal_axes():
    c = SculptController()
    up = np.array([0.0, 0.0, 1.0])
    for direction, axis in (("tilt_back", c.view_right), ("roll_right", c.view_forward)):
        c.pose = c.goal = c.pose.__class__(c.pose.position)
        c.key_down(direction)
        for _ in range(5):
            c.tick()
        c.key_up(direction)
        tilted = c.pose.rotation @ up
        assert np.degrees(np.arccos(tilted @ up)) > 2.0                  # no longer upright
        assert abs(tilted @ axis) < 1e-12                               # turned about that axis
    c.key_down("tilt_back")
    c.tick()
    c.key_up("tilt_back")
    assert c.pose.rotation @ c.view_forward @ up > 0                    # tilting back raises the far side


def test_the_tool_reaches_a_dragged_goal_at_the_next_tick_however_far():
    """Regression: the tool's speed was capped per tick, so at 12 fps it reached
    the end of a 1.45 s drag 6.8 s late.  A drag now costs substeps, not lag: one
    tick, one step of the session, played as recorded frames of at most
    MOST_FRAME_SUBSTEPS substeps each (the session's fast strokes)."""
    from curlsculpt.core import constants
    c = SculptController()
    top = float(c.session.vertices[:, 2].max())
    c.set_goal_z(top + c.R - c.tool.lowest + 0.01)
    c.tick()
    assert c.set_engaged(True)
    start, frame = c.session.recording.n_frames, c.session.frame
    far = c.pose.position[:2] + [0.5, 0.0]
    c.set_goal_xy(*far)
    c.tick()
    np.testing.assert_array_equal(c.pose.position[:2], far)
    assert c.session.frame == frame + 1
    substeps = c.session.recording.arrays().substeps[start:]
    assert len(substeps) > 1 and substeps.max() <= constants.MOST_FRAME_SUBSTEPS
    c.key_down("left")                      # keys still move a bounded step per tick
    c.tick()
    c.key_up("left")
    assert 0 < np.linalg.norm(c.pose.position[:2] - far) <= c.speed + 1e-12


def test_held_keys_move_by_the_time_held_not_by_the_ticks():
    """Issue 24: holding Right 4 s moves the tool as far on a fast slab (20 ticks a second) as on
    a slow target (2 ticks a second): ``key_speed`` times the time held, to the release."""
    moved = []
    for dt in (0.05, 0.2, 0.5):               # up to KEY_MAX_DT a tick
        clock = FakeClock()
        c = SculptController(clock=clock)
        x0 = c.pose.position.copy()
        c.key_down("right", timed=True)
        while clock.t + dt <= 104.0 + 1e-9:
            clock.t += dt
            c.tick()
        clock.t = 104.0                           # released between two ticks
        c.key_up("right")
        c.tick()
        moved.append(c.pose.position - x0)
        assert not c.held
    for m in moved:
        np.testing.assert_allclose(m, [4.0 * c.key_speed, 0.0, 0.0], atol=1e-12)


def test_a_timed_key_turns_by_the_time_held_and_shift_is_a_quarter():
    clock = FakeClock()
    c = SculptController(clock=clock)
    c.key_down("turn_left", timed=True)
    for _ in range(4):
        clock.t += 0.25
        c.tick()
    c.key_up("turn_left")
    angle = np.arctan2(c.pose.rotation[1, 0], c.pose.rotation[0, 0])
    assert angle == pytest.approx(c.key_turn_rate * 1.0, abs=1e-12)
    x0 = c.pose.position.copy()
    c.fine = True
    c.key_down("left", timed=True)
    for _ in range(4):
        clock.t += 0.5
        c.tick()
    c.key_up("left")
    np.testing.assert_allclose(c.pose.position - x0, [-0.25 * 2.0 * c.key_speed, 0.0, 0.0], atol=1e-12)


def test_a_stall_of_the_window_does_not_fling_a_held_key():
    clock = FakeClock()
    c = SculptController(clock=clock)
    x0 = c.pose.position.copy()
    c.key_down("right", timed=True)
    clock.t += 10.0                                # one tick 10 s late
    c.tick()
    c.key_up("right")
    from curlsculpt.app.controller import KEY_MAX_DT
    assert c.pose.position[0] - x0[0] == pytest.approx(KEY_MAX_DT * c.key_speed, abs=1e-12)


def test_a_ctrl_click_far_away_while_engaged_travels_at_the_bounded_speed():
    """The plane drag's press (``set_goal_position(..., press=True)``): engaged, the tool goes to a
    goal 1.4 away at the brush's max speed, never in one tick; then the drag follows at once."""
    c, clock, _ = _brush_controller()
    top = float(c.session.vertices[:, 2].max())
    c.goal = c.pose = c.pose.moved((0.0, 0.0, top + c.R - c.pose.position[2] - c.tool.lowest))
    c.session.pose = c.pose
    assert c.set_engaged(True)
    far = c.pose.position + [1.0, 1.0, 0.0]
    c.set_goal_position(far, press=True)
    steps, last = [], c.pose.position.copy()
    for _ in range(60):
        clock.t += 0.05
        c.tick()
        steps.append(np.linalg.norm(c.pose.position - last))
        last = c.pose.position.copy()
        if np.array_equal(c.pose.position, far):
            break
    assert np.array_equal(c.pose.position, far)
    assert max(steps) <= c.brush_settings.max_speed * 0.05 + 1e-12 and len(steps) >= 14
    c.set_goal_position(far + [0.3, 0.0, 0.0])           # caught up: a drag follows at the next tick
    clock.t += 0.05
    c.tick()
    np.testing.assert_array_equal(c.pose.position, far + [0.3, 0.0, 0.0])
