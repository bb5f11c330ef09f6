"""Every numba kernel of the engine.  Private: they check nothing."""
from __future__ import annotations

import numba as nb
import numpy as np

from .constants import NUMBA_FLAGS, NUMBA_PARALLEL_FLAGS


@nb.njit(inline="always", **NUMBA_FLAGS)
def _face_volume(vertices, faces, f, ox, oy, oz):
    a = faces[f, 0]
    b = faces[f, 1]
    c = faces[f, 2]
    ax = vertices[a, 0] - ox
    ay = vertices[a, 1] - oy
    az = vertices[a, 2] - oz
    bx = vertices[b, 0] - ox
    by = vertices[b, 1] - oy
    bz = vertices[b, 2] - oz
    cx = vertices[c, 0] - ox
    cy = vertices[c, 1] - oy
    cz = vertices[c, 2] - oz
    return (ax * (by * cz - bz * cy) + ay * (bz * cx - bx * cz) + az * (bx * cy - by * cx)) / 6.0


@nb.njit(**NUMBA_FLAGS)
def face_volumes(vertices, faces, origin):
    """(m,) signed volume of the tetrahedron (origin, face) for every face."""
    out = np.empty(faces.shape[0])
    for f in range(faces.shape[0]):
        out[f] = _face_volume(vertices, faces, f, origin[0], origin[1], origin[2])
    return out


@nb.njit(**NUMBA_FLAGS)
def signed_volume(vertices, faces, origin):
    total = 0.0
    for f in range(faces.shape[0]):
        total += _face_volume(vertices, faces, f, origin[0], origin[1], origin[2])
    return total


@nb.njit(**NUMBA_FLAGS)
def vertex_faces(faces, n_vertices):
    """CSR vertex -> incident faces: (offsets (n+1,), face ids (3m,))."""
    counts = np.zeros(n_vertices + 1, np.int64)
    for f in range(faces.shape[0]):
        for k in range(3):
            counts[faces[f, k] + 1] += 1
    for i in range(n_vertices):
        counts[i + 1] += counts[i]
    fill = counts[:-1].copy()
    ids = np.empty(3 * faces.shape[0], np.int64)
    for f in range(faces.shape[0]):
        for k in range(3):
            v = faces[f, k]
            ids[fill[v]] = f
            fill[v] += 1
    return counts, ids


@nb.njit(**NUMBA_FLAGS)
def update_face_volumes(vertices, faces, origin, offsets, ids, moved, fvol, mark):
    """Recompute ``fvol`` for faces around ``moved`` vertices; returns the change.

    ``mark`` is an (m,) uint8 scratch array of zeros, left zeroed.
    """
    delta = 0.0
    touched = np.empty(3 * moved.shape[0] * 8 + 16, np.int64)
    nt = 0
    for k in range(moved.shape[0]):
        v = moved[k]
        for j in range(offsets[v], offsets[v + 1]):
            f = ids[j]
            if mark[f] == 0:
                mark[f] = 1
                if nt == touched.shape[0]:
                    bigger = np.empty(2 * nt, np.int64)
                    bigger[:nt] = touched
                    touched = bigger
                touched[nt] = f
                nt += 1
                new = _face_volume(vertices, faces, f, origin[0], origin[1], origin[2])
                delta += new - fvol[f]
                fvol[f] = new
    for k in range(nt):
        mark[touched[k]] = 0
    return delta


# --------------------------------------------------------------------------
# Tool signed distance (tool frame).  kind 0: sphere, params[0] = radius;
# kind 1: cubic B-spline grid.  Returns (d, gx, gy, gz); d = inf outside the
# grid's valid support.


@nb.njit(inline="always", **NUMBA_FLAGS)
def _bspline(t):
    s = 1.0 - t
    t2 = t * t
    t3 = t2 * t
    return ((s * s * s / 6.0, (3.0 * t3 - 6.0 * t2 + 4.0) / 6.0,
             (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) / 6.0, t3 / 6.0),
            (-0.5 * s * s, 0.5 * (3.0 * t2 - 4.0 * t),
             0.5 * (-3.0 * t2 + 2.0 * t + 1.0), 0.5 * t2))


