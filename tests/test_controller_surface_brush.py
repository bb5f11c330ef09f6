"""The controller's surface brush (app/controller/surface_brush.py): hover, stroke, depth."""
import numpy as np
import pytest

from curlsculpt.app.controller import SculptController

from controller_ticks import brush_controller as _brush_controller


def test_brush_hover_shows_the_lifted_tool_clear_above_the_surface_under_the_pointer():
    c, clock, down = _brush_controller()
    assert c.brush_hover(down(0.3, -0.2))
    c.tick()
    np.testing.assert_allclose(c.pose.position, [0.3, -0.2, c.hover_clearance + 0.3], atol=1e-12)
    assert not c.engaged and c.set_engaged(True)          # clear of the target: engaging is allowed there
    assert not c.brush_hover(down(0.0, 0.0))               # engaged (a key stroke): the pointer moves nothing


def test_a_brush_stroke_keeps_the_tool_at_the_set_depth_below_the_surface_as_it_began():
    """Press, drag 0.5 along the slab, release: the press's tick moves the tool lifted over the
    press, then it goes in engaged; once in, its lowest point stays at the depth below the slab's
    top as it was (z = 0), whatever the groove does; the release lifts it, the print stays."""
    c, clock, down = _brush_controller()
    c.set_brush(depth=0.04)
    before = c.session.vertices.copy()
    assert c.brush_press(down(-0.25, 0.0), [-0.25, -3.0, 3.0]) and c.brushing
    clock.t += 1 / 30
    first = c.tick()
    assert first.stats is not None and not first.stats.engaged and c.engaged
    depths, engaged = [], []
    for k in range(40):
        clock.t += 1 / 30
        x = -0.25 + 0.5 * min(1.0, k / 30)
        eye = np.array([x, -3.0, 3.0])
        c.brush_aim(eye, np.array([x, 0.0, 0.0]) - eye)
        result = c.tick()
        if result.stats is not None:               # None: the tool stood still (the pointer too)
            engaged.append(result.stats.engaged)
        if c.brush_stroke.settled:
            depths.append(-(c.pose.position[2] + c.tool.lowest))
    assert all(engaged) and len(engaged) >= 30
    assert len(depths) > 25
    np.testing.assert_allclose(depths, 0.04, atol=1e-12)
    np.testing.assert_allclose(c.pose.position[:2], [0.25, 0.0], atol=1e-12)
    assert c.undo_stack and not np.array_equal(c.session.vertices[:len(before)], before)
    assert c.brush_release() and not c.engaged and not c.brushing
    clock.t += 1 / 30
    result = c.tick()
    assert not result.stats.engaged
    assert c.pose.position[2] + c.tool.lowest == pytest.approx(c.hover_clearance, abs=1e-12)


def test_a_brush_press_far_away_while_engaged_restarts_the_stroke_there():
    """Issue 23: a click far away while engaged made the tool jump 1.4 units in one engaged tick.
    Now the stroke there ends, the tool travels lifted, and is engaged at the new place."""
    c, clock, down = _brush_controller()
    assert c.set_engaged(True)
    start = c.pose.position.copy()
    assert c.brush_press(down(0.9, 0.9), start + [0.0, -3.0, 3.0])
    clock.t += 1 / 30
    travel = c.tick()
    assert not travel.stats.engaged and np.linalg.norm(c.pose.position[:2] - start[:2]) > 1.2
    assert c.engaged


def test_a_refused_brush_engage_cancels_the_stroke_with_the_reason(monkeypatch):
    """The press's travel ends with the tool in the target (and no raise may clear it): the engage is
    refused and says why."""
    import curlsculpt.app.controller.surface_brush as ctl
    c, clock, down = _brush_controller()
    monkeypatch.setattr(ctl, "HOVER_CLEARANCE_R", -0.5)      # "hovering" 0.05 inside the slab
    monkeypatch.setattr(ctl, "BRUSH_CLEAR_RAISES", 0)
    assert c.brush_press(down(0.0, 0.0), [0.0, -3.0, 3.0])
    clock.t += 1 / 30
    c.tick()
    assert not c.brushing and not c.engaged
    assert "inside the target" in c.notice


