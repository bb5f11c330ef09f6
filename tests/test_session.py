"""The sculpt session: reversal, prints, penetration, volume, bad input."""
import numpy as np
import pytest

from curlsculpt.core import constants
from curlsculpt.core.flow.motion import Pose, rotation_matrix
from curlsculpt.core.geometry.mesh import closed_manifold_problems
from curlsculpt.core.geometry.shapes import earth_slab
from curlsculpt.core.scenes import highest_under, press_stroke, run_press, run_stroke, surface_height
from curlsculpt.core.sculpt.session import SculptSession, ToolInsideTargetError
from curlsculpt.core.tool.sdf import SphereSDF


R = 0.1


def test_reversal_returns_every_vertex(slab40, sphere_tool):
    """Press in while turning, then go back along the same path, engaged both ways."""
    v, f = slab40
    tool = sphere_tool
    poses = [Pose([0.0, 0.0, 0.3 + 1.05 * R - 0.0 * k], rotation_matrix([0, 0, 1], 0.0)) for k in range(1)]
    for k in range(1, 21):
        poses.append(Pose([0.004 * k, 0.0, 0.3 + 1.05 * R - 0.01 * k],
                          rotation_matrix([0.3, 1.0, 0.2], 0.02 * k)))
    s = SculptSession(v, f, tool.sdf, poses[0], R=R, substep_fraction=0.05)
    for p in poses[1:]:
        s.step(p)
    assert np.abs(s.vertices - v).max() > 0.05  # it did deform
    for p in poses[-2::-1]:
        s.step(p)
    assert np.abs(s.vertices - v).max() < 1e-6


def test_press_then_lift_leaves_print_and_nothing_inside_tool(sphere_tool):
    r = run_press(tool=sphere_tool, frames=60, remesh=False)
    s = r["session"]
    assert r["print_depth"] >= 0.9 * r["press_depth"]
    # deepest pose of the stroke: lowest point at -depth
    centre = np.array([0.0, 0.0, -r["press_depth"] + 0.3])
    d = np.linalg.norm(s.vertices - centre, axis=1) - 0.3
    assert d.min() > -1e-4 * R


def test_replay_of_rest_positions_reproduces_current_positions(slab40, sphere_tool):
    v, f = slab40
    tool = sphere_tool
    stroke = press_stroke(tool, R, 0.12, 30)
    s = SculptSession(v, f, tool.sdf, stroke[0][0], R=R)
    run_stroke(s, stroke)
    np.testing.assert_allclose(s.replay(s.rest), s.vertices, rtol=0, atol=1e-12)


def test_step_counts_the_integration_of_advection_and_replay(slab40, sphere_tool):
    """Each frame reports the point-substeps its advection and its replay
    integrated: every culled vertex for every substep, and what the
    remesher's replays added to the session's running count."""
    from curlsculpt.core.sculpt.remesher import Remesher
    from curlsculpt.core.sculpt.stats import replay_per_advect
    v, f = slab40
    tool = sphere_tool
    stroke = press_stroke(tool, R, 0.12, 30)
    s = SculptSession(v, f, tool.sdf, stroke[0][0], R=R, remesher=Remesher(tool.sdf.spacing))
    stats = run_stroke(s, stroke)
    for st in stats:
        assert st.advect_substeps == st.vertices_advected * st.substeps
    assert sum(st.replay_substeps for st in stats) == s.replay_work > 0
    assert all(st.replay_substeps == 0 for st in stats if st.splits == 0 and st.collapses == 0)
    ratio = replay_per_advect(stats)
    assert ratio == s.replay_work / sum(st.advect_substeps for st in stats) > 0


def test_disengaged_steps_move_nothing(slab40):
    v, f = slab40
    s = SculptSession(v, f, SphereSDF(0.3), Pose([0, 0, 0.35]), R=R)
    st = s.step(Pose([0, 0, 0.2]), engaged=False)
    assert st.vertices_moved == 0 and np.array_equal(s.vertices, v)
    assert s.recording.n_frames == 0


