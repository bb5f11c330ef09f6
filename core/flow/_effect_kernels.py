"""numba kernels of :class:`curlsculpt.core.flow.effects.Effect`: the effects' exact flow, in closed
form.  Private: they check nothing.

Effect kinds are the integers :data:`ROTATE`, :data:`TWIST`, :data:`BEND`; an effect is passed as
its unit axis ``(ax, ay, az)``, pivot ``(ox, oy, oz)``, kind, window ``lo``, ``hi``, ``ramp``
(``-inf`` / ``inf`` for no limit) and ``kt``, the rate times the time.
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


@nb.njit(inline="always", **NUMBA_FLAGS)
def _flow_row(R, i, V, j, ax, ay, az, ox, oy, oz, kind, lo, hi, ramp, kt):
    """V[j] = the flow of R[i] over the time in ``kt``; returns whether the point moves at all (w != 0)."""
    px = R[i, 0]
    py = R[i, 1]
    pz = R[i, 2]
    rx = px - ox
    ry = py - oy
    rz = pz - oz
    s = rx * ax + ry * ay + rz * az
    factor = _speed_factor(rx, ry, rz, s, kind, lo, hi, ramp)
    theta = kt * factor
    if theta == 0.0:
        V[j, 0] = px
        V[j, 1] = py
        V[j, 2] = pz
        return factor != 0.0
    qx = rx - s * ax
    qy = ry - s * ay
    qz = rz - s * az
    c = np.cos(theta)
    sn = np.sin(theta)
    # Rodrigues about a: q -> c q + sin (a x q); the axial part s a stays.
    V[j, 0] = ox + s * ax + (c * qx + sn * (ay * qz - az * qy))
    V[j, 1] = oy + s * ay + (c * qy + sn * (az * qx - ax * qz))
    V[j, 2] = oz + s * az + (c * qz + sn * (ax * qy - ay * qx))
    return True


@nb.njit(**NUMBA_FLAGS)
def flow_points(P, ax, ay, az, ox, oy, oz, kind, lo, hi, ramp, kt):
    """The flow (k, 3) of points ``P`` (k, 3)."""
    out = np.empty_like(P)
    for i in range(P.shape[0]):
        _flow_row(P, i, out, i, ax, ay, az, ox, oy, oz, kind, lo, hi, ramp, kt)
    return out


@nb.njit(**NUMBA_FLAGS)
def flow_rows(R, V, n, moving, ax, ay, az, ox, oy, oz, kind, lo, hi, ramp, kt):
    """V[:n] = the flow of R[:n]; ``moving[:n]`` = 1 where the field turns the vertex; returns their count.

    Serial: with numba's threads the 0.5 ms of a 30k-vertex flow became 5-11 ms
    whenever the machine's other core was busy.
    """
    count = 0
    for i in range(n):
        if _flow_row(R, i, V, i, ax, ay, az, ox, oy, oz, kind, lo, hi, ramp, kt):
            moving[i] = 1
            count += 1
        else:
            moving[i] = 0
    return count


@nb.njit(**NUMBA_FLAGS)
def flow_index(R, V, index, ax, ay, az, ox, oy, oz, kind, lo, hi, ramp, kt):
    """V[index] = the flow of R[index] (``index`` (k,) int64)."""
    for k in range(index.shape[0]):
        i = index[k]
        _flow_row(R, i, V, i, ax, ay, az, ox, oy, oz, kind, lo, hi, ramp, kt)
