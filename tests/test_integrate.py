import numpy as np
import pytest

from core import integrate
from core.motion import Pose, Recording, plan_frame, rotation_matrix, substep_count
from core.sdf import SphereSDF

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
