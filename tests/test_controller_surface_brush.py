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
    """The press's travel ends with the tool in the target: the engage is refused and says why."""
    import curlsculpt.app.controller.surface_brush as ctl
    c, clock, down = _brush_controller()
    monkeypatch.setattr(ctl, "HOVER_CLEARANCE_R", -0.5)      # "hovering" 0.05 inside the slab
    assert c.brush_press(down(0.0, 0.0), [0.0, -3.0, 3.0])
    clock.t += 1 / 30
    c.tick()
    assert not c.brushing and not c.engaged
    assert "inside the target" in c.notice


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
