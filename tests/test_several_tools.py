"""Several tools at once: the summed field, SculptSession.step_tools, the walk and the clap."""
import numpy as np
import pytest

from curlsculpt.core.flow import fields
from curlsculpt.core.flow.motion import Pose, rotation_matrix
from curlsculpt.core.geometry.crossings import find_crossings
from curlsculpt.core.geometry.mesh import closed_manifold_problems, signed_volume
from curlsculpt.core.geometry.shapes import earth_slab
from curlsculpt.core.scenes import press_stroke, run_clap, run_walk
from curlsculpt.core.sculpt.remesher import Remesher
from curlsculpt.core.sculpt.session import SculptSession, ToolInsideTargetError
from curlsculpt.core.tool.sdf import SphereSDF
from curlsculpt.core.tool.spec import ToolSpec

R = 0.1
RADIUS = 0.3
# Two spheres whose bands overlap: centres 0.65 apart, so the bands
# (0.3 + R each) overlap in a lens 0.15 thick between them.
A = (np.array([-0.325, 0.0, 0.05]), rotation_matrix([1.0, 0.2, 0.3], 0.4),
     np.array([0.02, -0.01, -0.03]), np.array([0.05, 0.1, -0.08]), SphereSDF(RADIUS))
B = (np.array([0.325, 0.02, -0.04]), rotation_matrix([0.1, 1.0, -0.4], 1.1),
     np.array([-0.03, 0.02, 0.01]), np.array([-0.04, 0.02, 0.09]), SphereSDF(RADIUS))


def sphere_tool():
    return ToolSpec("sphere", SphereSDF(RADIUS), -RADIUS)


def points_near(centre, n, rng, lo, hi):
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    return centre + u * rng.uniform(lo, hi, n)[:, None]


def band_distance(points, motion):
    return np.linalg.norm(points - motion[0], axis=1) - RADIUS


def test_summed_field_is_divergence_free_where_two_bands_overlap():
    rng = np.random.default_rng(3)
    p = np.concatenate([points_near(A[0], 40_000, rng, RADIUS + 0.01 * R, RADIUS + 0.99 * R),
                        points_near(B[0], 40_000, rng, RADIUS + 0.01 * R, RADIUS + 0.99 * R)])
    p = p[(band_distance(p, A) < R) & (band_distance(p, B) < R)]     # the overlap only
    for m in (A, B):      # away from where the falloff is only C1 (the surface, the band's edge)
        d = band_distance(p, m)
        p = p[(np.abs(d) > 0.01 * R) & (np.abs(d - R) > 0.01 * R)]
    assert len(p) > 500
    eps = 1e-5
    J = np.stack([(fields.summed_field(p + eps * e, [A, B], R) - fields.summed_field(p - eps * e, [A, B], R))
                  / (2 * eps) for e in np.eye(3)], axis=2)
    div = np.trace(J, axis1=1, axis2=2)
    scale = np.linalg.norm(J, axis=(1, 2)).max()
    assert scale > 0.1
    assert np.abs(div).max() <= 1e-6 * scale
    # and both tools really act there: the sum is not either term
    VA = fields.tool_field(p, *A[:4], A[4], R)
    VB = fields.tool_field(p, *B[:4], B[4], R)
    assert np.linalg.norm(VA, axis=1).min() > 0 and np.linalg.norm(VB, axis=1).min() > 0


def test_each_tools_normal_velocity_holds_outside_the_overlap_and_not_inside():
    rng = np.random.default_rng(4)
    p = points_near(A[0], 20_000, rng, RADIUS, RADIUS)          # on tool A's surface
    n = (p - A[0]) / RADIUS
    u = A[2] + np.cross(A[3], p - A[0])
    V = fields.summed_field(p, [A, B], R)
    alone = band_distance(p, B) >= R
    assert alone.sum() > 1000 and (~alone).sum() > 20
    np.testing.assert_allclose(np.einsum("ij,ij->i", V[alone], n[alone]),
                               np.einsum("ij,ij->i", u[alone], n[alone]), rtol=0, atol=1e-12)
    # inside B's band, B's field adds its own normal component on A's surface
    gap = np.abs(np.einsum("ij,ij->i", V[~alone] - u[~alone], n[~alone]))
    assert gap.max() > 1e-3


