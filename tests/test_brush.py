"""The surface brush's geometry (app/brush.py, no Qt): placement for a surface point, and strokes."""
import numpy as np
import pytest
import trimesh

from curlsculpt.app.brush import (BrushSettings, BrushStroke, contact_offset, lowest_along, push_direction,
                                  tool_pose)
from curlsculpt.core.flow.motion import rotation_matrix
from curlsculpt.core.geometry.raycast import first_hit
from curlsculpt.core.geometry.shapes import earth_slab
from curlsculpt.core.tool.spec import ToolSpec, make_tool

DOWN = np.array([0.0, 0.0, -1.0])


@pytest.fixture(scope="module")
def slab():
    return earth_slab()


@pytest.fixture(scope="module")
def ball():
    m = trimesh.creation.icosphere(subdivisions=4, radius=0.8)
    return np.asarray(m.vertices, dtype=np.float64), np.asarray(m.faces, dtype=np.int64)


@pytest.fixture(scope="module")
def sphere():
    return make_tool("sphere")


@pytest.fixture
def ico_tool(ico_grid, ico_tool_mesh):
    return ToolSpec("ico", ico_grid, float(ico_tool_mesh[0][:, 2].min()), *ico_tool_mesh)


def down_hit(mesh, x, y):
    return first_hit(*mesh, [x, y, 5.0], DOWN)


def contact_depth(pose, tool, top=0.0):
    """How far the tool's lowest point lies below the plane z = top (upright)."""
    return top - (pose.position[2] + lowest_along(tool, pose.rotation, [0.0, 0.0, 1.0]))


def test_tool_pose_puts_the_lowest_point_offset_below_the_surface_along_the_normal(ico_tool):
    """A mesh tool turned any way: its lowest point along u lies exactly ``offset`` below the point."""
    q = rotation_matrix((1.0, 2.0, 0.5), 0.7)
    point, normal = np.array([0.2, -0.1, 0.3]), np.array([0.3, -0.2, 1.0])
    u = normal / np.linalg.norm(normal)
    for offset in (0.05, 0.0, -0.105):
        pose = tool_pose(point, normal, offset, ico_tool, q, along_normal=True)
        np.testing.assert_array_equal(pose.rotation, q)                       # the brush never turns the tool
        lowest = np.min((ico_tool.vertices @ q.T + pose.position) @ u)
        assert lowest == pytest.approx(point @ u - offset, abs=1e-12)
        assert contact_offset(pose, ico_tool, point, normal) == pytest.approx(offset, abs=1e-12)


def test_upright_pushes_straight_down_whatever_the_normal(sphere):
    pose = tool_pose([0.1, 0.2, 0.0], [1.0, 0.0, 0.2], 0.05, sphere, np.eye(3), along_normal=False)
    np.testing.assert_allclose(pose.position, [0.1, 0.2, 0.3 - 0.05], atol=1e-15)
    np.testing.assert_array_equal(push_direction([1.0, 0.0, 0.2], False), [0.0, 0.0, 1.0])


def test_the_sphere_s_lowest_point_is_its_radius_in_every_direction(sphere):
    for u in ([0, 0, 1], [1, 0, 0], [0.3, -0.4, 0.5]):
        assert lowest_along(sphere, rotation_matrix((0, 1, 0), 1.0), u) == -0.3


def test_bad_placement_input_is_refused_quoting_it(sphere):
    with pytest.raises(ValueError, match="normal"):
        tool_pose([0, 0, 0], [0, 0, 0], 0.05, sphere, np.eye(3))
    with pytest.raises(ValueError, match="point"):
        tool_pose([0, np.nan, 0], [0, 0, 1], 0.05, sphere, np.eye(3))
    with pytest.raises(ValueError, match="depth"):
        BrushSettings(depth=-0.01)
    with pytest.raises(TypeError, match="depth"):
        BrushSettings(depth=True)
    with pytest.raises(ValueError, match="max_speed"):
        BrushSettings(max_speed=0.0)
    with pytest.raises(TypeError, match="along_normal"):
        BrushSettings(along_normal="yes")


def test_scaled_settings_scale_every_length_and_speed():
    s = BrushSettings(depth=0.05, lazy_radius=0.01, max_speed=2.0, press_speed=0.6, normal_length=0.1)
    t = s.scaled(1e-3)
    assert (t.depth, t.lazy_radius, t.max_speed, t.press_speed, t.normal_length) == pytest.approx(
        (5e-5, 1e-5, 2e-3, 6e-4, 1e-4))
    assert t.along_normal is s.along_normal


def _stroke(mesh, tool, x0=-0.4, y0=0.0, **settings):
    hit = down_hit(mesh, x0, y0)
    s = BrushSettings(**settings)
    return BrushStroke(*mesh, hit, hit.point + [0.0, -2.0, 2.0], s, tool, np.eye(3), start_offset=-0.105)


def test_a_press_goes_in_to_the_depth_at_the_press_speed(slab, sphere):
    st = _stroke(slab, sphere, depth=0.05, press_speed=0.6)
    offsets = [st.offset]
    for _ in range(40):
        st.advance(0.01)
        offsets.append(st.offset)
    steps = np.diff(offsets)
    assert steps.max() <= 0.6 * 0.01 + 1e-15 and steps.min() >= 0.0
    assert offsets[-1] == 0.05 and st.settled
    first = next(k for k, o in enumerate(offsets) if o == 0.05)
    assert first == int(np.ceil(0.155 / 0.006 - 1e-9))                   # 0.155 of travel at 0.006 a tick


