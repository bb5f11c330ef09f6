"""numba kernels of the edge flips after remeshing (:meth:`curlsculpt.core.sculpt.editable.EditableMesh.flip_edges`):
a flip is made where it improves a badly shaped triangle pair and makes no crossing.  Private: they check nothing.
"""
from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np

from curlsculpt.core.constants import FLIP_APART_SIN, NUMBA_FLAGS
from curlsculpt.core.geometry.kernel_primitives import (
    cross,
    face_ids,
    face_points,
    face_volume,
    pair_crosses,
    smallest_angle_cos,
)
from curlsculpt.core.sculpt._corner_kernels import (
    _has_edge,
    _link_corner,
    _twin,
    _unlink_corner,
    _valence,
    faces_around,
)


@nb.njit(inline="always", **NUMBA_FLAGS)
def _smallest_angle_below(vertices, p, q, r, sin2):
    """Is the smallest angle of triangle (p, q, r) under the angle whose sine squared is ``sin2``?

    No root or division: the smallest angle (at most 60 degrees) lies
    between the two longest edges a, b, and sin^2 = |a x b|^2 / (|a|^2 |b|^2).
    """
    ax = vertices[q, 0] - vertices[p, 0]
    ay = vertices[q, 1] - vertices[p, 1]
    az = vertices[q, 2] - vertices[p, 2]
    bx = vertices[r, 0] - vertices[q, 0]
    by = vertices[r, 1] - vertices[q, 1]
    bz = vertices[r, 2] - vertices[q, 2]
    cx = vertices[p, 0] - vertices[r, 0]
    cy = vertices[p, 1] - vertices[r, 1]
    cz = vertices[p, 2] - vertices[r, 2]
    la = ax * ax + ay * ay + az * az
    lb = bx * bx + by * by + bz * bz
    lc = cx * cx + cy * cy + cz * cz
    nx = ay * bz - az * by
    ny = az * bx - ax * bz
    nz = ax * by - ay * bx
    n2 = nx * nx + ny * ny + nz * nz       # |a x b|^2 = |b x c|^2 = |c x a|^2 (twice the area)
    shortest = min(la, min(lb, lc))
    if shortest == la:
        prod = lb * lc
    elif shortest == lb:
        prod = la * lc
    else:
        prod = la * lb
    return n2 < sin2 * prod


@nb.njit(inline="always", **NUMBA_FLAGS)
def _angle_parts(vertices, u, v, o):
    """(cos, sin) of the angle at o facing (u, v), both times |u - o| |v - o|."""
    dot = 0.0
    for c in range(3):
        dot += (vertices[u, c] - vertices[o, c]) * (vertices[v, c] - vertices[o, c])
    x, y, z = cross(vertices, o, u, v)
    return dot, np.sqrt(x * x + y * y + z * z)


@nb.njit(inline="always", **NUMBA_FLAGS)
def _non_delaunay(vertices, u, v, c, d):
    """Do the angles at c and d facing edge (u, v) sum to more than pi?

    cot(alpha) + cot(beta) < 0, written without divisions.  A flip can
    only raise the smallest angle of the pair where this holds.
    """
    cos1, sin1 = _angle_parts(vertices, u, v, c)
    cos2, sin2 = _angle_parts(vertices, u, v, d)
    return cos1 * sin2 + cos2 * sin1 < 0.0


@nb.njit(**NUMBA_FLAGS)
def _flat_enough(vertices, u, v, c, d, planar_cos):
    """Can the quad's diagonal (u, v) become (c, d) without creasing the surface?

    The old pair (u, v, c), (v, u, d) and the new pair (c, u, d), (d, v, c)
    must all face within arccos(planar_cos) of the quad's area-weighted
    normal.  Triangles under a thousandth of the quad's larger area are
    exempt: their normals are rounding noise, and slivers are what flips
    are for.  Each new triangle must still face the same way (no fold).
    """
    ax, ay, az = cross(vertices, u, v, c)
    bx, by, bz = cross(vertices, v, u, d)
    cx, cy, cz = cross(vertices, c, u, d)
    dx, dy, dz = cross(vertices, d, v, c)
    mx = ax + bx
    my = ay + by
    mz = az + bz
    m = np.sqrt(mx * mx + my * my + mz * mz)
    if m <= 0.0:
        return False
    big = max(np.sqrt(ax * ax + ay * ay + az * az), np.sqrt(bx * bx + by * by + bz * bz))
    for i in range(4):
        if i == 0:
            x, y, z = ax, ay, az
        elif i == 1:
            x, y, z = bx, by, bz
        elif i == 2:
            x, y, z = cx, cy, cz
        else:
            x, y, z = dx, dy, dz
        s = np.sqrt(x * x + y * y + z * z)
        dot = x * mx + y * my + z * mz
        if i >= 2 and dot <= 0.0:
            return False            # a new triangle would fold over
        if s > 1e-3 * big and dot <= planar_cos * s * m:
            return False
    return True


