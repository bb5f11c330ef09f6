"""numba kernels of :class:`curlsculpt.core.flow.effects.Effect`: the effects' exact flow, in closed
form.  They check nothing (:meth:`~curlsculpt.core.flow.effects.Effect.flow` is the checked entry point).
Public so that the effect stroke's kernels (:mod:`curlsculpt.core.sculpt.effect_stroke`) can inline
:func:`flow_row`.

Effect kinds are the integers :data:`ROTATE`, :data:`TWIST`, :data:`BEND`; an effect is passed as
one :class:`~curlsculpt.core.flow.field_arrays.EffectParams`: its unit axis ``(ax, ay, az)``, pivot
``(ox, oy, oz)``, kind, window ``lo``, ``hi``, ``ramp`` (``-inf`` / ``inf`` for no limit) and ``kt``,
the rate times the time.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from curlsculpt.core.constants import NUMBA_FLAGS

ROTATE = 0
TWIST = 1
BEND = 2


@nb.njit(inline="always", **NUMBA_FLAGS)
def _smoothstep(t):
    """C2 ramp 6t^5 - 15t^4 + 10t^3 of t clipped to [0, 1]."""
    t = min(max(t, 0.0), 1.0)
    return t * t * t * (t * (6.0 * t - 15.0) + 10.0)


@nb.njit(inline="always", **NUMBA_FLAGS)
def _speed_factor(rx, ry, rz, s, kind, lo, hi, ramp):
    """chi(s) m(x): the angular speed over the rate at offset r (from the pivot), axial coordinate s."""
    chi = 1.0
    if lo > -np.inf:
        chi *= _smoothstep((s - (lo - ramp)) / ramp)
    if hi < np.inf:
        chi *= _smoothstep(((hi + ramp) - s) / ramp)
    if kind == ROTATE:
        return chi
    if kind == TWIST:
        return chi * s
    return chi * (rx * rx + ry * ry + rz * rz)


# fdlibm's minimax polynomials of sin and cos on [-pi/4, pi/4] (k_sin.c, k_cos.c).
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11
# pi/2 in three parts (Cody-Waite): n * _PIO2_1 and n * _PIO2_2 are exact for |n| < 2**20.
_PIO2_1, _PIO2_2, _PIO2_3 = 1.57079632673412561417e+00, 6.07710050630396597660e-11, 2.02226624879595063154e-21
_TWO_OVER_PI = 6.36619772367581382433e-01
#: Beyond this angle (radians) :func:`_sincos` calls libm's sin and cos.
_SINCOS_REDUCED_MAX = 1.0e5


@nb.njit(inline="always", **NUMBA_FLAGS)
def _sincos_reduced(x):
    """(sin x, cos x) with one argument reduction for both, for ``|x| < _SINCOS_REDUCED_MAX``.

    Within two units in the last place of libm's; branch-free (selects), so
    that a loop of it vectorises.  libm's separate sin and cos were most of
    an effect step's flow.
    """
    n = np.floor(x * _TWO_OVER_PI + 0.5)
    r = ((x - n * _PIO2_1) - n * _PIO2_2) - n * _PIO2_3
    z = r * r
    sr = r + r * z * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
    cr = 1.0 - 0.5 * z + z * z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6)))))
    q = np.int64(n) & 3                   # the quadrant: turn (sr, cr) by q quarter turns
    swap = (q & 1) != 0
    s0 = cr if swap else sr
    c0 = sr if swap else cr
    return (-s0 if (q & 2) != 0 else s0), (-c0 if ((q + 1) & 2) != 0 else c0)


@nb.njit(inline="always", **NUMBA_FLAGS)
def _sincos(x):
    """(sin x, cos x): :func:`_sincos_reduced`, or libm's beyond ``_SINCOS_REDUCED_MAX``."""
    if not abs(x) < _SINCOS_REDUCED_MAX:
        return np.sin(x), np.cos(x)
    return _sincos_reduced(x)


@nb.njit(**NUMBA_FLAGS)
def sincos(x):
    """:func:`_sincos` of every element of ``x`` (k,): (sin (k,), cos (k,)); for the tests."""
    s = np.empty_like(x)
    c = np.empty_like(x)
    for i in range(x.shape[0]):
        s[i], c[i] = _sincos(x[i])
    return s, c


@nb.njit(inline="always", **NUMBA_FLAGS)
def _turn(R, i, V, j, effect, reduced_only):
    """V[j] = the flow of R[i] over the time in ``effect.kt``; returns (the angle, the speed factor).

    Rodrigues about the axis a: the offset's part q across the axis turns
    to c q + s (a x q), the axial part stays; a point the field does not
    turn (angle 0) stays bit for bit.  Branch-free with ``reduced_only``
    (a literal True: the angle must be under ``_SINCOS_REDUCED_MAX``), so
    that a loop of it vectorises.
    """
    ax, ay, az, ox, oy, oz, kind, lo, hi, ramp, kt = effect
    px = R[i, 0]
    py = R[i, 1]
    pz = R[i, 2]
    rx = px - ox
    ry = py - oy
    rz = pz - oz
    s = rx * ax + ry * ay + rz * az
    factor = _speed_factor(rx, ry, rz, s, kind, lo, hi, ramp)
    theta = kt * factor
    if reduced_only:
        sn, c = _sincos_reduced(theta)
    else:
        sn, c = _sincos(theta)
    qx = rx - s * ax
    qy = ry - s * ay
    qz = rz - s * az
    still = theta == 0.0
    V[j, 0] = px if still else ox + s * ax + (c * qx + sn * (ay * qz - az * qy))
    V[j, 1] = py if still else oy + s * ay + (c * qy + sn * (az * qx - ax * qz))
    V[j, 2] = pz if still else oz + s * az + (c * qz + sn * (ax * qy - ay * qx))
    return theta, factor


@nb.njit(inline="always", **NUMBA_FLAGS)
def flow_row(R, i, V, j, effect):
    """V[j] = the flow of R[i] (``effect`` an :class:`~curlsculpt.core.flow.field_arrays.EffectParams`);
    returns whether the point moves at all (w != 0)."""
    return _turn(R, i, V, j, effect, False)[1] != 0.0


@nb.njit(**NUMBA_FLAGS)
def flow_points(P, effect):
    """The flow (k, 3) of points ``P`` (k, 3)."""
    out = np.empty_like(P)
    for i in range(P.shape[0]):
        flow_row(P, i, out, i, effect)
    return out


@nb.njit(**NUMBA_FLAGS)
def flow_rows(R, V, n, moving, effect):
    """V[:n] = the flow of R[:n]; ``moving[:n]`` = 1 where the field turns the vertex; returns their count.

    The same values as :func:`flow_row` row by row, in a loop without
    branches (it vectorises); if a row's angle is beyond
    ``_SINCOS_REDUCED_MAX``, every row is done again by :func:`flow_row`
    (libm's sin and cos there).
    Serial: with numba's threads the 0.5 ms of a 30k-vertex flow became
    5-11 ms whenever the machine's other core was busy.
    """
    count = 0
    far = False
    for i in range(n):
        theta, factor = _turn(R, i, V, i, effect, True)
        far |= not abs(theta) < _SINCOS_REDUCED_MAX
        turns = factor != 0.0
        moving[i] = turns
        count += turns
    if far:
        for i in range(n):
            flow_row(R, i, V, i, effect)
    return count


@nb.njit(**NUMBA_FLAGS)
def flow_index(R, V, index, effect):
    """V[index] = the flow of R[index] (``index`` (k,) int64)."""
    for k in range(index.shape[0]):
        i = index[k]
        flow_row(R, i, V, i, effect)
