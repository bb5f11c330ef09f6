"""Local triangle-triangle crossing finder for a closed triangle mesh.

The answer is defined as libigl's ``igl.predicates.find_self_intersections``
(libigl 2.6.x, as bound by the ``libigl`` 2.6.3 wheel) reports it, so the two
can be swapped; the cost here follows the edited region ("band") instead of
the whole mesh when a ``query`` set of faces is given.

What counts as a crossing (libigl's rules, reproduced here)
-----------------------------------------------------------
Every pair ``i < j`` of faces whose closed bounding boxes overlap is tested,
by one of three tests chosen from the face indices alone:

* the faces share an edge (two vertex ids, in either direction): they cross
  iff the angle between their normals is within ``1e-8`` rad of ``pi``,
  i.e. the pair is folded flat onto itself.  With consistently oriented faces
  this is a coplanar overlap; a flat, unfolded pair never crosses.  (Because
  only normals are compared, a pair with *inconsistent* orientation that lies
  flat is reported, and one folded onto itself is not.)  Floating point, with
  that tolerance.
* the faces share exactly one vertex: they cross iff the edge of one face
  opposite the shared vertex meets the other triangle (Moller-Trumbore with
  ``epsilon = 1e-14``, a hit needs ``0 < t < 1 + 1e-14``), tried both ways; a
  segment parallel to the other triangle (``|det| < 1e-14``) that lies in its
  plane is clipped in that triangle's barycentric coordinates.  Touching at
  the shared vertex alone is not a crossing.  Floating point.
* otherwise (no shared vertex id): Guigue-Devillers on *exact* orientation
  signs, closed triangles: touching at a single point, along an edge, and
  coplanar overlap all count.  Coincident vertices with different ids count as
  touching.

Exactness
---------
The non-adjacent test only ever branches on signs of ``orient3d`` /
``orient2d`` of input coordinates (plus libigl's floating-point choice of the
projection axis for coplanar pairs, replicated operation by operation).  Each
sign is computed by Shewchuk's error-bound filter on the very expression the
bound was proved for; when the filter cannot decide, the determinant is
expanded into a sum of products of input coordinates, every product is turned
into an exact sum of doubles with Dekker's two-product, and the sum is
accumulated as a non-overlapping expansion with Knuth's two-sum, whose most
significant component carries the exact sign.  This is exact as long as no
product underflows or overflows, which holds when every nonzero coordinate
lies between ``1e-60`` and ``1e60`` in magnitude (Shewchuk's predicates, which
libigl uses, have the same limits).  The adjacent tests copy libigl's
floating-point formulas; they agree with it except possibly when a quantity
sits within rounding of one of libigl's own tolerances.

All kernels are numba functions that check nothing; :func:`find_crossings`
validates its input.
"""

import math
from typing import NamedTuple

import numba
import numpy as np

from curlsculpt.core.constants import CROSSING_SHARED_EDGE_EPS, CROSSING_SHARED_VERTEX_EPS, NUMBA_FLAGS

_FLAGS = dict(NUMBA_FLAGS, error_model="numpy")
_PAR_FLAGS = dict(_FLAGS, parallel=True)

#: libigl's tolerance for the shared-edge (dihedral angle) test.
#: libigl's tolerance for the shared-vertex (segment-triangle) test.

_EPS = 2.0 ** -53  # Shewchuk's epsilon: half an ulp of 1.0
_SPLITTER = 2.0 ** 27 + 1.0
_O3D_ERRBOUND_A = (7.0 + 56.0 * _EPS) * _EPS
_CCW_ERRBOUND_A = (3.0 + 16.0 * _EPS) * _EPS


# --------------------------------------------------------------------------
# Error-free transformations and expansions (Shewchuk 1997)
# --------------------------------------------------------------------------


@numba.njit(**_FLAGS)
def _two_sum(a, b):
    """``a + b == x + y`` exactly, ``x = fl(a + b)``."""
    x = a + b
    bv = x - a
    av = x - bv
    return x, (a - av) + (b - bv)


@numba.njit(**_FLAGS)
def _split(a):
    c = _SPLITTER * a
    hi = c - (c - a)
    return hi, a - hi


@numba.njit(**_FLAGS)
def _two_prod(a, b):
    """``a * b == x + y`` exactly, ``x = fl(a * b)`` (Dekker, no FMA)."""
    x = a * b
    ahi, alo = _split(a)
    bhi, blo = _split(b)
    err3 = ((x - ahi * bhi) - alo * bhi) - ahi * blo
    return x, alo * blo - err3


@numba.njit(**_FLAGS)
def _grow(h, hlen, b):
    """Add double ``b`` to the expansion ``h[:hlen]`` in place.

    Parameters
    ----------
    h : (>= hlen + 1,) float64
        Non-overlapping expansion, increasing magnitude, no zeros (except a
        lone zero).
    hlen : int
    b : float

    Returns
    -------
    int, the new length (Shewchuk's grow_expansion_zeroelim; in place is
    safe because the write index never passes the read index).
    """
    q = b
    out = 0
    for i in range(hlen):
        q, hh = _two_sum(q, h[i])
        if hh != 0.0:
            h[out] = hh
            out += 1
    if q != 0.0 or out == 0:
        h[out] = q
        out += 1
    return out


@numba.njit(**_FLAGS)
def _grow_triple(h, hlen, x, y, z, neg):
    """Add ``+-x*y*z`` (exactly, as four doubles) to the expansion ``h``."""
    p1, p0 = _two_prod(x, y)
    q1, q0 = _two_prod(p1, z)
    r1, r0 = _two_prod(p0, z)
    if neg:
        q1, q0, r1, r0 = -q1, -q0, -r1, -r0
    hlen = _grow(h, hlen, r0)
    hlen = _grow(h, hlen, q0)
    hlen = _grow(h, hlen, r1)
    hlen = _grow(h, hlen, q1)
    return hlen


@numba.njit(**_FLAGS)
def _expansion_sign(h, hlen):
    top = h[hlen - 1]
    if top > 0.0:
        return 1
    if top < 0.0:
        return -1
    return 0


