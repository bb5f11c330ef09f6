"""The controller's target (app/controller/loaded_target.py): loading, its unit, and where a tool starts over it."""
import numpy as np
import pytest

from curlsculpt.app.controller import FieldSettings, SculptController
from curlsculpt.core.geometry.mesh import median_edge_length
from curlsculpt.core.scenes import press_stroke

from controller_ticks import play_to_end as _play


def test_a_target_with_bad_indices_is_refused_and_the_scene_kept():
    import pytest
    c = SculptController()
    v, f = c.base
    before = c.session
    with pytest.raises(ValueError, match="index vertices"):
        c.set_target((v, np.vstack([f, [[0, 1, 10 ** 6]]])))
    assert c.session is before and c.base_length == median_edge_length(v, f)


def test_press_site_is_under_the_tool_or_the_middle_of_the_target():
    from curlsculpt.core.flow.motion import Pose
    c = SculptController()
    c.pose = c.goal = Pose([0.3, -0.2, c.pose.position[2]])
    x, y, top = c.press_site()
    assert (x, y) == (0.3, -0.2) and top == 0.0                     # the slab's top is z = 0
    c.pose = c.goal = Pose([5.0, 5.0, c.pose.position[2]])          # beside the slab
    x, y, top = c.press_site()
    v = c.session.vertices
    np.testing.assert_array_equal([x, y], 0.5 * (v.min(axis=0)[:2] + v.max(axis=0)[:2]))
    assert top == 0.0


def test_a_target_in_other_units_scales_the_scene_with_it(ico_tool_mesh, ico_grid):
    """A slab in millimetres (a thousandth of the unit one) gets R, the tool, the key speed and
    the R range a thousandth as large, and a press into it prints like the unit press."""
    from curlsculpt.core.geometry.shapes import earth_slab
    from curlsculpt.core.tool.spec import SPHERE_RADIUS
    v, f = earth_slab()
    unit_run = SculptController()
    prints = []
    for scale in (1.0, 1e-3):
        from curlsculpt.core.tool.spec import ToolSpec
        mesh_tool = ToolSpec("ico", ico_grid, -0.3, *ico_tool_mesh)
        c = SculptController() if scale == 1.0 else SculptController(mesh_tool, settings=FieldSettings(R=0.1))
        c.set_target((v * scale, f), name="slab")
        assert c.unit == scale and c.R == pytest.approx((FieldSettings().R if scale == 1.0 else 0.1) * scale)
        assert c.tool.name == "sphere" and c.tool.sdf.radius == pytest.approx(SPHERE_RADIUS * scale)
        assert c.speed == pytest.approx(unit_run.speed * scale)
        assert c.R_range == pytest.approx(tuple(x * scale for x in unit_run.R_range))
        assert c.tool_to_rebuild == (None if scale == 1.0 else "ico")       # the window rebuilds it at that scale
        top = float(c.session.vertices[:, 2].max())
        _play(c, [(p.moved((0.0, 0.0, top)), e) for p, e in press_stroke(c.tool, c.R, 0.1 * scale, 30)])
        prints.append((top - c.session.vertices[:, 2][np.abs(c.session.vertices[:, 2] - top) < 0.2 * scale].min())
                      / scale)
        assert abs(c.drift_pct) < 0.05
    assert prints[1] == pytest.approx(prints[0], rel=1e-6)
    c.set_target("slab")                                  # back to the unit scene
    assert c.unit == 1.0 and c.R == pytest.approx(0.1)


def test_a_target_in_other_units_that_cannot_be_used_changes_nothing():
    c = SculptController()
    R, tool, unit = c.R, c.tool, c.unit
    with pytest.raises(ValueError):
        c.set_target((np.array([[0, 0, 0], [1e3, 0, 0], [0, 1e3, 0.0]]), np.array([[0, 1, 2]])))
    assert (c.R, c.tool, c.unit) == (R, tool, unit)


