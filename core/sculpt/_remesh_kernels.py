"""numba kernels of the in-place remeshing (:meth:`curlsculpt.core.sculpt.editable.EditableMesh.split_around`,
``collapse_around``) and of the replay placement (:mod:`curlsculpt.core.sculpt.remesher`).  Private: they
check nothing.

They assume a closed, consistently oriented 2-manifold.
"""
from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np

from curlsculpt.core.constants import NUMBA_FLAGS
from curlsculpt.core.flow.effect_flow_kernels import flow_row
from curlsculpt.core.flow.field_arrays import EffectParams
from curlsculpt.core.geometry.kernel_primitives import cross, face_volume, smallest_angle_cos
from curlsculpt.core.sculpt._corner_kernels import _corner_count_from, _edge_faces, _link_corner, _unlink_corner, _valence
from curlsculpt.core.tool.distance_kernels import tool_distance as _tool_distance


class EditBuffers(NamedTuple):
    """The buffers of an editable mesh, passed to the kernels as one argument.

    Rows past the mesh's live counts are spare capacity.
    """

    vertices: np.ndarray    # (cap_v, 3) float64, current positions
    rest: np.ndarray        # (cap_v, 3) float64, rest positions
    faces: np.ndarray       # (cap_f, 3) int64
    head: np.ndarray        # (cap_v,) int64, first corner of each vertex (-1: none)
    nxt: np.ndarray         # (3 cap_f,) int64, next corner of the same vertex
    prv: np.ndarray         # (3 cap_f,) int64, previous corner (-(v + 1) at the head)
    fvol: np.ndarray        # (cap_f,) float64, tetrahedron volume of each face about ``origin``
    origin: np.ndarray      # (3,) float64
    vmark: np.ndarray       # (cap_v,) uint8 scratch flags, zero between calls


@nb.njit(**NUMBA_FLAGS)
def place_unless_folding(vertices, faces, tri, new, exact, min_normal_cos, max_angle_cos, vmark):
    """Move vertices ``new`` (k,) to ``exact`` (k, 3) unless that folds a triangle.

    ``tri`` (t,) are the ids of every triangle around a new vertex.  A new
    vertex stays where it is (its edge midpoint) if one of its triangles
    would turn its normal by more than arccos(min_normal_cos) or get an angle
    whose cosine exceeds ``max_angle_cos``.  ``vmark`` is a zeroed uint8
    scratch array over the vertices (bits ``_IS_NEW`` and ``_KEEP``), left
    zeroed, so the work follows ``tri``, not the mesh.  Returns how many
    stayed.
    """
    t = tri.shape[0]
    before = np.empty((t, 3))
    for i in range(t):
        f = tri[i]
        before[i, 0], before[i, 1], before[i, 2] = cross(vertices, faces[f, 0], faces[f, 1], faces[f, 2])
    mid = np.empty((new.shape[0], 3))
    for i in range(new.shape[0]):
        v = new[i]
        vmark[v] |= _IS_NEW
        for c in range(3):
            mid[i, c] = vertices[v, c]
            vertices[v, c] = exact[i, c]
    for i in range(t):
        f = tri[i]
        nx, ny, nz = cross(vertices, faces[f, 0], faces[f, 1], faces[f, 2])
        bx, by, bz = before[i, 0], before[i, 1], before[i, 2]
        dot = nx * bx + ny * by + nz * bz
        lim = min_normal_cos * np.sqrt((nx * nx + ny * ny + nz * nz) * (bx * bx + by * by + bz * bz))
        if dot <= lim or smallest_angle_cos(vertices, faces[f, 0], faces[f, 1], faces[f, 2]) > max_angle_cos:
            for j in range(3):
                if vmark[faces[f, j]] & _IS_NEW:
                    vmark[faces[f, j]] |= _KEEP
    stayed = 0
    for i in range(new.shape[0]):
        v = new[i]
        if vmark[v] & _KEEP:
            stayed += 1
            for c in range(3):
                vertices[v, c] = mid[i, c]
        vmark[v] &= ~(_IS_NEW | _KEEP)
    return stayed


_IS_NEW = 1       # ``place_unless_folding`` flags in ``vmark``


_KEEP = 2


@nb.njit(**NUMBA_FLAGS)
def _midpoint_in_band(V, a, b, tool, inv_sp, R):
    """Whether the midpoint of edge (a, b) lies in the tool's band ``|d| < R``.

    An edge of squared length l2 is too long (:func:`split_around`) when
    ``l2 > fine**2 and (l2 > outside**2 or _midpoint_in_band(...))``.  That
    test is written out where it is used: wrapped in an inlined function
    that takes the tool's arrays, it made the loops calling it fivefold
    slower, whether the distance was evaluated or not.  ``tool`` is a
    :class:`ToolAtPose`, ``inv_sp`` 1 / its spacing.
    """
    d = _tool_distance(0.5 * (V[a, 0] + V[b, 0]), 0.5 * (V[a, 1] + V[b, 1]), 0.5 * (V[a, 2] + V[b, 2]),
                       tool.centre, tool.rot, tool.kind, tool.params, tool.coeffs, tool.origin, inv_sp)
    return abs(d) < R


@nb.njit(inline="always", **NUMBA_FLAGS)
def _len2(V, a, b):
    dx = V[a, 0] - V[b, 0]
    dy = V[a, 1] - V[b, 1]
    dz = V[a, 2] - V[b, 2]
    return dx * dx + dy * dy + dz * dz