def two_presses(slab, remesher=None):
    """Two sphere presses 1.2 apart at once (tools 0 and 1), and one after the other (tool 0, then tool 1)."""
    v, f = slab
    tool = sphere_tool()
    left = press_stroke(tool, R, 0.1, 20, xy=(-0.6, 0.0))
    right = press_stroke(tool, R, 0.1, 20, xy=(0.6, 0.0))
    together = SculptSession(v, f, tool.sdf, left[0][0], R=R, remesher=remesher and remesher())
    together.add_tool(tool.sdf, right[0][0])
    for (pl, el), (pr, er) in zip(left[1:], right[1:]):
        together.step_tools([pl, pr], [el, er])
    apart = SculptSession(v, f, tool.sdf, left[0][0], R=R, remesher=remesher and remesher())
    apart.add_tool(tool.sdf, right[0][0])
    for pose, on in left[1:]:
        apart.step_tools([pose, right[0][0]], [on, False])
    for pose, on in right[1:]:
        apart.step_tools([left[-1][0], pose], [False, on])
    return together, apart


@pytest.fixture(scope="module")
def slab():
    return earth_slab(50, size=2.4, thickness=0.4)


def test_two_tool_press_equals_two_one_tool_presses_where_the_bands_do_not_overlap(slab):
    together, apart = two_presses(slab)
    assert np.abs(together.vertices - slab[0]).max() > 0.05          # both pressed
    np.testing.assert_array_equal(together.vertices, apart.vertices)  # bit for bit
    single = SculptSession(*slab, sphere_tool().sdf, press_stroke(sphere_tool(), R, 0.1, 20, xy=(-0.6, 0))[0][0], R=R)
    for pose, on in press_stroke(sphere_tool(), R, 0.1, 20, xy=(-0.6, 0.0))[1:]:
        single.step(pose, on)
    left = slab[0][:, 0] < 0
    np.testing.assert_array_equal(together.vertices[left], single.vertices[left])   # tool 1 did not reach


def test_two_tool_press_with_remeshing_makes_the_same_surface_as_two_presses(slab):
    together, apart = two_presses(slab, lambda: Remesher(0.02, flips=False))
    assert len(together.faces) > len(slab[1])                  # it refined
    assert len(together.faces) == len(apart.faces)
    assert together.volume == pytest.approx(apart.volume, rel=1e-12)
    a = together.vertices[np.lexsort(together.vertices.T)]
    b = apart.vertices[np.lexsort(apart.vertices.T)]
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
    for s in (together, apart):
        np.testing.assert_allclose(s.replay(s.rest), s.vertices, rtol=0, atol=1e-12)   # exact replay


def test_replay_with_two_tools_in_overlapping_bands_follows_the_live_frames(slab):
    """Where the bands overlap the parts compose; replay walks them in the same order."""
    v, f = slab
    tool = sphere_tool()
    left = press_stroke(tool, R, 0.1, 16, xy=(-0.33, 0.0), lift=False)
    right = press_stroke(tool, R, 0.1, 16, xy=(0.33, 0.0), lift=False)
    s = SculptSession(v, f, tool.sdf, left[0][0], R=R)
    s.add_tool(tool.sdf, right[0][0])
    for (pl, _), (pr, _) in zip(left[1:], right[1:]):
        s.step_tools([pl, pr], [True, True])
    assert s.recorded_frames == 32 and len(s._runs) == 32
    np.testing.assert_allclose(s.replay(s.rest), s.vertices, rtol=0, atol=1e-12)
    # undo to the first 10 tool-frames: the replay follows only those
    s.truncate_recording(10)
    assert (s.recordings[0].n_frames, s.recordings[1].n_frames) == (5, 5)
    s2 = SculptSession(v, f, tool.sdf, left[0][0], R=R)
    s2.add_tool(tool.sdf, right[0][0])
    for (pl, _), (pr, _) in zip(left[1:6], right[1:6]):
        s2.step_tools([pl, pr], [True, True])
    np.testing.assert_array_equal(s.replay(s.rest), s2.vertices)