def test_a_key_held_after_a_fold_stop_does_not_wait_for_the_backstop(monkeypatch):
    """Holding PageDown for 3 s in the window pushed the sphere through the slab, the fold stop ended the
    stroke and its backstop went to the worker; the next tick, Right still held, clamped the goal to the
    target's box through ``SculptController.session``, which waits for that backstop: the window froze for
    46 s.  Lifted key motion and the brush's hover read the shape as it is and never touch ``session``."""
    from controller_ticks import brush_controller
    c, clock, down = brush_controller()
    hit = down(0.2, 0.1)                                   # the pointer's ray, cast as the window does
    waited = []
    real = SculptController.session

    def session_that_waits(self):
        waited.append(True)
        return real.fget(self)
    monkeypatch.setattr(SculptController, "session", property(session_that_waits, real.fset))
    start = c.pose.position.copy()
    c.key_down("right", timed=True)
    for _ in range(3):
        clock.t += 1 / 30
        c.tick()
    c.key_up("right")
    assert c.pose.position[0] > start[0]                   # the held key moved the tool, lifted
    assert c.brush_hover(hit)
    clock.t += 1 / 30
    c.tick()
    assert waited == []


def test_holding_pagedown_stops_the_tool_R_above_the_slabs_bottom_instead_of_pushing_it_through():
    """In the window, PageDown held for 3 s took the sphere 0.75 down (0.25 a second), through the
    0.5-thick slab and out of its underside; the drag after it folded the surface (the fold stop,
    drift -0.11 %).  Engaged key motion now stops where the tool's lowest point is R above the
    target's bottom, says so once, and the stroke goes on unstopped with its volume kept."""
    from controller_ticks import FakeClock
    clock = FakeClock()
    c = SculptController(clock=clock)
    bottom = float(c.session.vertices[:, 2].min())
    assert c.set_engaged(True)
    c.key_down("down", timed=True)
    notices = []
    for _ in range(90):
        clock.t += 1 / 30
        c.tick()
        if c.notice:
            notices.append(c.notice)
            c.notice = None
    c.key_up("down")
    assert c.engaged and c.session.stroke_stopped is None
    assert c.pose.position[2] + c.tool.lowest == pytest.approx(bottom + c.R, abs=1e-12)
    assert len(notices) == 1 and "R above the target's bottom" in notices[0]
    assert abs(c.drift_pct) < 0.05
    c.key_down("up", timed=True)                 # up is free: the floor never holds a tool down
    clock.t += 1 / 30
    c.tick()
    assert c.pose.position[2] + c.tool.lowest > bottom + c.R


def test_engaging_a_brush_press_or_an_effect_while_a_backstop_runs_says_so_instead_of_freezing(monkeypatch):
    """Space, a brush press or T while the last stroke's backstop ran in the worker went through
    ``SculptController.session``, which waits for it on the GUI thread (up to 60 s).  Each is refused
    now with a notice that says what to do, nothing starts, and nothing waits."""
    from curlsculpt.app.controller.stroke_backstop import StrokeBackstop
    from controller_ticks import brush_controller
    c, clock, down = brush_controller()
    hit = down(0.0, 0.0)
    before = c.session.vertices.copy()
    monkeypatch.setattr(StrokeBackstop, "busy", property(lambda self: True))
    monkeypatch.setattr(type(c.backstop.runner), "done", lambda self: False)
    monkeypatch.setattr(type(c.backstop.runner), "pairs", property(lambda self: 416), raising=False)

    def no_waiting(self):
        raise AssertionError("waited for the backstop")
    monkeypatch.setattr(SculptController, "session", property(no_waiting))
    for act in (lambda: c.set_engaged(True), lambda: c.brush_press(hit, [0.0, -3.0, 3.0]),
                lambda: c.effect_key(1)):
        c.notice = None
        assert not act()
        assert "Still resolving the last stroke's 416 crossing pairs" in c.notice
    assert not c.engaged and not c.brushing and not c.applying_effect
    np.testing.assert_array_equal(c.session_now.vertices, before)
    # The same while the stroke's region is still checked on the thread, before any job: in the window
    # (a drag 0.5 deep that the fold stop ended) Space waited 55.6 s there, through check and job.
    monkeypatch.setattr(StrokeBackstop, "busy", property(lambda self: False))
    monkeypatch.setattr(StrokeBackstop, "checking", property(lambda self: True))
    c.notice = None
    assert not c.set_engaged(True)
    assert "Still resolving the last stroke's crossings" in c.notice
