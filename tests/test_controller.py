"""The GUI's controller without a window: sessions, split length, engaging."""
import numpy as np
import pytest

from curlsculpt.app.controller import FieldSettings, SculptController
from curlsculpt.core.geometry.mesh import median_edge_length
from curlsculpt.core.scenes import press_stroke
from curlsculpt.core.tool.spec import make_tool


def _play(c, stroke, limit=2000):
    c.play_stroke(stroke)
    _finish(c, limit)


def _finish(c, limit=2000):
    """Tick until the stroke playing ends."""
    for _ in range(limit):
        if not c.playing:
            return
        c.tick()
    raise AssertionError("the stroke did not finish")


def test_new_session_on_a_refined_print_keeps_the_split_length():
    """Regression: a tool change after a detailed print started a session whose
    split length came from the print's fine edges; the next touch split the
    slab around it into 550,000 triangles."""
    c = SculptController(settings=FieldSettings(band_detail=True, R=0.15, falloff="smooth", field="paper"))   # refines most
    loaded = median_edge_length(*c.base)
    assert c.session.remesher.base_length == loaded
    top = float(c.session.vertices[:, 2].max())
    stroke = press_stroke(c.tool, c.R, 0.1, 30)
    _play(c, [(p.moved((0.0, 0.0, top)), e) for p, e in stroke])
    assert median_edge_length(c.session.vertices, c.session.faces) < 0.8 * loaded   # refined
    c.set_tool(make_tool("sphere", size=0.4))                                        # a new session
    assert c.session.remesher.base_length == loaded
    tris = c.tris
    x = 0.6                                              # press beside the first print
    stroke = press_stroke(c.tool, c.R, 0.05, 20, xy=(x, 0.0))
    _play(c, [(p.moved((0.0, 0.0, top)), e) for p, e in stroke])
    assert c.tris < tris + 20000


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


def test_a_target_with_bad_indices_is_refused_and_the_scene_kept():
    import pytest
    c = SculptController()
    v, f = c.base
    before = c.session
    with pytest.raises(ValueError, match="index vertices"):
        c.set_target((v, np.vstack([f, [[0, 1, 10 ** 6]]])))
    assert c.session is before and c.base_length == median_edge_length(v, f)


def test_undo_clears_a_stopped_stroke():
    c = SculptController()
    top = float(c.session.vertices[:, 2].max())
    _play(c, [(p.moved((0.0, 0.0, top)), e) for p, e in press_stroke(c.tool, c.R, 0.05, 10)])
    remesher = c.session.remesher
    remesher.stop_reason = c.session.stroke_stopped = "stroke stopped: the surface folds around the tool"
    assert c.undo()
    assert c.session.remesher is remesher and remesher.stop_reason is None and c.session.stroke_stopped is None


def test_a_stroke_the_engine_stops_lifts_the_tool_and_says_why():
    """Regression: remeshing used to switch itself off for the session; now
    the stroke ends (the tool lifts) with a message and the next one remeshes."""
    c = SculptController()
    c.session.remesher.max_triangles = len(c.session.faces)      # the first split reaches the cap
    top = float(c.session.vertices[:, 2].max())
    c.goal = c.pose = c.pose.moved((0.0, 0.0, top + c.R - c.pose.position[2] - c.tool.lowest))
    c.session.pose = c.pose
    assert c.set_engaged(True)
    c.key_down("down")
    for _ in range(200):
        c.tick()
        if not c.engaged:
            break
    c.key_up("down")
    assert not c.engaged
    notices = c.limit_notices()
    assert any(n.startswith("Stroke stopped") and "triangles reached" in n for n in notices)
    assert c.limit_notices() == []
    assert c.session.remesher.stop_reason is not None       # until the next stroke begins


def test_loading_another_target_takes_its_own_split_length():
    """Regression: a new target's session kept the previous target's base length."""
    from curlsculpt.core.geometry.shapes import earth_slab
    c = SculptController()
    v, f = earth_slab(20, size=2.0, thickness=0.5)
    assert median_edge_length(v, f) > 2 * c.base_length
    c.set_target((v, f))
    assert c.base_length == c.session.remesher.base_length == median_edge_length(v, f)


