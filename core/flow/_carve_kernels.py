"""numba pieces of carve mode (:class:`curlsculpt.core.flow.fields.CarveWindow`): the window on the tool's
leading side and the carve gauge of the rigid potential, inlined into the field kernel
(:func:`curlsculpt.core.flow._field_kernels._field_point`).  Private: they check nothing.  Their numpy
references are :func:`curlsculpt.core.flow.fields.carve_window` and
:func:`curlsculpt.core.flow.fields.carve_potential`.

These are inlined (numba IR) into the cached kernels of :mod:`curlsculpt.core.flow._field_kernels` and
:mod:`curlsculpt.core.flow._advect_kernels`, and numba's cache keys a cached kernel on its own file only:
after an edit here, clear ``core/flow/__pycache__`` (or edit those files), or the cached kernels keep the old
code (measured: a parity test passed against the old maths until the cache was cleared).
"""
from __future__ import annotations

import numba as nb
import numpy as np

from curlsculpt.core.constants import CARVE_PRESS_FROM, CARVE_PRESS_FULL, CARVE_TILT, NUMBA_FLAGS

tilt = CARVE_TILT
press_from = CARVE_PRESS_FROM
press_full = CARVE_PRESS_FULL


@nb.njit(inline="always", **NUMBA_FLAGS)
def press_share(descent):
    """``a``: how much of a press a motion is, from ``descent = -v_hat . e`` (``e`` the tool's unit up): the C2
    step from ``CARVE_PRESS_FROM`` (0) to ``CARVE_PRESS_FULL`` (1) (``fields.press_share``)."""
    t = (descent - press_from) / (press_full - press_from)
    if t <= 0.0:
        return 0.0
    if t >= 1.0:
        return 1.0
    return t * t * t * (10.0 + t * (-15.0 + 6.0 * t))


@nb.njit(inline="always", **NUMBA_FLAGS)
def carve_window(rx, ry, rz, v0, v1, v2, ramp, ex, ey, ez):
    """``(chi, d chi/dx, d chi/dy, d chi/dz)`` at offset r from the pivot: 1 ahead of the plane through
    the pivot across v, 0 from ``ramp`` behind it, the C2 quintic between, and that raised to
    ``a + (1 - a) chi`` for a press (:func:`press_share` about the tool's up e); (1, 0, 0, 0) when v = 0."""
    speed = np.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    if speed == 0.0:
        return 1.0, 0.0, 0.0, 0.0
    inv = 1.0 / speed
    hx = v0 * inv
    hy = v1 * inv
    hz = v2 * inv
    a = press_share(-(hx * ex + hy * ey + hz * ez))
    if a >= 1.0:
        return 1.0, 0.0, 0.0, 0.0
    t = (rx * hx + ry * hy + rz * hz + ramp) / ramp
    if t >= 1.0:
        return 1.0, 0.0, 0.0, 0.0
    if t <= 0.0:
        return a, 0.0, 0.0, 0.0
    chi = t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
    dchi = (1.0 - a) * 30.0 * t * t * (1.0 - t) * (1.0 - t) / ramp
    return a + (1.0 - a) * chi, dchi * hx, dchi * hy, dchi * hz


@nb.njit(inline="always", **NUMBA_FLAGS)
def rigid_potential(r, motion):
    """The paper's potential ``B = 1/2 v x r - 1/2 |r|^2 w`` (3 floats) at offset ``r`` (a tuple of 3) for
    ``motion`` ``(v0, v1, v2, w0, w1, w2)`` (the numpy reference: ``fields.potential_B``)."""
    rx, ry, rz = r
    v0, v1, v2, w0, w1, w2 = motion
    r2h = 0.5 * (rx * rx + ry * ry + rz * rz)
    return (0.5 * (v1 * rz - v2 * ry) - r2h * w0, 0.5 * (v2 * rx - v0 * rz) - r2h * w1,
            0.5 * (v0 * ry - v1 * rx) - r2h * w2)


@nb.njit(inline="always", **NUMBA_FLAGS)
def _apply_m(a, h, p, q, c):
    """``M a`` for ``M = 1/2 (I - h h^T) + c (p p^T - q q^T)`` (``c = 1/2 - side``; ``a``, ``h``, ``p``, ``q``
    tuples of 3)."""
    ax, ay, az = a
    hx, hy, hz = h
    px, py, pz = p
    qx, qy, qz = q
    ah = ax * hx + ay * hy + az * hz
    ap = c * (ax * px + ay * py + az * pz)
    aq = c * (ax * qx + ay * qy + az * qz)
    return (0.5 * (ax - ah * hx) + (ap * px - aq * qx), 0.5 * (ay - ah * hy) + (ap * py - aq * qy),
            0.5 * (az - ah * hz) + (ap * pz - aq * qz))