def test_step_tools_refuses_wrong_counts_and_types(slab):
    tool = sphere_tool()
    s = SculptSession(*slab, tool.sdf, Pose([0.0, 0.0, 1.0]), R=R)
    s.add_tool(tool.sdf, Pose([0.5, 0.0, 1.0]))
    with pytest.raises(ValueError, match="one pose and one engaged flag per tool"):
        s.step_tools([Pose([0.0, 0.0, 1.0])], [True])
    with pytest.raises(TypeError, match=r"poses\[1\]"):
        s.step_tools([Pose([0.0, 0.0, 1.0]), (0.5, 0.0, 1.0)], [True, True])
    with pytest.raises(TypeError, match="Pose"):
        s.add_tool(tool.sdf, (0.0, 0.0, 1.0))
    with pytest.raises(ValueError, match="exceeds"):
        SculptSession(*slab, tool.sdf, Pose([0.0, 0.0, 1.0]), R=R).add_tool(
            type("Grid", (), {"kernel_args": None, "max_band": 0.05})(), Pose([0.0, 0.0, 1.0]))


def test_engaging_a_second_tool_inside_the_target_is_refused_and_changes_nothing(slab):
    v, f = slab
    tool = sphere_tool()
    s = SculptSession(v, f, tool.sdf, Pose([-0.6, 0.0, RADIUS + 2 * R]), R=R)
    s.add_tool(tool.sdf, Pose([0.6, 0.0, RADIUS - 0.05]))           # sunk into the slab, lifted
    with pytest.raises(ToolInsideTargetError, match="tool 1 is inside the target"):
        s.step_tools([Pose([-0.6, 0.0, RADIUS + R]), Pose([0.6, 0.0, RADIUS - 0.06])], [True, True])
    assert s.recorded_frames == 0
    np.testing.assert_array_equal(s.vertices, v)


def check_result(r, bound_pct=0.05):
    """Closed, uncrossed, the volume kept within ``bound_pct`` (issue 22's bar for every stroke)."""
    s = r["session"]
    assert closed_manifold_problems(s.vertices, s.faces) == []
    assert r["crossing_frames"] == 0
    assert len(find_crossings(s.vertices, s.faces)) == 0
    assert abs(r["drift_pct"]) < bound_pct
    assert signed_volume(s.vertices, s.faces) == pytest.approx(s.volume, rel=1e-12)


def test_walk_leaves_a_trail_of_prints_closed_and_uncrossed():
    r = run_walk(check_crossings=True)
    check_result(r)
    assert r["steps"] == 4 and len(r["print_depths"]) == 4
    assert min(r["print_depths"]) > 0.5 * 0.06          # every step printed, at least half its press
    assert r["stopped"] is None


def test_clap_dents_the_ball_from_both_sides_alike():
    r = run_clap(check_crossings=True)
    check_result(r)
    left, right = r["dents"]
    assert left > 0.5 * 0.15 and right > 0.5 * 0.15
    assert left == pytest.approx(right, rel=0.05)        # the two fists mirror each other


def test_run_clap_json_and_refusal_of_options_the_scene_fixes(capsys, tmp_path):
    import json

    from curlsculpt.app.cli import main
    out = tmp_path / "clap.ply"
    assert main(["run", "clap", "--json", "--out", str(out)]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["scene"] == "clap" and r["tools"] == ["fist", "fist"] and r["crossings"] == 0
    assert out.exists()
    assert main(["run", "walk", "--tool", "foot", "--frames", "9"]) == 2
    err = capsys.readouterr().err
    assert "--tool, --frames do not apply to walk" in err


def test_run_walk_refuses_the_triangle_budgets_it_does_not_take(capsys):
    from curlsculpt.app.cli import main
    assert main(["run", "walk", "--stroke-triangles", "1000", "--max-triangles", "9"]) == 2
    assert "--max-triangles, --stroke-triangles do not apply to walk" in capsys.readouterr().err