@nb.njit(inline="always", **NUMBA_FLAGS)
def _longest_corner(V, F, f):
    """Corner j whose half-edge (j -> j + 1) is face f's longest edge.

    Ties go to the larger (min, max) vertex pair, so both faces of an edge,
    and every visit, rank it alike: longest-edge paths cannot cycle.
    """
    best = -1
    bl = -1.0
    bk = -1
    for j in range(3):
        a = F[f, j]
        b = F[f, (j + 1) % 3]
        l2 = _len2(V, a, b)
        key = min(a, b) * 4294967296 + max(a, b)
        if l2 > bl or (l2 == bl and key > bk):
            best = j
            bl = l2
            bk = key
    return best


@nb.njit(inline="always", **NUMBA_FLAGS)
def _refile_corner(F, f, j, v, head, nxt, prv):
    _unlink_corner(3 * f + j, head, nxt, prv)
    F[f, j] = v
    _link_corner(F, f, j, head, nxt, prv)


@nb.njit(inline="always", **NUMBA_FLAGS)
def _walk_to_terminal(V, F, head, nxt, path, ptop):
    """Walk the longest-edge path on the stack ``path`` (edges as vertex pairs, ``ptop`` entries) on.

    An edge is split once it is the longest edge of both its faces (a
    terminal edge, Rivara's longest-edge propagation path); until then the
    longer edge of the face where it is not the longest goes on the stack.
    Edges split since they were pushed are dropped.  Returns (ptop, f1, j1,
    f2, j2): ``ptop`` > 0 with the top edge u = path[ptop - 2], w =
    path[ptop - 1] terminal, f1 the face with half-edge u -> w (u at corner
    j1) and f2 the one with w -> u (w at j2); 0 when the stack emptied; -1
    when it outgrew ``path``.
    """
    while ptop > 0:
        u = path[ptop - 2]
        w = path[ptop - 1]
        f1, j1, f2, j2 = _edge_faces(F, head, nxt, u, w)
        if f1 < 0 or f2 < 0:
            ptop -= 2
            continue
        step = -1
        jl = _longest_corner(V, F, f1)
        if jl != j1:
            step = f1
        else:
            jl = _longest_corner(V, F, f2)
            if jl != j2:
                step = f2
        if step < 0:
            return ptop, f1, j1, f2, j2
        if ptop == path.shape[0]:
            return -1, -1, -1, -1, -1
        path[ptop] = F[step, jl]
        path[ptop + 1] = F[step, (jl + 1) % 3]
        ptop += 2
    return 0, -1, -1, -1, -1


@nb.njit(inline="always", **NUMBA_FLAGS)
def _bisect_terminal(mesh, f1, j1, f2, j2, u, w, m, nf):
    """Bisect terminal edge u-w (faces as :func:`_walk_to_terminal` returns them) through new vertex m.

    f1 = (u, w, c) and f2 = (w, u, d) become (u, m, c), (m, w, c), (w, m, d),
    (m, u, d): rows f1 and f2 are rewritten and rows nf, nf + 1 appended
    (the caller counts them); corner lists are updated, ``head[m]`` set.
    Positions and face volumes are the caller's.  Returns (c, d).  ``mesh`` an :class:`EditBuffers`.
    """
    F, head, nxt, prv = mesh.faces, mesh.head, mesh.nxt, mesh.prv
    c1 = F[f1, (j1 + 2) % 3]
    c2 = F[f2, (j2 + 2) % 3]
    head[m] = -1
    _refile_corner(F, f1, (j1 + 1) % 3, m, head, nxt, prv)
    _refile_corner(F, f2, (j2 + 1) % 3, m, head, nxt, prv)
    g1 = nf
    g2 = nf + 1
    F[g1, 0] = m
    F[g1, 1] = w
    F[g1, 2] = c1
    F[g2, 0] = m
    F[g2, 1] = u
    F[g2, 2] = c2
    for q in range(3):
        _link_corner(F, g1, q, head, nxt, prv)
        _link_corner(F, g2, q, head, nxt, prv)
    return c1, c2


#: Longest-edge paths longer than this are left for the next frame (each
#: step along a path is to a strictly longer edge, so real paths are short).
_LEPP_MAX = 4096


class SplitBand(NamedTuple):
    """:func:`split_around`'s rule: an edge of squared length l2 is too long when
    ``l2 > fine2 and (l2 > outside2 or its midpoint lies in the tool's band |d| < R)``."""

    R: float
    fine2: float
    outside2: float


class SplitStretch(NamedTuple):
    """The effect stroke's rule and placement (``_effect_split_kernels.split_stretched``).

    An edge is too long when :func:`too_long_stretched` says so; a new
    vertex gets its rest midpoint's exact flow by the effect (the values
    of :func:`curlsculpt.core.flow.effect_flow_kernels.flow_row` after the
    points), and ``moving`` is set for it.
    """

    split2: float
    ratio2: float
    moving: np.ndarray      # (cap_v,) uint8, set where the effect moves a vertex
    ax: float
    ay: float
    az: float
    ox: float
    oy: float
    oz: float
    kind: int
    lo: float
    hi: float
    ramp: float
    kt: float