@nb.njit(inline="always", **NUMBA_FLAGS)
def carve_potential(r, motion, up, blend, side, drop, floor, width):
    """``B_g`` (3 floats), the carve gauge (``curl B_g = u``) about the tool's up ``e``
    (``fields.carve_potential``, with its curved floor ``fields.carve_floor``); the paper's ``B`` when v = 0.
    ``r`` is the offset from the pivot and ``up`` the tool's unit up (tuples of 3), ``motion`` the frame's
    ``(v0, v1, v2, w0, w1, w2)``."""
    rx, ry, rz = r
    v0, v1, v2, w0, w1, w2 = motion
    ex, ey, ez = up
    speed = np.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    if speed == 0.0:
        return rigid_potential(r, motion)
    r2h = 0.5 * (rx * rx + ry * ry + rz * rz)
    inv = 1.0 / speed
    hx = v0 * inv
    hy = v1 * inv
    hz = v2 * inv
    eh = ex * hx + ey * hy + ez * hz
    px = ex - eh * hx
    py = ey - eh * hy
    pz = ez - eh * hz
    qx = hy * pz - hz * py
    qy = hz * px - hx * pz
    qz = hx * py - hy * px
    h = (hx, hy, hz)
    pp = (px, py, pz)
    qq = (qx, qy, qz)
    fx, fy, fz = _apply_m(r, h, pp, qq, 0.5 - side)
    gx, gy, gz = _apply_m(r, h, pp, qq, 0.5)
    # the drop along p_hat (across the motion, towards the tool's up), faded where the motion nears the up
    pn = np.sqrt(px * px + py * py + pz * pz)
    dsc = 0.0
    fade = 0.0
    if pn > 0.0:
        tt = min(pn / tilt, 1.0)
        fade = tt * tt * tt * (10.0 + tt * (-15.0 + 6.0 * tt))
        dsc = drop * fade / pn
    dx, dy, dz = _apply_m((dsc * px, dsc * py, dsc * pz), h, pp, qq, 0.5)
    bfx = v1 * fz - v2 * fy                       # B_f = v x M_side r
    bfy = v2 * fx - v0 * fz
    bfz = v0 * fy - v1 * fx
    bex = v1 * gz - v2 * gy                       # v x M_0 r
    bey = v2 * gx - v0 * gz
    bez = v0 * gy - v1 * gx
    cx = v1 * dz - v2 * dy                        # v x M_0 (drop e)
    cy = v2 * dx - v0 * dz
    cz = v0 * dy - v1 * dx
    t = 1.0 - (rx * hx + ry * hy + rz * hz) / blend
    lam = 0.0
    dlam = 0.0
    if t >= 1.0:
        lam = 1.0
    elif t > 0.0:
        lam = t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
        dlam = -30.0 * t * t * (1.0 - t) * (1.0 - t) / blend
    # phi = 1/2 r . (v x (M_0 - M_side) r) + r . c, grad phi = B_e - B_f
    phi = 0.5 * (rx * (bex - bfx) + ry * (bey - bfy) + rz * (bez - bfz)) + (rx * cx + ry * cy + rz * cz)
    tilt_share = 0.5 * (3.0 * pn * pn - 1.0)
    if floor > 0.0 and tilt_share > 0.0 and lam > 0.0:
        # the curved floor (fields.carve_floor): B_e - |v| S m g(eta) q_hat, phi - |v| S m G(eta),
        # eta = r . q_hat (|q| = |p|), m = (3 |p|^2 - 1) / 2; B_e is read only where lam > 0 and phi only
        # where its slope is not 0 (the blend), so the arc tangent is taken there only
        inv_pn = 1.0 / pn
        eta = (rx * qx + ry * qy + rz * qz) * inv_pn
        e2 = eta * eta
        sm = speed * fade * tilt_share
        a = -sm * floor * e2 / (width * width + e2) * inv_pn
        cx += a * qx
        cy += a * qy
        cz += a * qz
        if dlam != 0.0:
            phi -= sm * floor * (eta - width * np.arctan(eta / width))
    pd = phi * dlam
    return (bfx + lam * (bex + cx - bfx) + pd * hx - r2h * w0, bfy + lam * (bey + cy - bfy) + pd * hy - r2h * w1,
            bfz + lam * (bez + cz - bfz) + pd * hz - r2h * w2)