def test_press_volume_drift_without_remeshing_is_bounded(sphere_tool):
    """Fixed connectivity: the polyhedron's error is the only source of drift."""
    r = run_press(tool=sphere_tool, frames=60, remesh=False)
    assert abs(r["drift_pct"]) < 0.25


def test_press_drift_shrinks_with_resolution(sphere_tool):
    coarse = run_press(tool=sphere_tool, frames=40, remesh=False, slab_n=40)
    fine = run_press(tool=sphere_tool, frames=40, remesh=False, slab_n=80)
    assert abs(fine["drift_pct"]) < 0.5 * abs(coarse["drift_pct"])


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_pose_is_refused(bad):
    with pytest.raises(ValueError, match="finite"):
        Pose([0.0, bad, 0.0])


def test_non_finite_vertices_are_refused(slab40):
    v, f = slab40
    v = v.copy()
    v[3, 1] = np.nan
    with pytest.raises(ValueError, match="NaN or infinite"):
        SculptSession(v, f, SphereSDF(0.3), Pose([0, 0, 1]), R=R)


@pytest.mark.parametrize("radius", [0.0, -0.1, np.nan])
def test_bad_field_radius_is_refused(slab40, radius):
    v, f = slab40
    with pytest.raises(ValueError, match="field radius R"):
        SculptSession(v, f, SphereSDF(0.3), Pose([0, 0, 1]), R=radius)


def test_open_target_is_refused(slab40):
    v, f = slab40
    with pytest.raises(ValueError, match="holes"):
        SculptSession(v, f[:-3], SphereSDF(0.3), Pose([0, 0, 1]), R=R)


def test_non_manifold_target_is_refused(slab40):
    v, f = slab40
    # a second copy of one face makes three of its edges shared by 3+ faces
    with pytest.raises(ValueError, match="non-manifold"):
        SculptSession(v, np.concatenate([f, f[:1]]), SphereSDF(0.3), Pose([0, 0, 1]), R=R)


def test_inverted_target_is_refused(slab40):
    v, f = slab40
    with pytest.raises(ValueError, match="inside out"):
        SculptSession(v, f[:, ::-1], SphereSDF(0.3), Pose([0, 0, 1]), R=R)


def test_field_radius_beyond_grid_is_refused(slab40, ico_grid):
    v, f = slab40
    with pytest.raises(ValueError, match="max_band"):
        SculptSession(v, f, ico_grid, Pose([0, 0, 1]), R=1.0)


def test_wrong_shapes_are_refused(slab40):
    v, f = slab40
    with pytest.raises(ValueError, match=r"shape \(n, 3\)"):
        SculptSession(v[:, :2], f, SphereSDF(0.3), Pose([0, 0, 1]), R=R)
    with pytest.raises(ValueError, match="shape"):
        Pose([0.0, 0.0])


def test_vertices_inside_tool_are_those_a_plain_distance_test_finds(slab40, sphere_tool):
    v, f = slab40
    tool = sphere_tool
    pose = Pose([0.1, -0.05, 0.3 - 0.08])          # sphere sunk 0.08 into the slab's top
    s = SculptSession(v, f, tool.sdf, pose, R=R)
    d = np.linalg.norm(v - pose.position, axis=1) - 0.3
    for depth in (0.0, 0.001, 0.03):
        np.testing.assert_array_equal(s.vertices_inside_tool(depth=depth), np.nonzero(d < -depth)[0])
    assert len(s.vertices_inside_tool(depth=0.03)) > 0
    assert len(s.vertices_inside_tool(Pose([0.0, 0.0, 0.3 + 1.05 * R]))) == 0


