"""Carve mode (docs/method.md, "Carve mode"): the field windowed to the tool's leading side.

V = curl(chi w B_g): divergence-free, V . n = u . n on the leading side, zero behind the
window, B_g a gauge of the rigid potential (curl B_g = u), the numba kernels against the numpy
reference, and what a session in carve mode does (a groove, volume, the print kept).
"""
import numpy as np
import pytest

from curlsculpt.core import constants
from curlsculpt.core.flow import fields, integrate
from curlsculpt.core.flow.motion import Pose, rotation_matrix
from curlsculpt.core.tool.sdf import SphereSDF

R = 0.1
CENTRE = np.array([0.1, -0.05, 0.2])
ROT = rotation_matrix([1.0, 2.0, 0.5], 0.7)
VEL = np.array([0.02, -0.01, -0.03])
OMEGA = np.array([0.05, 0.1, -0.08])
CARVE = fields.CarveWindow(ramp=0.2, side=0.5, drop=0.3, blend=0.3)
#: With the curved floor of the return flow (docs/method.md, "The floor of the return flow").
FLOORED = fields.CarveWindow(ramp=0.2, side=0.5, drop=0.3, blend=0.3, floor=0.05, width=0.17)
WINDOWS = pytest.mark.parametrize("carve", [CARVE, FLOORED], ids=["flat floor", "curved floor"])


def shell_points(n, rng, radius=0.3, lo=-0.1, hi=0.1):
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    return CENTRE + u * (radius + rng.uniform(lo, hi, n))[:, None]


def jacobian(points, sdf, carve, lever=None, eps=1e-6, motion=(VEL, OMEGA)):
    v, w = motion
    cols = []
    for e in np.eye(3):
        vp = fields.tool_field(points + eps * e, CENTRE, ROT, v, w, sdf, R, "paper", lever, carve)
        vm = fields.tool_field(points - eps * e, CENTRE, ROT, v, w, sdf, R, "paper", lever, carve)
        cols.append((vp - vm) / (2 * eps))
    return np.stack(cols, axis=2)


def curl(fn, points, eps=1e-6):
    d = np.stack([(fn(points + eps * e) - fn(points - eps * e)) / (2 * eps) for e in np.eye(3)], axis=2)
    return np.stack([d[:, 2, 1] - d[:, 1, 2], d[:, 0, 2] - d[:, 2, 0], d[:, 1, 0] - d[:, 0, 1]], axis=1)


@WINDOWS
@pytest.mark.parametrize("lever", [None, fields.LeverBand(0.3)], ids=["paper band", "lever band"])
def test_carve_field_divergence_vanishes(lever, carve):
    rng = np.random.default_rng(20)
    p = shell_points(6000, rng)
    J = jacobian(p, SphereSDF(0.3), carve, lever)
    div = np.trace(J, axis1=1, axis2=2)
    scale = np.linalg.norm(J, axis=(1, 2)).max()
    assert scale > 0.1
    assert np.abs(div).max() <= 1e-6 * scale


@WINDOWS
def test_carve_field_divergence_vanishes_for_mesh_tool_grid(ico_grid, carve):
    rng = np.random.default_rng(21)
    local = rng.uniform(-0.4, 0.4, size=(60000, 3))
    d, _ = ico_grid.evaluate(local)
    local = local[(np.abs(d) > 0.005) & (np.abs(d) < 0.095)][:6000]
    p = CENTRE + local @ ROT.T
    J = jacobian(p, ico_grid, carve, eps=1e-7)
    div = np.trace(J, axis1=1, axis2=2)
    scale = np.linalg.norm(J, axis=(1, 2)).max()
    assert scale > 0.1
    assert np.abs(div).max() <= 1e-4 * scale