def test_a_stroke_keeps_its_depth_below_the_surface_as_it_was_at_the_press(slab, sphere):
    """The rays of a stroke meet the surface as it was at the press: a groove made since (here
    the whole top pushed down 0.03) neither deepens nor lifts the tool."""
    v, f = slab[0].copy(), slab[1]
    st = BrushStroke(v, f, down_hit((v, f), -0.4, 0.0), [-0.4, -2.0, 2.0], BrushSettings(depth=0.05),
                     sphere, np.eye(3), start_offset=0.05)
    v[v[:, 2] > -0.01, 2] -= 0.03                                          # the live mesh changes
    depths = []
    for x in np.linspace(-0.4, 0.4, 41):
        eye = np.array([x, -2.0, 2.0])
        assert st.aim(eye, np.array([x, 0.0, 0.0]) - eye) is not None
        depths.append(contact_depth(st.advance(1 / 60), sphere))
    np.testing.assert_allclose(depths, 0.05, atol=1e-12)
    assert st.point[0] == pytest.approx(0.4, abs=1e-12)


def test_a_pointer_far_away_is_followed_at_the_bounded_speed_on_the_surface(ball, sphere):
    """A jump of the pointer (1.4 units of chord over the ball) is travelled at max_speed, each
    step put back on the ball (the stroke's surface), not cut across it."""
    hit = first_hit(*ball, [-2.0, 0.0, 0.3], [1.0, 0.0, 0.0])
    st = BrushStroke(*ball, hit, [0.0, 0.0, 3.0], BrushSettings(depth=0.05, max_speed=2.0), sphere, np.eye(3),
                     start_offset=0.05)
    far = first_hit(*ball, [0.7, 0.0, 3.0], [0.0, 0.0, -1.0])
    st.target = far
    points = [st.point.copy()]
    for _ in range(200):
        st.advance(0.02)
        points.append(st.point.copy())
        if np.array_equal(st.point, far.point):
            break
    points = np.array(points)
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    assert steps.max() <= 2.0 * 0.02 + 1e-12
    assert np.array_equal(points[-1], far.point) and len(points) > 1.4 / 0.04
    v, f = ball
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    n = np.cross(b - a, c - a)
    inradius = np.min(np.abs(np.einsum("ij,ij->i", n, a)) / np.linalg.norm(n, axis=1))   # the nearest facet
    assert np.linalg.norm(points, axis=1).min() >= inradius - 1e-12        # on the ball's facets, never inside
    # The push follows the normal: at the end the tool sits along the ball's radius there.
    assert st.normal @ (far.point / 0.8) > 0.99


def test_the_lazy_radius_moves_nothing_until_the_pointer_is_farther_then_trails_it(slab, sphere):
    st = _stroke(slab, sphere, x0=0.0, lazy_radius=0.05)
    start = st.point.copy()
    st.target = down_hit(slab, 0.04, 0.0)
    st.advance(0.1)
    np.testing.assert_array_equal(st.point, start)
    st.target = down_hit(slab, 0.3, 0.0)
    st.advance(1.0)
    assert np.linalg.norm(st.target.point - st.point) == pytest.approx(0.05, abs=1e-12)


def test_normal_jitter_over_a_short_travel_barely_turns_the_push(slab, sphere):
    """The push direction is the normal averaged over ``normal_length`` of travel: hits whose
    normals alternate 20 degrees either side, 0.001 apart, turn it by well under a degree."""
    from curlsculpt.core.geometry.raycast import RayHit
    st = _stroke(slab, sphere, x0=0.0, normal_length=0.1)
    for k in range(10):
        tilt = rotation_matrix((0.0, 1.0, 0.0), np.radians(20.0 if k % 2 else -20.0))
        st.target = RayHit(st.point + [0.001, 0.0, 0.0], 0, tilt @ [0.0, 0.0, 1.0], 1.0)
        st.advance(0.01)
    assert np.degrees(np.arccos(min(1.0, st.normal @ [0.0, 0.0, 1.0]))) < 1.0


def test_a_miss_leaves_the_target_where_it_was(slab, sphere):
    st = _stroke(slab, sphere)
    before = st.target
    assert st.aim([5.0, 5.0, 5.0], [0.0, 0.0, 1.0]) is None
    assert st.target is before



@pytest.mark.parametrize("seed", range(6))
def test_brush_creep_the_tool_is_at_rest_once_the_brush_point_reaches_the_pointer(slab, sphere, seed):
    """The bug: a brush point that arrived by a step put back on the surface (a ray cast) lay a
    rounding error (4e-16) off the pointer's target, and crept there at the next tick, moving the
    tool and running a frame of the engine after the hand had stopped: the window's brush lag read
    0.14-0.26 s where the tool had arrived in one tick.  Now a gap under ``REST_FRACTION`` of the
    normal length is no move.  (With the old rule, half of these strokes crept.)"""
    rng = np.random.default_rng(seed)
    eye = np.array([0.1, -3.0, 3.0])
    start, end = rng.uniform(-0.5, 0.5, 2), rng.uniform(-0.5, 0.5, 2)
    hit = first_hit(*slab, eye, np.array([*start, 0.0]) - eye)
    st = BrushStroke(*slab, hit, eye, BrushSettings(depth=0.05), sphere, np.eye(3), start_offset=0.05)
    for s in np.linspace(0.0, 1.0, 9)[1:]:                              # the pointer moves between ticks
        assert st.aim(eye, np.array([*(start + s * (end - start)), 0.0]) - eye) is not None
        st.advance(0.1)
    assert np.linalg.norm(st.target.point - st.point) <= 1e-12          # the hand stopped; the brush is there
    arrived = st.pose().position.copy()
    for _ in range(3):
        assert np.array_equal(st.advance(0.1).position, arrived)