@numba.njit(**_FLAGS)
def _grow_det3(h, hlen, p, q, r, neg):
    """Add ``+-det[p; q; r]`` (six triple products) to the expansion ``h``."""
    hlen = _grow_triple(h, hlen, p[0], q[1], r[2], neg)
    hlen = _grow_triple(h, hlen, p[0], q[2], r[1], not neg)
    hlen = _grow_triple(h, hlen, p[1], q[0], r[2], not neg)
    hlen = _grow_triple(h, hlen, p[1], q[2], r[0], neg)
    hlen = _grow_triple(h, hlen, p[2], q[0], r[1], neg)
    hlen = _grow_triple(h, hlen, p[2], q[1], r[0], not neg)
    return hlen


@numba.njit(**_FLAGS)
def _orient3d_exact(a, b, c, d):
    """Exact sign of ``det[a - d; b - d; c - d]``.

    Uses ``det[a-d; b-d; c-d] = det3(a,b,c) - det3(a,b,d) + det3(a,c,d)
    - det3(b,c,d)`` (the 4x4 determinant with a column of ones), i.e. 24
    products of three input coordinates, each exact as four doubles.
    """
    h = np.empty(128, dtype=np.float64)
    n = 0
    n = _grow_det3(h, n, a, b, c, False)
    n = _grow_det3(h, n, a, b, d, True)
    n = _grow_det3(h, n, a, c, d, False)
    n = _grow_det3(h, n, b, c, d, True)
    return _expansion_sign(h, n)


@numba.njit(**_FLAGS)
def orient3d(a, b, c, d):
    """Exact sign of Shewchuk's ``orient3d(a, b, c, d) = det[a-d; b-d; c-d]``.

    Same convention as ``igl.predicates.orient3d``: negative when ``d`` lies
    above the plane of ``a, b, c`` seen counter-clockwise from above.

    Parameters
    ----------
    a, b, c, d : tuple of 3 float64

    Returns
    -------
    int, -1, 0 or 1.
    """
    adx = a[0] - d[0]
    bdx = b[0] - d[0]
    cdx = c[0] - d[0]
    ady = a[1] - d[1]
    bdy = b[1] - d[1]
    cdy = c[1] - d[1]
    adz = a[2] - d[2]
    bdz = b[2] - d[2]
    cdz = c[2] - d[2]
    bdxcdy = bdx * cdy
    cdxbdy = cdx * bdy
    cdxady = cdx * ady
    adxcdy = adx * cdy
    adxbdy = adx * bdy
    bdxady = bdx * ady
    det = (adz * (bdxcdy - cdxbdy) + bdz * (cdxady - adxcdy)
           + cdz * (adxbdy - bdxady))
    permanent = ((abs(bdxcdy) + abs(cdxbdy)) * abs(adz)
                 + (abs(cdxady) + abs(adxcdy)) * abs(bdz)
                 + (abs(adxbdy) + abs(bdxady)) * abs(cdz))
    if permanent == 0.0:
        # Every term has a factor that is a difference of two equal
        # coordinates (a float difference is zero only then): det is 0
        # exactly.  Flat regions (a slab's top) hit this all the time.
        return 0
    errbound = _O3D_ERRBOUND_A * permanent
    if det > errbound:
        return 1
    if -det > errbound:
        return -1
    return _orient3d_exact(a, b, c, d)


@numba.njit(**_FLAGS)
def _orient2d_exact(a, b, c):
    h = np.empty(16, dtype=np.float64)
    n = 0
    for x, y, neg in ((a[0], b[1], False), (a[1], b[0], True),
                      (b[0], c[1], False), (b[1], c[0], True),
                      (c[0], a[1], False), (c[1], a[0], True)):
        p1, p0 = _two_prod(x, y)
        if neg:
            p1, p0 = -p1, -p0
        n = _grow(h, n, p0)
        n = _grow(h, n, p1)
    return _expansion_sign(h, n)


@numba.njit(**_FLAGS)
def orient2d(a, b, c):
    """Exact sign of ``det[a - c; b - c]`` (positive: counter-clockwise).

    Parameters
    ----------
    a, b, c : tuple of 2 float64

    Returns
    -------
    int, -1, 0 or 1.
    """
    detleft = (a[0] - c[0]) * (b[1] - c[1])
    detright = (a[1] - c[1]) * (b[0] - c[0])
    det = detleft - detright
    if detleft > 0.0:
        if detright <= 0.0:
            return 1 if det > 0.0 else (-1 if det < 0.0 else 0)
        detsum = detleft + detright
    elif detleft < 0.0:
        if detright >= 0.0:
            return 1 if det > 0.0 else (-1 if det < 0.0 else 0)
        detsum = -detleft - detright
    else:
        return 1 if det > 0.0 else (-1 if det < 0.0 else 0)
    errbound = _CCW_ERRBOUND_A * detsum
    if det > errbound:
        return 1
    if -det > errbound:
        return -1
    return _orient2d_exact(a, b, c)


# --------------------------------------------------------------------------
# Guigue-Devillers triangle-triangle test on exact signs (libigl's
# igl::predicates::triangle_triangle_intersect, transcribed branch by branch)
# --------------------------------------------------------------------------


@numba.njit(**_FLAGS)
def _edge_test_2d(p1, q1, r1, p2, q2, r2):
    if orient2d(r2, p2, q1) >= 0:
        if orient2d(p1, p2, q1) >= 0:
            return orient2d(p1, q1, r2) >= 0
        if orient2d(q1, r1, p2) >= 0:
            return orient2d(r1, p1, p2) >= 0
        return False
    if orient2d(r2, p2, r1) >= 0:
        if orient2d(p1, p2, r1) >= 0:
            if orient2d(p1, r1, r2) >= 0:
                return True
            return orient2d(q1, r1, r2) >= 0
        return False
    return False