def test_carve_gauge_has_the_rigid_velocity_as_its_curl():
    rng = np.random.default_rng(22)
    r = rng.normal(scale=0.3, size=(3000, 3))
    for side in (0.0, 0.5, 1.0):
        for motion in ((VEL, OMEGA), (np.array([0.0, 0.0, -0.02]), np.zeros(3))):   # any motion, and a press
            for floor in (0.0, 0.05):
                v, w = motion
                got = curl(lambda x: fields.carve_potential(x, v, w, ROT[:, 2], 0.3, side, 0.35, floor, 0.17), r)
                np.testing.assert_allclose(got, v + np.cross(w, r), rtol=0, atol=1e-8)


def test_carve_floor_term_is_the_gradient_of_its_potential():
    """The curved floor changes the edge gauge by a gradient, so the blend ``grad(lam phi)`` stays a gauge."""
    rng = np.random.default_rng(29)
    r = rng.normal(scale=0.3, size=(3000, 3))
    eps = 1e-6
    term, pot = fields.carve_floor(r, VEL, ROT[:, 2], 0.05, 0.17)
    grad = np.stack([(fields.carve_floor(r + eps * e, VEL, ROT[:, 2], 0.05, 0.17)[1]
                      - fields.carve_floor(r - eps * e, VEL, ROT[:, 2], 0.05, 0.17)[1]) / (2 * eps)
                     for e in np.eye(3)], axis=1)
    assert np.abs(term).max() > 1e-3
    np.testing.assert_allclose(grad, term, rtol=0, atol=1e-9)


def test_carve_floor_rises_from_the_drop_line_under_the_tool_to_its_height_beside_it():
    """The return flow ``-|v| (zeta + drop - g(eta)) p_hat`` (a motion across the up) stops on the floor
    ``g``: 0 under the tool's middle, ``floor / 2`` at ``eta = width``, nearly ``floor`` far beside it."""
    v = np.array([0.01, 0.0, 0.0])
    up = np.array([0.0, 0.0, 1.0])                       # q_hat = v_hat x up = -y: eta = -y
    y = np.array([0.0, 0.17, 1.7])
    term, _ = fields.carve_floor(np.column_stack([np.zeros(3), y, np.zeros(3)]), v, up, 0.05, 0.17)
    g = -term @ np.array([0.0, -1.0, 0.0]) / 0.01     # -|v| g q_hat, q_hat = -y
    np.testing.assert_allclose(g, [0.0, 0.025, 0.05 * 100 / 101], rtol=1e-12, atol=1e-15)


@WINDOWS
def test_carve_field_is_the_curl_of_its_windowed_potential(carve):
    rng = np.random.default_rng(23)
    p = shell_points(2000, rng, lo=0.005, hi=0.095)
    sdf = SphereSDF(0.3)
    got = curl(lambda x: fields.potential(x, CENTRE, ROT, VEL, OMEGA, sdf, R, carve=carve), p)
    np.testing.assert_allclose(got, fields.tool_field(p, CENTRE, ROT, VEL, OMEGA, sdf, R, carve=carve),
                               rtol=0, atol=1e-8)


@WINDOWS
@pytest.mark.parametrize("lever", [None, fields.LeverBand(0.3)], ids=["paper band", "lever band"])
def test_carve_normal_velocity_is_the_tools_on_the_leading_side_and_zero_behind_the_window(lever, carve):
    rng = np.random.default_rng(24)
    n = rng.normal(size=(20000, 3))
    n /= np.linalg.norm(n, axis=1)[:, None]
    x = CENTRE + 0.3 * n
    V = fields.tool_field(x, CENTRE, ROT, VEL, OMEGA, SphereSDF(0.3), R, "paper", lever, carve)
    u = VEL + np.cross(OMEGA, x - CENTRE)
    xi = (x - CENTRE) @ (VEL / np.linalg.norm(VEL))
    lead = xi >= 0.0
    assert lead.sum() > 5000
    np.testing.assert_allclose((V * n).sum(axis=1)[lead], (u * n).sum(axis=1)[lead], rtol=0, atol=1e-13)
    behind = xi <= -CARVE.ramp
    assert behind.sum() > 1000
    assert np.abs(V[behind]).max() == 0.0


