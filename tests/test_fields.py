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


def jacobian(points, sdf, falloff, eps):
    cols = []
    for e in np.eye(3):
        vp = fields.tool_field(points + eps * e, CENTRE, ROT, VEL, OMEGA, sdf, R, falloff)
        vm = fields.tool_field(points - eps * e, CENTRE, ROT, VEL, OMEGA, sdf, R, falloff)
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

    from curlsculpt.core.flow import _kernels as fk
    from curlsculpt.core.tool import _kernels as tk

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
        w = [np.stack(tk._bspline_weights(fracs[:, a]), axis=1) for a in range(3)]
        s = [np.stack(tk._bspline_slopes(fracs[:, a]), axis=1) for a in range(3)]
        idx = cl[:, :, None] + np.arange(4)
        block = coeffs[idx[:, 0, :, None, None], idx[:, 1, None, :, None], idx[:, 2, None, None, :]]
        ref = [np.einsum("na,nb,nc,nabc->n", *ws, block)
               for ws in ((w[0], w[1], w[2]), (s[0], w[1], w[2]), (w[0], s[1], w[2]), (w[0], w[1], s[2]))]
        np.testing.assert_allclose(out[:, 1], np.stack(ref, axis=1), rtol=0, atol=1e-13)