#: Stand-ins for the bundle :func:`split_listed` does not use (see there),
#: passed in as arguments (a global would be frozen as a constant of
#: another type): :func:`split_around` takes :data:`NO_STRETCH`, the effect
#: stroke's split :data:`NO_BAND`.  Never read.
NO_BAND = SplitBand(0.0, 0.0, 0.0)
NO_STRETCH = SplitStretch(0.0, 0.0, np.zeros(1, np.uint8), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0, 0.0)


class CollapseRule(NamedTuple):
    """What :func:`collapse_around` may collapse.

    ``short``: edges shorter than this; ``cos_min``: no surviving triangle
    turns its normal by more than arccos(cos_min); ``degenerate_rel``: nor
    becomes degenerate (``constants.DEGENERATE_AREA_REL``); ``R``, ``fine``,
    ``outside``: :func:`split_around`'s rule, which no new edge may break;
    ``max_rounds``; ``flat_cos`` (> -1: coarsening's flat patch) and
    ``angle_cos`` (< 1: the smallest angle kept).
    """

    short: float
    cos_min: float
    degenerate_rel: float
    R: float
    fine: float
    outside: float
    max_rounds: int
    flat_cos: float = -2.0
    angle_cos: float = 2.0


@nb.njit(inline="always", **NUMBA_FLAGS)
def too_long_stretched(V, Rr, a, b, split2, ratio2):
    """Edge (a, b) is longer than sqrt(split2) and (ratio2 > 0) than sqrt(ratio2) times its rest length."""
    dx = V[a, 0] - V[b, 0]
    dy = V[a, 1] - V[b, 1]
    dz = V[a, 2] - V[b, 2]
    l2 = dx * dx + dy * dy + dz * dz
    if l2 <= split2:
        return False
    if ratio2 <= 0.0:
        return True
    ex = Rr[a, 0] - Rr[b, 0]
    ey = Rr[a, 1] - Rr[b, 1]
    ez = Rr[a, 2] - Rr[b, 2]
    return l2 > ratio2 * (ex * ex + ey * ey + ez * ez)


@nb.njit(**NUMBA_FLAGS)
def split_listed(mesh, nv, nf, work, top, tool, band, stretch, by_stretch, max_splits):
    """Split the edges listed on the stack ``work`` (``top`` entries, vertex pairs) by longest-edge bisection.

    The one split loop of :func:`split_around` (``by_stretch`` False: the
    rule ``band``, a :class:`SplitBand` with ``tool``, a :class:`ToolAtPose`,
    and new vertices at their edges' midpoints) and of the effect stroke's
    split (``by_stretch`` True: the rule and placement of ``stretch``, a
    :class:`SplitStretch`).  Both callers pass all three bundles, the ones
    unused being stand-ins of the same types (:data:`NO_BAND`,
    :data:`NO_STRETCH`, the effect stroke's stand-in tool), so that numba
    compiles this loop once for both (it compiled it twice, once per
    None-pruned variant: 19 s of a fresh clone's test run).  A listed edge that is still an edge is
    still too long (no vertex moves here, and two vertices a split parted
    are never joined again); it is split once it is the longest edge of
    both its faces (Rivara's longest-edge propagation path), so no
    T-junction is ever made.  The four edges at a new vertex go back on the
    stack when too long: for :func:`split_around` only where the split
    edge had an end flagged ``NEAR`` in ``mesh.vmark`` (the new vertex is
    flagged in turn).  Rows, corner lists and face volumes of ``mesh`` (an
    :class:`EditBuffers`) are updated in place; new vertices and faces are
    appended at ``nv`` / ``nf``.

    Stops after ``max_splits`` splits or when a buffer is full.  Returns
    (nv, nf, splits, volume change, stopped early).
    """
    V, Rr, F, head, nxt, prv = mesh.vertices, mesh.rest, mesh.faces, mesh.head, mesh.nxt, mesh.prv
    fvol, origin, vmark = mesh.fvol, mesh.origin, mesh.vmark
    inv_sp = 0.0
    R = fine2 = outside2 = 0.0
    if not by_stretch:
        inv_sp = 1.0 / tool.spacing
        R, fine2, outside2 = band.R, band.fine2, band.outside2
    cap_v = V.shape[0]
    cap_f = F.shape[0]
    splits = 0
    delta = 0.0
    full = False
    path = np.empty(2 * _LEPP_MAX, np.int64)
    ox = origin[0]
    oy = origin[1]
    oz = origin[2]
    while top > 0 and not full:
        top -= 2
        a0 = work[top]
        b0 = work[top + 1]
        f1, j1, f2, j2 = _edge_faces(F, head, nxt, a0, b0)
        if f1 < 0 or f2 < 0:
            continue                      # split since it was listed
        # Still an edge, so still too long: no vertex moves here, and two
        # vertices a split parted are never joined again.
        path[0] = a0
        path[1] = b0
        ptop = 2
        while True:
            ptop, f1, j1, f2, j2 = _walk_to_terminal(V, F, head, nxt, path, ptop)
            if ptop <= 0:
                break                     # done, or (never seen) a path too long: left to the next frame
            if splits >= max_splits or nv >= cap_v or nf + 2 > cap_f:
                full = True
                break
            u = path[ptop - 2]
            w = path[ptop - 1]
            m = nv
            nv += 1
            if not by_stretch:
                for q in range(3):
                    V[m, q] = 0.5 * (V[u, q] + V[w, q])
                    Rr[m, q] = 0.5 * (Rr[u, q] + Rr[w, q])
            if by_stretch:
                for q in range(3):
                    Rr[m, q] = 0.5 * (Rr[u, q] + Rr[w, q])
                s = stretch
                effect = EffectParams(s.ax, s.ay, s.az, s.ox, s.oy, s.oz, s.kind, s.lo, s.hi, s.ramp, s.kt)
                stretch.moving[m] = 1 if flow_row(Rr, m, V, m, effect) else 0
            delta -= fvol[f1] + fvol[f2]
            c1, c2 = _bisect_terminal(mesh, f1, j1, f2, j2, u, w, m, nf)
            g1 = nf
            g2 = nf + 1
            nf += 2
            for g in (f1, f2, g1, g2):
                fvol[g] = face_volume(V, F, g, ox, oy, oz)
                delta += fvol[g]
            splits += 1
            ptop -= 2
            if not by_stretch:
                if not ((vmark[u] | vmark[w]) & NEAR):
                    continue              # a propagation step away from the seeds
                vmark[m] |= NEAR
            # The four edges at m may still be too long.
            for e in range(4):
                o = u if e == 0 else (w if e == 1 else (c1 if e == 2 else c2))
                long = False
                if not by_stretch:
                    l2 = _len2(V, m, o)
                    long = l2 > fine2 and (l2 > outside2 or _midpoint_in_band(
                        V, m, o, tool, inv_sp, R))
                if by_stretch:
                    long = too_long_stretched(V, Rr, m, o, stretch.split2, stretch.ratio2)
                if long:
                    work[top] = m
                    work[top + 1] = o
                    top += 2
    return nv, nf, splits, delta, full