@numba.njit(**_FLAGS)
def _vertex_test_2d(p1, q1, r1, p2, q2, r2):
    if orient2d(r2, p2, q1) >= 0:
        if orient2d(r2, q2, q1) <= 0:
            if orient2d(p1, p2, q1) > 0:
                return orient2d(p1, q2, q1) <= 0
            if orient2d(p1, p2, r1) >= 0:
                return orient2d(q1, r1, p2) >= 0
            return False
        if orient2d(p1, q2, q1) <= 0:
            if orient2d(r2, q2, r1) <= 0:
                return orient2d(q1, r1, q2) >= 0
            return False
        return False
    if orient2d(r2, p2, r1) >= 0:
        if orient2d(q1, r1, r2) >= 0:
            return orient2d(p1, p2, r1) >= 0
        if orient2d(q1, r1, q2) >= 0:
            return orient2d(r2, r1, q2) >= 0
        return False
    return False


@numba.njit(**_FLAGS)
def _ccw_tri_tri_2d(p1, q1, r1, p2, q2, r2):
    if orient2d(p2, q2, p1) >= 0:
        if orient2d(q2, r2, p1) >= 0:
            if orient2d(r2, p2, p1) >= 0:
                return True
            return _edge_test_2d(p1, q1, r1, p2, q2, r2)
        if orient2d(r2, p2, p1) >= 0:
            return _edge_test_2d(p1, q1, r1, r2, p2, q2)
        return _vertex_test_2d(p1, q1, r1, p2, q2, r2)
    if orient2d(q2, r2, p1) >= 0:
        if orient2d(r2, p2, p1) >= 0:
            return _edge_test_2d(p1, q1, r1, q2, r2, p2)
        return _vertex_test_2d(p1, q1, r1, q2, r2, p2)
    return _vertex_test_2d(p1, q1, r1, r2, p2, q2)


@numba.njit(**_FLAGS)
def _tri_tri_overlap_2d(p1, q1, r1, p2, q2, r2):
    if orient2d(p1, q1, r1) < 0:
        if orient2d(p2, q2, r2) < 0:
            return _ccw_tri_tri_2d(p1, r1, q1, p2, r2, q2)
        return _ccw_tri_tri_2d(p1, r1, q1, p2, q2, r2)
    if orient2d(p2, q2, r2) < 0:
        return _ccw_tri_tri_2d(p1, q1, r1, p2, r2, q2)
    return _ccw_tri_tri_2d(p1, q1, r1, p2, q2, r2)


@numba.njit(**_FLAGS)
def _coplanar_tri_tri(p1, q1, r1, p2, q2, r2):
    # Projection axis from the floating-point normal, as libigl does (any
    # axis the plane is not parallel to gives the same exact 2D answer).
    ux, uy, uz = q1[0] - p1[0], q1[1] - p1[1], q1[2] - p1[2]
    vx, vy, vz = r1[0] - p1[0], r1[1] - p1[1], r1[2] - p1[2]
    n_x = abs(uy * vz - uz * vy)
    n_y = abs(uz * vx - ux * vz)
    n_z = abs(ux * vy - uy * vx)
    if n_x > n_z and n_x >= n_y:  # onto YZ (p, q swapped, as libigl)
        return _tri_tri_overlap_2d(
            (q1[2], q1[1]), (p1[2], p1[1]), (r1[2], r1[1]),
            (q2[2], q2[1]), (p2[2], p2[1]), (r2[2], r2[1]))
    if n_y > n_z and n_y >= n_x:  # onto XZ
        return _tri_tri_overlap_2d(
            (q1[0], q1[2]), (p1[0], p1[2]), (r1[0], r1[2]),
            (q2[0], q2[2]), (p2[0], p2[2]), (r2[0], r2[2]))
    return _tri_tri_overlap_2d(
        (p1[0], p1[1]), (q1[0], q1[1]), (r1[0], r1[1]),
        (p2[0], p2[1]), (q2[0], q2[1]), (r2[0], r2[1]))


@numba.njit(**_FLAGS)
def _check_min_max(p1, q1, r1, p2, q2, r2):
    if orient3d(p2, p1, q1, q2) > 0:
        return False
    if orient3d(p2, r1, p1, r2) > 0:
        return False
    return True


@numba.njit(**_FLAGS)
def _tri_tri_3d(p1, q1, r1, p2, q2, r2, dp2, dq2, dr2):
    if dp2 > 0:
        if dq2 > 0:
            return _check_min_max(p1, r1, q1, r2, p2, q2)
        if dr2 > 0:
            return _check_min_max(p1, r1, q1, q2, r2, p2)
        return _check_min_max(p1, q1, r1, p2, q2, r2)
    if dp2 < 0:
        if dq2 < 0:
            return _check_min_max(p1, q1, r1, r2, p2, q2)
        if dr2 < 0:
            return _check_min_max(p1, q1, r1, q2, r2, p2)
        return _check_min_max(p1, r1, q1, p2, q2, r2)
    if dq2 < 0:
        if dr2 >= 0:
            return _check_min_max(p1, r1, q1, q2, r2, p2)
        return _check_min_max(p1, q1, r1, p2, q2, r2)
    if dq2 > 0:
        if dr2 > 0:
            return _check_min_max(p1, r1, q1, p2, q2, r2)
        return _check_min_max(p1, q1, r1, q2, r2, p2)
    if dr2 > 0:
        return _check_min_max(p1, q1, r1, r2, p2, q2)
    if dr2 < 0:
        return _check_min_max(p1, r1, q1, r2, p2, q2)
    return _coplanar_tri_tri(p1, q1, r1, p2, q2, r2)