def test_held_twist_turns_the_rod_ends_and_undo_puts_it_back():
    """T held for 60 ticks twists the rod about its long axis: the fastest
    points (the ends) turn 1.5 degrees a tick, so 90 degrees, opposite ways."""
    from curlsculpt.app.controller import EFFECT_TURN_PER_TICK
    from curlsculpt.core.geometry.mesh import closed_manifold_problems
    c = SculptController(target="rod")
    before_v, before_f = c.session.vertices.copy(), c.session.faces.copy()
    c.set_effect("twist", axis="auto", region="whole")
    c.effect_key(+1)
    for _ in range(60):
        r = c.tick()
        assert r.mesh_changed and r.stats.ms["effect"] >= 0
    c.effect_release()
    assert not c.tick().mesh_changed                   # released: nothing more happens
    v, f = c.session.vertices, c.session.faces
    assert len(f) > len(before_f)                      # stretched edges were split
    assert closed_manifold_problems(v, f) == []
    assert abs(c.drift_pct) < 0.05
    for end in (1.0, -1.0):
        tip = np.flatnonzero(np.isclose(before_v[:, 0], end) & (np.abs(before_v[:, 1]) > 1e-6))
        a0 = np.arctan2(before_v[tip, 2], before_v[tip, 1])
        a1 = np.arctan2(v[tip, 2], v[tip, 1])
        turn = np.angle(np.exp(1j * (a1 - a0)))
        np.testing.assert_allclose(np.abs(turn), 60 * EFFECT_TURN_PER_TICK, atol=1e-9)
        assert np.all(np.sign(turn) == np.sign(end))
    assert c.undo()
    np.testing.assert_array_equal(c.session.vertices, before_v)
    np.testing.assert_array_equal(c.session.faces, before_f)


def test_upper_half_bend_leaves_the_lower_half_and_a_later_press_replays_exactly():
    c = SculptController(target="rod")
    before = c.session.vertices.copy()
    c.set_effect("bend", axis="x", region="upper half")
    c.effect_key(-1)
    for _ in range(20):
        c.tick()
    c.effect_release()
    v = c.session.vertices[:len(before)]
    low = before[:, 0] < -0.2 - 1e-9                   # beyond the fade (a tenth of the length 2)
    np.testing.assert_array_equal(v[low], before[low])
    assert np.abs(v[before[:, 0] > 0.5] - before[before[:, 0] > 0.5]).max() > 0.01
    # the session goes on from the bent shape: a press replays exactly
    stroke = press_stroke(c.tool, c.R, 0.05, 16, xy=(0.6, 0.0))
    top = c.session.vertices[:, 2].max()
    for pose, engaged in stroke[1:]:
        c.session.step(pose.moved((0, 0, top)), engaged)
    s = c.session
    assert np.abs(s.vertices[: len(before)] - s.rest[: len(before)]).max() > 0.01   # the press moved it
    np.testing.assert_allclose(s.replay(s.rest[: len(before)]), s.vertices[: len(before)], atol=1e-12)


def test_bad_effect_choices_are_refused():
    import pytest
    c = SculptController(target="rod")
    for kw in ({"kind": "shear"}, {"axis": "w"}, {"region": "left"}):
        with pytest.raises(ValueError):
            c.set_effect(**kw)
    with pytest.raises(ValueError, match="direction"):
        c.effect_key(0)


def test_effect_presses_do_not_keep_old_sessions_alive_and_a_tap_adds_no_undo_step():
    """Regression (review): every T press starts a session, and the undo
    stack held each old one (3x the memory of the snapshots themselves)."""
    import gc
    import weakref
    c = SculptController(target="rod")
    first = weakref.ref(c.session)
    for _ in range(3):
        c.effect_key(+1)
        c.tick()
        c.effect_release()
    gc.collect()
    assert first() is None and len(c.undo_stack) == 3
    c.effect_key(+1)                                   # a tap: released before any tick
    c.effect_release()
    assert len(c.undo_stack) == 3
    shapes = []
    while c.undo():
        shapes.append(c.session.vertices.copy())
    assert len(shapes) == 3
    np.testing.assert_array_equal(shapes[-1], c.base[0])   # back to the rod as loaded


def test_redo_puts_back_what_undo_took_and_a_new_edit_drops_it():
    c = SculptController(target="rod")
    v0 = c.session.vertices.copy()
    c.effect_key(+1)
    for _ in range(20):
        c.tick()
    c.effect_release()
    v1, f1 = c.session.vertices.copy(), c.session.faces.copy()
    assert not c.redo() and c.undo()
    np.testing.assert_array_equal(c.session.vertices, v0)
    assert c.redo()
    np.testing.assert_array_equal(c.session.vertices, v1)
    np.testing.assert_array_equal(c.session.faces, f1)
    s = c.session
    np.testing.assert_array_equal(s.rest, s.vertices)            # a fresh session on the redone shape
    assert c.undo()                                                # and undo takes it away again
    np.testing.assert_array_equal(c.session.vertices, v0)
    c.effect_key(-1)
    c.tick()                                                       # a new edit
    c.effect_release()
    assert not c.redo_stack and not c.redo()