def test_carve_without_motion_of_the_pivot_is_the_papers_field():
    """A turn in place has no leading side: the paper's field, to rounding."""
    rng = np.random.default_rng(25)
    p = shell_points(3000, rng)
    still = np.zeros(3)
    carve = fields.tool_field(p, CENTRE, ROT, still, OMEGA, SphereSDF(0.3), R, carve=CARVE)
    paper = fields.tool_field(p, CENTRE, ROT, still, OMEGA, SphereSDF(0.3), R)
    np.testing.assert_allclose(carve, paper, rtol=0, atol=1e-15)


def test_press_share_is_a_c2_step_of_the_motions_descent_below_the_tools_horizontal():
    up = ROT[:, 2]
    side = np.cross(up, [1.0, 0.0, 0.0])
    side /= np.linalg.norm(side)
    angles = np.radians(np.linspace(-90.0, 90.0, 721))           # the motion's angle below the horizontal
    a = np.array([fields.press_share(0.02 * (np.cos(t) * side - np.sin(t) * up), up) for t in angles])
    sin = np.sin(angles)
    assert (a[sin <= constants.CARVE_PRESS_FROM] == 0.0).all()     # a drag, a climb, a lift: carve's window
    assert (a[sin >= constants.CARVE_PRESS_FULL] == 1.0).all()     # a press: the paper's field
    assert np.all(np.diff(a) >= 0.0)
    assert fields.press_share(np.zeros(3), up) == 0.0
    chi, grad = fields.carve_window(np.zeros((1, 3)) - 0.5 * up, -0.02 * up, 0.2, up)   # behind, a press
    assert chi[0] == 1.0 and np.abs(grad).max() == 0.0


#: A motion 43 degrees below the tool's horizontal: half a press (``press_share`` about 0.5).
HALF_PRESS = 0.03 * (np.cos(np.radians(43.0)) * np.cross(ROT[:, 2], [1.0, 0.0, 0.0])
                     / np.linalg.norm(np.cross(ROT[:, 2], [1.0, 0.0, 0.0])) - np.sin(np.radians(43.0)) * ROT[:, 2])


@WINDOWS
@pytest.mark.parametrize("lever", [None, fields.LeverBand(0.3)], ids=["paper band", "lever band"])
def test_a_half_press_field_is_divergence_free_the_curl_of_its_potential_and_the_kernels(lever, carve):
    assert 0.3 < fields.press_share(HALF_PRESS, ROT[:, 2]) < 0.7
    rng = np.random.default_rng(29)
    sdf = SphereSDF(0.3)
    p = shell_points(4000, rng)
    J = jacobian(p, sdf, carve, lever, motion=(HALF_PRESS, OMEGA))
    scale = np.linalg.norm(J, axis=(1, 2)).max()
    assert scale > 0.1
    assert np.abs(np.trace(J, axis1=1, axis2=2)).max() <= 1e-6 * scale
    q = shell_points(2000, rng, lo=0.005, hi=0.095)
    if lever is None:          # the lever band's potential is w(d / R(x)) B: its curl is checked in test_fields
        got = curl(lambda x: fields.potential(x, CENTRE, ROT, HALF_PRESS, OMEGA, sdf, R, carve=carve), q)
        np.testing.assert_allclose(got, fields.tool_field(q, CENTRE, ROT, HALF_PRESS, OMEGA, sdf, R, carve=carve),
                                   rtol=0, atol=1e-8)
    ref = fields.tool_field(p, CENTRE, ROT, HALF_PRESS, OMEGA, sdf, R, "paper", lever, carve)
    got = integrate.field(p, CENTRE, ROT, HALF_PRESS, OMEGA, sdf, R, "paper", lever, carve)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)