@numba.njit(**_FLAGS)
def tri_tri_intersect(p1, q1, r1, p2, q2, r2):
    """Do two closed triangles intersect?  Exact (see module docstring).

    Parameters
    ----------
    p1, q1, r1 : tuple of 3 float64
        First triangle.
    p2, q2, r2 : tuple of 3 float64
        Second triangle.

    Returns
    -------
    bool, True if they share at least one point (touching counts).
    """
    dp1 = orient3d(p2, q2, r2, p1)
    dq1 = orient3d(p2, q2, r2, q1)
    dr1 = orient3d(p2, q2, r2, r1)
    if (dp1 > 0 and dq1 > 0 and dr1 > 0) or (dp1 < 0 and dq1 < 0 and dr1 < 0):
        return False
    dp2 = orient3d(p1, q1, r1, p2)
    dq2 = orient3d(p1, q1, r1, q2)
    dr2 = orient3d(p1, q1, r1, r2)
    if (dp2 > 0 and dq2 > 0 and dr2 > 0) or (dp2 < 0 and dq2 < 0 and dr2 < 0):
        return False
    if dp1 > 0:
        if dq1 > 0:
            return _tri_tri_3d(r1, p1, q1, p2, r2, q2, dp2, dr2, dq2)
        if dr1 > 0:
            return _tri_tri_3d(q1, r1, p1, p2, r2, q2, dp2, dr2, dq2)
        return _tri_tri_3d(p1, q1, r1, p2, q2, r2, dp2, dq2, dr2)
    if dp1 < 0:
        if dq1 < 0:
            return _tri_tri_3d(r1, p1, q1, p2, q2, r2, dp2, dq2, dr2)
        if dr1 < 0:
            return _tri_tri_3d(q1, r1, p1, p2, q2, r2, dp2, dq2, dr2)
        return _tri_tri_3d(p1, q1, r1, p2, r2, q2, dp2, dr2, dq2)
    if dq1 < 0:
        if dr1 >= 0:
            return _tri_tri_3d(q1, r1, p1, p2, r2, q2, dp2, dr2, dq2)
        return _tri_tri_3d(p1, q1, r1, p2, q2, r2, dp2, dq2, dr2)
    if dq1 > 0:
        if dr1 > 0:
            return _tri_tri_3d(p1, q1, r1, p2, r2, q2, dp2, dr2, dq2)
        return _tri_tri_3d(q1, r1, p1, p2, q2, r2, dp2, dq2, dr2)
    if dr1 > 0:
        return _tri_tri_3d(r1, p1, q1, p2, q2, r2, dp2, dq2, dr2)
    if dr1 < 0:
        return _tri_tri_3d(r1, p1, q1, p2, r2, q2, dp2, dr2, dq2)
    return _coplanar_tri_tri(p1, q1, r1, p2, q2, r2)


# --------------------------------------------------------------------------
# Adjacent pairs: libigl's floating-point tests
# --------------------------------------------------------------------------


@numba.njit(**_FLAGS)
def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@numba.njit(**_FLAGS)
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@numba.njit(**_FLAGS)
def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0])


@numba.njit(**_FLAGS)
def _point(V, v):
    return (V[v, 0], V[v, 1], V[v, 2])


@numba.njit(**_FLAGS)
def _stable_norm(a):
    """Eigen's ``stableNorm`` of a 3-vector (scaled by the largest entry)."""
    w = max(abs(a[0]), abs(a[1]), abs(a[2]))
    if not w > 0.0:
        return w  # 0 (or NaN)
    s = 1.0 / w
    x, y, z = a[0] * s, a[1] * s, a[2] * s
    return w * math.sqrt(x * x + y * y + z * z)


@numba.njit(**_FLAGS)
def _shared_edge_cross(P, c, Q, eps):
    """libigl's ``triangle_triangle_intersect_shared_edge``.

    Parameters
    ----------
    P, Q : tuple of 3 (tuple of 3 float64)
        Corners of the two faces, in face order.
    c : int
        Corner of ``P`` opposite the edge shared with ``Q``.
    eps : float

    Returns
    -------
    bool, True when the normals are within ``eps`` rad of opposite.
    """
    ng = _cross(_sub(Q[1], Q[0]), _sub(Q[2], Q[0]))
    p = P[c]
    a = P[(c + 1) % 3]
    b = P[(c + 2) % 3]
    nf = _cross(_sub(a, p), _sub(b, p))
    o = _sub(b, a)
    # Eigen's stableNormalized: o / (sqrt(|o / w|^2) * w), w = max |o_i|.  The
    # divisor is one number (not o / r * w, a vector of length w^2, which
    # scales the angle's sine by w^2 and counted folds far past libigl's
    # tolerance as crossings on short edges, e.g. every pair folded past
    # 90 degrees on edges of 1e-4).
    w = max(abs(o[0]), abs(o[1]), abs(o[2]))
    ox, oy, oz = o[0] / w, o[1] / w, o[2] / w
    zz = ox * ox + oy * oy + oz * oz
    if zz > 0.0:
        r = math.sqrt(zz) * w
        o = (o[0] / r, o[1] / r, o[2] / r)
    theta = abs(math.atan2(_dot(o, _cross(ng, nf)), _dot(ng, nf)))
    return not (theta < math.pi - eps)


@numba.njit(**_FLAGS)
def _ray_tri(o, d, v0, v1, v2, eps):
    """libigl's ``ray_triangle_intersect`` (Moller-Trumbore with tolerance).

    Returns
    -------
    (hit, t, parallel) : (bool, float, bool)
    """
    e1 = _sub(v1, v0)
    e2 = _sub(v2, v0)
    pvec = _cross(d, e2)
    det = _dot(e1, pvec)
    if det > -eps and det < eps:
        return False, 0.0, True
    inv_det = 1.0 / det
    tvec = _sub(o, v0)
    u = _dot(tvec, pvec) * inv_det
    if u < 0.0 - eps or u > 1.0 + eps:
        return False, 0.0, False
    qvec = _cross(tvec, e1)
    v = _dot(d, qvec) * inv_det
    if v < 0.0 - eps or u + v > 1.0 + eps:
        return False, 0.0, False
    return True, _dot(e2, qvec) * inv_det, False


@numba.njit(**_FLAGS)
def _bary(p, a, b, c):
    v0 = _sub(b, a)
    v1 = _sub(c, a)
    v2 = _sub(p, a)
    d00 = _dot(v0, v0)
    d01 = _dot(v0, v1)
    d11 = _dot(v1, v1)
    d20 = _dot(v2, v0)
    d21 = _dot(v2, v1)
    denom = d00 * d11 - d01 * d01
    return (d11 * d20 - d01 * d21) / denom, (d00 * d21 - d01 * d20) / denom


@numba.njit(**_FLAGS)
def _open_interval_has_zero(a, b):
    if a == 0.0 or b == 0.0:
        return False
    return (math.copysign(1.0, a) < 0.0) != (math.copysign(1.0, b) < 0.0)


