"""The sculpt session: reversal, prints, penetration, volume, bad input."""
import numpy as np
import pytest

from core.engine import SculptSession
from core.motion import Pose, rotation_matrix
from core.scenes import press_stroke, run_press, run_stroke, surface_height
from core.sdf import SphereSDF
from core.shapes import earth_slab
from core.tools import ToolSpec

R = 0.1


@pytest.fixture(scope="module")
def slab():
    return earth_slab(40, size=1.6, thickness=0.4)


def sphere_tool():
    return ToolSpec("sphere", SphereSDF(0.3), -0.3)


def test_reversal_returns_every_vertex(slab):
    """Press in while turning, then go back along the same path, engaged both ways."""
    v, f = slab
    tool = sphere_tool()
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


def test_press_then_lift_leaves_print_and_nothing_inside_tool():
    r = run_press(tool=sphere_tool(), frames=60, remesh=False)
    s = r["session"]
    assert r["print_depth"] >= 0.9 * r["press_depth"]
    # deepest pose of the stroke: lowest point at -depth
    centre = np.array([0.0, 0.0, -r["press_depth"] + 0.3])
    d = np.linalg.norm(s.vertices - centre, axis=1) - 0.3
    assert d.min() > -1e-4 * R


def test_replay_of_rest_positions_reproduces_current_positions(slab):
    v, f = slab
    tool = sphere_tool()
    stroke = press_stroke(tool, R, 0.12, 30)
    s = SculptSession(v, f, tool.sdf, stroke[0][0], R=R)
    run_stroke(s, stroke)
    np.testing.assert_allclose(s.replay(s.rest), s.vertices, rtol=0, atol=1e-12)


def test_disengaged_steps_move_nothing(slab):
    v, f = slab
    s = SculptSession(v, f, SphereSDF(0.3), Pose([0, 0, 0.35]), R=R)
    st = s.step(Pose([0, 0, 0.2]), engaged=False)
    assert st.vertices_moved == 0 and np.array_equal(s.vertices, v)
    assert s.recording.n_frames == 0


def test_press_volume_drift_without_remeshing_is_bounded():
    """Fixed connectivity: the polyhedron's error is the only source of drift."""
    r = run_press(tool=sphere_tool(), frames=60, remesh=False)
    assert abs(r["drift_pct"]) < 0.25


def test_press_drift_shrinks_with_resolution():
    coarse = run_press(tool=sphere_tool(), frames=40, remesh=False, slab_n=40)
    fine = run_press(tool=sphere_tool(), frames=40, remesh=False, slab_n=80)
    assert abs(fine["drift_pct"]) < 0.5 * abs(coarse["drift_pct"])


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_pose_is_refused(bad):
    with pytest.raises(ValueError, match="finite"):
        Pose([0.0, bad, 0.0])


def test_non_finite_vertices_are_refused(slab):
    v, f = slab
    v = v.copy()
    v[3, 1] = np.nan
    with pytest.raises(ValueError, match="NaN or infinite"):
        SculptSession(v, f, SphereSDF(0.3), Pose([0, 0, 1]), R=R)


@pytest.mark.parametrize("radius", [0.0, -0.1, np.nan])
def test_bad_field_radius_is_refused(slab, radius):
    v, f = slab
    with pytest.raises(ValueError, match="field radius R"):
        SculptSession(v, f, SphereSDF(0.3), Pose([0, 0, 1]), R=radius)


def test_open_target_is_refused(slab):
    v, f = slab
    with pytest.raises(ValueError, match="holes"):
        SculptSession(v, f[:-3], SphereSDF(0.3), Pose([0, 0, 1]), R=R)


def test_non_manifold_target_is_refused(slab):
    v, f = slab
    # a second copy of one face makes three of its edges shared by 3+ faces
    with pytest.raises(ValueError, match="non-manifold"):
        SculptSession(v, np.concatenate([f, f[:1]]), SphereSDF(0.3), Pose([0, 0, 1]), R=R)


def test_inverted_target_is_refused(slab):
    v, f = slab
    with pytest.raises(ValueError, match="inside out"):
        SculptSession(v, f[:, ::-1], SphereSDF(0.3), Pose([0, 0, 1]), R=R)


def test_field_radius_beyond_grid_is_refused(slab, ico_grid):
    v, f = slab
    with pytest.raises(ValueError, match="max_band"):
        SculptSession(v, f, ico_grid, Pose([0, 0, 1]), R=1.0)


def test_wrong_shapes_are_refused(slab):
    v, f = slab
    with pytest.raises(ValueError, match=r"shape \(n, 3\)"):
        SculptSession(v[:, :2], f, SphereSDF(0.3), Pose([0, 0, 1]), R=R)
    with pytest.raises(ValueError, match="shape"):
        Pose([0.0, 0.0])


def test_surface_height_of_flat_slab(slab):
    v, f = slab
    assert surface_height(v, f, 0.1, -0.2) == pytest.approx(0.0, abs=1e-15)


def test_indexed_cull_finds_the_same_vertices_as_the_plain_pass():
    from core import _kernels
    rng = np.random.default_rng(40)
    ref = rng.uniform(-2, 2, (50_000, 3))
    cur = ref.copy()
    moved = rng.choice(len(ref), 5000, replace=False)
    cur[moved] += rng.normal(scale=0.05, size=(5000, 3))
    slack = _kernels.max_distance(cur, ref, moved)
    lo, dims, start, items = _kernels.build_cell_index(ref, 0.2)
    for c in rng.uniform(-2.5, 2.5, (20, 3)):
        plain = _kernels.points_in_ball(cur, c[0], c[1], c[2], 0.45)
        fast = np.sort(_kernels.points_in_ball_indexed(cur, lo, dims, start, items, 0.2, slack, c[0], c[1], c[2], 0.45))
        np.testing.assert_array_equal(fast, plain)


def test_session_with_cull_index_deforms_exactly_like_plain_cull(monkeypatch, slab):
    from core import constants
    v, f = slab
    tool = sphere_tool()
    stroke = press_stroke(tool, R, 0.1, 30)
    plain = SculptSession(v, f, tool.sdf, stroke[0][0], R=R)
    run_stroke(plain, stroke)
    monkeypatch.setattr(constants, "CULL_INDEX_MIN_VERTICES", 0)
    indexed = SculptSession(v, f, tool.sdf, stroke[0][0], R=R)
    run_stroke(indexed, stroke)
    assert indexed._cell_index is not None
    np.testing.assert_array_equal(indexed.vertices, plain.vertices)
    assert indexed.volume == plain.volume