@WINDOWS
@pytest.mark.parametrize("lever", [None, fields.LeverBand(0.3)], ids=["paper band", "lever band"])
def test_a_carve_press_pushes_no_rim_into_the_tool(lever, carve):
    """A press straight down is the paper's field in carve mode: its window was 0 above the pivot's plane
    and its edge there drew the rim that the press raises up the tool's sides into the tool (a sphere
    pressed 0.47 deep at R 0.03 in the soak of seed 1: 1,440 vertices up to 5.8 R inside, the fold stop)."""
    rng = np.random.default_rng(30)
    n = rng.normal(size=(20000, 3))
    n /= np.linalg.norm(n, axis=1)[:, None]
    x = CENTRE + 0.3 * n
    press = -0.03 * ROT[:, 2]
    V = fields.tool_field(x, CENTRE, ROT, press, np.zeros(3), SphereSDF(0.3), R, "paper", lever, carve)
    np.testing.assert_allclose((V * n).sum(axis=1), n @ press, rtol=0, atol=1e-13)   # the whole tool
    p, sdf, still = shell_points(4000, rng), SphereSDF(0.3), np.zeros(3)
    carved = fields.tool_field(p, CENTRE, ROT, press, still, sdf, R, "paper", lever, carve)
    np.testing.assert_allclose(carved, fields.tool_field(p, CENTRE, ROT, press, still, sdf, R, "paper", lever),
                               rtol=0, atol=1e-15)
    np.testing.assert_allclose(integrate.field(p, CENTRE, ROT, press, still, sdf, R, "paper", lever, carve), carved,
                               rtol=0, atol=1e-12)


def test_a_deep_carve_press_at_a_small_R_leaves_no_vertex_inside_the_tool():
    """The engine's side of :func:`test_a_carve_press_pushes_no_rim_into_the_tool`: the default sphere
    pressed 0.35 deep at R 0.05 into the slab, remeshed, in carve mode.  Before, 6,987 vertices lay inside
    the tool and the fold stop ended the press."""
    from curlsculpt.core.scenes import make_target, press_stroke
    from curlsculpt.core.sculpt.remesher import Remesher
    from curlsculpt.core.sculpt.session import SculptSession
    from curlsculpt.core.tool.spec import make_tool
    spec = make_tool("sphere", max_band=0.3)
    vertices, faces, top = make_target("slab")
    stroke = [(p.moved((0.0, 0.0, top)), e) for p, e in press_stroke(spec, 0.05, 0.35, 10, lift=False)]
    s = SculptSession(vertices, faces, spec.sdf, stroke[0][0], R=0.05, mode="carve",
                      remesher=Remesher(spec.sdf.spacing, band_detail=True))
    for pose, engaged in stroke[1:]:
        s.step(pose, engaged)
        assert len(s.vertices_inside_tool()) == 0
    assert s.stroke_stopped is None
    assert abs(s.drift_pct) < 0.05


def test_carve_window_is_a_c2_step_behind_the_pivots_plane():
    r = np.column_stack([np.linspace(-0.3, 0.1, 401), np.zeros(401), np.zeros(401)])
    chi, grad = fields.carve_window(r, np.array([0.5, 0.0, 0.0]), 0.2)
    x = r[:, 0]
    assert (chi[x >= 0] == 1.0).all() and (chi[x <= -0.2] == 0.0).all()
    assert np.all(np.diff(chi) >= 0)
    np.testing.assert_allclose(grad[1:-1, 0], np.gradient(chi, x)[1:-1], atol=2e-3)
    assert np.abs(grad[:, 1:]).max() == 0.0


@WINDOWS
@pytest.mark.parametrize("lever", [None, fields.LeverBand(0.3)], ids=["paper band", "lever band"])
def test_numba_carve_field_matches_numpy_reference(ico_grid, lever, carve):
    rng = np.random.default_rng(26)
    # and with the pivot still (a turn in place: paper mode's field, with the lever band's sole gauge)
    for sdf, vel in ((SphereSDF(0.3), VEL), (ico_grid, VEL), (ico_grid, np.zeros(3))):
        p = shell_points(4000, rng, lo=-0.12, hi=0.12)
        ref = fields.tool_field(p, CENTRE, ROT, vel, OMEGA, sdf, R, "paper", lever, carve)
        got = integrate.field(p, CENTRE, ROT, vel, OMEGA, sdf, R, "paper", lever, carve)
        assert np.abs(ref).max() > 0.01
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)


