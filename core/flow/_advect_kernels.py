"""numba kernels of :mod:`curlsculpt.core.flow.integrate`: RK4 path lines of the curl field
(:mod:`curlsculpt.core.flow._field_kernels`) through recorded frames.  Private: they check nothing.

The field is inlined (numba IR) into these cached kernels, and numba's cache keys a cached kernel on its
own file only: after an edit of ``_field_kernels.py`` or ``_carve_kernels.py``, clear
``core/flow/__pycache__``.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from curlsculpt.core.constants import NUMBA_FLAGS, NUMBA_PARALLEL_FLAGS
from curlsculpt.core.flow._field_kernels import _field_point, _lever_coefficient


@nb.njit(inline="always", **NUMBA_FLAGS)
def _advect_points(points, index, lo, hi, f0, f1, pose_off, substeps, fv, fw, fbound, centres, rots,
                   R, falloff, kappa2, delta2, rho, kind, params, coeffs, origin, spacing, changed, work, carve):
    """RK4 through frames f0..f1-1 for ``points[index[lo:hi]]``, in place (see :func:`advect_frames`).

    Each branch inlines the loop over the points with a constant tool
    kind, so the compiler drops the other kind's code from it.  The loop
    over points lives here, not in the kernels, because a function
    inlined into a loop's body holds references to its array arguments
    for each pass (two atomic reference counts each, some 20 a point,
    shared by the threads); inlined once per call, it holds them once.
    """
    if kind == 0:
        _rk4_points(points, index, lo, hi, f0, f1, pose_off, substeps, fv, fw, fbound, centres, rots,
                    R, falloff, kappa2, delta2, rho, 0, params, coeffs, origin, spacing, changed, work, carve)
    else:
        _rk4_points(points, index, lo, hi, f0, f1, pose_off, substeps, fv, fw, fbound, centres, rots,
                    R, falloff, kappa2, delta2, rho, 1, params, coeffs, origin, spacing, changed, work, carve)


@nb.njit(inline="always", **NUMBA_FLAGS)
def _rk4_points(points, index, lo, hi, f0, f1, pose_off, substeps, fv, fw, fbound, centres, rots,
                R, falloff, kappa2, delta2, rho, kind, params, coeffs, origin, spacing, changed, work, carve):
    """RK4 through frames f0..f1-1 for ``points[index[lo:hi]]`` (inlined into :func:`_advect_points`).

    ``work[k]`` receives the substeps integrated for point k: frames whose
    bounding sphere the point is outside of are skipped and not counted.
    """
    nx, ny, nz = coeffs.shape
    inv_r = 1.0 / R
    inv_sp = 1.0 / spacing
    for k in range(lo, hi):
        i = index[k]
        x = points[i, 0]
        y = points[i, 1]
        z = points[i, 2]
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
            clev = _lever_coefficient(kappa2, delta2, rho, v0, v1, v2, w0, w1, w2)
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
                                              inv_r, falloff, clev, delta2, kind, params, coeffs, origin,
                                              inv_sp, nx, ny, nz, carve)
                    sx += wgt * kx
                    sy += wgt * ky
                    sz += wgt * kz
                x += h6 * sx
                y += h6 * sy
                z += h6 * sz
        work[k] = done
        changed[k] = x != points[i, 0] or y != points[i, 1] or z != points[i, 2]
        points[i, 0] = x
        points[i, 1] = y
        points[i, 2] = z


#: Points per task of :func:`advect_frames`: each task inlines the loop over
#: its points once (:func:`_advect_points`).
_CHUNK = 64


@nb.njit(**NUMBA_PARALLEL_FLAGS)
def advect_frames(points, index, f0, f1, pose_off, substeps, fv, fw, fbound, centres, rots,
                  R, falloff, kappa2, delta2, rho, kind, params, coeffs, origin, spacing, changed, work, carve):
    """Advect ``points[index]`` in place through recorded frames f0..f1-1.

    ``changed`` (k,) bool receives whether each point moved at all,
    ``work`` (k,) int64 the substeps integrated for it.
    The points go to the threads in chunks of ``_CHUNK``.
    """
    n = index.shape[0]
    for c in nb.prange((n + _CHUNK - 1) // _CHUNK):
        _advect_points(points, index, c * _CHUNK, min(n, (c + 1) * _CHUNK), f0, f1, pose_off, substeps,
                       fv, fw, fbound, centres, rots, R, falloff, kappa2, delta2, rho, kind, params, coeffs,
                       origin, spacing, changed, work, carve)


@nb.njit(**NUMBA_FLAGS)
def advect_frames_serial(points, index, f0, f1, pose_off, substeps, fv, fw, fbound, centres, rots,
                         R, falloff, kappa2, delta2, rho, kind, params, coeffs, origin, spacing, changed, work, carve):
    """:func:`advect_frames` on one thread, for small batches."""
    _advect_points(points, index, 0, index.shape[0], f0, f1, pose_off, substeps, fv, fw, fbound, centres,
                   rots, R, falloff, kappa2, delta2, rho, kind, params, coeffs, origin, spacing, changed, work, carve)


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
