"""numba kernels of :mod:`curlsculpt.core.flow.integrate`: the curl field at points (its numpy reference is
:func:`curlsculpt.core.flow.fields.tool_field`).  Private: they check nothing.

The path lines (:mod:`curlsculpt.core.flow._advect_kernels`) inline :func:`_field_point`, and numba's
cache keys a cached kernel on its own file only: after an edit here, clear ``core/flow/__pycache__``.
"""
from __future__ import annotations

import numba as nb
import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from curlsculpt.core.constants import NUMBA_FLAGS
from curlsculpt.core.flow._carve_kernels import carve_potential, carve_window, rigid_potential
from curlsculpt.core.tool.distance_kernels import bspline_slopes, bspline_weights6, grid_cell

#: The field's B-spline weights are their polynomials times this (one multiply
#: instead of a division: :func:`_field_weights`).
_SIXTH = 1.0 / 6.0


@nb.njit(inline="always", **NUMBA_FLAGS)
def _field_weights(t):
    """The cubic B-spline weights (4,) at fraction t as the field's kernels compute them.

    Times ``_SIXTH`` rather than divided by 6 (the divisions were some 10 %
    of the advection at the footprint's peak): a rounding-level difference from
    :func:`curlsculpt.core.tool.distance_kernels.bspline_weights`.
    """
    a, b, c, d = bspline_weights6(t)
    return a * _SIXTH, b * _SIXTH, c * _SIXTH, d * _SIXTH


@nb.njit(inline="always", **NUMBA_FLAGS)
def _lanes(coeffs, i, j, k):
    """The 4 coefficients ``coeffs[i, j, k:k+4]`` (contiguous: one vector load)."""
    return coeffs[i, j, k], coeffs[i, j, k + 1], coeffs[i, j, k + 2], coeffs[i, j, k + 3]


@nb.njit(inline="always", **NUMBA_FLAGS)
def _y_sums(coeffs, i, j, k, w, s):
    """For one x layer i, the 4 z lanes of sum_b w[b] co[i, j+b, k+c], then those of sum_b s[b] co[i, j+b, k+c]
    (``w``, ``s``: tuples of 4 weights)."""
    w0, w1, w2, w3 = w
    s0, s1, s2, s3 = s
    a0, a1, a2, a3 = _lanes(coeffs, i, j, k)
    b0, b1, b2, b3 = _lanes(coeffs, i, j + 1, k)
    c0, c1, c2, c3 = _lanes(coeffs, i, j + 2, k)
    e0, e1, e2, e3 = _lanes(coeffs, i, j + 3, k)
    return (w0 * a0 + w1 * b0 + w2 * c0 + w3 * e0, w0 * a1 + w1 * b1 + w2 * c1 + w3 * e1,
            w0 * a2 + w1 * b2 + w2 * c2 + w3 * e2, w0 * a3 + w1 * b3 + w2 * c3 + w3 * e3,
            s0 * a0 + s1 * b0 + s2 * c0 + s3 * e0, s0 * a1 + s1 * b1 + s2 * c1 + s3 * e1,
            s0 * a2 + s1 * b2 + s2 * c2 + s3 * e2, s0 * a3 + s1 * b3 + s2 * c3 + s3 * e3)


