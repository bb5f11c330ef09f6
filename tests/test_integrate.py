import numpy as np
import pytest

from curlsculpt.core.flow import integrate
from curlsculpt.core.flow.motion import Pose, Recording, plan_frame, rotation_matrix, substep_count, without_twist
from curlsculpt.core.tool.sdf import SphereSDF

R = 0.1


@pytest.mark.parametrize("falloff", ["paper", "smooth"])
def test_numba_advect_matches_numpy_reference(ico_grid, falloff):
    rng = np.random.default_rng(20)
    start = Pose([0.0, 0.0, 0.0], rotation_matrix([0, 1, 0], 0.3))
    end = Pose([0.03, -0.02, -0.05], rotation_matrix([0.2, 1, 0.1], 0.45))
    for sdf in (SphereSDF(0.3), ico_grid):
        plan = plan_frame(start, end, sdf.bounding_radius, R)
        assert plan.substeps >= 2
        x = rng.uniform(-0.5, 0.5, (4000, 3))
        ref = integrate.advect_reference(x, plan, sdf, R, falloff)
        fast = integrate.advect(x, plan, sdf, R, falloff)
        assert np.abs(ref - x).max() > 0.01
        np.testing.assert_allclose(fast, ref, rtol=0, atol=1e-12)


def test_points_outside_swept_band_do_not_move():
    plan = plan_frame(Pose([0, 0, 0]), Pose([0.05, 0, 0]), 0.3, R)
    x = np.array([[0.0, 0.0, 0.3 + R + 1e-9], [0.0, 0.0, 0.3 + 0.5 * R], [2.0, 0, 0]])
    y = integrate.advect(x, plan, SphereSDF(0.3), R)
    assert np.array_equal(y[[0, 2]], x[[0, 2]])
    assert not np.array_equal(y[1], x[1])


def test_substep_rule_limits_sweep_to_quarter_band():
    v = np.array([0.0, 0.0, -0.26])
    w = np.array([0.0, 0.5, 0.0])
    n = substep_count(v, w, 0.3, R)
    assert (0.26 + 0.5 * 0.3) / n <= 0.25 * R + 1e-15
    assert (0.26 + 0.5 * 0.3) / (n - 1) > 0.25 * R


