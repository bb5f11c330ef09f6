"""Properties of the curl field V = curl(w(d) B) (docs/method.md, paper eqs. 3-5)."""
import numpy as np
import pytest

from curlsculpt.core.flow import fields, integrate
from curlsculpt.core.flow.motion import rotation_matrix
from curlsculpt.core.tool.sdf import SphereSDF

R = 0.1
CENTRE = np.array([0.1, -0.05, 0.2])
ROT = rotation_matrix([1.0, 2.0, 0.5], 0.7)
VEL = np.array([0.02, -0.01, -0.03])
OMEGA = np.array([0.05, 0.1, -0.08])


def band_points_sphere(n, rng, radius=0.3, lo=0.02, hi=0.98, sides=(-1.0, 1.0)):
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    d = rng.uniform(lo * R, hi * R, n) * rng.choice(sides, n)
    return CENTRE + (u * (radius + d)[:, None]) @ ROT.T


def band_points_grid(grid, n, rng, lo=0.05, hi=0.95):
    pts = []
    while sum(len(p) for p in pts) < n:
        p = rng.uniform(-0.45, 0.45, size=(20 * n, 3))
        d, _ = grid.evaluate(p)
        ok = (np.abs(d) > lo * R) & (np.abs(d) < hi * R)
        pts.append(p[ok])
    local = np.concatenate(pts)[:n]
    return CENTRE + local @ ROT.T


def jacobian(points, sdf, falloff, eps, r=R, lever=None):
    cols = []
    for e in np.eye(3):
        vp = fields.tool_field(points + eps * e, CENTRE, ROT, VEL, OMEGA, sdf, r, falloff, lever)
        vm = fields.tool_field(points - eps * e, CENTRE, ROT, VEL, OMEGA, sdf, r, falloff, lever)
        cols.append((vp - vm) / (2 * eps))
    return np.stack(cols, axis=2)  # J[:, i, j] = dV_i / dx_j


@pytest.mark.parametrize("falloff", ["paper", "smooth"])
def test_divergence_vanishes_for_sphere(falloff):
    rng = np.random.default_rng(10)
    p = band_points_sphere(10_000, rng)
    J = jacobian(p, SphereSDF(0.3), falloff, 1e-5)
    div = np.trace(J, axis1=1, axis2=2)
    scale = np.linalg.norm(J, axis=(1, 2)).max()
    assert scale > 0.1
    assert np.abs(div).max() <= 1e-6 * scale


@pytest.mark.parametrize("falloff", ["paper", "smooth"])
def test_divergence_vanishes_for_mesh_tool_grid(ico_grid, falloff):
    rng = np.random.default_rng(11)
    p = band_points_grid(ico_grid, 10_000, rng)
    J = jacobian(p, ico_grid, falloff, 1e-7)
    div = np.trace(J, axis1=1, axis2=2)
    scale = np.linalg.norm(J, axis=(1, 2)).max()
    assert scale > 0.1
    assert np.abs(div).max() <= 1e-4 * scale


def test_field_is_curl_of_windowed_potential():
    rng = np.random.default_rng(12)
    p = band_points_sphere(2000, rng, lo=0.05, hi=0.95)
    sdf, eps = SphereSDF(0.3), 1e-5
    dA = []
    for e in np.eye(3):
        ap = fields.potential(p + eps * e, CENTRE, ROT, VEL, OMEGA, sdf, R)
        am = fields.potential(p - eps * e, CENTRE, ROT, VEL, OMEGA, sdf, R)
        dA.append((ap - am) / (2 * eps))  # dA/dx_j
    dA = np.stack(dA, axis=2)  # [:, i, j] = dA_i/dx_j
    curl = np.stack([dA[:, 2, 1] - dA[:, 1, 2], dA[:, 0, 2] - dA[:, 2, 0], dA[:, 1, 0] - dA[:, 0, 1]], 1)
    V = fields.tool_field(p, CENTRE, ROT, VEL, OMEGA, sdf, R)
    np.testing.assert_allclose(curl, V, rtol=0, atol=1e-8)