@numba.njit(**_FLAGS)
def _segment_meets_unit_triangle(a0, a1, b0, b1):
    """Does segment A-B meet the triangle (0,0), (1,0), (0,1)? (libigl)"""
    if (a0 >= 0.0 and a1 >= 0.0 and a0 + a1 <= 1.0) or (
            b0 >= 0.0 and b1 >= 0.0 and b0 + b1 <= 1.0):
        return True
    if _open_interval_has_zero(a1, b1):
        t = a1 / (a1 - b1)
        x = a0 + t * (b0 - a0)
        if x >= 0.0 and x <= 1.0:
            return True
    if _open_interval_has_zero(a0, b0):
        t = a0 / (a0 - b0)
        y = a1 + t * (b1 - a1)
        if y >= 0.0 and y <= 1.0:
            return True
    if _open_interval_has_zero(a0 + a1 - 1.0, b0 + b1 - 1.0):
        t = (1.0 - a0 - a1) / (b0 - a0 + b1 - a1)
        y = a1 + t * (b1 - a1)
        if y >= 0.0 and y <= 1.0:
            return True
    return False


@numba.njit(**_FLAGS)
def _segment_stabs(s, e, t0, t1, t2, eps):
    """Half of libigl's shared-vertex test: segment s-e against t0 t1 t2."""
    hit, t, parallel = _ray_tri(s, _sub(e, s), t0, t1, t2, eps)
    if hit:
        return t > 0.0 and t < 1.0 + eps
    if parallel:
        n = _cross(_sub(t1, t0), _sub(t2, t0))
        if abs(_dot(n, _sub(s, t0))) < eps * _stable_norm(n):
            su, sv = _bary(s, t0, t1, t2)
            eu, ev = _bary(e, t0, t1, t2)
            return _segment_meets_unit_triangle(su, sv, eu, ev)
    return False


@numba.njit(**_FLAGS)
def _shared_vertex_cross(P, sp, Q, sq, eps):
    """libigl's ``triangle_triangle_intersect_shared_vertex``.

    Parameters
    ----------
    P, Q : tuple of 3 (tuple of 3 float64)
        Corners of the two faces; corner ``sp`` of ``P`` is corner ``sq`` of
        ``Q`` (the shared vertex).
    sp, sq : int
    eps : float

    Returns
    -------
    bool, True when the edge of either face opposite the shared vertex meets
    the other triangle.
    """
    if _segment_stabs(P[(sp + 1) % 3], P[(sp + 2) % 3], Q[0], Q[1], Q[2],
                      eps):
        return True
    return _segment_stabs(Q[(sq + 1) % 3], Q[(sq + 2) % 3], P[0], P[1], P[2],
                          eps)


@numba.njit(**_FLAGS)
def pair_crosses(fi, fj, P, Q):
    """Do faces ``i < j`` of a mesh cross (libigl's definition)?

    Parameters
    ----------
    fi, fj : tuple of 3 int64
        Vertex ids of face ``i`` and of face ``j`` (``i < j``, the order
        libigl tests them in; the adjacent tests are not symmetric in
        rounding).
    P, Q : tuple of 3 (tuple of 3 float64)
        Their corner positions.

    Returns
    -------
    bool
    """
    # shared edge (either direction): corner of i opposite it
    for c in range(3):
        s = fi[(c + 1) % 3]
        d = fi[(c + 2) % 3]
        for e in range(3):
            a = fj[e]
            b = fj[(e + 1) % 3]
            if (a == d and b == s) or (a == s and b == d):
                return _shared_edge_cross(P, c, Q, CROSSING_SHARED_EDGE_EPS)
    for sf in range(3):
        for sg in range(3):
            if fj[sg] == fi[sf]:
                return _shared_vertex_cross(P, sf, Q, sg, CROSSING_SHARED_VERTEX_EPS)
    return tri_tri_intersect(Q[0], Q[1], Q[2], P[0], P[1], P[2])


@numba.njit(**_FLAGS)
def _face_ids(F, f):
    return (F[f, 0], F[f, 1], F[f, 2])


@numba.njit(**_FLAGS)
def _face_points(V, fi):
    return (_point(V, fi[0]), _point(V, fi[1]), _point(V, fi[2]))


@numba.njit(**_FLAGS)
def faces_cross(V, F, i, j):
    """:func:`pair_crosses` for faces ``i < j`` of the mesh ``V``, ``F``.

    Parameters
    ----------
    V : (n, 3) float64
    F : (m, 3) int64
    i, j : int

    Returns
    -------
    bool
    """
    fi = _face_ids(F, i)
    fj = _face_ids(F, j)
    return pair_crosses(fi, fj, _face_points(V, fi), _face_points(V, fj))


# --------------------------------------------------------------------------
# Broad phase: uniform grid (hashed) over the query faces' boxes
#
# Hot loops pass tuples, not arrays, to the functions they call: a call that
# numba does not inline pays reference counting for every array argument.
# --------------------------------------------------------------------------


@numba.njit(**_FLAGS)
def _box(P):
    """Closed bounding box of the points ``P`` (tuple of 3 points)."""
    lo = (min(P[0][0], P[1][0], P[2][0]), min(P[0][1], P[1][1], P[2][1]),
          min(P[0][2], P[1][2], P[2][2]))
    hi = (max(P[0][0], P[1][0], P[2][0]), max(P[0][1], P[1][1], P[2][1]),
          max(P[0][2], P[1][2], P[2][2]))
    return lo, hi


@numba.njit(**_FLAGS)
def _outside(lo, hi, rlo, rhi):
    """Is the closed box lo-hi disjoint from the closed box rlo-rhi?"""
    return (lo[0] > rhi[0] or hi[0] < rlo[0] or lo[1] > rhi[1]
            or hi[1] < rlo[1] or lo[2] > rhi[2] or hi[2] < rlo[2])


@numba.njit(**_FLAGS)
def _cell(x, o, inv_h, n):
    """Cell index of coordinate ``x``: monotone in ``x``, clipped to [0, n).

    Monotone (rounding and truncation are), so closed intervals that overlap
    get cell ranges that overlap, and boxes that only touch share a cell.
    """
    k = (x - o) * inv_h
    if not k > 0.0:
        return 0
    if k >= n:
        return n - 1
    return int(k)  # k > 0: truncation is floor