def test_moving_engaged_in_the_air_is_no_edit_and_keeps_redo():
    """Regression (review): the undo step, and the end of the redo history,
    came with the first engaged frame even when it touched nothing."""
    c = SculptController(target="rod")
    c.effect_key(+1)
    for _ in range(5):
        c.tick()
    c.effect_release()
    twisted = c.session.vertices.copy()
    assert c.undo() and len(c.redo_stack) == 1
    c.set_goal_position(c.pose.position + [0.0, 0.0, 0.3])          # up, clear of the rod
    for _ in range(40):
        c.tick()
    assert c.set_engaged(True)
    c.set_goal_position(c.pose.position + [0.2, 0.0, 0.0])
    moved = [c.tick() for _ in range(25)]
    assert any(r.stats is not None and r.stats.engaged for r in moved)
    assert not any(r.mesh_changed for r in moved)
    assert not c.undo_stack and len(c.redo_stack) == 1
    c.set_engaged(False)
    assert c.redo()
    np.testing.assert_array_equal(c.session.vertices, twisted)


def test_falloff_names_are_the_engine_s():
    from curlsculpt.app.controller import FALLOFF_NAMES
    from curlsculpt.core.constants import FALLOFFS
    assert FALLOFF_NAMES == tuple(FALLOFFS)
    with pytest.raises(ValueError, match="falloff"):
        SculptController().set_falloff("no-such-falloff")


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


def test_print_tool_keeps_a_tool_of_the_scene_s_kind():
    import dataclasses
    c = SculptController()
    assert (c.print_tool("footprint"), c.print_tool("handprint")) == ("foot_left", "hand")
    c.tool = dataclasses.replace(c.tool, name="foot_right")         # only its name is read
    assert (c.print_tool("footprint"), c.print_tool("handprint")) == ("foot_right", "hand")


def test_start_print_plays_the_scene_s_press_and_a_second_starts_clear_of_the_first():
    from curlsculpt.core.scenes import FOOTPRINT, highest_under
    c = SculptController()
    assert not c.band_detail
    assert c.start_print("footprint") == FOOTPRINT["depth"]
    assert c.playing and c.band_detail and c.session.remesher.band_detail
    assert (c.R, c.falloff) == (FOOTPRINT["R"], FOOTPRINT["falloff"])
    x, y, top = c.press_site()
    _finish(c)
    assert not c.playing and not c.engaged and len(c.undo_stack) == 1
    assert (c.R, c.falloff, c.band_detail) == (0.1, "paper", False)     # the demo's settings put back
    assert c.session.vertices[:, 2].min() < -0.05                     # a print below the top
    assert c.pose.position[2] + c.tool.lowest > 0                     # lifted clear again
    # the print raised a rim: the lever band's is low and wide, beside the tool's reach
    assert highest_under(c.session.vertices, x, y, c.tool.sdf.bounding_radius + c.band_max) > top
    highest = highest_under(c.session.vertices, x, y, c.tool.sdf.bounding_radius)   # under the tool
    assert c.pose.position[2] + c.tool.lowest > top + 1.5 * c.tool.sdf.bounding_radius   # risen clear: the print shows
    c.start_print("footprint")
    assert c.goal.position[2] + c.tool.lowest == pytest.approx(highest + 1.05 * c.R)   # clear of the first
    c.stop_stroke()                                                   # Esc: settings back at once
    assert (c.R, c.falloff, c.band_detail) == (0.1, "paper", False) and not c.playing


def test_start_print_leaves_fine_detail_off_without_remeshing():
    c = SculptController(settings=FieldSettings(remesh=False))
    c.start_print("handprint")
    assert not c.band_detail and c.session.remesher is None and c.playing


def test_effect_axis_of_the_applied_effect():
    c = SculptController(target="rod")
    assert c.effect_axis_name is None and c.effect_axis_line() is None
    c.set_effect("bend", axis="auto")
    c.effect_key(+1)
    pivot, axis, half = c.effect_axis_line()
    v = c.session.vertices
    assert c.effect_axis_name == "x"                                  # the rod lies along x
    np.testing.assert_array_equal(axis, [1.0, 0.0, 0.0])
    np.testing.assert_allclose(pivot, 0.5 * (v.min(axis=0) + v.max(axis=0)))
    assert half == pytest.approx(0.6 * np.linalg.norm(v.max(axis=0) - v.min(axis=0)))
    c.effect_release()
    assert c.effect_axis_name is None