@pytest.mark.parametrize("falloff", ["paper", "smooth"])
def test_normal_velocity_matches_tool_on_sphere_surface(falloff):
    rng = np.random.default_rng(13)
    u = rng.normal(size=(5000, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    p = CENTRE + 0.3 * u @ ROT.T
    n = u @ ROT.T
    V = fields.tool_field(p, CENTRE, ROT, VEL, OMEGA, SphereSDF(0.3), R, falloff)
    rigid = VEL + np.cross(OMEGA, p - CENTRE)
    err = np.einsum("ij,ij->i", V - rigid, n)
    assert np.abs(err).max() <= 1e-10 * np.abs(rigid).max()


def test_normal_velocity_matches_tool_on_mesh_surface(ico_tool_mesh, ico_grid):
    """On the grid's zero level set V.n = u.n; that set lies on the mesh to a fraction of a cell."""
    import trimesh
    v, f = ico_tool_mesh
    m = trimesh.Trimesh(v, f, process=False)
    pts, _ = trimesh.sample.sample_surface(m, 3000, seed=5)
    d_true_surface, _ = ico_grid.evaluate(pts)
    assert np.abs(d_true_surface).max() < 0.1 * ico_grid.spacing
    # and exactly on the spline's own zero level set, with its own gradient
    q = pts.copy()
    for _ in range(6):  # Newton projection onto d = 0
        d, g = ico_grid.evaluate(q)
        q -= (d / np.einsum("ij,ij->i", g, g))[:, None] * g
    d, g = ico_grid.evaluate(q)
    assert np.abs(d).max() < 1e-12
    p = CENTRE + q @ ROT.T
    gw = g @ ROT.T
    V = fields.tool_field(p, CENTRE, ROT, VEL, OMEGA, ico_grid, R)
    rigid = VEL + np.cross(OMEGA, p - CENTRE)
    err = np.einsum("ij,ij->i", V - rigid, gw) / np.linalg.norm(gw, axis=1)
    assert np.abs(err).max() <= 1e-10 * np.linalg.norm(rigid, axis=1).max()


@pytest.mark.parametrize("falloff", ["paper", "smooth"])
def test_field_vanishes_outside_band_and_is_continuous_at_its_edge(falloff):
    rng = np.random.default_rng(14)
    sdf = SphereSDF(0.3)
    outside = band_points_sphere(2000, rng, lo=1.0, hi=3.0, sides=(1.0,))
    V = fields.tool_field(outside, CENTRE, ROT, VEL, OMEGA, sdf, R, falloff)
    assert np.all(V == 0.0)
    inner = band_points_sphere(2000, rng, lo=1.0, hi=1.0, sides=(1.0,))  # exactly d = R
    for eps in (1e-3, 1e-5):
        u = (inner - CENTRE) / np.linalg.norm(inner - CENTRE, axis=1)[:, None]
        sign = np.sign(np.linalg.norm(inner - CENTRE, axis=1) - 0.3)[:, None]
        near = inner - sign * eps * R * u
        Vn = fields.tool_field(near, CENTRE, ROT, VEL, OMEGA, sdf, R, falloff)
        # |V| <= C * eps: w and w' both vanish at d = R
        assert np.linalg.norm(Vn, axis=1).max() < 20 * eps * np.linalg.norm(VEL) + 20 * eps * 0.5 * np.linalg.norm(OMEGA)


@pytest.mark.parametrize("falloff", ["paper", "smooth"])
def test_field_is_continuous_across_the_tool_surface(falloff):
    """Regression: a falloff mirrored in |d| made w' jump at d = 0 (by 4/R for the paper
    falloff), so the tangential field did too, and RK4 substeps that looked inside the
    tool carried points near its surface wrongly (folded triangles in a foot press)."""
    rng = np.random.default_rng(16)
    sdf = SphereSDF(0.3)
    surface = band_points_sphere(500, rng, lo=0.0, hi=0.0, sides=(1.0,))
    u = (surface - CENTRE) / 0.3
    scale = np.linalg.norm(VEL) + 0.5 * np.linalg.norm(OMEGA)
    for eps in (1e-4, 1e-6):
        out = fields.tool_field(surface + eps * u, CENTRE, ROT, VEL, OMEGA, sdf, R, falloff)
        inn = fields.tool_field(surface - eps * u, CENTRE, ROT, VEL, OMEGA, sdf, R, falloff)
        assert np.linalg.norm(out - inn, axis=1).max() < 100 * eps / R * scale


@pytest.mark.parametrize("falloff", ["paper", "smooth"])
def test_numba_field_matches_numpy_reference(ico_grid, falloff):
    rng = np.random.default_rng(15)
    for sdf, p in ((SphereSDF(0.3), band_points_sphere(5000, rng, lo=-1.5, hi=1.5)),
                   (ico_grid, CENTRE + rng.uniform(-0.5, 0.5, (5000, 3)))):
        ref = fields.tool_field(p, CENTRE, ROT, VEL, OMEGA, sdf, R, falloff)
        fast = integrate.field(p, CENTRE, ROT, VEL, OMEGA, sdf, R, falloff)
        assert np.abs(ref).max() > 1e-3
        np.testing.assert_allclose(fast, ref, rtol=0, atol=1e-12)


def test_unknown_falloff_is_refused():
    with pytest.raises(ValueError, match="falloff"):
        fields.falloff_weight(np.zeros(3), R, "cubic")


def test_vector_spline_is_bit_identical_to_its_scalar_form_and_matches_the_triple_loop():
    """The field's B-spline (explicit 4-lane vector code) gives the scalar lane-parallel sums' bits,
    on a C-contiguous grid and a strided one, and the plain triple sum to rounding."""
    import numba as nb

    from curlsculpt.core.flow import _field_kernels as fk
    from curlsculpt.core.tool import distance_kernels as tk

    @nb.njit
    def both(coeffs, cells, fracs):
        out = np.empty((len(cells), 2, 4))
        for n in range(len(cells)):
            i, j, k = cells[n]
            tx, ty, tz = fracs[n]
            out[n, 0] = fk._spline_value_slopes(coeffs, i, j, k, tx, ty, tz)
            out[n, 1] = fk._spline_value_slopes_simd(coeffs, i, j, k, tx, ty, tz)
        return out

    rng = np.random.default_rng(7)
    grid = rng.normal(size=(9, 10, 11))
    cells = rng.integers(0, 6, size=(200, 3))
    fracs = rng.random((200, 3))
    for coeffs in (grid, grid[::-1, :, ::-2][:, :, :5].copy(), grid[:, ::-1, ::-2]):
        if coeffs.shape[2] < 4:
            continue
        cl = np.minimum(cells, np.array(coeffs.shape) - 4)
        out = both(coeffs, cl, fracs)
        np.testing.assert_array_equal(out[:, 1], out[:, 0])
        # plain reference: sum over the 4x4x4 support of w(x) w(y) w(z) and its slopes
        w = [np.stack(tk.bspline_weights(fracs[:, a]), axis=1) for a in range(3)]
        s = [np.stack(tk.bspline_slopes(fracs[:, a]), axis=1) for a in range(3)]
        idx = cl[:, :, None] + np.arange(4)
        block = coeffs[idx[:, 0, :, None, None], idx[:, 1, None, :, None], idx[:, 2, None, None, :]]
        ref = [np.einsum("na,nb,nc,nabc->n", *ws, block)
               for ws in ((w[0], w[1], w[2]), (s[0], w[1], w[2]), (w[0], s[1], w[2]), (w[0], w[1], s[2]))]
        np.testing.assert_allclose(out[:, 1], np.stack(ref, axis=1), rtol=0, atol=1e-13)


# --- the lever band (fields.LeverBand): R(x) grows with the distance from the pivot -------------

LEVER = fields.LeverBand(slope=1.0, band_max=0.3)
GRID_R, GRID_LEVER = 0.05, fields.LeverBand(slope=1.0, band_max=0.12)   # ico_grid supports |d| < 0.12


def lever_band_points_sphere(n, rng, radius=0.3, lo=0.02, hi=0.98, sides=(-1.0, 1.0)):
    """Points at a fraction in [lo, hi] of the lever band's own thickness R(x) from the sphere."""
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    frac = rng.uniform(lo, hi, n) * rng.choice(sides, n)
    rad = np.full(n, radius)
    for _ in range(60):     # fixed point: d = frac * R(x) with |x - c| = radius + d
        Rx, _ = fields.band_radius((u * rad[:, None]) @ ROT.T, VEL, OMEGA, 0.3, R, LEVER)
        rad = radius + frac * Rx
    return CENTRE + (u * rad[:, None]) @ ROT.T


def test_band_radius_is_R_straight_ahead_widens_with_the_lever_and_stays_below_band_max():
    """A press (v down): R on the line of motion through the pivot, about sqrt(R^2 + (k r_perp)^2)
    beside it, never above band_max; the same at any speed."""
    v = np.array([0.0, 0.0, -0.01])
    r = np.array([[0.0, 0.0, -0.3], [0.0, 0.0, 0.7], [0.05, 0.0, -0.3], [0.0, 0.1, 0.2], [0.0, 0.3, 0.0],
                  [5.0, 0.0, 0.0]])
    Rx, _ = fields.band_radius(r, v, np.zeros(3), 0.3, R, LEVER)
    assert Rx[0] == R and Rx[1] == R
    assert abs(Rx[2] - np.hypot(R, 0.05)) < 1e-3
    assert np.all(np.diff(Rx[2:]) > 0)
    assert 0.3 - 1e-5 < Rx[-1] <= 0.3
    np.testing.assert_allclose(fields.band_radius(r, 7.0 * v, np.zeros(3), 0.3, R, LEVER)[0], Rx, rtol=1e-14)
    np.testing.assert_array_equal(fields.band_radius(r, v, np.zeros(3), 0.3, R, None)[0], R)
    # a turn in place about z: the lever is |r|^2 / rho
    Rt, _ = fields.band_radius(np.array([[0.1, 0.0, 0.0]]), np.zeros(3), np.array([0.0, 0.0, 0.02]), 0.3, R,
                               LEVER)
    assert abs(Rt[0] - np.hypot(R, 0.1 ** 2 / 0.3)) < 1e-4


def test_band_radius_gradient_matches_finite_differences():
    rng = np.random.default_rng(30)
    r = rng.uniform(-0.6, 0.6, (500, 3))
    _, g = fields.band_radius(r, VEL, OMEGA, 0.3, R, LEVER)
    eps = 1e-6

    def rad(p):
        return fields.band_radius(p, VEL, OMEGA, 0.3, R, LEVER)[0]
    fd = np.stack([(rad(r + eps * e) - rad(r - eps * e)) / (2 * eps) for e in np.eye(3)], axis=1)
    assert np.abs(g).max() > 0.1
    np.testing.assert_allclose(g, fd, rtol=0, atol=1e-8)


@pytest.mark.parametrize("bad", [0.0, -1.0, np.nan, np.inf, "1"])
def test_lever_band_refuses_bad_numbers(bad):
    with pytest.raises(ValueError, match="lever band slope"):
        fields.LeverBand(band_max=0.3, slope=bad)
    with pytest.raises(ValueError, match="lever band band_max"):
        fields.LeverBand(band_max=bad)
    if bad != 0.0:                                  # a ring of 0 is none: the sole gauge's R(x) term alone
        with pytest.raises(ValueError, match="lever band ring"):
            fields.LeverBand(band_max=0.3, ring=bad)


def test_lever_band_no_wider_than_R_is_the_paper_band():
    assert fields.LeverBand(slope=1.0, band_max=0.05).kernel_args(0.1) == (0.0, 0.0)
    p = band_points_sphere(200, np.random.default_rng(31))
    sdf = SphereSDF(0.3)
    np.testing.assert_array_equal(fields.tool_field(p, CENTRE, ROT, VEL, OMEGA, sdf, R, "paper",
                                                    fields.LeverBand(slope=1.0, band_max=0.05)),
                                  fields.tool_field(p, CENTRE, ROT, VEL, OMEGA, sdf, R, "paper"))


@pytest.mark.parametrize("falloff", ["paper", "smooth"])
def test_lever_field_divergence_vanishes_for_sphere(falloff):
    rng = np.random.default_rng(32)
    p = lever_band_points_sphere(10_000, rng)
    J = jacobian(p, SphereSDF(0.3), falloff, 1e-5, lever=LEVER)
    div = np.trace(J, axis1=1, axis2=2)
    scale = np.linalg.norm(J, axis=(1, 2)).max()
    assert scale > 0.05
    assert np.abs(div).max() <= 1e-6 * scale


@pytest.mark.parametrize("falloff", ["paper", "smooth"])
def test_lever_field_divergence_vanishes_for_mesh_tool_grid(ico_grid, falloff):
    rng = np.random.default_rng(33)
    p = CENTRE + rng.uniform(-0.45, 0.45, (60_000, 3)) @ ROT.T
    d, _ = ico_grid.evaluate((p - CENTRE) @ ROT)
    Rx, _ = fields.band_radius(p - CENTRE, VEL, OMEGA, ico_grid.bounding_radius, GRID_R, GRID_LEVER)
    p = p[(np.abs(d) > 0.05 * Rx) & (np.abs(d) < 0.95 * Rx)][:10_000]
    J = jacobian(p, ico_grid, falloff, 1e-7, GRID_R, GRID_LEVER)
    div = np.trace(J, axis1=1, axis2=2)
    scale = np.linalg.norm(J, axis=(1, 2)).max()
    assert scale > 0.05
    assert np.abs(div).max() <= 1e-4 * scale


def test_lever_field_is_curl_of_windowed_potential():
    rng = np.random.default_rng(34)
    p = lever_band_points_sphere(2000, rng, lo=0.05, hi=0.95)
    sdf, eps = SphereSDF(0.3), 1e-5
    dA = []
    for e in np.eye(3):
        ap = fields.potential(p + eps * e, CENTRE, ROT, VEL, OMEGA, sdf, R, lever=LEVER)
        am = fields.potential(p - eps * e, CENTRE, ROT, VEL, OMEGA, sdf, R, lever=LEVER)
        dA.append((ap - am) / (2 * eps))
    dA = np.stack(dA, axis=2)
    curl = np.stack([dA[:, 2, 1] - dA[:, 1, 2], dA[:, 0, 2] - dA[:, 2, 0], dA[:, 1, 0] - dA[:, 0, 1]], 1)
    V = fields.tool_field(p, CENTRE, ROT, VEL, OMEGA, sdf, R, lever=LEVER)
    np.testing.assert_allclose(curl, V, rtol=0, atol=1e-8)


@pytest.mark.parametrize("falloff", ["paper", "smooth"])
def test_lever_field_normal_velocity_matches_tool_and_slip_is_w_prime_over_band(falloff):
    """On the surface V.n = u.n exactly, and the slip along it is -w'(0) n x B / R(x):
    the lever band's R(x) > R divides the paper's slip (what folds thin layers)."""
    rng = np.random.default_rng(35)
    u = rng.normal(size=(5000, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    n = u @ ROT.T
    p = CENTRE + 0.3 * n
    r = p - CENTRE
    V = fields.tool_field(p, CENTRE, ROT, VEL, OMEGA, SphereSDF(0.3), R, falloff, LEVER)
    rigid = VEL + np.cross(OMEGA, r)
    err = np.einsum("ij,ij->i", V - rigid, n)
    assert np.abs(err).max() <= 1e-10 * np.abs(rigid).max()
    B = 0.5 * np.cross(VEL, r) - 0.5 * np.einsum("ij,ij->i", r, r)[:, None] * OMEGA
    Rx, gR = fields.band_radius(r, VEL, OMEGA, 0.3, R, LEVER)
    w_prime0 = -2.0 if falloff == "paper" else 0.0
    if falloff == "paper":                 # written in the sole gauge (fields.sole_gauge)
        B = B + fields.sole_gauge(r, ROT[:, 2], OMEGA, Rx, gR, LEVER.ring2(0.3))
    np.testing.assert_allclose(V, rigid + (w_prime0 / Rx)[:, None] * np.cross(n, B), rtol=0, atol=1e-12)
    assert np.median(Rx) > 2.0 * R


class _FlatSole:
    """A tool filling the half-space above the plane ``z = -h`` (local frame), its sole that plane."""

    bounding_radius = 0.4

    def __init__(self, h):
        self.h = h

    def evaluate(self, p):
        p = np.asarray(p, dtype=np.float64)
        return -self.h - p[:, 2], np.tile([0.0, 0.0, -1.0], (len(p), 1))


def test_a_turn_about_the_tools_up_slides_over_the_floor_under_its_sole_instead_of_carrying_it_round():
    """A foot turned in place folded the thin target under its toes at about 45 degrees (docs/remeshing.md,
    "Fold stop"): on a face looking down the paper's B is parallel to the turn, n x B = 0, and the field
    there was the turn's own velocity, so the sole carried the floor round and the layer below sheared.
    In the sole gauge the turn's velocity on the sole is cancelled but for the part R(x)'s own slope
    leaves (under 40 % at mid-radius, under 15 % at the ends of a foot-sized sole); the field is still
    divergence-free and V . n = u . n."""
    lever = fields.LeverBand(band_max=0.3, slope=1.5)
    sole = _FlatSole(0.15)
    radius = np.linspace(0.02, 0.4, 8)
    p = CENTRE + np.c_[radius, np.zeros(8), np.full(8, -0.15)] @ ROT.T
    omega = 0.05 * ROT[:, 2]                             # a turn about the tool's up, no translation
    u = np.cross(omega, p - CENTRE)
    V = fields.tool_field(p, CENTRE, ROT, np.zeros(3), omega, sole, R, "paper", lever)
    slip = np.linalg.norm(V, axis=1) / np.linalg.norm(u, axis=1)     # V . n = u . n = 0 on the sole
    assert np.all(slip < 0.4) and np.all(slip[radius >= 0.29] < 0.15)
    np.testing.assert_allclose(V @ ROT[:, 2], 0.0, atol=1e-15)
    no_slip = fields.tool_field(p, CENTRE, ROT, np.zeros(3), omega, sole, R, "smooth", lever)
    np.testing.assert_allclose(no_slip, u, rtol=1e-12)     # the smooth falloff: w'(0) = 0, no slip whatever the gauge
    carve = fields.CarveWindow(ramp=0.2, side=0.5, drop=0.3, blend=0.3, floor=0.05, width=0.17)
    in_carve = fields.tool_field(p, CENTRE, ROT, np.zeros(3), omega, sole, R, "paper", lever, carve)
    np.testing.assert_array_equal(in_carve, V)             # a turn in place has no leading side: paper mode's
    q = p + np.array([0.01, -0.02, -0.03]) @ ROT.T                      # inside the band, below the sole
    J = np.stack([(fields.tool_field(q + 1e-6 * e, CENTRE, ROT, np.zeros(3), omega, sole, R, "paper", lever)
                   - fields.tool_field(q - 1e-6 * e, CENTRE, ROT, np.zeros(3), omega, sole, R, "paper", lever))
                  / 2e-6 for e in np.eye(3)], axis=2)
    assert np.abs(np.trace(J, axis1=1, axis2=2)).max() <= 1e-7 * np.abs(J).max()


def test_the_sole_gauges_ring_is_where_a_turns_slip_across_a_side_wall_changes_sign():
    """On a side wall (normal n across the up e) the paper's gauge slips a turn by |r|^2 (w . e) / R(x)
    along the wall, against the turn; the ring's constant term makes it (|r|^2 - c^2) (w . e) / R(x),
    zero on the ring |r| = c instead of at the pivot.  On a sphere's equator the gauge's R(x) term adds
    nothing (r_perp and grad R(x) are along n there), so the field is exactly u minus that slip."""
    sphere = SphereSDF(0.3)
    e = ROT[:, 2]
    n = ROT[:, 0]                                        # the equator's normal at local x
    p = (CENTRE + 0.3 * n)[None]
    turn = 0.05
    for ring in (0.0, 0.5):
        lever = fields.LeverBand(band_max=0.3, slope=1.5, ring=ring)
        c2 = lever.ring2(sphere.bounding_radius)
        assert c2 == pytest.approx((ring * 0.3) ** 2)
        Rx, _ = fields.band_radius(p - CENTRE, np.zeros(3), turn * e, 0.3, R, lever)
        V = fields.tool_field(p, CENTRE, ROT, np.zeros(3), turn * e, sphere, R, "paper", lever)[0]
        expected = turn * (0.3 - (0.3 ** 2 - c2) / Rx[0]) * np.cross(e, n)
        np.testing.assert_allclose(V, expected, rtol=0, atol=1e-15)


@pytest.mark.parametrize("falloff", ["paper", "smooth"])
def test_lever_field_vanishes_beyond_its_band_and_is_continuous_at_its_edge(falloff):
    rng = np.random.default_rng(36)
    sdf = SphereSDF(0.3)
    far = lever_band_points_sphere(2000, rng, lo=1.0 + 1e-9, hi=3.0, sides=(1.0,))
    assert np.all(fields.tool_field(far, CENTRE, ROT, VEL, OMEGA, sdf, R, falloff, LEVER) == 0.0)
    edge = lever_band_points_sphere(2000, rng, lo=1.0, hi=1.0, sides=(1.0,))
    scale = np.linalg.norm(VEL) + 0.6 * np.linalg.norm(OMEGA)
    for eps in (1e-3, 1e-5):
        u = (edge - CENTRE) / np.linalg.norm(edge - CENTRE, axis=1)[:, None]
        Vn = fields.tool_field(edge - eps * u, CENTRE, ROT, VEL, OMEGA, sdf, R, falloff, LEVER)
        assert np.linalg.norm(Vn, axis=1).max() < 20 * eps / R * scale


@pytest.mark.parametrize("falloff", ["paper", "smooth"])
def test_numba_lever_field_matches_numpy_reference(ico_grid, falloff):
    rng = np.random.default_rng(37)
    for sdf, p, r, lever in ((SphereSDF(0.3), lever_band_points_sphere(5000, rng, lo=-1.5, hi=1.5), R, LEVER),
                             (ico_grid, CENTRE + rng.uniform(-0.5, 0.5, (5000, 3)), GRID_R, GRID_LEVER)):
        ref = fields.tool_field(p, CENTRE, ROT, VEL, OMEGA, sdf, r, falloff, lever)
        fast = integrate.field(p, CENTRE, ROT, VEL, OMEGA, sdf, r, falloff, lever)
        assert np.abs(ref).max() > 1e-3
        np.testing.assert_allclose(fast, ref, rtol=0, atol=1e-12)


def test_lever_advection_matches_the_numpy_reference_and_keeps_a_sphere_press_volume():
    from curlsculpt.core.flow.motion import Pose, plan_frame
    rng = np.random.default_rng(38)
    p = lever_band_points_sphere(3000, rng, lo=0.01, hi=1.2, sides=(1.0,))
    start = Pose(CENTRE, ROT)
    end = Pose(CENTRE + np.array([0.03, -0.01, -0.04]), rotation_matrix([0.0, 0.0, 1.0], 0.2) @ ROT)
    plan = plan_frame(start, end, 0.3, R, reach=LEVER.reach(R))
    ref = integrate.advect_reference(p, plan, SphereSDF(0.3), R, "paper", LEVER)
    fast = integrate.advect(p, plan, SphereSDF(0.3), R, "paper", LEVER)
    assert np.abs(ref - p).max() > 1e-3
    np.testing.assert_allclose(fast, ref, rtol=0, atol=1e-12)