def test_a_brush_press_beside_a_wall_starts_above_it_and_goes_in():
    """Issue 23: a press beside the wall of an earlier groove put the hovering tool into the wall, and the
    engage was refused ("the tool is inside the target").  Now the start is raised until the tool is
    clear, the tool is engaged there and comes down to the set depth, pressing into the wall beside it."""
    from curlsculpt.core.geometry.shapes import earth_slab
    from curlsculpt.core.geometry.mesh import closed_manifold_problems
    c, clock, down = _brush_controller()
    v, f = earth_slab(48)
    v = v.copy()
    wall = (v[:, 2] == 0.0) & (v[:, 1] > 0.24) & (v[:, 1] < 0.32) & (np.abs(v[:, 0]) < 0.6)
    v[wall, 2] = 0.3                                        # a ridge 0.3 high beside the press
    c.set_target((v, f), name="slab with a wall")
    c.set_brush(depth=0.05)
    volume = c.volume
    hit = down(0.0, 0.45)
    from curlsculpt.app.brush import tool_pose
    old = tool_pose(hit.point, hit.normal, -c.hover_clearance, c.tool, c.pose.rotation, c.brush_settings.along_normal)
    assert len(c.session.vertices_inside_tool(old)) > 0    # where the tool used to start: in the wall
    hover = c.brush.hover_pose(hit)                         # shown where the press will start
    assert hover.position[2] > old.position[2] and len(c.session.vertices_inside_tool(hover)) == 0
    assert c.brush_press(hit, [0.0, -3.0, 3.0])
    clock.t += 1 / 30
    c.tick()
    assert c.brushing and c.engaged and c.notice is None
    np.testing.assert_allclose(c.pose.position, hover.position, atol=1e-12)
    for _ in range(200):
        clock.t += 1 / 30
        c.tick()
        if c.brush_stroke.settled:
            break
    assert c.brush_stroke.settled
    assert -(c.pose.position[2] + c.tool.lowest) == pytest.approx(0.05, abs=1e-12)
    assert c.brush_release()
    c.finish_live_check()
    s = c.session
    assert not closed_manifold_problems(s.vertices, s.faces)
    assert c.volume == pytest.approx(volume, rel=5e-4)


def test_brush_depth_steps_and_stays_in_range():
    from curlsculpt.app.controller import BRUSH_DEPTH_MAX, BRUSH_DEPTH_STEP
    c = SculptController()
    d = c.brush_settings.depth
    assert c.step_brush_depth(+1) == pytest.approx(d + BRUSH_DEPTH_STEP)
    assert c.set_brush(depth=5.0).depth == BRUSH_DEPTH_MAX
    assert c.set_brush(depth=-1.0).depth == 0.0
    with pytest.raises(ValueError, match="lazy_radius"):
        c.set_brush(lazy_radius=-1.0)
    assert c.brush_settings.lazy_radius == 0.0


def test_two_brush_strokes_side_by_side_at_the_default_R_fold_nothing():
    """A new user's first two strokes (carve, 0.05 deep, the second beside the first's wall): at the old
    default R 0.1 the second folded the slab into 11,862 crossing pairs, whose backstop took 58 s (the
    give-up, which undoes the stroke, is at 60 s), and the first left 144.  At the default R 0.15 (the
    prints' R) neither folds."""
    import time

    from curlsculpt.app.controller import FieldSettings
    from curlsculpt.core.geometry.crossings import find_crossings
    from curlsculpt.core.geometry.mesh import closed_manifold_problems
    c, clock, down = _brush_controller()
    assert c.R == FieldSettings().R == 0.15 and c.mode == "carve"
    volume = c.volume
    c.set_brush(depth=0.05)
    for y in (-0.3, 0.05):
        assert c.brush_press(down(-0.5, y), [-0.5, y - 3.0, 3.0])
        for k in range(25):
            clock.t += 0.1                                    # a window at 10 frames a second
            x = -0.5 + 0.9 * min(1.0, (k + 1) / 15)
            eye = np.array([x, y - 3.0, 3.0])
            c.brush_aim(eye, np.array([x, y, 0.0]) - eye)
            c.tick()
        assert c.brush_release()
        clock.t += 0.1
        c.tick()
        while c.backstop_busy:                               # its check runs on a thread: give it the GIL
            time.sleep(0.01)
            clock.t += 0.1
            c.tick()
    s = c.session
    assert c.crossings.stroke_resolved == 0 and len(find_crossings(s.vertices, s.faces)) == 0
    assert c.backstops_given_up == 0 and not closed_manifold_problems(s.vertices, s.faces)
    assert s.vertices[:, 2].min() < -0.045                    # the grooves are there
    assert abs(c.volume - volume) <= 5e-4 * volume