@numba.njit(**_FLAGS)
def _cell_range(lo, hi, rlo, inv_h, dims):
    return (_cell(lo[0], rlo[0], inv_h, dims[0]),
            _cell(hi[0], rlo[0], inv_h, dims[0]),
            _cell(lo[1], rlo[1], inv_h, dims[1]),
            _cell(hi[1], rlo[1], inv_h, dims[1]),
            _cell(lo[2], rlo[2], inv_h, dims[2]),
            _cell(hi[2], rlo[2], inv_h, dims[2]))


@numba.njit(**_FLAGS)
def _hash(ix, iy, iz, mask):
    return ((ix * 73856093) ^ (iy * 19349663) ^ (iz * 83492791)) & mask


@numba.njit(**_FLAGS)
def _median_edge(V, F, faces):
    """Median edge length over (at most ~4096 evenly spaced) ``faces``."""
    k = faces.shape[0]
    step = max(1, k // 4096)
    lens = np.empty(3 * ((k + step - 1) // step), dtype=np.float64)
    n = 0
    for qi in range(0, k, step):
        f = faces[qi]
        for c in range(3):
            a = F[f, c]
            b = F[f, (c + 1) % 3]
            dx = V[a, 0] - V[b, 0]
            dy = V[a, 1] - V[b, 1]
            dz = V[a, 2] - V[b, 2]
            lens[n] = math.sqrt(dx * dx + dy * dy + dz * dz)
            n += 1
    return np.median(lens[:n])


@numba.njit(**_FLAGS)
def _query_boxes(V, F, query):
    """Boxes of the query faces, ``(k, 6)`` as lo xyz, hi xyz, and their
    union as two tuples."""
    k = query.shape[0]
    boxes = np.empty((k, 6), dtype=np.float64)
    rlo = np.full(3, np.inf)
    rhi = np.full(3, -np.inf)
    for qi in range(k):
        lo, hi = _box(_face_points(V, _face_ids(F, query[qi])))
        for ax in range(3):
            boxes[qi, ax] = lo[ax]
            boxes[qi, 3 + ax] = hi[ax]
            rlo[ax] = min(rlo[ax], lo[ax])
            rhi[ax] = max(rhi[ax], hi[ax])
    return boxes, (rlo[0], rlo[1], rlo[2]), (rhi[0], rhi[1], rhi[2])


@numba.njit(**_FLAGS)
def _box_cells(boxes, qi, rlo, inv_h, dims):
    return _cell_range((boxes[qi, 0], boxes[qi, 1], boxes[qi, 2]),
                       (boxes[qi, 3], boxes[qi, 4], boxes[qi, 5]),
                       rlo, inv_h, dims)


@numba.njit(**_FLAGS)
def _count_entries(boxes, rlo, inv_h, dims):
    total = 0
    for qi in range(boxes.shape[0]):
        x0, x1, y0, y1, z0, z1 = _box_cells(boxes, qi, rlo, inv_h, dims)
        total += (x1 - x0 + 1) * (y1 - y0 + 1) * (z1 - z0 + 1)
    return total


@numba.njit(**_FLAGS)
def _find_slot(tkeys, key, ix, iy, iz, mask):
    """Slot of ``key`` in the open-addressing table, or the empty slot where
    it would go."""
    slot = _hash(ix, iy, iz, mask)
    while tkeys[slot] != key and tkeys[slot] != -1:
        slot = (slot + 1) & mask
    return slot


@numba.njit(**_FLAGS)
def _build_grid(boxes, rlo, inv_h, dims, total):
    """Hashed uniform grid of the query boxes, as CSR over occupied cells.

    Returns
    -------
    tkeys : (T,) int64, cell key per table slot (-1: empty), T a power of 2
    tvals : (T,) int64, occupied-cell id per slot
    starts : (u + 1,) int64, CSR offsets per occupied cell
    items : (total,) int64, query positions (rows of ``boxes``)
    """
    nx, ny = dims[0], dims[1]
    size = 16
    while size < 2 * total:
        size *= 2
    mask = size - 1
    tkeys = np.full(size, -1, dtype=np.int64)
    tvals = np.empty(size, dtype=np.int64)
    counts = np.zeros(total + 1, dtype=np.int64)
    nuniq = 0
    for qi in range(boxes.shape[0]):  # sweep 1: occupied cells, counts
        x0, x1, y0, y1, z0, z1 = _box_cells(boxes, qi, rlo, inv_h, dims)
        for iz in range(z0, z1 + 1):
            for iy in range(y0, y1 + 1):
                for ix in range(x0, x1 + 1):
                    key = ix + nx * (iy + ny * iz)
                    slot = _find_slot(tkeys, key, ix, iy, iz, mask)
                    if tkeys[slot] == -1:
                        tkeys[slot] = key
                        tvals[slot] = nuniq
                        nuniq += 1
                    counts[tvals[slot]] += 1
    starts = np.zeros(nuniq + 1, dtype=np.int64)
    for u in range(nuniq):
        starts[u + 1] = starts[u] + counts[u]
    fill = starts[:nuniq].copy()
    items = np.empty(total, dtype=np.int64)
    for qi in range(boxes.shape[0]):  # sweep 2: fill the CSR
        x0, x1, y0, y1, z0, z1 = _box_cells(boxes, qi, rlo, inv_h, dims)
        for iz in range(z0, z1 + 1):
            for iy in range(y0, y1 + 1):
                for ix in range(x0, x1 + 1):
                    key = ix + nx * (iy + ny * iz)
                    u = tvals[_find_slot(tkeys, key, ix, iy, iz, mask)]
                    items[fill[u]] = qi
                    fill[u] += 1
    return tkeys, tvals, starts, items


#: Grid cell size in median edge lengths of the query faces.


class QueryGrid(NamedTuple):
    """The query faces and :func:`_query_grid`'s hashed grid over their boxes, one argument of :func:`_scan`."""

    query: np.ndarray       # (k,) int64, the query face ids
    boxes: np.ndarray       # (k, 6) float64, their boxes
    rlo: tuple              # 3 float64, the query region's low corner
    rhi: tuple              # 3 float64, its high corner
    inv_h: float            # 1 / cell size
    dims: tuple             # 3 int, cells per axis
    tkeys: np.ndarray       # int64, see _build_grid
    tvals: np.ndarray
    starts: np.ndarray
    items: np.ndarray


class ScanSink(NamedTuple):
    """Where :func:`_scan` counts (``out`` with no rows) or writes its pairs."""

    counts: np.ndarray      # (s,) int64, pairs per stream position
    out: np.ndarray         # (p, 2) int64
    offsets: np.ndarray     # (s + 1,) int64, each stream position's first row in ``out``


@numba.njit(**_FLAGS)
def _query_grid(V, F, query, cell_factor):
    """Boxes of the query faces and the hashed grid over them.

    Cell size: ``cell_factor`` times the median edge length of the query
    faces, doubled while the
    boxes would fill more than ~32 cells per face; at least 2**-20 of the
    query region's extent, so cell keys fit in int64.

    Returns
    -------
    boxes : (k, 6) float64
    rlo, rhi : tuple of 3 float64, the query region
    inv_h : float, 1 / cell size
    dims : tuple of 3 int, cells per axis
    tkeys, tvals, starts, items : int64 arrays, see :func:`_build_grid`

    as a :class:`QueryGrid`, with ``query`` first.
    """
    boxes, rlo, rhi = _query_boxes(V, F, query)
    k = query.shape[0]
    ext = max(rhi[0] - rlo[0], rhi[1] - rlo[1], rhi[2] - rlo[2])
    h = cell_factor * _median_edge(V, F, query)
    if not (h > 0.0 and h < np.inf):
        h = ext if ext > 0.0 else 1.0
    h = max(h, ext * 2.0 ** -20)
    while True:
        inv_h = 1.0 / h
        dims = (_cell(rhi[0], rlo[0], inv_h, 1 << 40) + 1,
                _cell(rhi[1], rlo[1], inv_h, 1 << 40) + 1,
                _cell(rhi[2], rlo[2], inv_h, 1 << 40) + 1)
        total = _count_entries(boxes, rlo, inv_h, dims)
        if total <= 32 * k + 1024:
            break
        h *= 2.0
    tkeys, tvals, starts, items = _build_grid(boxes, rlo, inv_h, dims, total)
    return QueryGrid(query, boxes, rlo, rhi, inv_h, dims, tkeys, tvals, starts, items)


@numba.njit(**_FLAGS)
def _scan(V, F, stream, stream_is_query, sel, use_sel, begin, end, grid, sink):
    """Crossing pairs between stream faces and the query faces (``grid``, a :class:`QueryGrid`).

    Visits stream positions ``begin:end`` (positions in ``sel`` when
    ``use_sel``, else in ``stream``).  Each unordered pair is seen exactly
    once over the whole stream: a pair of two query faces only from its
    larger face, and inside the grid only in the cell holding the low corner
    of the two boxes' intersection.  When ``out`` has no rows, stores the
    number of pairs per stream position in ``counts``; else writes them to
    ``out[offsets[si]:]`` (``sink``, a :class:`ScanSink`).
    """
    query, boxes, rlo, rhi, inv_h, dims = grid.query, grid.boxes, grid.rlo, grid.rhi, grid.inv_h, grid.dims
    tkeys, tvals, starts, items = grid.tkeys, grid.tvals, grid.starts, grid.items
    counts, out, offsets = sink.counts, sink.out, sink.offsets
    write = out.shape[0] > 0
    nx, ny = dims[0], dims[1]
    mask = tkeys.shape[0] - 1
    for t in range(begin, end):
        si = sel[t] if use_sel else t
        s = stream[si]
        fs = _face_ids(F, s)
        Ps = _face_points(V, fs)
        lo, hi = _box(Ps)
        if _outside(lo, hi, rlo, rhi):
            continue
        s_is_query = stream_is_query[si]
        base = offsets[si] if write else 0
        count = 0
        x0, x1, y0, y1, z0, z1 = _cell_range(lo, hi, rlo, inv_h, dims)
        if (x1 - x0 + 1) * (y1 - y0 + 1) * (z1 - z0 + 1) > query.shape[0]:
            # A face much larger than the grid's cells (a coarse face next to
            # a refined band): its cells outnumber the query faces, so test
            # those directly.  Each pair is still seen once.
            for qi in range(query.shape[0]):
                g = query[qi]
                if g == s or (s_is_query and s < g):
                    continue
                if _outside(lo, hi, (boxes[qi, 0], boxes[qi, 1], boxes[qi, 2]),
                            (boxes[qi, 3], boxes[qi, 4], boxes[qi, 5])):
                    continue
                fg = _face_ids(F, g)
                Pg = _face_points(V, fg)
                hit = pair_crosses(fs, fg, Ps, Pg) if s < g else pair_crosses(fg, fs, Pg, Ps)
                if hit:
                    if write:
                        out[base + count, 0] = min(s, g)
                        out[base + count, 1] = max(s, g)
                    count += 1
            if not write:
                counts[si] = count
            continue
        for iz in range(z0, z1 + 1):
            for iy in range(y0, y1 + 1):
                for ix in range(x0, x1 + 1):
                    key = ix + nx * (iy + ny * iz)
                    slot = _hash(ix, iy, iz, mask)
                    while tkeys[slot] != key and tkeys[slot] != -1:
                        slot = (slot + 1) & mask
                    if tkeys[slot] == -1:
                        continue
                    u = tvals[slot]
                    for e in range(starts[u], starts[u + 1]):
                        qi = items[e]
                        g = query[qi]
                        if g == s or (s_is_query and s < g):
                            continue
                        glo = (boxes[qi, 0], boxes[qi, 1], boxes[qi, 2])
                        ghi = (boxes[qi, 3], boxes[qi, 4], boxes[qi, 5])
                        if _outside(lo, hi, glo, ghi):
                            continue
                        if (_cell(max(lo[0], glo[0]), rlo[0], inv_h,
                                  dims[0]) != ix
                                or _cell(max(lo[1], glo[1]), rlo[1], inv_h,
                                         dims[1]) != iy
                                or _cell(max(lo[2], glo[2]), rlo[2], inv_h,
                                         dims[2]) != iz):
                            continue
                        fg = _face_ids(F, g)
                        Pg = _face_points(V, fg)
                        if s < g:
                            hit = pair_crosses(fs, fg, Ps, Pg)
                        else:
                            hit = pair_crosses(fg, fs, Pg, Ps)
                        if hit:
                            if write:
                                out[base + count, 0] = min(s, g)
                                out[base + count, 1] = max(s, g)
                            count += 1
        if not write:
            counts[si] = count


_BLOCKS = 256  # work blocks of the parallel scan


@numba.njit(**_FLAGS)
def _offsets_and_hits(counts):
    ns = counts.shape[0]
    offsets = np.zeros(ns + 1, dtype=np.int64)
    for si in range(ns):
        offsets[si + 1] = offsets[si] + counts[si]
    return offsets, np.nonzero(counts)[0]


@numba.njit(**_FLAGS)
def _sorted_pairs(pairs, m):
    return pairs[np.argsort(pairs[:, 0] * m + pairs[:, 1])]


@numba.njit(**_FLAGS)
def _unique_pair_rows(pairs, m):
    """The distinct rows of ``pairs`` (p, 2) int64 (ids in [0, m)), sorted: ``np.unique(pairs, axis=0)``
    without the GIL (numpy's sorts the rows as structured values holding it: on a pleated region's
    millions of pairs, for seconds, while the window's thread waited)."""
    keys = np.sort(pairs[:, 0] * m + pairs[:, 1])
    n = 0
    for i in range(keys.shape[0]):
        if i == 0 or keys[i] != keys[i - 1]:
            keys[n] = keys[i]
            n += 1
    out = np.empty((n, 2), dtype=np.int64)
    for i in range(n):
        out[i, 0] = keys[i] // m
        out[i, 1] = keys[i] % m
    return out


@numba.njit(**_FLAGS)
def crossing_pairs(V, F, query, stream, stream_is_query, cell_factor):
    """All crossing pairs with at least one face in ``query`` (one thread).

    Parameters
    ----------
    V : (n, 3) float64, finite
    F : (m, 3) int64, ids in [0, n)
    query : (k,) int64, unique face ids, k >= 1
    stream : (s,) int64, unique face ids to pair against the query; must
        contain every query face (for pairs inside the query) and every face
        that may cross one (e.g. ``arange(m)``)
    stream_is_query : (s,) bool, whether ``stream[i]`` is in ``query``
    cell_factor : float, grid cell size in median query edge lengths

    Returns
    -------
    (p, 2) int64, pairs ``i < j``, rows in lexicographic order, no repeats.
    """
    grid = _query_grid(V, F, query, cell_factor)
    ns = stream.shape[0]
    counts = np.zeros(ns, dtype=np.int64)
    none = np.empty((0, 2), dtype=np.int64)
    # pass 1: count (every candidate pair tested once).  np.bool_ and np.int64, not the literals False
    # and 0: every caller then shares _scan's one compiled (bool, int64, int64) version, the one that
    # crossings.py's Python loop uses (literals compiled four more).
    _scan(V, F, stream, stream_is_query, counts, np.bool_(False), np.int64(0), ns, grid, ScanSink(counts, none, counts))
    offsets, hits = _offsets_and_hits(counts)
    pairs = np.empty((offsets[ns], 2), dtype=np.int64)
    # pass 2: write, only for the stream faces that cross something
    _scan(V, F, stream, stream_is_query, hits, np.bool_(True), np.int64(0), len(hits), grid, ScanSink(counts, pairs, offsets))
    return _sorted_pairs(pairs, F.shape[0])


@numba.njit(**_PAR_FLAGS)
def crossing_pairs_parallel(V, F, query, stream, stream_is_query,
                            cell_factor):
    """:func:`crossing_pairs` with the stream spread over numba's threads,
    in ``_BLOCKS`` contiguous blocks."""
    # The grid's fields go into the parallel loops one by one (numba's parfor
    # lowering cannot take a named tuple in); each block bundles them again.
    q, boxes, rlo, rhi, inv_h, dims, tkeys, tvals, starts, items = _query_grid(V, F, query, cell_factor)
    ns = stream.shape[0]
    counts = np.zeros(ns, dtype=np.int64)
    none = np.empty((0, 2), dtype=np.int64)
    nb = _BLOCKS
    for c in numba.prange(nb):
        b = c
        grid = QueryGrid(q, boxes, rlo, rhi, inv_h, dims, tkeys, tvals, starts, items)
        _scan(V, F, stream, stream_is_query, counts, np.bool_(False), b * ns // nb, (b + 1) * ns // nb, grid,
              ScanSink(counts, none, counts))
    offsets, hits = _offsets_and_hits(counts)
    pairs = np.empty((offsets[ns], 2), dtype=np.int64)
    nh = hits.shape[0]
    for c in numba.prange(nb):
        b = c
        grid = QueryGrid(q, boxes, rlo, rhi, inv_h, dims, tkeys, tvals, starts, items)
        _scan(V, F, stream, stream_is_query, hits, np.bool_(True), b * nh // nb, (b + 1) * nh // nb, grid,
              ScanSink(counts, pairs, offsets))
    return _sorted_pairs(pairs, F.shape[0])


@numba.njit(**_FLAGS)
def merge_stream(query, candidates):
    """Union of two sorted id arrays, flagged by membership of the first.

    Parameters
    ----------
    query : (k,) int64, sorted, unique
    candidates : (c,) int64, sorted, unique

    Returns
    -------
    stream : (s,) int64, sorted union
    is_query : (s,) bool, ``stream[i]`` in ``query``
    """
    k = query.shape[0]
    c = candidates.shape[0]
    stream = np.empty(k + c, dtype=np.int64)
    is_query = np.empty(k + c, dtype=np.bool_)
    i = 0
    j = 0
    n = 0
    while i < k or j < c:
        if j == c or (i < k and query[i] <= candidates[j]):
            if j < c and query[i] == candidates[j]:
                j += 1
            stream[n] = query[i]
            is_query[n] = True
            i += 1
        else:
            stream[n] = candidates[j]
            is_query[n] = False
            j += 1
        n += 1
    return stream[:n], is_query[:n]