@nb.njit(inline="always", **NUMBA_FLAGS)
def _spline_value_slopes(coeffs, i, j, k, tx, ty, tz):
    """Cubic B-spline (d, dd/dtx, dd/dty, dd/dtz) on the 4x4x4 coefficients from corner (i, j, k).

    Summed as a tensor product, y first, then x, then z, each sum over
    4 independent z lanes, so that the compiler can vectorise it without
    reassociating (fastmath stays off): per x layer a, T[a][c] = sum_b
    wy[b] co[a, b, c] and U[a][c] = sum_b wy'[b] co[a, b, c]; then P[c] =
    sum_a wx[a] T[a][c], Q[c] = sum_a wx'[a] T[a][c], S[c] = sum_a wx[a]
    U[a][c]; d = sum_c wz[c] P[c], and the slopes sum_c wz[c] Q[c],
    sum_c wz[c] S[c], sum_c wz'[c] P[c].  The same sums as the plain
    triple loop, in another order (rounding-level differences).
    """
    wx0, wx1, wx2, wx3 = _field_weights(tx)
    sx0, sx1, sx2, sx3 = bspline_slopes(tx)
    wy = _field_weights(ty)
    sy = bspline_slopes(ty)
    wz0, wz1, wz2, wz3 = _field_weights(tz)
    sz0, sz1, sz2, sz3 = bspline_slopes(tz)
    t00, t01, t02, t03, u00, u01, u02, u03 = _y_sums(coeffs, i, j, k, wy, sy)
    t10, t11, t12, t13, u10, u11, u12, u13 = _y_sums(coeffs, i + 1, j, k, wy, sy)
    t20, t21, t22, t23, u20, u21, u22, u23 = _y_sums(coeffs, i + 2, j, k, wy, sy)
    t30, t31, t32, t33, u30, u31, u32, u33 = _y_sums(coeffs, i + 3, j, k, wy, sy)
    p0 = wx0 * t00 + wx1 * t10 + wx2 * t20 + wx3 * t30
    p1 = wx0 * t01 + wx1 * t11 + wx2 * t21 + wx3 * t31
    p2 = wx0 * t02 + wx1 * t12 + wx2 * t22 + wx3 * t32
    p3 = wx0 * t03 + wx1 * t13 + wx2 * t23 + wx3 * t33
    q0 = sx0 * t00 + sx1 * t10 + sx2 * t20 + sx3 * t30
    q1 = sx0 * t01 + sx1 * t11 + sx2 * t21 + sx3 * t31
    q2 = sx0 * t02 + sx1 * t12 + sx2 * t22 + sx3 * t32
    q3 = sx0 * t03 + sx1 * t13 + sx2 * t23 + sx3 * t33
    r0 = wx0 * u00 + wx1 * u10 + wx2 * u20 + wx3 * u30
    r1 = wx0 * u01 + wx1 * u11 + wx2 * u21 + wx3 * u31
    r2 = wx0 * u02 + wx1 * u12 + wx2 * u22 + wx3 * u32
    r3 = wx0 * u03 + wx1 * u13 + wx2 * u23 + wx3 * u33
    d = wz0 * p0 + wz1 * p1 + wz2 * p2 + wz3 * p3
    gx = wz0 * q0 + wz1 * q1 + wz2 * q2 + wz3 * q3
    gy = wz0 * r0 + wz1 * r1 + wz2 * r2 + wz3 * r3
    gz = sz0 * p0 + sz1 * p1 + sz2 * p2 + sz3 * p3
    return d, gx, gy, gz


_QUAD = types.UniTuple(types.float64, 4)