def test_engaging_with_the_tool_inside_the_target_is_refused_and_changes_nothing(slab40, sphere_tool):
    v, f = slab40
    tool = sphere_tool
    s = SculptSession(v, f, tool.sdf, Pose([0.0, 0.0, 0.3 + 1.05 * R]), R=R)
    s.step(Pose([0.0, 0.0, 0.3 - 0.05]), engaged=False)      # lowered into the target lifted
    volume = s.volume
    with pytest.raises(ToolInsideTargetError, match="inside the target"):
        s.step(Pose([0.0, 0.0, 0.3 - 0.06]))
    assert s.recording.n_frames == 0 and s.volume == volume
    np.testing.assert_array_equal(s.vertices, v)
    s.step(Pose([0.0, 0.0, 0.3 + 1.05 * R]), engaged=False)  # raised clear: engaging works
    s.step(Pose([0.0, 0.0, 0.3 + 1.0 * R]))
    assert s.recording.n_frames == 1


def test_second_press_at_the_same_spot_does_not_run_away():
    """Regression: a second footprint pressed into the first began with the print's
    rim inside the foot, and splits fed on themselves to the 2M-triangle cap."""
    from curlsculpt.core.sculpt.remesher import Remesher
    from curlsculpt.core.tool.spec import make_tool
    v, f = earth_slab(70, size=2.0, thickness=0.5)
    spec = make_tool("bunny", max_band=constants.TOOL_GRID_BAND)   # the scenes' band: one grid a run
    s = None
    tris = []
    for press in range(2):
        top = 0.0 if s is None else surface_height(s.vertices, s.faces, 0.0, 0.0)
        rim = 0.0 if s is None else highest_under(s.vertices, 0.0, 0.0, spec.sdf.bounding_radius) - top
        stroke = [(p.moved((0, 0, top)), e) for p, e in press_stroke(spec, R, 0.1, 30, rim=max(rim, 0.0))]
        if s is None:
            s = SculptSession(v, f, spec.sdf, stroke[0][0], R=R, remesher=Remesher(spec.sdf.spacing))
        else:
            s.step(stroke[0][0], engaged=False)
        assert len(s.vertices_inside_tool()) == 0
        run_stroke(s, stroke)
        tris.append(len(s.faces))
    assert rim > 0.05                          # the first print did raise a rim
    assert tris[1] < 2 * tris[0]               # it ran to 3.3x, then 100x, before
    assert not closed_manifold_problems(s.vertices, s.faces)
    assert abs(s.drift_pct) < 0.05


def test_highest_under_and_press_stroke_start_clear_of_the_rim(sphere_tool):
    v = np.array([[0.0, 0.0, 0.1], [0.3, 0.0, 0.5], [2.0, 0.0, 9.0]])
    assert highest_under(v, 0.0, 0.0, 0.5) == 0.5
    assert highest_under(v, 0.0, 0.0, 0.2) == 0.1
    assert highest_under(v, 5.0, 5.0, 0.1) == -np.inf
    tool = sphere_tool
    stroke = press_stroke(tool, R, 0.1, 10, rim=0.25)
    assert stroke[0][0].position[2] - 0.3 == pytest.approx(0.25 + 1.05 * R)
    assert min(p.position[2] for p, _ in stroke) - 0.3 == pytest.approx(-0.1)
    with pytest.raises(ValueError, match="rim"):
        press_stroke(tool, R, 0.1, 10, rim=-1.0)
    with pytest.raises(ValueError, match="radius"):
        highest_under(v, 0.0, 0.0, float("nan"))


def test_surface_height_of_flat_slab(slab40):
    v, f = slab40
    assert surface_height(v, f, 0.1, -0.2) == pytest.approx(0.0, abs=1e-15)


