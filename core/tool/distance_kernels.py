"""numba functions of a tool's signed distance at points (cubic B-spline grid or sphere).

Public so that the kernels of other packages (the field, the remesher) can inline them; like every
kernel they check nothing: the checked entry points are :mod:`curlsculpt.core.tool.sdf`'s
``evaluate`` methods, their numpy references.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from curlsculpt.core.constants import NUMBA_FLAGS


@nb.njit(inline="always", **NUMBA_FLAGS)
def bspline_weights6(t):
    """Six times the cubic B-spline weights (4,) at fraction t of a cell (the polynomials, not divided)."""
    s_ = 1.0 - t
    t2 = t * t
    t3 = t2 * t
    return s_ * s_ * s_, 3.0 * t3 - 6.0 * t2 + 4.0, -3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0, t3


@nb.njit(inline="always", **NUMBA_FLAGS)
def bspline_weights(t):
    """Cubic B-spline weights (4,) at fraction t of a cell."""
    a, b, c, d = bspline_weights6(t)
    return a / 6.0, b / 6.0, c / 6.0, d / 6.0


@nb.njit(inline="always", **NUMBA_FLAGS)
def bspline_slopes(t):
    """Derivatives (4,) of :func:`bspline_weights` with respect to t."""
    s_ = 1.0 - t
    t2 = t * t
    return (-0.5 * s_ * s_, 0.5 * (3.0 * t2 - 4.0 * t), 0.5 * (-3.0 * t2 + 2.0 * t + 1.0), 0.5 * t2)


@nb.njit(inline="always", **NUMBA_FLAGS)
def grid_cell(lx, ly, lz, origin, inv_sp, nx, ny, nz):
    """Cell of a tool-frame point in a B-spline grid of shape (nx, ny, nz).

    Returns (inside, ix, iy, iz, tx, ty, tz): the cell's lower corner and
    the fractions within it; ``inside`` is False where the 4x4x4 support
    would leave the grid.
    """
    ux = (lx - origin[0]) * inv_sp
    uy = (ly - origin[1]) * inv_sp
    uz = (lz - origin[2]) * inv_sp
    ix = int(np.floor(ux))
    iy = int(np.floor(uy))
    iz = int(np.floor(uz))
    inside = not (ix < 1 or iy < 1 or iz < 1 or ix > nx - 3 or iy > ny - 3 or iz > nz - 3)
    return inside, ix, iy, iz, ux - ix, uy - iy, uz - iz


@nb.njit(inline="always", **NUMBA_FLAGS)
def tool_distance(px, py, pz, centre, rot, kind, params, coeffs, origin, inv_sp):
    """Tool signed distance at one world point (see :func:`tool_distance_many`)."""
    rx = px - centre[0]
    ry = py - centre[1]
    rz = pz - centre[2]
    if kind == 0:
        return np.sqrt(rx * rx + ry * ry + rz * rz) - params[0]
    nx, ny, nz = coeffs.shape
    lx = rot[0] * rx + rot[3] * ry + rot[6] * rz
    ly = rot[1] * rx + rot[4] * ry + rot[7] * rz
    lz = rot[2] * rx + rot[5] * ry + rot[8] * rz
    inside, ix, iy, iz, tx, ty, tz = grid_cell(lx, ly, lz, origin, inv_sp, nx, ny, nz)
    if not inside:
        return np.inf
    d = 0.0
    wx = bspline_weights(tx)
    wy = bspline_weights(ty)
    wz = bspline_weights(tz)
    for a in range(4):
        for b in range(4):
            s0 = 0.0
            for c in range(4):
                s0 += coeffs[ix - 1 + a, iy - 1 + b, iz - 1 + c] * wz[c]
            d += wx[a] * wy[b] * s0
    return d


@nb.njit(**NUMBA_FLAGS)
def points_within_tool(points, index, limit, tool):
    """Those of ``index`` (k,) whose point has tool distance below ``limit`` at one pose (``tool`` a
    :class:`~curlsculpt.core.tool.tool_arrays.ToolAtPose`)."""
    centre, rot, kind, params, coeffs, origin, spacing = tool
    out = np.empty(index.shape[0], np.int64)
    inv_sp = 1.0 / spacing
    m = 0
    for k in range(index.shape[0]):
        i = index[k]
        if tool_distance(points[i, 0], points[i, 1], points[i, 2], centre, rot, kind, params, coeffs,
                         origin, inv_sp) < limit:
            out[m] = i
            m += 1
    return out[:m]


@nb.njit(**NUMBA_FLAGS)
def points_inside_tool(points, index, tool):
    """Those of ``index`` (k,) whose point lies inside the tool (d < 0) at one pose."""
    return points_within_tool(points, index, 0.0, tool)


@nb.njit(**NUMBA_FLAGS)
def tool_distance_many(points, tool):
    """Tool signed distance (k,) at world ``points`` (k, 3) for one pose (``tool`` a ``ToolAtPose``).

    The same spline as :func:`curlsculpt.core.flow._field_kernels._field_point` (+inf where its
    support leaves the grid).
    """
    centre, rot, kind, params, coeffs, origin, spacing = tool
    out = np.empty(points.shape[0])
    inv_sp = 1.0 / spacing
    for p in range(points.shape[0]):
        out[p] = tool_distance(points[p, 0], points[p, 1], points[p, 2], centre, rot, kind, params,
                               coeffs, origin, inv_sp)
    return out