@intrinsic
def _spline_value_slopes_simd(typingctx, coeffs, i, j, k, tx, ty, tz):
    """:func:`_spline_value_slopes` in explicit 4-lane vector code: the same (d, slopes), bit for bit.

    numba leaves LLVM's SLP vectoriser off (it once miscompiled), so the
    lane-parallel sums of :func:`_spline_value_slopes` stay scalar there.
    Here the weights and slopes of x, y and z are one vector each (lanes
    x, y, z and a spare), and each sum over 4 z lanes is one vector
    multiply and add (AVX2: one instruction each), with the scalar
    function's operations in its order and nothing fused, so the result
    is bit-identical (tests check it).  A C-contiguous grid reads each row
    of 4 coefficients with one vector load, any other layout with 4
    scalar loads.
    """
    if not (isinstance(coeffs, types.Array) and coeffs.ndim == 3 and coeffs.dtype == types.float64
            and all(isinstance(x, types.Integer) for x in (i, j, k))
            and all(x == types.float64 for x in (tx, ty, tz))):
        return None
    contiguous = coeffs.layout == "C"

    def codegen(context, builder, sig, args):
        arr = context.make_array(sig.args[0])(context, builder, args[0])
        st0, st1, st2 = cgutils.unpack_tuple(builder, arr.strides, 3)
        i64, i32, dbl = ir.IntType(64), ir.IntType(32), ir.DoubleType()
        v4 = ir.VectorType(dbl, 4)
        undef = ir.Constant(v4, ir.Undefined)
        idx = [context.cast(builder, v, t, types.int64) for v, t in zip(args[1:4], sig.args[1:4])]

        def const(x):
            return ir.Constant(v4, [x] * 4)

        def lane(vec, n):
            return builder.shuffle_vector(vec, undef, ir.Constant(ir.VectorType(i32, 4), [n] * 4))

        # Weights and slopes (_field_weights, tool.distance_kernels.bspline_slopes) of tx, ty, tz at once.
        t = undef
        for n, x in enumerate((args[4], args[5], args[6], args[6])):
            t = builder.insert_element(t, x, ir.Constant(i32, n))
        mul, add, sub = builder.fmul, builder.fadd, builder.fsub
        s_ = sub(const(1.0), t)
        t2 = mul(t, t)
        t3 = mul(t2, t)
        sixth = const(_SIXTH)
        w = [mul(mul(mul(s_, s_), s_), sixth),
             mul(add(sub(mul(const(3.0), t3), mul(const(6.0), t2)), const(4.0)), sixth),
             mul(add(add(add(mul(const(-3.0), t3), mul(const(3.0), t2)), mul(const(3.0), t)), const(1.0)), sixth),
             mul(t3, sixth)]
        sl = [mul(mul(const(-0.5), s_), s_),
              mul(const(0.5), sub(mul(const(3.0), t2), mul(const(4.0), t))),
              mul(const(0.5), add(add(mul(const(-3.0), t2), mul(const(2.0), t)), const(1.0))),
              mul(const(0.5), t2)]
        wx, sx, wy, sy = ([lane(v, n) for v in vs] for n, vs in ((0, w), (0, sl), (1, w), (1, sl)))
        wz = [builder.extract_element(v, ir.Constant(i32, 2)) for v in w]
        sz = [builder.extract_element(v, ir.Constant(i32, 2)) for v in sl]

        def axpy4(ws, vs):
            # ((w0 v0 + w1 v1) + w2 v2) + w3 v3, each lane on its own
            acc = mul(ws[0], vs[0])
            for wn, vn in zip(ws[1:], vs[1:]):
                acc = add(acc, mul(wn, vn))
            return acc

        base = builder.add(builder.ptrtoint(arr.data, i64),
                           builder.add(builder.mul(idx[0], st0),
                                       builder.add(builder.mul(idx[1], st1), builder.mul(idx[2], st2))))

        def row(a, b):
            at = builder.add(base, builder.add(builder.mul(ir.Constant(i64, a), st0),
                                               builder.mul(ir.Constant(i64, b), st1)))
            if contiguous:
                return builder.load(builder.inttoptr(at, v4.as_pointer()), align=8)
            vec = undef
            for c in range(4):
                ptr = builder.inttoptr(builder.add(at, builder.mul(ir.Constant(i64, c), st2)), dbl.as_pointer())
                vec = builder.insert_element(vec, builder.load(ptr, align=8), ir.Constant(i32, c))
            return vec

        tt, uu = [], []
        for a in range(4):
            rows = [row(a, b) for b in range(4)]
            tt.append(axpy4(wy, rows))
            uu.append(axpy4(sy, rows))
        p = axpy4(wx, tt)
        q = axpy4(sx, tt)
        r = axpy4(wx, uu)

        def dot(ws, vec):
            lanes = [builder.extract_element(vec, ir.Constant(i32, c)) for c in range(4)]
            acc = mul(ws[0], lanes[0])
            for wn, x in zip(ws[1:], lanes[1:]):
                acc = add(acc, mul(wn, x))
            return acc

        return context.make_tuple(builder, sig.return_type, [dot(wz, p), dot(wz, q), dot(wz, r), dot(sz, p)])

    return _QUAD(coeffs, i, j, k, tx, ty, tz), codegen


