"""numba kernels of :mod:`curlsculpt.core.flow.integrate`: the curl field at points and RK4 path lines
through recorded frames.  Private: they check nothing.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from curlsculpt.core.constants import NUMBA_FLAGS, NUMBA_PARALLEL_FLAGS
from curlsculpt.core.tool._kernels import _bspline_slopes, _bspline_weights, _grid_cell


@nb.njit(inline="always", **NUMBA_FLAGS)
def _field_point(px, py, pz, centres, rots, pi, v0, v1, v2, w0, w1, w2, R, inv_r, falloff,
                 kind, params, coeffs, origin, inv_sp, nx, ny, nz, floor, skip):
    """Curl field (kx, ky, kz) at one world point for pose ``pi``.

    The same maths as :func:`curlsculpt.core.flow.fields.tool_field`.  Poses are read in
    place (no array views) and the function is inlined into its callers at
    numba IR level: numba compiles each cached function into a module of its
    own, so an ordinary call is never inlined and costs more than the maths.
    Tool kind 0 is the sphere (``params[0]`` its radius), kind 1 the cubic
    B-spline grid; outside the grid's valid support the field is zero.
    A grid cell whose ``floor`` (:func:`curlsculpt.core.tool._kernels.support_floor`)
    is at least ``skip`` (R with a margin for rounding) has ``d >= R``
    everywhere, so its field is exactly zero and the spline is not
    evaluated: the same bits, for the points of the culled ball that lie
    outside the band.
    """
    kx = 0.0
    ky = 0.0
    kz = 0.0
    rx = px - centres[pi, 0]
    ry = py - centres[pi, 1]
    rz = pz - centres[pi, 2]
    valid = True
    d = 0.0
    gx = 0.0
    gy = 0.0
    gz = 0.0
    if kind == 0:
        # The sphere is centred on the pivot: no rotation needed.
        rr = np.sqrt(rx * rx + ry * ry + rz * rz)
        d = rr - params[0]
        if rr > 0.0:
            inv = 1.0 / rr
            gx = rx * inv
            gy = ry * inv
            gz = rz * inv
    else:
        q0 = rots[pi, 0]
        q1 = rots[pi, 1]
        q2 = rots[pi, 2]
        q3 = rots[pi, 3]
        q4 = rots[pi, 4]
        q5 = rots[pi, 5]
        q6 = rots[pi, 6]
        q7 = rots[pi, 7]
        q8 = rots[pi, 8]
        lx = q0 * rx + q3 * ry + q6 * rz  # local = Q^T r
        ly = q1 * rx + q4 * ry + q7 * rz
        lz = q2 * rx + q5 * ry + q8 * rz
        inside, ix, iy, iz, tx, ty, tz = _grid_cell(lx, ly, lz, origin, inv_sp, nx, ny, nz)
        if not inside or floor[ix, iy, iz] >= skip:
            valid = False
        else:
            glx = 0.0
            gly = 0.0
            glz = 0.0
            wx = _bspline_weights(tx)
            dxw = _bspline_slopes(tx)
            wy = _bspline_weights(ty)
            dyw = _bspline_slopes(ty)
            wz = _bspline_weights(tz)
            dzw = _bspline_slopes(tz)
            for a in range(4):
                for b in range(4):
                    s0 = 0.0
                    s1 = 0.0
                    for c in range(4):
                        co = coeffs[ix - 1 + a, iy - 1 + b, iz - 1 + c]
                        s0 += co * wz[c]
                        s1 += co * dzw[c]
                    wab = wx[a] * wy[b]
                    d += wab * s0
                    glx += dxw[a] * wy[b] * s0
                    gly += wx[a] * dyw[b] * s0
                    glz += wab * s1
            glx *= inv_sp
            gly *= inv_sp
            glz *= inv_sp
            gx = q0 * glx + q1 * gly + q2 * glz
            gy = q3 * glx + q4 * gly + q5 * glz
            gz = q6 * glx + q7 * gly + q8 * glz
    # paper: (1 - d/R)^2 for d < R, continued inside the tool (C-infinity
    # across d = 0); smooth: mirrored in |d| (already C1 there: w'(0) = 0).
    ad = d if falloff == 0 else abs(d)
    if valid and ad < R and d < R:
        sr = ad * inv_r
        q = 1.0 - sr
        sg = 1.0 if (d > 0.0 or falloff == 0) else (-1.0 if d < 0.0 else 0.0)
        if falloff == 0:
            wt = q * q
            dwt = -2.0 * q * sg * inv_r
        else:
            wt = q * q * q * (1.0 + 3.0 * sr)
            dwt = -12.0 * sr * q * q * sg * inv_r
        uxx = v0 + (w1 * rz - w2 * ry)
        uyy = v1 + (w2 * rx - w0 * rz)
        uzz = v2 + (w0 * ry - w1 * rx)
        r2h = 0.5 * (rx * rx + ry * ry + rz * rz)
        bbx = 0.5 * (v1 * rz - v2 * ry) - r2h * w0
        bby = 0.5 * (v2 * rx - v0 * rz) - r2h * w1
        bbz = 0.5 * (v0 * ry - v1 * rx) - r2h * w2
        kx = wt * uxx + dwt * (gy * bbz - gz * bby)
        ky = wt * uyy + dwt * (gz * bbx - gx * bbz)
        kz = wt * uzz + dwt * (gx * bby - gy * bbx)
    return kx, ky, kz


@nb.njit(**NUMBA_FLAGS)
def field_many(points, c, rot, v, w, R, falloff, kind, params, coeffs, origin, spacing, floor, skip):
    """The field at many points for one pose (rot: (9,) row-major)."""
    out = np.zeros_like(points)
    centres = c.reshape(1, 3)
    rots = rot.reshape(1, 9)
    nx, ny, nz = coeffs.shape
    for i in range(points.shape[0]):
        kx, ky, kz = _field_point(points[i, 0], points[i, 1], points[i, 2], centres, rots, 0,
                                  v[0], v[1], v[2], w[0], w[1], w[2], R, 1.0 / R, falloff,
                                  kind, params, coeffs, origin, 1.0 / spacing, nx, ny, nz, floor, skip)
        out[i, 0] = kx
        out[i, 1] = ky
        out[i, 2] = kz
    return out


@nb.njit(inline="always", **NUMBA_FLAGS)
def _advect_point(x, y, z, f0, f1, pose_off, substeps, fv, fw, fbound, centres, rots,
                  R, falloff, kind, params, coeffs, origin, spacing, floor, skip):
    """RK4 through frames f0..f1-1 for one point.

    Each branch inlines :func:`_rk4_frames` with a constant tool kind, so the
    compiler drops the other kind's code from the loop.
    """
    if kind == 0:
        return _rk4_frames(x, y, z, f0, f1, pose_off, substeps, fv, fw, fbound, centres, rots,
                           R, falloff, 0, params, coeffs, origin, spacing, floor, skip)
    return _rk4_frames(x, y, z, f0, f1, pose_off, substeps, fv, fw, fbound, centres, rots,
                       R, falloff, 1, params, coeffs, origin, spacing, floor, skip)


@nb.njit(inline="always", **NUMBA_FLAGS)
def _rk4_frames(x, y, z, f0, f1, pose_off, substeps, fv, fw, fbound, centres, rots,
                R, falloff, kind, params, coeffs, origin, spacing, floor, skip):
    """RK4 through frames f0..f1-1 for one point (inlined into :func:`_advect_point`).

    Returns (x, y, z, substeps integrated): frames whose bounding sphere
    the point is outside of are skipped and not counted.
    """
    nx, ny, nz = coeffs.shape
    inv_r = 1.0 / R
    inv_sp = 1.0 / spacing
    done = 0
    for f in range(f0, f1):
        bx = x - fbound[f, 0]
        by = y - fbound[f, 1]
        bz = z - fbound[f, 2]
        if bx * bx + by * by + bz * bz >= fbound[f, 3] * fbound[f, 3]:
            continue
        n = substeps[f]
        done += n
        h = 1.0 / n
        hh = 0.5 * h
        h6 = h / 6.0
        p = pose_off[f]
        v0 = fv[f, 0]
        v1 = fv[f, 1]
        v2 = fv[f, 2]
        w0 = fw[f, 0]
        w1 = fw[f, 1]
        w2 = fw[f, 2]
        for s in range(n):
            sx = 0.0
            sy = 0.0
            sz = 0.0
            kx = 0.0
            ky = 0.0
            kz = 0.0
            for stage in range(4):
                if stage == 0:
                    px, py, pz, pi, wgt = x, y, z, p + 2 * s, 1.0
                elif stage == 1:
                    px, py, pz, pi, wgt = x + hh * kx, y + hh * ky, z + hh * kz, p + 2 * s + 1, 2.0
                elif stage == 2:
                    px, py, pz, pi, wgt = x + hh * kx, y + hh * ky, z + hh * kz, p + 2 * s + 1, 2.0
                else:
                    px, py, pz, pi, wgt = x + h * kx, y + h * ky, z + h * kz, p + 2 * s + 2, 1.0
                kx, ky, kz = _field_point(px, py, pz, centres, rots, pi, v0, v1, v2, w0, w1, w2, R,
                                          inv_r, falloff, kind, params, coeffs, origin, inv_sp,
                                          nx, ny, nz, floor, skip)
                sx += wgt * kx
                sy += wgt * ky
                sz += wgt * kz
            x += h6 * sx
            y += h6 * sy
            z += h6 * sz
    return x, y, z, done


@nb.njit(**NUMBA_PARALLEL_FLAGS)
def advect_frames(points, index, f0, f1, pose_off, substeps, fv, fw, fbound, centres, rots,
                  R, falloff, kind, params, coeffs, origin, spacing, floor, skip, changed, work):
    """Advect ``points[index]`` in place through recorded frames f0..f1-1.

    ``changed`` (k,) bool receives whether each point moved at all,
    ``work`` (k,) int64 the substeps integrated for it.  ``floor`` and
    ``skip`` as in :func:`_field_point` (a grid's support floor; any
    array of the right rank and ``skip = inf`` evaluate every point).
    """
    for k in nb.prange(index.shape[0]):
        i = index[k]
        x, y, z, work[k] = _advect_point(points[i, 0], points[i, 1], points[i, 2], f0, f1, pose_off,
                                         substeps, fv, fw, fbound, centres, rots, R, falloff, kind,
                                         params, coeffs, origin, spacing, floor, skip)
        changed[k] = x != points[i, 0] or y != points[i, 1] or z != points[i, 2]
        points[i, 0] = x
        points[i, 1] = y
        points[i, 2] = z


@nb.njit(**NUMBA_FLAGS)
def advect_frames_serial(points, index, f0, f1, pose_off, substeps, fv, fw, fbound, centres, rots,
                         R, falloff, kind, params, coeffs, origin, spacing, floor, skip, changed, work):
    """:func:`advect_frames` on one thread, for small batches."""
    for k in range(index.shape[0]):
        i = index[k]
        x, y, z, work[k] = _advect_point(points[i, 0], points[i, 1], points[i, 2], f0, f1, pose_off,
                                         substeps, fv, fw, fbound, centres, rots, R, falloff, kind,
                                         params, coeffs, origin, spacing, floor, skip)
        changed[k] = x != points[i, 0] or y != points[i, 1] or z != points[i, 2]
        points[i, 0] = x
        points[i, 1] = y
        points[i, 2] = z


@nb.njit(**NUMBA_FLAGS)
def reached_frames(points, index, substeps, bound, first, stop):
    """(substeps, first frame) of the frames first..stop-1 whose bounding sphere meets the box of ``points[index]``.

    The first frame is ``stop`` when none does.
    """
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    for k in range(index.shape[0]):
        i = index[k]
        for c in range(3):
            lo[c] = min(lo[c], points[i, c])
            hi[c] = max(hi[c], points[i, c])
    total = 0
    start = stop
    for f in range(first, stop):
        g2 = 0.0
        for c in range(3):
            g = max(lo[c] - bound[f, c], 0.0) + max(bound[f, c] - hi[c], 0.0)
            g2 += g * g
        if g2 < bound[f, 3] * bound[f, 3]:
            total += substeps[f]
            if start == stop:
                start = f
    return total, start