@pytest.mark.parametrize("turn", [0.0, 1.3])
def test_motion_parts_follow_the_frames_path_in_the_fewest_parts_of_few_enough_substeps(turn):
    """motion_parts cuts a motion into k equal parts on plan_frame's own path (lerp and slerp), none
    needing more than the given substeps, and k - 1 parts would need more."""
    from curlsculpt.core.flow.motion import motion_parts
    Q0 = rotation_matrix([1, 0, 0], 0.2)
    Q1 = rotation_matrix([0, 0, 1], turn) @ Q0
    start, end = Pose([0.1, -0.2, 0.3], Q0), Pose([0.5, 0.1, -0.2], Q1)
    whole = plan_frame(start, end, 0.3, R)
    parts = motion_parts(start, end, 0.3, R, 4)
    k = len(parts)
    assert k == -(-whole.substeps // 4) > 1 and parts[-1] is end
    prev = start
    for j, part in enumerate(parts, 1):
        np.testing.assert_allclose(part.position, start.position + j / k * (end.position - start.position), atol=1e-15)
        np.testing.assert_allclose(part.rotation, rotation_matrix([0, 0, 1], turn * j / k) @ Q0, atol=1e-14)
        assert plan_frame(prev, part, 0.3, R).substeps <= 4
        prev = part
    assert motion_parts(start, end, 0.3, R, whole.substeps) == [end]
    with pytest.raises(ValueError, match="most_substeps"):
        motion_parts(start, end, 0.3, R, 0)


def test_plan_poses_follow_lerp_and_slerp():
    Q0 = rotation_matrix([1, 0, 0], 0.2)
    Q1 = rotation_matrix([0, 1, 0], 0.3) @ Q0
    plan = plan_frame(Pose([0, 0, 0], Q0), Pose([1.0, 2.0, 3.0], Q1), 0.3, 1.0)
    np.testing.assert_allclose(plan.centres[-1], [1.0, 2.0, 3.0], atol=1e-15)
    np.testing.assert_allclose(plan.rotations[-1], Q1, atol=1e-14)
    mid = len(plan.centres) // 2
    np.testing.assert_allclose(plan.rotations[mid], rotation_matrix([0, 1, 0], 0.15) @ Q0, atol=1e-14)
    np.testing.assert_allclose(plan.omega, [0, 0.3, 0], atol=1e-14)


def test_recording_truncate_keeps_earlier_frames():
    rec = Recording()
    plans = [plan_frame(Pose([0, 0, 0.1 * k]), Pose([0, 0, 0.1 * k + 0.05 * (k + 1)]), 0.3, R)
             for k in range(100)]
    for p in plans:
        rec.append(p)
    rec.truncate(40)
    assert rec.n_frames == 40
    np.testing.assert_array_equal(rec.plan(39).centres, plans[39].centres)
    rec.append(plans[77])
    np.testing.assert_array_equal(rec.plan(40).centres, plans[77].centres)


def _drag_recording(n=40):
    rec = Recording()
    sdf = SphereSDF(0.3)
    start = Pose([-0.6, 0.0, 0.25])
    for k in range(n):
        a = Pose([-0.6 + 0.03 * k, 0.01 * k, 0.25 - 0.002 * k], rotation_matrix([0, 0, 1], 0.01 * k))
        b = Pose([-0.6 + 0.03 * (k + 1), 0.01 * (k + 1), 0.25 - 0.002 * (k + 1)],
                 rotation_matrix([0, 0, 1], 0.01 * (k + 1)))
        rec.append(plan_frame(a if k else start, b, 0.3, 0.1))
    return rec, sdf


def test_replay_skipping_the_frames_before_the_batch_is_reached_is_bit_identical(monkeypatch):
    """advect_recorded starts at the first frame whose bounding sphere meets the
    batch's box; the kernels run from frame 0 must give the very same bits,
    on one thread and on two."""
    from curlsculpt.core import constants
    from curlsculpt.core.flow import _advect_kernels
    from curlsculpt.core.flow.field_arrays import FieldParams, PathBatch
    rec, sdf = _drag_recording()
    rng = np.random.default_rng(5)
    pts = np.column_stack([rng.uniform(0.0, 0.9, 300), rng.uniform(-0.2, 0.6, 300), rng.uniform(-0.1, 0.0, 300)])
    frames = rec.arrays()
    reached, first = _advect_kernels.reached_frames(pts, np.arange(300), frames.substeps, frames.bound, 0,
                                                    rec.n_frames)
    assert 0 < first < rec.n_frames // 2               # the early frames are skipped
    full = {}
    field = FieldParams(0.1, 0, 0.0, 0.0, 0.3, np.zeros(6))
    for name in ("advect_frames_serial", "advect_frames"):
        out = pts.copy()
        batch = PathBatch(out, np.arange(300), np.empty(300, np.bool_), np.empty(300, np.int64))
        getattr(_advect_kernels, name)(batch, 0, rec.n_frames, frames, sdf.kernel_args(), field)
        full[name] = out
    assert np.abs(full["advect_frames_serial"] - pts).max() > 1e-3      # they did move
    np.testing.assert_array_equal(full["advect_frames"], full["advect_frames_serial"])
    for threshold in (0, 10 ** 12):                    # either kernel (the faster lately), then serial
        monkeypatch.setattr(constants, "PARALLEL_MIN_WORK", threshold)
        out = pts.copy()
        integrate.advect_recorded(out, np.arange(300), rec, 0, rec.n_frames, sdf, integrate.field_params(sdf, 0.1))
        np.testing.assert_array_equal(out, full["advect_frames_serial"])


def test_advect_recorded_counts_the_substeps_each_point_integrates():
    """The work a replay reports is the substeps of the frames whose bounding
    sphere held each point when the frame began, counted frame by frame."""
    rec, sdf = _drag_recording()
    rng = np.random.default_rng(9)
    pts = np.column_stack([rng.uniform(-0.5, 1.4, 200), rng.uniform(-0.5, 1.0, 200), rng.uniform(-0.2, 0.1, 200)])
    off, sub, v, w, b, c, r = rec.arrays()
    out = pts.copy()
    field = integrate.field_params(sdf, 0.1)
    _, work = integrate.advect_recorded(out, np.arange(200), rec, 0, rec.n_frames, sdf, field, return_work=True)
    step = pts.copy()
    expected = 0
    for f in range(rec.n_frames):
        inside = ((step - b[f, :3]) ** 2).sum(axis=1) < b[f, 3] ** 2
        expected += int(inside.sum()) * int(sub[f])
        integrate.advect_recorded(step, np.arange(200), rec, f, f + 1, sdf, field)
    assert 0 < work == expected < 200 * int(sub[:rec.n_frames].sum())
    np.testing.assert_array_equal(out, step)


def test_replay_of_a_batch_no_frame_reaches_changes_nothing():
    rec, sdf = _drag_recording()
    pts = np.array([[5.0, 5.0, 5.0], [6.0, 5.0, 5.0]])
    out = pts.copy()
    changed = integrate.advect_recorded(out, np.arange(2), rec, 0, rec.n_frames, sdf,
                                        integrate.field_params(sdf, 0.1))
    assert not changed.any() and np.array_equal(out, pts)


def test_thread_choice_tries_both_kernels_then_keeps_the_faster_and_looks_again():
    """advect_recorded's choice of one thread or two: each kernel until it has one timed call
    (its first is not timed), then the one with the lower running time per point-substep,
    the other every EXPLORE calls."""
    choice = integrate._ThreadChoice()
    first = choice.parallel()
    choice.note(first, 1.0, 1000)                      # a first call (loading the kernel) is not timed
    assert choice.parallel() == first
    choice.note(first, 2e-3, 1000)
    second = choice.parallel()
    assert second != first
    choice.note(second, 1.0, 1000)
    assert choice.parallel() == second
    choice.note(second, 1e-3, 1000)                    # the second was twice as fast
    picks = []
    for _ in range(2 * choice.EXPLORE):
        p = choice.parallel()
        picks.append(p)
        choice.note(p, 1e-3 if p == second else 2e-3, 1000)
    assert picks.count(second) == len(picks) - 2 and picks.count(first) == 2
    for _ in range(10):                                # the first became faster: it takes over
        choice.note(first, 1e-4, 1000)
    assert choice.parallel() == first


def test_slerp_and_turn_toward_follow_the_geodesic_between_two_rotations():
    """motion.slerp: r0 at 0, r1 at 1, half the angle at 1/2, about the relative rotation's axis;
    turn_toward: at most max_turn along the same geodesic, orthonormal, the goal once within reach."""
    from curlsculpt.core.flow.motion import rotation_matrix, slerp, turn_toward
    r0 = rotation_matrix((0.3, -1.0, 0.2), 0.7)
    r1 = rotation_matrix((1.0, 0.5, 2.0), 2.9) @ r0
    assert np.array_equal(slerp(r0, r1, 0.0), r0) and np.array_equal(slerp(r0, r0, 0.4), r0)
    assert np.allclose(slerp(r0, r1, 1.0), r1, atol=1e-14)
    half = slerp(r0, r1, 0.5)
    assert np.allclose(half, rotation_matrix((1.0, 0.5, 2.0), 1.45) @ r0, atol=1e-14)
    step = turn_toward(r0, r1, 0.25)
    assert np.allclose(step @ step.T, np.eye(3), atol=1e-15)
    assert np.allclose(step, rotation_matrix((1.0, 0.5, 2.0), 0.25) @ r0, atol=1e-14)
    assert turn_toward(r0, r1, 3.0) is r1


def test_without_twist_keeps_the_axis_where_the_turn_takes_it_and_drops_only_the_twist():
    rng = np.random.default_rng(3)
    axis = np.array([0.0, 0.0, 1.0])
    for _ in range(20):
        start = rotation_matrix(rng.normal(size=3), rng.uniform(0.0, 3.0))
        end = rotation_matrix(rng.normal(size=3), rng.uniform(0.0, 3.0)) @ start
        kept = without_twist(start, end, axis)
        assert np.abs(kept.T @ kept - np.eye(3)).max() < 1e-14 and abs(np.linalg.det(kept) - 1.0) < 1e-14
        assert np.abs(kept @ axis - end @ axis).max() < 1e-14          # the axis goes where the turn takes it
        assert np.abs((kept.T @ end) @ axis - axis).max() < 1e-14      # the rest is a turn about the axis
    start = rotation_matrix([1.0, 2.0, 3.0], 0.7)
    assert np.abs(without_twist(start, start @ rotation_matrix(axis, 1.3), axis) - start).max() < 1e-15
    swing = rotation_matrix(start @ np.array([1.0, 0.0, 0.0]), 0.9) @ start
    assert np.abs(without_twist(start, swing, axis) - swing).max() < 1e-15