@nb.njit(inline="always", **NUMBA_FLAGS)
def _field_point(p, pi, centres, rots, coeffs, motion, band, kind, grid, carve):
    """Curl field (kx, ky, kz) at one world point ``p`` (a tuple of 3 floats) for pose ``pi``.

    The rest are tuples of scalars, built by the callers once a frame or a call (:func:`_grid_scalars`):
    ``motion`` the frame's ``(v0, v1, v2, w0, w1, w2)``, ``band`` its ``(R, 1 / R, falloff, clev,
    delta2, ring2)``, ``grid`` the tool's ``(radius, ox, oy, oz, 1 / spacing)`` (its grid's origin and spacing),
    ``carve`` the window ``(ramp, side, drop, blend, floor, width)``; the arrays are the poses (``centres`` (p, 3),
    ``rots`` (p, 9)) and the tool's B-spline ``coeffs``.

    The same maths as :func:`curlsculpt.core.flow.fields.tool_field`.  Poses are read in
    place (no array views) and the function is inlined into its callers at
    numba IR level: numba compiles each cached function into a module of its
    own, so an ordinary call is never inlined and costs more than the maths.
    Tool kind 0 is the sphere (``radius`` its radius), kind 1 the cubic
    B-spline grid (:func:`_spline_value_slopes_simd`); outside the grid's
    valid support the field is zero.  The spline is evaluated at every
    point in the grid: skipping the cells whose support floor (the least
    of the 64 coefficients a cell's spline reads) is at least R, where the
    field is exactly zero, gave the same bits but cost more than
    it saved once the spline was vector code (one more read of a grid-sized
    array per evaluation: footprint peak 250 -> 310 ns per point-substep,
    bunny press 260 -> 420, with 3 % and 21 % of the evaluations skippable).
    ``carve`` is carve mode's window ``(ramp, side, drop, blend, floor, width)`` (``fields.CarveWindow``), ramp 0 for
    none; with a ramp the field is ``chi (w u + grad w x B_g) + w grad chi x B_g`` with the carve gauge
    ``B_g`` (:mod:`curlsculpt.core.flow._carve_kernels`), and zero behind the window.  The lever band with the
    paper's falloff writes ``B`` in the sole gauge (:func:`_sole_gauge`; in carve mode only while the pivot is
    still, when the window is 1 and its gauge the paper's).
    """
    px, py, pz = p
    v0, v1, v2, w0, w1, w2 = motion
    R, inv_r, falloff, clev, delta2, ring2 = band
    radius, ox, oy, oz, inv_sp = grid
    ramp = carve[0]
    if ramp > 0.0 and v0 == 0.0 and v1 == 0.0 and v2 == 0.0:
        # Carve mode with the pivot still (a turn in place): its window is 1 and its gauge the paper's B
        # (carve_window, carve_potential), so the field is paper mode's, the sole gauge with it.
        ramp = 0.0
        carve = (0.0, carve[1], carve[2], carve[3], carve[4], carve[5])
    kx = 0.0
    ky = 0.0
    kz = 0.0
    rx = px - centres[pi, 0]
    ry = py - centres[pi, 1]
    rz = pz - centres[pi, 2]
    chi = 1.0
    cgx = 0.0
    cgy = 0.0
    cgz = 0.0
    if ramp > 0.0:
        chi, cgx, cgy, cgz = carve_window(rx, ry, rz, v0, v1, v2, ramp, rots[pi, 2], rots[pi, 5], rots[pi, 8])
        if chi == 0.0:
            return kx, ky, kz
    valid = True
    d = 0.0
    gx = 0.0
    gy = 0.0
    gz = 0.0
    if kind == 0:
        # The sphere is centred on the pivot: no rotation needed.
        rr = np.sqrt(rx * rx + ry * ry + rz * rz)
        d = rr - radius
        if rr > 0.0:
            inv = 1.0 / rr
            gx = rx * inv
            gy = ry * inv
            gz = rz * inv
    else:
        q0, q1, q2 = rots[pi, 0], rots[pi, 1], rots[pi, 2]
        q3, q4, q5 = rots[pi, 3], rots[pi, 4], rots[pi, 5]
        q6, q7, q8 = rots[pi, 6], rots[pi, 7], rots[pi, 8]
        lx = q0 * rx + q3 * ry + q6 * rz  # local = Q^T r
        ly = q1 * rx + q4 * ry + q7 * rz
        lz = q2 * rx + q5 * ry + q8 * rz
        nx, ny, nz = coeffs.shape
        inside, ix, iy, iz, tx, ty, tz = grid_cell(lx, ly, lz, (ox, oy, oz), inv_sp, nx, ny, nz)
        if not inside:
            valid = False
        else:
            d, glx, gly, glz = _spline_value_slopes_simd(coeffs, ix - 1, iy - 1, iz - 1, tx, ty, tz)
            glx *= inv_sp
            gly *= inv_sp
            glz *= inv_sp
            gx = q0 * glx + q1 * gly + q2 * glz
            gy = q3 * glx + q4 * gly + q5 * glz
            gz = q6 * glx + q7 * gly + q8 * glz
    # paper: (1 - d/R)^2 for d < R, continued inside the tool (C-infinity
    # across d = 0); smooth: mirrored in |d| (already C1 there: w'(0) = 0).
    ad = d if falloff == 0 else abs(d)
    # Each branch sets the weight, its slope factor, the direction it multiplies and the potential;
    # one call of _windowed_curl after them (inlined once, not once a branch: a cold compile of the
    # path-line kernel that inlines all this took a third less).
    inside_band = False
    wt = 0.0
    dw = 0.0
    hx = 0.0
    hy = 0.0
    hz = 0.0
    bbx = 0.0
    bby = 0.0
    bbz = 0.0
    if clev > 0.0:
        # The lever band (fields.LeverBand): R(x)^2 = R^2 + D sig(t), t = clev |B|^2 / D, sig(t) =
        # t / sqrt(1 + t^2) (clev / D is ``clev`` here), s = |d| / R(x), grad s = (sg grad d - s grad R(x)) / R(x),
        # grad |B|^2 = B x v - 2 (B . w) r.
        if valid and (ad < R or ad * ad < R * R + delta2):     # within R_max: the band can reach here
            bbx, bby, bbz = rigid_potential((rx, ry, rz), motion)
            t = clev * (bbx * bbx + bby * bby + bbz * bbz)
            inv_t = 1.0 / np.sqrt(1.0 + t * t)
            rxb = np.sqrt(R * R + delta2 * (t * inv_t))
            if ad < rxb and d < rxb:
                inside_band = True
                inv_b = 1.0 / rxb
                sr = ad * inv_b
                sg = _sign(d, falloff)
                wt, dw = _falloff(sr, falloff)
                bw = 2.0 * (bbx * w0 + bby * w1 + bbz * w2)
                gr = sr * 0.5 * clev * delta2 * (inv_t * inv_t * inv_t) * inv_b
                hx = (sg * gx - gr * ((bby * v2 - bbz * v1) - bw * rx)) * inv_b
                hy = (sg * gy - gr * ((bbz * v0 - bbx * v2) - bw * ry)) * inv_b
                hz = (sg * gz - gr * ((bbx * v1 - bby * v0) - bw * rz)) * inv_b
                if falloff == 0 and not ramp > 0.0 and (w0 != 0.0 or w1 != 0.0 or w2 != 0.0):
                    # The sole gauge (fields.sole_gauge): B + grad phi, so that a turn about the tool's up
                    # does not carry the floor under its sole round with it.  grad R(x) = gq grad |B|^2.
                    # (A frame that does not turn, a press or a drag, reads nothing more.)
                    ex, ey, ez = rots[pi, 2], rots[pi, 5], rots[pi, 8]
                    turn = w0 * ex + w1 * ey + w2 * ez
                    gq = 0.5 * clev * delta2 * (inv_t * inv_t * inv_t) * inv_b
                    sx, sy, sz = _sole_gauge((rx, ry, rz), (ex, ey, ez), turn, rxb, ring2,
                                             (gq * ((bby * v2 - bbz * v1) - bw * rx),
                                              gq * ((bbz * v0 - bbx * v2) - bw * ry),
                                              gq * ((bbx * v1 - bby * v0) - bw * rz)))
                    bbx += sx
                    bby += sy
                    bbz += sz
    elif valid and ad < R and d < R:
        inside_band = True
        sr = ad * inv_r
        sg = _sign(d, falloff)
        wt, dwu = _falloff(sr, falloff)
        dw = dwu * sg * inv_r
        hx = gx
        hy = gy
        hz = gz
        if not ramp > 0.0:                  # carve mode uses its own gauge
            bbx, bby, bbz = rigid_potential((rx, ry, rz), motion)
    if inside_band:
        kx, ky, kz = _windowed_curl((rx, ry, rz), motion, wt, dw, (hx, hy, hz), (bbx, bby, bbz), rots, pi, carve,
                                    (chi, cgx, cgy, cgz))
    return kx, ky, kz