def test_goal_moves_in_its_plane_or_in_depth():
    c = SculptController()
    z = c.goal.position[2]
    c.set_goal_xy(0.2, -0.1)
    np.testing.assert_array_equal(c.goal.position, [0.2, -0.1, z])
    c.set_goal_z(z + 0.05)
    np.testing.assert_array_equal(c.goal.position, [0.2, -0.1, z + 0.05])


def test_limit_notices_report_each_limit_once():
    c = SculptController()
    assert c.limit_notices() == []
    c.reports.stop_notice = "stroke stopped: 2,000,000 triangles reached"
    notices = c.limit_notices()
    assert notices == ["Stroke stopped: 2,000,000 triangles reached"]
    assert c.limit_notices() == []


def test_drift_past_half_a_percent_with_remeshing_off_is_reported_once():
    from curlsculpt.app.controller import DRIFT_WARNING_PCT
    c = SculptController()
    mesh = c.session.mesh
    start = mesh.volume
    mesh.volume = start * (1 + 2 * DRIFT_WARNING_PCT / 100)       # remeshing on: drift is not the warning's business
    assert c.limit_notices() == []
    c.set_remesh(False)
    mesh = c.session.mesh
    mesh.volume = start * (1 - 2 * DRIFT_WARNING_PCT / 100)
    (notice,) = c.limit_notices()
    assert "-1.00 %" in notice and "remeshing off" in notice
    assert c.limit_notices() == []                                  # once, while it stays past the bound
    mesh.volume = start
    assert c.limit_notices() == []
    mesh.volume = start * (1 + 2 * DRIFT_WARNING_PCT / 100)
    assert len(c.limit_notices()) == 1                              # again, once it is passed again


def test_stroke_crossings_come_from_the_live_check_and_clear_on_undo():
    """The default foot press folds the slab (the live check, on its thread, sees it
    while the stroke goes on); the sphere press does not; undo clears the figure.  The
    paper's field: the lever band's foot press leaves no crossing to see."""
    for name, crosses in (("sphere", False), ("foot", True)):
        tool = make_tool(name)
        c = SculptController(tool, settings=FieldSettings(field="paper"))
        seen = 0
        c.play_stroke([(p.moved((0, 0, c.session.vertices[:, 2].max())), e)
                       for p, e in press_stroke(tool, c.R, min(tool.height / 3, 0.15), 60)])
        for _ in range(4000):
            if not c.playing:
                break
            c.tick()
            seen = max(seen, c.stroke_crossings)
        seen = max(seen, c.finish_live_check())      # the live check covers every frame, a few frames behind
        assert (seen > 0) == crosses
        assert c.undo() and c.stroke_crossings == 0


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


def test_a_foot_tilted_back_prints_deeper_at_the_heel_than_at_the_toes():
    from curlsculpt.core.flow.motion import Pose, rotation_matrix
    tool = make_tool("foot_left", max_band=0.2)
    c = SculptController(tool)
    for _ in range(4):                                   # tilt back: the heel (-y) goes down
        c.key_down("tilt_back")
        c.tick()
        c.key_up("tilt_back")
    rot = c.pose.rotation
    tilt = np.degrees(np.arccos(rot[2, 2]))
    assert 3.0 < tilt < 30.0
    np.testing.assert_allclose(rot, rotation_matrix(c.view_right, np.radians(tilt)), atol=1e-9)
    top = float(c.session.vertices[:, 2].max())
    lowest = float((tool.vertices @ rot.T)[:, 2].min())
    zs = np.linspace(top + 1.05 * c.R - lowest, top - 0.06 - lowest, 25)
    stroke = [(Pose([0.0, 0.0, z], rot), True) for z in zs] + [(Pose([0.0, 0.0, zs[0]], rot), False)]
    _play(c, stroke)
    v = c.session.vertices
    near = (np.abs(v[:, 0]) < 0.1) & (v[:, 2] > top - 0.2)        # the print, not the slab's walls
    heel = v[near & (v[:, 1] < -0.25) & (v[:, 1] > -0.45), 2].min()
    toes = v[near & (v[:, 1] > 0.25) & (v[:, 1] < 0.45), 2].min()
    assert top - heel > 0.03 and heel < toes - 0.02