NEAR = 8         # ``split_around``: a seed, or a vertex made by splitting an edge at one


_LONG_AT = 32    # ``split_around``'s pass over the faces: a seed with an edge over ``fine``


@nb.njit(**NUMBA_FLAGS)
def split_around(mesh, nv, nf, seeds, tool, band, max_splits, short, by_faces, no_stretch):
    """Split every too-long edge around ``seeds`` by longest-edge bisection, in place.

    The edges of the faces around ``seeds`` (k,) and every edge a split
    creates are tested: an edge is too long above ``fine`` where its
    midpoint lies in the tool's band ``|d| < R``, above ``outside`` elsewhere.  A long edge is split
    once it is the longest edge of both its faces (a terminal edge, Rivara's
    longest-edge propagation path): the two faces are bisected through the
    new vertex, so no T-junction is ever made.  The new vertex is the
    midpoint of its edge, in current and in rest positions.  Rows and corner
    lists (``head``, ``nxt``, ``prv``), face volumes ``fvol`` about
    ``origin`` are updated in place; new vertices and faces are appended at
    ``nv`` / ``nf``.

    Only splits of edges with an end at a seed or at a vertex such a split
    made put their new edges back on the work list; the new vertex of a
    propagation step elsewhere does not.  Otherwise, where every edge is
    over the limit (a target refined unevenly), each split would feed the
    next across the whole mesh in one frame.  ``vmark`` is a uint8 scratch
    array of the vertex capacity whose ``NEAR`` bits are clear; they are
    cleared again on return, except, when a buffer filled (``full``), on
    the new vertices that may still refine, so that the caller can go on
    from exactly those.

    With ``by_faces`` (the caller's choice where the seeds have much of the
    mesh around them) the seeds' corners are read in one pass over the face
    rows rather than walked; the results are the same.

    The same pass lists the edges between two seeds shorter than ``short``
    (0: none), as (a, b) rows with a < b, for :func:`collapse_around`'s
    first round (``pairs``): those of them that survive the splits keep
    their length, so a collapse after the splits need not walk the seeds
    again.

    ``no_stretch`` is :data:`NO_STRETCH`, the stand-in :func:`split_listed` is passed (never read).

    Stops after ``max_splits`` splits or when a buffer is full.  Returns
    (nv, nf, splits, any long edge around the seeds, shortest edge length
    around the seeds before splitting, volume change, stopped early,
    short pairs (p, 2) int64).

    ``mesh`` is an :class:`EditBuffers` of the buffers (capacity rows),
    ``tool`` a :class:`ToolAtPose` and ``band`` a :class:`SplitBand` (R,
    fine ** 2, outside ** 2).
    """
    V, F, head, nxt = mesh.vertices, mesh.faces, mesh.head, mesh.nxt
    vmark = mesh.vmark
    R, fine2, outside2 = band.R, band.fine2, band.outside2
    cap_v = V.shape[0]
    cap_f = F.shape[0]
    inv_sp = 1.0 / tool.spacing
    # Long edges at the seeds, and the shortest there.  Each corner of a
    # seed looks at its outgoing half-edge: every edge with a seed end is
    # seen (from either end), and no edge without one can have changed.
    # Work lists are sized up front: an array grown inside the loops makes
    # numba reload and refcount it at every access.
    # Distinct seeds have at most the live corners (no walk to count them).
    dup = False
    for k in range(seeds.shape[0]):
        if vmark[seeds[k]] & NEAR:
            dup = True
        vmark[seeds[k]] |= NEAR
    n_around = _corner_count_from(head, nxt, seeds, np.int64(0)) if dup else 3 * nf
    room = min(max_splits, cap_v - nv, (cap_f - nf) // 2)
    work = np.empty(2 * n_around + 8 * max(room, 0) + 8, np.int64)
    top = np.int64(0)        # not 0: a Literal[int](0) first typing compiles split_listed once more
    shortest = np.inf
    short2 = short * short
    pairs = np.empty((n_around // 2 + 1, 2), np.int64)
    n_pairs = 0
    nv0 = nv
    if by_faces and not dup:
        # Seeds with much of the mesh around them (a press's peak): one pass
        # over the face rows, in memory order, finds the shortest and the
        # short pairs and flags the seeds with an edge over ``fine``; then
        # only those walk their corners, in the seeds' order, so that the
        # work list is the walk's own.
        # Each edge once: from its seed end, or from the lower one where
        # both ends are seeds (the other face holds the reverse half-edge).
        for f in range(nf):
            for j in range(3):
                a = F[f, j]
                if not (vmark[a] & NEAR):
                    continue
                b = F[f, j + 1 if j < 2 else 0]
                both = vmark[b] & NEAR
                if both and b < a:
                    continue
                l2 = _len2(V, a, b)
                if l2 < shortest:
                    shortest = l2
                if l2 < short2 and both and n_pairs < pairs.shape[0]:
                    pairs[n_pairs, 0] = a
                    pairs[n_pairs, 1] = b
                    n_pairs += 1
                if l2 > fine2:
                    vmark[a] |= _LONG_AT
                    if both:
                        vmark[b] |= _LONG_AT
        for k in range(seeds.shape[0]):
            if not (vmark[seeds[k]] & _LONG_AT):
                continue
            vmark[seeds[k]] &= ~_LONG_AT
            c = head[seeds[k]]
            while c >= 0:
                f = c // 3
                j = c - 3 * f
                c = nxt[c]
                a = F[f, j]
                b = F[f, j + 1 if j < 2 else 0]
                l2 = _len2(V, a, b)
                if l2 > fine2 and (l2 > outside2 or _midpoint_in_band(
                        V, a, b, tool, inv_sp, R)):
                    work[top] = a
                    work[top + 1] = b
                    top += 2
    else:
        for k in range(seeds.shape[0]):
            c = head[seeds[k]]
            while c >= 0:
                f = c // 3
                j = c - 3 * f
                c = nxt[c]
                a = F[f, j]
                b = F[f, j + 1 if j < 2 else 0]
                l2 = _len2(V, a, b)
                if l2 < shortest:
                    shortest = l2
                if l2 < short2 and a < b and (vmark[b] & NEAR) and n_pairs < pairs.shape[0]:
                    pairs[n_pairs, 0] = a
                    pairs[n_pairs, 1] = b
                    n_pairs += 1
                if l2 > fine2 and (l2 > outside2 or _midpoint_in_band(
                        V, a, b, tool, inv_sp, R)):
                    work[top] = a
                    work[top + 1] = b
                    top += 2
    any_long = top > 0
    # np.bool_: a literal False would have numba prune the branches and compile split_listed once more.
    nv, nf, splits, delta, full = split_listed(mesh, nv, nf, work, top, tool, band, no_stretch, np.bool_(False),
                                               max_splits)
    for k in range(seeds.shape[0]):
        vmark[seeds[k]] &= ~NEAR
    if not full:                          # (full: the caller goes on from the flagged ones)
        for m in range(nv0, nv):
            vmark[m] &= ~NEAR
    return nv, nf, splits, any_long, np.sqrt(shortest), delta, full, pairs[:n_pairs]


_ACTIVE = 1       # vertex flags in the ``vmark`` scratch array


_NEIGHBOUR = 2


_GONE = 4


@nb.njit(**NUMBA_FLAGS)
def _link_sound(F, head, nxt, vmark, a, b, c, d):
    """Link condition of edge (a, b) with opposite vertices c, d: a and b
    share no neighbour but c and d.  Each corner's next vertex lists a
    vertex's neighbours once each on a closed manifold."""
    k = head[a]
    while k >= 0:
        f = k // 3
        vmark[F[f, (k - 3 * f + 1) % 3]] |= _NEIGHBOUR
        k = nxt[k]
    ok = True
    k = head[b]
    while k >= 0:
        f = k // 3
        u = F[f, (k - 3 * f + 1) % 3]
        if u != a and u != c and u != d and (vmark[u] & _NEIGHBOUR):
            ok = False
        k = nxt[k]
    k = head[a]
    while k >= 0:
        f = k // 3
        vmark[F[f, (k - 3 * f + 1) % 3]] &= ~_NEIGHBOUR
        k = nxt[k]
    return ok


@nb.njit(**NUMBA_FLAGS)
def _normal_and_edge2(x0, y0, z0, x1, y1, z1, x2, y2, z2):
    """Twice-area normal of a triangle and its longest edge squared."""
    ux, uy, uz = x1 - x0, y1 - y0, z1 - z0
    vx, vy, vz = x2 - x0, y2 - y0, z2 - z0
    wx, wy, wz = x2 - x1, y2 - y1, z2 - z1
    e2 = max(ux * ux + uy * uy + uz * uz, max(vx * vx + vy * vy + vz * vz, wx * wx + wy * wy + wz * wz))
    return uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx, e2


@nb.njit(**NUMBA_FLAGS)
def _triangle_stays_sound(vertices, i0, i1, i2, v, mx, my, mz, cos_min, degenerate_rel):
    """Triangle (i0, i1, i2) with its corner ``v`` moved to m: its normal turns by
    at most arccos(cos_min) and twice its area stays above ``degenerate_rel``
    times its longest edge squared."""
    x0, y0, z0 = vertices[i0, 0], vertices[i0, 1], vertices[i0, 2]
    x1, y1, z1 = vertices[i1, 0], vertices[i1, 1], vertices[i1, 2]
    x2, y2, z2 = vertices[i2, 0], vertices[i2, 1], vertices[i2, 2]
    ox, oy, oz, _ = _normal_and_edge2(x0, y0, z0, x1, y1, z1, x2, y2, z2)
    if i0 == v:
        x0, y0, z0 = mx, my, mz
    elif i1 == v:
        x1, y1, z1 = mx, my, mz
    else:
        x2, y2, z2 = mx, my, mz
    nx, ny, nz, e2 = _normal_and_edge2(x0, y0, z0, x1, y1, z1, x2, y2, z2)
    n_new2 = nx * nx + ny * ny + nz * nz
    if n_new2 <= (degenerate_rel * e2) ** 2:
        return False
    n_old = np.sqrt(ox * ox + oy * oy + oz * oz)
    return ox * nx + oy * ny + oz * nz > cos_min * n_old * np.sqrt(n_new2)


@nb.njit(**NUMBA_FLAGS)
def _ring_sound(mesh, v, other, mx, my, mz, cos_min, degenerate_rel):
    """Would the triangles around ``v`` (not on edge v-other) stay sound with v at m?

    See :func:`_triangle_stays_sound`; ``mesh`` an :class:`EditBuffers`.
    """
    V, F, head, nxt = mesh.vertices, mesh.faces, mesh.head, mesh.nxt
    k = head[v]
    while k >= 0:
        f = k // 3
        k = nxt[k]
        i0, i1, i2 = F[f, 0], F[f, 1], F[f, 2]
        if i0 == other or i1 == other or i2 == other:
            continue
        if not _triangle_stays_sound(V, i0, i1, i2, v, mx, my, mz, cos_min, degenerate_rel):
            return False
    return True


@nb.njit(**NUMBA_FLAGS)
def _new_edges_short(mesh, v, mx, my, mz, tool, band):
    """No edge from m to a neighbour of ``v`` would be too long (split test of :func:`split_around`).

    ``mesh`` an :class:`EditBuffers`, ``tool`` a :class:`ToolAtPose`, ``band`` a :class:`SplitBand`.
    """
    V, F, head, nxt = mesh.vertices, mesh.faces, mesh.head, mesh.nxt
    R, fine2, outside2 = band.R, band.fine2, band.outside2
    k = head[v]
    while k >= 0:
        f = k // 3
        u = F[f, (k - 3 * f + 1) % 3]
        k = nxt[k]
        dx = V[u, 0] - mx
        dy = V[u, 1] - my
        dz = V[u, 2] - mz
        l2 = dx * dx + dy * dy + dz * dz
        if l2 > fine2:
            if l2 > outside2:
                return False
            d = _tool_distance(0.5 * (V[u, 0] + mx), 0.5 * (V[u, 1] + my), 0.5 * (V[u, 2] + mz),
                               tool.centre, tool.rot, tool.kind, tool.params, tool.coeffs, tool.origin,
                               1.0 / tool.spacing)
            if abs(d) < R:
                return False
    return True


@nb.njit(**NUMBA_FLAGS)
def _ring_flat(V, F, head, nxt, v, rx, ry, rz, flat_cos):
    """Every triangle around ``v`` has its unit normal within arccos(flat_cos) of the unit (rx, ry, rz)."""
    k = head[v]
    while k >= 0:
        f = k // 3
        k = nxt[k]
        nx, ny, nz = cross(V, F[f, 0], F[f, 1], F[f, 2])
        if nx * rx + ny * ry + nz * rz < flat_cos * np.sqrt(nx * nx + ny * ny + nz * nz):
            return False
    return True


@nb.njit(**NUMBA_FLAGS)
def _ring_angles_ok(V, F, head, nxt, v, other, mx, my, mz, angle_cos):
    """With ``v`` at m, every triangle around it (not on edge v-other) keeps its smallest angle's cosine <= angle_cos."""
    sx, sy, sz = V[v, 0], V[v, 1], V[v, 2]
    V[v, 0], V[v, 1], V[v, 2] = mx, my, mz
    ok = True
    k = head[v]
    while k >= 0 and ok:
        f = k // 3
        k = nxt[k]
        i0, i1, i2 = F[f, 0], F[f, 1], F[f, 2]
        if i0 == other or i1 == other or i2 == other:
            continue
        if smallest_angle_cos(V, i0, i1, i2) > angle_cos:
            ok = False
    V[v, 0], V[v, 1], V[v, 2] = sx, sy, sz
    return ok


@nb.njit(**NUMBA_FLAGS)
def _short_edges_at(V, F, head, nxt, vmark, verts, short2, pairs, nv0):
    """Edges (a < b, both active) at ``verts`` shorter than sqrt(short2), shortest first: (a, b, tied).

    With ``nv0`` > 0, only the vertices of ``verts`` from ``nv0`` on are
    walked, and ``pairs`` (p, 2) lists the short edges between the others
    (:func:`split_around`'s, made before the vertices from ``nv0`` on): an
    edge from a walked vertex to an active one below ``nv0`` is taken
    whatever the order of its ends.  ``nv0`` = 0 and no pairs: every
    vertex of ``verts`` is walked.  ``tied``: two edges are equally long
    (their order is then that of the walk).
    """
    n = _corner_count_from(head, nxt, verts, nv0) + pairs.shape[0]
    ea = np.empty(n, np.int64)
    eb = np.empty(n, np.int64)
    el = np.empty(n)
    m = 0
    for k in range(pairs.shape[0]):
        a = pairs[k, 0]
        b = pairs[k, 1]
        l2 = _len2(V, a, b)
        if l2 < short2:
            ea[m] = a
            eb[m] = b
            el[m] = l2
            m += 1
    for k in range(verts.shape[0]):
        if verts[k] < nv0:
            continue
        c = head[verts[k]]
        while c >= 0:
            f = c // 3
            j = c - 3 * f
            c = nxt[c]
            a = F[f, j]
            b = F[f, (j + 1) % 3]
            if not (a < b or b < nv0) or not (vmark[a] & _ACTIVE) or not (vmark[b] & _ACTIVE):
                continue
            l2 = _len2(V, a, b)
            if l2 < short2:
                if b < a:
                    a, b = b, a
                ea[m] = a
                eb[m] = b
                el[m] = l2
                m += 1
    order = np.argsort(el[:m])
    tied = False
    for i in range(1, m):
        if el[order[i]] == el[order[i - 1]]:
            tied = True
    return ea[order], eb[order], tied


@nb.njit(**NUMBA_FLAGS)
def collapse_around(mesh, nv, nf, seeds, tool, rule, pairs=None, nv0=0):
    """Collapse edges shorter than ``short`` between ``seeds`` (k,) vertices, in place.

    Candidates go shortest first, each checked against the mesh as it is
    then: the link condition, valences (every vertex keeps at least three
    neighbours), no surviving triangle around either end turning its normal
    by more than arccos(cos_min) or becoming degenerate, and no edge from
    the midpoint too long for :func:`split_around` (``fine``/``outside``),
    which would undo the collapse.  With ``flat_cos`` > -1 (coarsening) the
    surface around the edge must also be flat: every triangle around either
    end within arccos(flat_cos) of the normal of the edge's first triangle,
    and with ``angle_cos`` < 1 every triangle left around the midpoint must
    keep its smallest angle above arccos(angle_cos).  A collapse keeps the lower-index end at
    the midpoint (current and rest) and removes the other end and the two
    triangles on the edge.  Later rounds look at the edges around the
    merged vertices.  Dead rows are then filled with the last live rows and
    removed vertices with the last live vertices; corner lists and ``fvol``
    stay exact.  ``vmark`` is a zeroed uint8 scratch array of the vertex
    capacity, left zeroed.  ``pairs`` and ``nv0`` (see :func:`_short_edges_at`):
    the first round's short edges among the seeds below ``nv0`` are already
    known (``split_around``'s, the seeds being its seeds and then its new
    vertices); None: every seed is walked.  (Where two candidates are
    equally short, every seed is walked all the same: their order is that
    of the walk.)

    Returns (nv, nf, collapses, merged (t,) int64 renumbered, volume change).
    ``mesh`` and ``tool`` as in :func:`split_around`; ``rule`` a
    :class:`CollapseRule` (``short``, ``cos_min``, ``degenerate_rel``, the
    split rule ``R``, ``fine``, ``outside``, ``max_rounds``, ``flat_cos``
    and ``angle_cos``).
    """
    V, Rr, F, head, nxt, prv = mesh.vertices, mesh.rest, mesh.faces, mesh.head, mesh.nxt, mesh.prv
    fvol, origin, vmark = mesh.fvol, mesh.origin, mesh.vmark
    short, cos_min, degenerate_rel, max_rounds = rule.short, rule.cos_min, rule.degenerate_rel, rule.max_rounds
    flat_cos, angle_cos = rule.flat_cos, rule.angle_cos
    band = SplitBand(rule.R, rule.fine * rule.fine, rule.outside * rule.outside)
    ox = origin[0]
    oy = origin[1]
    oz = origin[2]
    for k in range(seeds.shape[0]):
        vmark[seeds[k]] |= _ACTIVE
    dead = np.empty(2 * seeds.shape[0] + 2, np.int64)
    removed = np.empty(seeds.shape[0] + 1, np.int64)
    merged = np.empty(seeds.shape[0] + 1, np.int64)
    count = 0
    delta = 0.0
    verts = seeds
    none = np.empty((0, 2), np.int64)
    known = none if pairs is None else pairs
    for rnd in range(max_rounds):
        ca, cb, tied = _short_edges_at(V, F, head, nxt, vmark, verts, short * short,
                                       known if rnd == 0 else none, nv0 if rnd == 0 else 0)
        if tied and rnd == 0 and nv0 > 0:
            # Equally short edges go in the order of the walk: walk every seed.
            ca, cb, tied = _short_edges_at(V, F, head, nxt, vmark, verts, short * short, none, 0)
        first = count
        for i in range(ca.shape[0]):
            a = ca[i]
            b = cb[i]
            if (vmark[a] & _GONE) or (vmark[b] & _GONE):
                continue
            f1, j1, f2, j2 = _edge_faces(F, head, nxt, a, b)
            if f1 < 0 or f2 < 0 or _len2(V, a, b) >= short * short:
                continue
            c = F[f1, (j1 + 2) % 3]
            d = F[f2, (j2 + 2) % 3]
            if c == d:
                continue
            va = _valence(head, nxt, a)
            vb = _valence(head, nxt, b)
            if va + vb - 4 < 3 or _valence(head, nxt, c) < 4 or _valence(head, nxt, d) < 4:
                continue
            if not _link_sound(F, head, nxt, vmark, a, b, c, d):
                continue
            if flat_cos > -1.0:
                rx, ry, rz = cross(V, F[f1, 0], F[f1, 1], F[f1, 2])
                rn = np.sqrt(rx * rx + ry * ry + rz * rz)
                if rn == 0.0:
                    continue
                rx, ry, rz = rx / rn, ry / rn, rz / rn
                if not (_ring_flat(V, F, head, nxt, a, rx, ry, rz, flat_cos)
                        and _ring_flat(V, F, head, nxt, b, rx, ry, rz, flat_cos)):
                    continue
            mx = 0.5 * (V[a, 0] + V[b, 0])
            my = 0.5 * (V[a, 1] + V[b, 1])
            mz = 0.5 * (V[a, 2] + V[b, 2])
            # The cheap length test first: it turns down most of the candidates (an
            # effect stroke's coarsening: more than half), before the ring's normals.
            if not (_new_edges_short(mesh, a, mx, my, mz, tool, band)
                    and _new_edges_short(mesh, b, mx, my, mz, tool, band)):
                continue
            if not (_ring_sound(mesh, a, b, mx, my, mz, cos_min, degenerate_rel)
                    and _ring_sound(mesh, b, a, mx, my, mz, cos_min, degenerate_rel)):
                continue
            if angle_cos < 1.0 and not (_ring_angles_ok(V, F, head, nxt, a, b, mx, my, mz, angle_cos)
                                        and _ring_angles_ok(V, F, head, nxt, b, a, mx, my, mz, angle_cos)):
                continue
            keep = min(a, b)
            gone = max(a, b)
            V[keep, 0] = mx
            V[keep, 1] = my
            V[keep, 2] = mz
            for q in range(3):
                Rr[keep, q] = 0.5 * (Rr[a, q] + Rr[b, q])
            for r in (f1, f2):
                delta -= fvol[r]
                fvol[r] = 0.0
                for q in range(3):
                    _unlink_corner(3 * r + q, head, nxt, prv)
                    F[r, q] = -1
                dead[2 * count + (0 if r == f1 else 1)] = r
            k = head[gone]
            while k >= 0:
                nk = nxt[k]
                f = k // 3
                j = k - 3 * f
                _unlink_corner(k, head, nxt, prv)
                F[f, j] = keep
                _link_corner(F, f, j, head, nxt, prv)
                k = nk
            k = head[keep]
            while k >= 0:
                f = k // 3
                k = nxt[k]
                delta -= fvol[f]
                fvol[f] = face_volume(V, F, f, ox, oy, oz)
                delta += fvol[f]
            vmark[gone] = _GONE
            removed[count] = gone
            merged[count] = keep
            count += 1
        if count == first:
            break
        verts = merged[first:count].copy()
    for k in range(seeds.shape[0]):
        vmark[seeds[k]] &= ~_ACTIVE
    # Compact the faces: each dead row takes the last live row.
    deads = np.sort(dead[:2 * count])
    m = nf
    for i in range(deads.shape[0]):
        dr = deads[i]
        while m > 0 and F[m - 1, 0] < 0:
            m -= 1
        if dr >= m:
            break
        last = m - 1
        for q in range(3):
            _unlink_corner(3 * last + q, head, nxt, prv)
            F[dr, q] = F[last, q]
            F[last, q] = -1
        for q in range(3):
            _link_corner(F, dr, q, head, nxt, prv)
        fvol[dr] = fvol[last]
        fvol[last] = 0.0
        m -= 1
    while m > 0 and F[m - 1, 0] < 0:
        m -= 1
    # Keep the merged vertices that survived, then compact the vertices.
    out = np.empty(count, np.int64)
    t = 0
    for i in range(count):
        if not (vmark[merged[i]] & _GONE):
            out[t] = merged[i]
            t += 1
    out = out[:t]
    gone_sorted = np.sort(removed[:count])
    n = nv
    for i in range(gone_sorted.shape[0]):
        h = gone_sorted[i]
        while n > 0 and (vmark[n - 1] & _GONE):
            n -= 1
        if h >= n:
            break
        last = n - 1
        for q in range(3):
            V[h, q] = V[last, q]
            Rr[h, q] = Rr[last, q]
        k = head[last]
        head[h] = k
        if k >= 0:
            prv[k] = -(h + 1)
        while k >= 0:
            F[k // 3, k % 3] = h
            k = nxt[k]
        head[last] = -1
        vmark[h] = 0
        vmark[last] = _GONE
        for q in range(t):
            if out[q] == last:
                out[q] = h
        n -= 1
    while n > 0 and (vmark[n - 1] & _GONE):
        n -= 1
    for v in range(n, nv):
        vmark[v] = 0
    return n, m, count, out, delta