@nb.njit(inline="always", **NUMBA_FLAGS)
def _sole_gauge(r, up, turn, rx_band, ring2, grad_band):
    """``grad phi`` (3 floats) of the sole gauge ``phi = turn (c^2 (r . e) / 2 - R(x) |r_perp|^2 / 4)``
    (``fields.sole_gauge``): ``r`` the offset from the pivot, ``up`` the tool's unit up ``e``, ``turn`` the turn
    about it (``w . e``), ``rx_band`` R(x), ``ring2`` the ring's ``c^2`` and ``grad_band`` R(x)'s gradient
    (tuples of 3); ``r_perp = r - (r . e) e``."""
    rx, ry, rz = r
    ex, ey, ez = up
    re = rx * ex + ry * ey + rz * ez
    px = rx - re * ex
    py = ry - re * ey
    pz = rz - re * ez
    p2 = px * px + py * py + pz * pz
    c = -0.25 * turn
    h = 0.5 * turn * ring2
    gx, gy, gz = grad_band
    return (h * ex + c * (2.0 * rx_band * px + p2 * gx), h * ey + c * (2.0 * rx_band * py + p2 * gy),
            h * ez + c * (2.0 * rx_band * pz + p2 * gz))


@nb.njit(inline="always", **NUMBA_FLAGS)
def _sign(d, falloff):
    """The sign of ``d`` as the falloff's derivative takes it: 1 for the paper falloff (a polynomial in d)."""
    return 1.0 if (d > 0.0 or falloff == 0) else (-1.0 if d < 0.0 else 0.0)