@pytest.mark.parametrize("tool", ["sphere", "foot"])
def test_per_frame_crossing_check_sees_what_the_exact_check_finds_after_the_stroke(tool):
    """With check_crossings, a frame that leaves crossing faces reports them; a clean stroke reports none."""
    from curlsculpt.core.geometry.mesh import self_intersections
    from curlsculpt.core.scenes import make_target, press_stroke
    from curlsculpt.core.sculpt.remesher import Remesher
    from curlsculpt.core.tool.spec import make_tool
    spec = make_tool(tool, max_band=0.2)
    v, f, top = make_target("slab")
    stroke = [(p.moved((0, 0, top)), e) for p, e in press_stroke(spec, 0.1, min(spec.height / 3, 0.15), 60)]
    s = SculptSession(v, f, spec.sdf, stroke[0][0], R=0.1, remesher=Remesher(spec.sdf.spacing),
                      check_crossings=True)
    stats = [s.step(p, e) for p, e in stroke[1:]]
    final = len(self_intersections(s.vertices, s.faces))
    assert (final > 0) == any(st.crossings for st in stats)
    engaged = [st for st in stats if st.engaged and st.vertices_moved]
    assert all("check" in st.ms for st in engaged)


def test_vertices_in_band_are_exactly_those_closer_than_R():
    from curlsculpt.core.flow.motion import Pose
    from curlsculpt.core.geometry.shapes import earth_slab
    from curlsculpt.core.sculpt.session import SculptSession
    from curlsculpt.core.tool.sdf import SphereSDF
    v, f = earth_slab(30, size=1.6, thickness=0.4)
    top = v[:, 2].max()
    R = 0.1
    s = SculptSession(v, f, SphereSDF(0.3), Pose([0.1, 0.0, top + 0.3 + 0.4 * R]), R=R)
    inside = s.vertices_in_band()
    d = np.linalg.norm(v - s.pose.position, axis=1) - 0.3
    np.testing.assert_array_equal(np.sort(inside), np.flatnonzero(d < R))
    assert len(inside) > 0
    assert len(s.vertices_in_band(Pose([0.1, 0.0, top + 0.3 + 1.5 * R]))) == 0


def test_enclosing_sphere_holds_both_and_is_the_smallest():
    from curlsculpt.core.sculpt.session import enclosing_sphere
    rng = np.random.default_rng(5)
    for _ in range(200):
        a = np.concatenate([rng.normal(size=3), [rng.uniform(0.01, 1.0)]])
        b = np.concatenate([rng.normal(size=3), [rng.uniform(0.01, 1.0)]])
        e = enclosing_sphere(a, b)
        for s in (a, b):                                   # each sphere lies inside
            assert np.linalg.norm(s[:3] - e[:3]) + s[3] <= e[3] * (1 + 1e-12) + 1e-12
        d = np.linalg.norm(a[:3] - b[:3])
        assert e[3] == pytest.approx(max(a[3], b[3], 0.5 * (d + a[3] + b[3])), rel=1e-12)
    inner, outer = np.array([0.1, 0, 0, 0.2]), np.array([0.0, 0, 0, 1.0])
    np.testing.assert_array_equal(enclosing_sphere(inner, outer), outer)
    np.testing.assert_array_equal(enclosing_sphere(outer, inner), outer)


def test_vertices_in_band_of_a_turned_grid_tool_match_the_numpy_spline():
    """The contact tint's kernel (regression: it ran the numpy spline, 130 ms a frame at the footprint's peak)."""
    from curlsculpt.core.flow.motion import Pose
    from curlsculpt.core.geometry.shapes import earth_slab
    from curlsculpt.core.sculpt.session import SculptSession
    from curlsculpt.core.tool.spec import make_tool
    tool = make_tool("foot")
    v, f = earth_slab(40)
    R = 0.1
    c, s_ = np.cos(0.4), np.sin(0.4)
    rot = np.array([[c, 0.0, s_], [0.0, 1.0, 0.0], [-s_, 0.0, c]])
    pose = Pose([0.05, -0.1, v[:, 2].max() - tool.lowest + 0.03], rot)
    s = SculptSession(v, f, tool.sdf, pose, R=R)
    d, _ = tool.sdf.evaluate((v - pose.position) @ pose.rotation)
    expected = np.flatnonzero(d < R)
    assert len(expected) > 100
    np.testing.assert_array_equal(np.sort(s.vertices_in_band()), expected)