@nb.njit(**NUMBA_FLAGS)
def tool_distance(x, y, z, kind, params, coeffs, origin, spacing):
    if kind == 0:
        r = np.sqrt(x * x + y * y + z * z)
        if r > 0.0:
            return r - params[0], x / r, y / r, z / r
        return -params[0], 0.0, 0.0, 0.0
    ux = (x - origin[0]) / spacing
    uy = (y - origin[1]) / spacing
    uz = (z - origin[2]) / spacing
    ix = int(np.floor(ux))
    iy = int(np.floor(uy))
    iz = int(np.floor(uz))
    nx, ny, nz = coeffs.shape
    if ix < 1 or iy < 1 or iz < 1 or ix > nx - 3 or iy > ny - 3 or iz > nz - 3:
        return np.inf, 0.0, 0.0, 0.0
    wx, dx = _bspline(ux - ix)
    wy, dy = _bspline(uy - iy)
    wz, dz = _bspline(uz - iz)
    d = 0.0
    gx = 0.0
    gy = 0.0
    gz = 0.0
    for a in range(4):
        for b in range(4):
            s0 = 0.0
            s1 = 0.0
            for c in range(4):
                co = coeffs[ix - 1 + a, iy - 1 + b, iz - 1 + c]
                s0 += co * wz[c]
                s1 += co * dz[c]
            wab = wx[a] * wy[b]
            d += wab * s0
            gx += dx[a] * wy[b] * s0
            gy += wx[a] * dy[b] * s0
            gz += wab * s1
    return d, gx / spacing, gy / spacing, gz / spacing


@nb.njit(**NUMBA_FLAGS)
def field_at(x, y, z, c, rot, v, w, R, falloff, kind, params, coeffs, origin, spacing):
    """Curl field at one world point for one pose (rot: (9,) row-major)."""
    rx = x - c[0]
    ry = y - c[1]
    rz = z - c[2]
    # local = Q^T r
    lx = rot[0] * rx + rot[3] * ry + rot[6] * rz
    ly = rot[1] * rx + rot[4] * ry + rot[7] * rz
    lz = rot[2] * rx + rot[5] * ry + rot[8] * rz
    d, glx, gly, glz = tool_distance(lx, ly, lz, kind, params, coeffs, origin, spacing)
    ad = abs(d)
    if not ad < R:
        return 0.0, 0.0, 0.0
    s = ad / R
    q = 1.0 - s
    sg = 1.0 if d > 0.0 else (-1.0 if d < 0.0 else 0.0)
    if falloff == 0:
        wt = q * q
        dwt = -2.0 * q * sg / R
    else:
        wt = q * q * q * (1.0 + 3.0 * s)
        dwt = -12.0 * s * q * q * sg / R
    gx = rot[0] * glx + rot[1] * gly + rot[2] * glz
    gy = rot[3] * glx + rot[4] * gly + rot[5] * glz
    gz = rot[6] * glx + rot[7] * gly + rot[8] * glz
    ux = v[0] + (w[1] * rz - w[2] * ry)
    uy = v[1] + (w[2] * rx - w[0] * rz)
    uz = v[2] + (w[0] * ry - w[1] * rx)
    r2h = 0.5 * (rx * rx + ry * ry + rz * rz)
    bx = 0.5 * (v[1] * rz - v[2] * ry) - r2h * w[0]
    by = 0.5 * (v[2] * rx - v[0] * rz) - r2h * w[1]
    bz = 0.5 * (v[0] * ry - v[1] * rx) - r2h * w[2]
    return (wt * ux + dwt * (gy * bz - gz * by),
            wt * uy + dwt * (gz * bx - gx * bz),
            wt * uz + dwt * (gx * by - gy * bx))


@nb.njit(**NUMBA_FLAGS)
def field_many(points, c, rot, v, w, R, falloff, kind, params, coeffs, origin, spacing):
    out = np.zeros_like(points)
    for i in range(points.shape[0]):
        a, b, cc = field_at(points[i, 0], points[i, 1], points[i, 2], c, rot, v, w, R,
                            falloff, kind, params, coeffs, origin, spacing)
        out[i, 0] = a
        out[i, 1] = b
        out[i, 2] = cc
    return out