@WINDOWS
def test_carve_advection_matches_the_numpy_reference(carve):
    from curlsculpt.core.flow.motion import plan_frame
    rng = np.random.default_rng(27)
    sdf = SphereSDF(0.3)
    plan = plan_frame(Pose([0.0, 0.0, 0.0]), Pose([0.05, 0.01, -0.02], rotation_matrix([0, 0, 1], 0.1)), 0.3, R)
    p = rng.normal(size=(500, 3))
    p = 0.3 * p / np.linalg.norm(p, axis=1)[:, None] * rng.uniform(1.01, 1.3, (500, 1))
    got = integrate.advect(p, plan, sdf, R, carve=carve)
    ref = integrate.advect_reference(p, plan, sdf, R, carve=carve)
    assert np.abs(got - p).max() > 1e-3
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)


@pytest.mark.parametrize("bad", [dict(ramp=0.0), dict(ramp=np.inf), dict(ramp=0.1, side=1.5),
                                 dict(ramp=0.1, drop=-0.1), dict(ramp=0.1, blend=0.0), dict(ramp="0.1"),
                                 dict(ramp=0.1, floor=-0.01), dict(ramp=0.1, floor=0.05, width=0.0),
                                 dict(ramp=0.1, floor=np.nan)])
def test_carve_window_refuses_bad_numbers(bad):
    with pytest.raises(ValueError, match="carve"):
        fields.CarveWindow(**bad)


def test_carve_drop_is_how_far_the_tool_reaches_below_its_pivot(ico_grid):
    assert fields.carve_drop(SphereSDF(0.25)) == 0.25
    assert abs(fields.carve_drop(ico_grid) - 0.3) <= ico_grid.spacing


def test_session_refuses_an_unknown_mode():
    from curlsculpt.core.geometry.shapes import icosphere_target
    from curlsculpt.core.sculpt.session import SculptSession
    v, f = icosphere_target(0.8, frequency=6)
    with pytest.raises(ValueError, match=r"mode must be one of \['paper', 'carve'\], got 'clay'"):
        SculptSession(v, f, SphereSDF(0.3), Pose([0.0, 0.0, 2.0]), mode="clay")


@pytest.fixture(scope="module")
def drags():
    """The issue's drag (a sphere 0.06 deep, 0.8 far) in both modes."""
    from curlsculpt.core.scenes import run_drag
    return {mode: run_drag(depth=0.06, distance=0.8, mode=mode) for mode in constants.MODES}


def test_carve_drag_leaves_a_groove_where_the_papers_field_fills_it_in(drags):
    carve, paper = drags["carve"], drags["paper"]
    assert carve["mode"] == "carve" and paper["mode"] == "paper"
    assert carve["trail_depth"] >= 0.8 * 0.06             # the target
    assert paper["trail_depth"] < 0.01
    assert abs(carve["drift_pct"]) <= 0.05
    assert carve["stopped"] is None
    from curlsculpt.core.geometry.crossings import find_crossings
    assert len(find_crossings(carve["session"].vertices, carve["session"].faces)) == 0     # after the backstop


def test_carve_drag_puts_the_displaced_volume_beside_the_groove(drags):
    from curlsculpt.core.geometry.raycast import first_hit
    s = drags["carve"]["session"]
    heights = []
    for y in np.linspace(-0.6, 0.6, 49):
        hit = first_hit(s.vertices, s.faces, [0.4, y, 2.0], [0, 0, -1])
        heights.append(hit.point[2])
    heights = np.array(heights)
    assert heights.min() < -0.048                              # the groove
    assert heights.max() > 0.005                               # and ridges beside it