@nb.njit(inline="always", **NUMBA_FLAGS)
def _tuple_normal(P):
    """(P[1] - P[0]) x (P[2] - P[0]) of a triangle's corner tuple."""
    return ((P[1][1] - P[0][1]) * (P[2][2] - P[0][2]) - (P[1][2] - P[0][2]) * (P[2][1] - P[0][1]),
            (P[1][2] - P[0][2]) * (P[2][0] - P[0][0]) - (P[1][0] - P[0][0]) * (P[2][2] - P[0][2]),
            (P[1][0] - P[0][0]) * (P[2][1] - P[0][1]) - (P[1][1] - P[0][1]) * (P[2][0] - P[0][0]))


@nb.njit(inline="always", **NUMBA_FLAGS)
def _side_apart(P, sp, Q, sq, sin2):
    """Do the corners of ``Q`` other than its corner ``sq`` (P's corner ``sp``) lie strictly on one side of
    P's plane, each at more than arcsin(sqrt(sin2)) off it?  Then the two
    triangles meet only at that vertex."""
    s = P[sp]
    nx, ny, nz = _tuple_normal(P)
    nn = nx * nx + ny * ny + nz * nz
    q = Q[(sq + 1) % 3]
    ex, ey, ez = q[0] - s[0], q[1] - s[1], q[2] - s[2]
    d1 = nx * ex + ny * ey + nz * ez
    if not (d1 * d1 > sin2 * nn * (ex * ex + ey * ey + ez * ez)):
        return False
    q = Q[(sq + 2) % 3]
    ex, ey, ez = q[0] - s[0], q[1] - s[1], q[2] - s[2]
    d2 = nx * ex + ny * ey + nz * ez
    if not (d2 * d2 > sin2 * nn * (ex * ex + ey * ey + ez * ez)):
        return False
    return (d1 > 0.0) == (d2 > 0.0)


@nb.njit(inline="always", **NUMBA_FLAGS)
def _well_shaped(P, sin2):
    """Is every angle of the triangle ``P`` more than arcsin(sqrt(sin2)) from 0 and pi?

    Then its normal (from any corner) is well defined and its opposite
    edges stay clear of its corners: the planes :func:`_pair_apart` reads
    mean something.  (``|n|^2`` against the two longest edges: the
    smallest angle's sine.)
    """
    l0 = (P[1][0] - P[0][0]) ** 2 + (P[1][1] - P[0][1]) ** 2 + (P[1][2] - P[0][2]) ** 2
    l1 = (P[2][0] - P[1][0]) ** 2 + (P[2][1] - P[1][1]) ** 2 + (P[2][2] - P[1][2]) ** 2
    l2 = (P[0][0] - P[2][0]) ** 2 + (P[0][1] - P[2][1]) ** 2 + (P[0][2] - P[2][2]) ** 2
    nx, ny, nz = _tuple_normal(P)
    return (nx * nx + ny * ny + nz * nz) * min(l0, l1, l2) > sin2 * l0 * l1 * l2


@nb.njit(inline="always", **NUMBA_FLAGS)
def _edges_at_comparable(P, sp, Q, sq, sin2):
    """Are the four edges at the shared vertex (P's corner ``sp``, Q's ``sq``) each at least
    sqrt(sin2) of the longest of them?"""
    s = P[sp]
    lo = np.inf
    hi = 0.0
    for e in range(4):
        q = P[(sp + 1 + e) % 3] if e < 2 else Q[(sq + e - 1) % 3]
        l2 = (q[0] - s[0]) ** 2 + (q[1] - s[1]) ** 2 + (q[2] - s[2]) ** 2
        lo = min(lo, l2)
        hi = max(hi, l2)
    return lo > sin2 * hi