@nb.njit(inline="always", **NUMBA_FLAGS)
def _falloff(s, falloff):
    """``(w(s), dw/ds)`` at ``s = |d| / R`` in [0, 1) (the numpy reference: ``fields.falloff_weight``)."""
    q = 1.0 - s
    if falloff == 0:
        return q * q, -2.0 * q
    return q * q * q * (1.0 + 3.0 * s), -12.0 * s * q * q


@nb.njit(inline="always", **NUMBA_FLAGS)
def _windowed_curl(r, motion, wt, dw, g, b, rots, pi, carve, window):
    """The field ``w u + grad w x B`` (3 floats) with ``w = wt``, ``grad w = dw g`` and the rigid potential
    ``b`` (tuples of 3); in carve mode (``carve[0] > 0``) ``chi (w u + grad w x B_g) + w grad chi x B_g``
    with the carve gauge ``B_g`` about the tool's up (row ``pi`` of ``rots``), ``window`` ``(chi, grad chi)``.
    """
    rx, ry, rz = r
    v0, v1, v2, w0, w1, w2 = motion
    gx, gy, gz = g
    ramp, side, drop, blend, floor, width = carve
    uxx = v0 + (w1 * rz - w2 * ry)
    uyy = v1 + (w2 * rx - w0 * rz)
    uzz = v2 + (w0 * ry - w1 * rx)
    if ramp > 0.0:
        chi, cgx, cgy, cgz = window
        cbx, cby, cbz = carve_potential(r, motion, (rots[pi, 2], rots[pi, 5], rots[pi, 8]), blend, side, drop, floor,
                                        width)
        return (chi * (wt * uxx + dw * (gy * cbz - gz * cby)) + wt * (cgy * cbz - cgz * cby),
                chi * (wt * uyy + dw * (gz * cbx - gx * cbz)) + wt * (cgz * cbx - cgx * cbz),
                chi * (wt * uzz + dw * (gx * cby - gy * cbx)) + wt * (cgx * cby - cgy * cbx))
    bbx, bby, bbz = b
    return (wt * uxx + dw * (gy * bbz - gz * bby), wt * uyy + dw * (gz * bbx - gx * bbz),
            wt * uzz + dw * (gx * bby - gy * bbx))