@nb.njit(**NUMBA_FLAGS)
def _advect_point(x, y, z, f0, f1, pose_off, substeps, fv, fw, fbound, centres, rots,
                  R, falloff, kind, params, coeffs, origin, spacing):
    for f in range(f0, f1):
        bx = x - fbound[f, 0]
        by = y - fbound[f, 1]
        bz = z - fbound[f, 2]
        if bx * bx + by * by + bz * bz >= fbound[f, 3] * fbound[f, 3]:
            continue
        n = substeps[f]
        h = 1.0 / n
        v = fv[f]
        w = fw[f]
        p = pose_off[f]
        for s in range(n):
            c0 = centres[p + 2 * s]
            c1 = centres[p + 2 * s + 1]
            c2 = centres[p + 2 * s + 2]
            q0 = rots[p + 2 * s]
            q1 = rots[p + 2 * s + 1]
            q2 = rots[p + 2 * s + 2]
            k1x, k1y, k1z = field_at(x, y, z, c0, q0, v, w, R, falloff, kind, params,
                                     coeffs, origin, spacing)
            k2x, k2y, k2z = field_at(x + 0.5 * h * k1x, y + 0.5 * h * k1y, z + 0.5 * h * k1z,
                                     c1, q1, v, w, R, falloff, kind, params, coeffs, origin, spacing)
            k3x, k3y, k3z = field_at(x + 0.5 * h * k2x, y + 0.5 * h * k2y, z + 0.5 * h * k2z,
                                     c1, q1, v, w, R, falloff, kind, params, coeffs, origin, spacing)
            k4x, k4y, k4z = field_at(x + h * k3x, y + h * k3y, z + h * k3z,
                                     c2, q2, v, w, R, falloff, kind, params, coeffs, origin, spacing)
            x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x)
            y += h / 6.0 * (k1y + 2.0 * k2y + 2.0 * k3y + k4y)
            z += h / 6.0 * (k1z + 2.0 * k2z + 2.0 * k3z + k4z)
    return x, y, z


@nb.njit(**NUMBA_PARALLEL_FLAGS)
def advect_frames(points, index, f0, f1, pose_off, substeps, fv, fw, fbound, centres, rots,
                  R, falloff, kind, params, coeffs, origin, spacing):
    """Advect ``points[index]`` in place through recorded frames f0..f1-1."""
    for k in nb.prange(index.shape[0]):
        i = index[k]
        x, y, z = _advect_point(points[i, 0], points[i, 1], points[i, 2], f0, f1, pose_off,
                                substeps, fv, fw, fbound, centres, rots, R, falloff, kind,
                                params, coeffs, origin, spacing)
        points[i, 0] = x
        points[i, 1] = y
        points[i, 2] = z


@nb.njit(**NUMBA_FLAGS)
def advect_frames_serial(points, index, f0, f1, pose_off, substeps, fv, fw, fbound, centres, rots,
                         R, falloff, kind, params, coeffs, origin, spacing):
    """:func:`advect_frames` on one thread, for small batches."""
    for k in range(index.shape[0]):
        i = index[k]
        x, y, z = _advect_point(points[i, 0], points[i, 1], points[i, 2], f0, f1, pose_off,
                                substeps, fv, fw, fbound, centres, rots, R, falloff, kind,
                                params, coeffs, origin, spacing)
        points[i, 0] = x
        points[i, 1] = y
        points[i, 2] = z


@nb.njit(**NUMBA_FLAGS)
def points_in_ball(points, cx, cy, cz, radius):
    """Indices (ascending) of points strictly inside a ball.

    Serial on purpose: one pass over memory is bandwidth bound, and a
    parallel region stalls whenever the other core is busy (rendering).
    """
    r2 = radius * radius
    n = points.shape[0]
    out = np.empty(n, np.int64)
    m = 0
    for i in range(n):
        dx = points[i, 0] - cx
        dy = points[i, 1] - cy
        dz = points[i, 2] - cz
        if dx * dx + dy * dy + dz * dz < r2:
            out[m] = i
            m += 1
    return out[:m]


@nb.njit(**NUMBA_FLAGS)
def faces_around(offsets, ids, vertices_index, n_faces):
    """Sorted unique ids of the faces incident on the given vertices."""
    mark = np.zeros(n_faces, np.bool_)
    for k in range(vertices_index.shape[0]):
        v = vertices_index[k]
        for j in range(offsets[v], offsets[v + 1]):
            mark[ids[j]] = True
    return np.flatnonzero(mark)