@nb.njit(**NUMBA_FLAGS)
def _pair_apart(fi, fj, P, Q, sin2):
    """A cheap sufficient test that faces ``fi``, ``fj`` (corners ``P``, ``Q``) do not cross.

    Sharing no vertex: their boxes are apart (the pair test is exact, and
    touching counts).  Sharing one: the two other corners of either face lie
    on one side of the other's plane, clear of it (:func:`_side_apart`; the
    pair test's tolerances act only within about 1e-8 of the shared vertex
    or plane).  Sharing an edge: their normals agree (positive dot; the
    pair test needs them opposite).  Sharing a vertex or an edge, only
    between faces whose every angle is clear of 0 and pi
    (:func:`_well_shaped`), and for a vertex with edges of comparable
    lengths there (:func:`_edges_at_comparable`): a face flat to rounding
    has a normal of noise, and one with a corner next to the shared vertex
    lies within the pair test's tolerances of it.  Otherwise False (the
    full test decides).

    An ordinary kernel, not inlined: its one caller (:func:`_rows_cross`) and the prefilter's tests
    share one compile of it (cold: 3.2 s, where inlined it cost 5 s in ``_rows_cross`` and 6 s again
    in the tests' kernel), and a call with tuple arguments costs no reference counts (engine ms a
    frame, footprint and handprint, the same within this machine's noise).
    """
    k = 0
    si = 0
    sj = 0
    for x in range(3):
        for y in range(3):
            if fi[x] == fj[y]:
                k += 1
                si = x
                sj = y
    if k == 0:
        for a in range(3):
            if max(P[0][a], P[1][a], P[2][a]) < min(Q[0][a], Q[1][a], Q[2][a]) or \
                    max(Q[0][a], Q[1][a], Q[2][a]) < min(P[0][a], P[1][a], P[2][a]):
                return True
        return False
    if (k == 1 or k == 2) and not (_well_shaped(P, sin2) and _well_shaped(Q, sin2)):
        return False
    if k == 1:
        if not _edges_at_comparable(P, si, Q, sj, sin2):
            return False
        return _side_apart(P, si, Q, sj, sin2) or _side_apart(Q, sj, P, si, sin2)
    if k == 2:
        # Sharing an edge, they cross only when folded flat onto each other
        # (normals within 1e-8 rad of opposite): not while the normals agree.
        ax, ay, az = _tuple_normal(P)
        bx, by, bz = _tuple_normal(Q)
        return ax * bx + ay * by + az * bz > 0.0
    return False


@nb.njit(**NUMBA_FLAGS)
def _rows_cross(a, pa, ia, b, pb, ib, sin2):
    """Do face ids ``a`` (row ``ia``, corners ``pa``) and ``b`` (row ``ib``, ``pb``) cross?  The cheap
    :func:`_pair_apart` first, then the exact pair test with the lower row first (libigl's order).

    One call site of ``pair_crosses`` for :func:`_flip_would_cross`: at six, LLVM inlined and
    optimised it six times (15 s of a cold start's compile, against about 5 now).
    """
    if _pair_apart(a, b, pa, pb, sin2):
        return False
    if ib < ia:
        a, b, pa, pb = b, a, pb, pa
    return pair_crosses(a, b, pa, pb)


@nb.njit(**NUMBA_FLAGS)
def _flip_would_cross(vertices, faces, head, nxt, u, v, c, d, f, g):
    """Would flipping (u, v) of faces ``f`` = (u, v, c) and ``g`` = (v, u, d) to (c, d) make
    the new faces (c, u, d) (row f) and (d, v, c) (row g) cross each other or a face around
    u, v, c or d (libigl's definition, :func:`curlsculpt.core.geometry._crossing_kernels.pair_crosses`)?

    Pairs that :func:`_pair_apart` clears cheaply (most: a fan's neighbours
    lean off each other's planes) skip the pair test.
    """
    n1 = (c, u, d)
    n2 = (d, v, c)
    sin2 = FLIP_APART_SIN * FLIP_APART_SIN
    p1 = face_points(vertices, n1)
    p2 = face_points(vertices, n2)
    if _rows_cross(n1, p1, f, n2, p2, g, sin2):
        return True
    # A face around two of u, v, c, d is tested once, with the first of them.
    for i in range(4):
        w = u if i == 0 else (v if i == 1 else (c if i == 2 else d))
        corner = head[w]
        while corner >= 0:
            h = corner // 3
            corner = nxt[corner]
            if h == f or h == g:
                continue
            h0 = faces[h, 0]
            h1 = faces[h, 1]
            h2 = faces[h, 2]
            if (i >= 1 and (h0 == u or h1 == u or h2 == u)) or (i >= 2 and (h0 == v or h1 == v or h2 == v)) \
                    or (i == 3 and (h0 == c or h1 == c or h2 == c)):
                continue
            fh = face_ids(faces, h)
            ph = face_points(vertices, fh)
            if _rows_cross(n1, p1, f, fh, ph, h, sin2) or _rows_cross(n2, p2, g, fh, ph, h, sin2):
                return True
    return False