@nb.njit(inline="always", **NUMBA_FLAGS)
def _lever_coefficient(kappa2, delta2, rho, motion):
    """``4 k^2 / (U^2 D)`` with ``U = |v| + |w| rho`` (the lever band's ``clev``; 0 for the paper band or no motion);
    ``motion`` is ``(v0, v1, v2, w0, w1, w2)``."""
    v0, v1, v2, w0, w1, w2 = motion
    if kappa2 == 0.0:
        return 0.0
    speed = np.sqrt(v0 * v0 + v1 * v1 + v2 * v2) + np.sqrt(w0 * w0 + w1 * w1 + w2 * w2) * rho
    if speed == 0.0:
        return 0.0
    return 4.0 * kappa2 / (speed * speed * delta2)


@nb.njit(inline="always", **NUMBA_FLAGS)
def _grid_scalars(tool):
    """The scalars of a :class:`~curlsculpt.core.tool.tool_arrays.ToolShape` that :func:`_field_point` reads
    (its ``grid``): ``(radius, ox, oy, oz, 1 / spacing)``, the grid's origin ``(ox, oy, oz)``.  Flat: numba's
    array analysis (in ``prange``) flattens nested tuples and then fails to match their elements."""
    origin = tool.origin
    return tool.params[0], origin[0], origin[1], origin[2], 1.0 / tool.spacing


@nb.njit(inline="always", **NUMBA_FLAGS)
def _carve_scalars(carve):
    """The carve window (6,) array as the tuple :func:`_field_point` reads."""
    return carve[0], carve[1], carve[2], carve[3], carve[4], carve[5]


@nb.njit(**NUMBA_FLAGS)
def field_many(points, c, rot, v, w, tool, field):
    """The field at many points for one pose (rot: (9,) row-major); ``tool`` a ``ToolShape``, ``field`` a
    :class:`~curlsculpt.core.flow.field_arrays.FieldParams`."""
    out = np.zeros_like(points)
    R = field.R
    motion = (v[0], v[1], v[2], w[0], w[1], w[2])
    clev = _lever_coefficient(field.kappa2, field.delta2, field.rho, motion)
    centres = c.reshape(1, 3)
    rots = rot.reshape(1, 9)
    band = (R, 1.0 / R, field.falloff, clev, field.delta2, field.ring2)
    grid = _grid_scalars(tool)
    carve = _carve_scalars(field.carve)
    coeffs = tool.coeffs
    kind = tool.kind
    for i in range(points.shape[0]):
        kx, ky, kz = _field_point((points[i, 0], points[i, 1], points[i, 2]), 0, centres, rots, coeffs,
                                  motion, band, kind, grid, carve)
        out[i, 0] = kx
        out[i, 1] = ky
        out[i, 2] = kz
    return out