def test_the_tool_reaches_a_dragged_goal_at_the_next_tick_however_far():
    """Regression: the tool's speed was capped per tick, so at 12 fps it reached
    the end of a 1.45 s drag 6.8 s late.  A drag now costs substeps, not lag."""
    c = SculptController()
    top = float(c.session.vertices[:, 2].max())
    c.set_goal_z(top + c.R - c.tool.lowest + 0.01)
    c.tick()
    assert c.set_engaged(True)
    start = c.session.recording.n_frames
    far = c.pose.position[:2] + [0.5, 0.0]
    c.set_goal_xy(*far)
    c.tick()
    np.testing.assert_array_equal(c.pose.position[:2], far)
    assert c.session.recording.n_frames == start + 1
    c.key_down("left")                      # keys still move a bounded step per tick
    c.tick()
    c.key_up("left")
    assert 0 < np.linalg.norm(c.pose.position[:2] - far) <= c.speed + 1e-12


def test_a_demo_keeps_the_tool_s_orientation():
    """Regression: the footprint demo turned a user's 60 degree yaw back to 0."""
    from curlsculpt.core.flow.motion import Pose, rotation_matrix
    c = SculptController()
    turned = rotation_matrix((0.0, 0.0, 1.0), np.radians(60.0))
    c.pose = c.goal = Pose(c.pose.position, turned)
    c.session.pose = c.pose
    c.start_print("footprint")
    rotations = [p.rotation for p, _ in c.playback.stroke]
    assert all(np.array_equal(r, turned) for r in rotations)
    _finish(c)
    np.testing.assert_array_equal(c.pose.rotation, turned)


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
        assert c.unit == scale and c.R == pytest.approx(0.1 * scale)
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


def test_live_check_counts_what_the_exact_check_of_the_region_finds():
    """The live check's count over the swept region equals find_crossings over the same faces."""
    from curlsculpt.app.live_check import LiveCrossingCheck, crossings_in_region
    from curlsculpt.core.geometry.crossings import find_crossings
    tool = make_tool("foot")
    c = SculptController(tool, settings=FieldSettings(field="paper"))        # the paper's field: its foot press crosses
    c.session.backstop = False                       # left as it crossed, for the checks to count
    c.play_stroke([(p.moved((0, 0, c.session.vertices[:, 2].max())), e)
                   for p, e in press_stroke(tool, c.R, min(tool.height / 3, 0.15), 60)])
    while c.playing:
        c.tick()
    s = c.session
    everything = np.array([0.0, 0.0, 0.0, 1e3])
    assert crossings_in_region(s.vertices, s.faces, everything) == len(find_crossings(s.vertices, s.faces)) > 0
    check = LiveCrossingCheck()
    assert check.submit("g", s.vertices, s.faces, everything) and not check.submit("h", s.vertices, s.faces,
                                                                                     everything)
    check.wait()
    assert check.poll() == ("g", len(find_crossings(s.vertices, s.faces))) and check.poll() is None
    far = np.array([50.0, 50.0, 50.0, 0.1])
    assert crossings_in_region(s.vertices, s.faces, far) == 0


def test_an_R_that_cannot_work_is_refused_by_the_controller_with_the_reason_and_changes_nothing():
    """Regression: only the panel's slider refused such an R; the [ ] keys and scripts went through."""
    from curlsculpt.core.geometry.shapes import earth_slab
    c = SculptController()
    c.set_target(earth_slab(8))                      # edges of 0.25: R under 0.0625 holds single vertices
    session, R = c.session, c.R
    with pytest.raises(ValueError, match="under a quarter of the target's edge length"):
        c.set_R(0.05)
    assert c.R == R and c.session is session
    c.set_R(0.07)                                    # above a quarter of the edges: taken
    assert c.R == 0.07


def test_a_demo_on_a_coarse_target_plays_with_its_own_R_and_puts_the_users_back():
    """Regression: the R check refused the footprint's R 0.15 on a target whose edges are over 0.6."""
    from curlsculpt.core.geometry.shapes import earth_slab
    c = SculptController()
    c.set_target(earth_slab(3))                      # edges of about 0.67
    c.set_field(0.2, "paper")                        # a quarter of the edges or more: accepted
    c.start_print("footprint")
    assert c.playing and c.R == pytest.approx(0.15)
    c.stop_stroke()                                  # Esc: the demo's settings go back
    assert c.R == pytest.approx(0.2) and c.falloff == "paper"


class FakeClock:
    """A clock the test moves by hand (seconds)."""

    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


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


def _brush_controller():
    from curlsculpt.core.geometry.raycast import first_hit
    clock = FakeClock()
    c = SculptController(clock=clock)
    return c, clock, lambda x, y: first_hit(c.session.vertices, c.session.faces, [x, y, 3.0], [0.0, 0.0, -1.0])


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