def test_a_sphere_turning_about_its_centre_moves_nothing_in_the_lever_field(slab40):
    """A sphere's surface moves within itself as it turns (``u·n = 0``): the lever field leaves its turn out,
    so a spin in place moves no vertex, and a drag with a turn gives the drag's own mesh (to rounding: the
    turned tool frame rounds the distances differently).  The paper's field keeps the turn, whose slip
    shears the band."""
    v, f = slab40
    top = float(v[:, 2].max())
    z = top + 0.3 - 0.08
    turned = [Pose([0.0, 0.0, z], rotation_matrix([0.0, 0.6, 0.8], np.radians(4.0 * k))) for k in range(1, 31)]
    moved = {}
    for field in ("lever", "paper"):
        s = SculptSession(v, f, SphereSDF(0.3), Pose([0.0, 0.0, top + 0.3 + 0.2]), R=R, field=field)
        s.step(Pose([0.0, 0.0, z]))
        pressed = s.vertices.copy()
        for p in turned:
            s.step(p)
        assert len(s.vertices) >= len(pressed)
        moved[field] = float(np.abs(s.vertices[:len(pressed)] - pressed).max())
    assert moved["lever"] == 0.0 and moved["paper"] > 0.05
    runs = []
    for turn in (0.0, 1.0):
        s = SculptSession(v, f, SphereSDF(0.3), Pose([0.0, 0.0, top + 0.3 + 0.2]), R=R)
        s.step(Pose([0.0, 0.0, z]))
        for k in range(1, 21):
            s.step(Pose([0.01 * k, 0.0, z], rotation_matrix([0.0, 0.6, 0.8], turn * np.radians(6.0 * k))))
        runs.append((s.vertices.copy(), s.faces.copy()))
    assert np.array_equal(runs[0][1], runs[1][1]) and np.abs(runs[0][0] - runs[1][0]).max() <= 1e-12


def test_a_pawn_twisting_about_its_axis_moves_nothing_in_the_lever_field(slab40):
    """The pawn is a solid of revolution about its z axis: the lever field leaves its twist about that axis
    out (``without_twist``), so a twist in place moves no vertex, while a tilt of the axis still deforms."""
    from curlsculpt.core.tool.spec import make_tool
    v, f = slab40
    pawn = make_tool("pawn", max_band=0.3)
    assert np.array_equal(pawn.sdf.revolution_axis, [0.0, 0.0, 1.0])
    top = float(v[:, 2].max())
    z = top - pawn.lowest - 0.06
    s = SculptSession(v, f, pawn.sdf, Pose([0.0, 0.0, z + 0.2]), R=R)
    s.step(Pose([0.0, 0.0, z]))
    pressed = s.vertices.copy()
    for k in range(1, 21):
        s.step(Pose([0.0, 0.0, z], rotation_matrix([0.0, 0.0, 1.0], np.radians(9.0 * k))))
    assert len(s.vertices) == len(pressed) and np.array_equal(s.vertices, pressed)
    s.step(Pose([0.0, 0.0, z], rotation_matrix([0.0, 0.0, 1.0], np.radians(180.0)) @ rotation_matrix([1.0, 0.0, 0.0], 0.2)))
    assert np.abs(s.vertices[:len(pressed)] - pressed).max() > 0.005



@pytest.mark.parametrize("frames, depth, R", [(4, 0.3, 0.03), (10, 0.45, 0.03)])
def test_a_fast_deep_press_at_a_small_R_keeps_its_volume(frames, depth, R):
    """Regression (soak seed 1, strokes 12 and 117: a deep press at a small R drifted 0.10 %): a
    step whose motion needs more than MOST_FRAME_SUBSTEPS substeps is played as several recorded
    frames, each remeshed before the next, so the triangles follow the stretch.  Played as one
    frame a step, the same presses drift 0.108 % and 0.087 %."""
    result = run_press(frames=frames, depth=depth, R=R)
    s = result["session"]
    rec = s.recordings[0]
    assert s.most_frame_substeps == constants.MOST_FRAME_SUBSTEPS
    assert rec.n_frames > frames // 2 and (rec.arrays().substeps <= constants.MOST_FRAME_SUBSTEPS).all()
    assert abs(result["drift_pct"]) < 0.025 and not result["stopped"]
    # replay is exact through the split frames (the vertices the remesher left off the surface aside:
    # kept at a chord's midpoint where the exact place would fold a triangle)
    on = np.setdiff1d(np.arange(len(s.vertices)), s.off_surface())
    assert len(on) > 0.85 * len(s.vertices)      # 88 % at 0.45 deep (86 % with one frame a step)
    np.testing.assert_array_equal(s.replay(s.rest[on]), s.vertices[on])