def test_carve_press_lifted_engaged_leaves_its_print_where_the_papers_field_takes_it_back():
    """Issue 23: a tool lifted engaged leaves its print in carve mode; the paper's field undoes it."""
    from curlsculpt.core.scenes import make_target, press_stroke, surface_height
    from curlsculpt.core.sculpt.session import SculptSession
    from curlsculpt.core.tool.spec import make_tool
    spec = make_tool("sphere", max_band=0.3)
    vertices, faces, top = make_target("slab")
    stroke = [(p.moved((0.0, 0.0, top)), True) for p, _ in press_stroke(spec, R, 0.06, 40)]   # lift engaged
    depth = {}
    for mode in constants.MODES:
        s = SculptSession(vertices, faces, spec.sdf, stroke[0][0], R=R, mode=mode)
        for pose, engaged in stroke[1:]:
            s.step(pose, engaged)
        depth[mode] = top - surface_height(s.vertices, s.faces, 0.0, 0.0)
        assert abs(s.drift_pct) < 0.05
    assert depth["carve"] >= 0.8 * 0.06
    assert abs(depth["paper"]) < 0.01


@pytest.mark.parametrize("slope_deg", [0.0, 20.0, 39.0])
@pytest.mark.parametrize("lever", [None, fields.LeverBand(0.3)], ids=["paper band", "lever band"])
def test_carve_window_edge_pushes_nothing_into_the_tool_where_it_touches_the_surface(slope_deg, lever):
    """Issue 23's window edge: with the paper's potential windowed, material under the tool was pushed
    into it (up to 2.4 times the tool's speed over half the contact); with the carve gauge, nowhere the
    tool touches a surface it moves along (0.06 deep, up a slope) does (V - u) . n go below zero."""
    a = 0.3
    t = np.radians(slope_deg)
    v = 0.01 * np.array([np.cos(t), 0.0, np.sin(t)])
    up_slope = np.array([-np.sin(t), 0.0, np.cos(t)])                     # the surface's normal
    rng = np.random.default_rng(28)
    n = rng.normal(size=(40000, 3))
    n /= np.linalg.norm(n, axis=1)[:, None]
    contact = n @ up_slope < -(a - 0.06) / a
    assert contact.sum() > 500
    x = a * n[contact]
    # the curved floor as a session makes it for this sphere: width sqrt(2 a floor), under the tool's profile
    floored = fields.CarveWindow(0.2, 0.5, a, 0.3, 0.05, np.sqrt(2 * a * 0.05))
    for carve in (fields.CarveWindow(0.2, 0.5, a, 0.3), floored):
        V = fields.tool_field(x, np.zeros(3), np.eye(3), v, np.zeros(3), SphereSDF(a), R, "paper", lever, carve)
        rel = ((V - v) * n[contact]).sum(axis=1) / np.linalg.norm(v)
        assert rel.min() >= -1e-12
    naive = fields.CarveWindow(0.2, 0.5, 0.0, 0.3)                        # the paper's potential, windowed
    V = fields.tool_field(x, np.zeros(3), np.eye(3), v, np.zeros(3), SphereSDF(a), R, "paper", lever, naive)
    assert ((V - v) * n[contact]).sum(axis=1).min() / np.linalg.norm(v) < -1.0


def test_a_carve_brush_leaves_the_slab_beside_its_groove_where_it_was():
    """Regression: the return flow ran down to the drop line across the whole band, so a brush stroke
    0.05 deep lowered the slab 0.05 out to 0.25 from its line (1.5 times the tool's half-chord, 0.166),
    and its end stood 0.37 high (0.29 now); the curved floor keeps the surface beside the groove (docs/method.md,
    "The floor of the return flow")."""
    from curlsculpt.core.geometry.raycast import first_hit
    from curlsculpt.core.scenes import run_brush
    r = run_brush(path=(-0.4, 0.0, 0.4, 0.0), depth=0.05, frames=40, R=0.15)
    s = r["session"]
    height = {y: first_hit(s.vertices, s.faces, [0.0, y, 2.0], [0, 0, -1]).point[2] for y in (0.0, 0.25)}
    assert height[0.0] < -0.048                       # the groove, the tool's depth
    assert height[0.25] > -0.035                      # beside it, the slab not pulled down with it
    assert s.vertices[:, 2].max() < 0.33              # no wall at the stroke's end 7.4 times the depth
    assert abs(r["drift_pct"]) <= 0.05