class FlipRule(NamedTuple):
    """When :func:`flip_edges` flips (the ``FLIP_*`` constants, as cosines) and how often at most."""

    trigger_cos: float      # a triangle with an angle whose cosine exceeds this is badly shaped
    planar_cos: float       # old and new triangles face within arccos(planar_cos) of each other
    gain_cos: float         # a flip must lower the worst angle's cosine by more than this
    max_flips: int


@nb.njit(**NUMBA_FLAGS)
def flip_edges(vertices, faces, head, nxt, prv, fvol, origin, seeds, mark, rule):
    """Flip edges of badly shaped triangles around the ``seeds`` vertices.

    ``rule`` is a :class:`FlipRule` (``trigger_cos``, ``planar_cos``,
    ``gain_cos``, ``max_flips``).

    A triangle is looked at when its smallest angle's cosine exceeds
    ``trigger_cos``.  Its edge (u, v), shared with the triangle on the other
    side, is flipped to the other diagonal (c, d) of the quad when

    * old and new triangles all face within arccos(``planar_cos``) of the
      quad's normal, slivers excepted (:func:`_flat_enough`), so the
      surface barely changes and nothing folds;
    * (c, d) is not an edge already and u, v keep at least three
      neighbours (the mesh stays a 2-manifold);
    * the new triangles cross neither each other nor any triangle around
      u, v, c or d (:func:`_flip_would_cross`);
    * the edge is not Delaunay (the angles facing it sum to more than pi)
      and the smallest angle of the pair grows (its cosine drops by more
      than ``gain_cos``), which also makes the process terminate.

    Rows are rewritten in place; corner lists and ``fvol`` are kept exact.
    ``mark`` is an (m,) uint8 scratch array of zeros, left zeroed.
    Returns (number of flips, volume change).
    """
    trigger_cos, planar_cos, gain_cos, max_flips = rule.trigger_cos, rule.planar_cos, rule.gain_cos, rule.max_flips
    trigger_sin2 = 1.0 - trigger_cos * trigger_cos
    queue = faces_around(head, nxt, seeds, mark)
    stack = np.empty(queue.shape[0] + 2 * max_flips + 2, np.int64)
    top = queue.shape[0]
    stack[:top] = queue
    for i in range(top):
        mark[stack[i]] = 1
    flips = 0
    delta = 0.0
    while top > 0:
        top -= 1
        f = stack[top]
        mark[f] = 0
        if flips >= max_flips:
            continue
        if not _smallest_angle_below(vertices, faces[f, 0], faces[f, 1], faces[f, 2], trigger_sin2):
            continue
        for j in range(3):
            u = faces[f, j]
            v = faces[f, (j + 1) % 3]
            c = faces[f, (j + 2) % 3]
            # The triangle across (u, v) holds the half-edge v -> u.
            g, i = _twin(faces, head, nxt, v, u)
            if g < 0:
                continue
            d = faces[g, (i + 2) % 3]
            if d == c:
                continue
            if not _non_delaunay(vertices, u, v, c, d):
                continue
            old = max(smallest_angle_cos(vertices, u, v, c), smallest_angle_cos(vertices, v, u, d))
            new = max(smallest_angle_cos(vertices, c, u, d), smallest_angle_cos(vertices, d, v, c))
            if new >= old - gain_cos:
                continue
            if not _flat_enough(vertices, u, v, c, d, planar_cos):
                continue
            if _valence(head, nxt, u) <= 3 or _valence(head, nxt, v) <= 3:
                continue
            if _has_edge(faces, head, nxt, c, d):
                continue
            if _flip_would_cross(vertices, faces, head, nxt, u, v, c, d, f, g):
                continue
            for r in (f, g):
                delta -= fvol[r]
                for q in range(3):
                    _unlink_corner(3 * r + q, head, nxt, prv)
            faces[f, 0] = c
            faces[f, 1] = u
            faces[f, 2] = d
            faces[g, 0] = d
            faces[g, 1] = v
            faces[g, 2] = c
            for r in (f, g):
                for q in range(3):
                    _link_corner(faces, r, q, head, nxt, prv)
                fvol[r] = face_volume(vertices, faces, r, origin[0], origin[1], origin[2])
                delta += fvol[r]
            flips += 1
            for r in (f, g):
                if mark[r] == 0:
                    mark[r] = 1
                    stack[top] = r
                    top += 1
            break
    return flips, delta