def test_one_recorded_frame_a_step_drifts_on_a_fast_deep_press(monkeypatch):
    """The control of the test above: the same press with one recorded frame a step (the paper
    field's way) drifts more than issue 22's 0.05 %."""
    init = SculptSession.__init__

    def one_frame_a_step(self, *args, **kwargs):
        init(self, *args, **kwargs)
        self.most_frame_substeps = None
    monkeypatch.setattr(SculptSession, "__init__", one_frame_a_step)
    result = run_press(frames=4, depth=0.3, R=0.03)
    assert result["session"].recordings[0].n_frames == 2
    assert abs(result["drift_pct"]) > 0.05


def test_the_paper_field_plays_one_recorded_frame_a_step():
    """Table 1 and the figures time the paper's frames: with field="paper" a step is one recorded
    frame whatever its motion."""
    result = run_press(frames=4, depth=0.3, R=0.03, field="paper")
    s = result["session"]
    assert s.most_frame_substeps is None and s.recordings[0].n_frames == 2
    assert s.recordings[0].arrays().substeps.max() > constants.MOST_FRAME_SUBSTEPS


def _fast_press_session():
    """A session over the slab with the sphere just above it, and the pose 0.3 below (a step of many parts)."""
    from curlsculpt.core.sculpt.remesher import Remesher
    v, f = earth_slab(40, size=1.6, thickness=0.5)
    sdf = SphereSDF(0.3)
    top = float(v[:, 2].max())
    s = SculptSession(v, f, sdf, Pose([0.0, 0.0, top + 0.3]), R=0.03, remesher=Remesher(sdf.spacing))
    return s, Pose([0.0, 0.0, top]), Pose([0.0, 0.0, top + 0.3 - 0.3])


def test_a_work_budget_stops_a_fast_step_between_its_parts_and_the_next_step_finishes_it():
    whole, _, goal = _fast_press_session()
    one = whole.step(goal)
    assert one.reached and whole.recordings[0].n_frames > 4          # a step of several recorded frames
    s, _, _ = _fast_press_session()
    first = s.step(goal, work_budget=1)
    assert not first.reached and s.recordings[0].n_frames == 1        # one part, then the budget is spent
    assert first.substeps == constants.MOST_FRAME_SUBSTEPS
    assert goal.position[2] < s.pose.position[2] < 0.3 + goal.position[2]
    steps = 1
    while not s.step(goal, work_budget=1).reached:
        steps += 1
    assert np.array_equal(s.pose.position, goal.position)
    # a part of two substeps spent more than the budget: the rest went in parts of one substep, one a step
    substeps = s.recordings[0].arrays().substeps
    assert steps + 1 == len(substeps) and (substeps[1:] == 1).all()
    assert substeps.sum() == whole.recordings[0].arrays().substeps.sum()
    # the same motion in finer parts: a closed shape, and the volume kept as well as in one step
    assert closed_manifold_problems(s.vertices, s.faces) == []
    assert abs(s.drift_pct - whole.drift_pct) < 5e-3


@pytest.mark.parametrize("budget", [0, -3, 1.5])
def test_a_bad_work_budget_is_refused(budget):
    s, _, goal = _fast_press_session()
    with pytest.raises(ValueError, match="work_budget"):
        s.step(goal, work_budget=budget)
