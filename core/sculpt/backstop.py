"""The crossing backstop: resolve whatever crossing triangle pairs a frame still leaves (issue 22).

The flow never makes the target cross itself, but its piecewise-linear
image can: a triangle whose corners follow the path lines exactly still
cuts through a sheet the path lines went around.  The remesher keeps such
pairs rare; :func:`resolve_crossings` removes those that are left, exactly,
so that none is left for the user.

What it computes is the *outer surface of the union*: the boundary of the
region where the mesh's winding number is at least 1, the solid the user
sees.  Where a sheet was pushed through another, the two are cut along
their intersection curve and the pieces inside the solid (winding number 2)
or inside out (-1) are dropped.  It does so locally:

1. **Region.**  The faces of the crossing pairs plus ``rings`` vertex rings
   around them.
2. **Exact remesh.**  The region's faces are cut along their intersection
   curves by CGAL in exact arithmetic
   (``igl.copyleft.cgal.remesh_self_intersections``); the new vertices are
   the exact intersection points rounded to doubles.  The region is grown
   first if an intersecting face touches its boundary, so the faces along
   the boundary intersect nothing and the stitch back to the rest of the
   mesh is exact (the boundary's vertices and edges are the input's, bit
   for bit).
3. **Selection.**  The cut faces fall into patches (faces joined across
   edges that are not on an intersection curve).  Each patch is kept where
   the winding number of the whole input mesh just off its front is 0 and
   just off its back at least 1 (libigl's fast winding number, exact
   solid-angle sums where it is not within 0.1 of an integer), at the
   incentre of its widest face.
4. **Check.**  The result must be closed, edge- and vertex-manifold and
   outward (:func:`curlsculpt.core.geometry.mesh.closed_manifold_problems`).
   A vertex where two fans of kept faces meet (a folded fan whose faces
   cross at their shared corner) is split, one copy per fan, each pulled
   ``_PINCH_PULL`` of the way into its fan.  Otherwise the region grows (twice the rings, up to ``tries`` times) and
   the last resort is the self-union of the whole mesh
   (``igl.copyleft.cgal.mesh_boolean(V, F, "union")``).
5. **Slivers.**  Rounding the exact points leaves needles and caps along
   the curves.  A region face with an edge or a height under
   ``sliver_ratio`` times the mesh's median edge, or an angle under
   ``SLIVER_ANGLE_DEG``, loses its shortest edge (a needle: a collapse under
   the link condition, a valence-3 vertex in the way removed first, the
   point of an intersection curve kept) or has its long edge flipped (a
   cap).  Each edit is taken back at once if it makes a crossing
   (:func:`curlsculpt.core.geometry.crossings.find_crossings` of its faces
   against those whose boxes meet theirs).
6. **Volume.**  Cutting changes the enclosed volume (a pushed-through tip
   is removed).  The region's inner vertices are moved along their normals,
   tapered to zero at the region's boundary and at creases, by the amount
   that brings the signed volume (the sum of the tetrahedra of
   ``curlsculpt.core.geometry.kernel_primitives.face_volumes`` about ``origin``)
   back to ``volume``, what it was before the backstop: Newton's method on
   the one unknown, to a relative 1e-14.  Where that makes a crossing the
   crossing faces' vertices are held too and it is tried again.
7. Steps 1-6 run again on any pair the rounding left, up to
   ``BACKSTOP_ROUNDS`` times.

Every vertex the backstop creates or moves has ``source`` -1 in the result;
the others keep their input index and their position to the bit, and the
faces outside the region are the input's, first and in their order.

Rest positions, undo and redo (the decision; docs/remeshing.md, "Crossing
backstop").  This module works on plain arrays and knows no recording.
:meth:`curlsculpt.core.sculpt.session.SculptSession.resolve` runs it and
never touches the recording: a kept vertex keeps its rest position, one the
backstop made or moved gets the rest position that replaying maps to where
it is (``SculptSession.unreplay``: backwards through the recorded frames,
the same path lines with time reversed, then Newton's method on
``replay(r) = p``).  Where the recorded map folds (the zones the crossings
come from, where the remesher's replay fallbacks already left vertices off
the exact surface) a point may have no preimage; that vertex keeps its
best rest position and is listed by ``SculptSession.off_surface``, as the
remesher's fallbacks are.  A rebase of the session (every rest position the
current one, replay from there on) was not taken: the app's fresh session
(redo, a new R or tool) is that rebase already.  Undo restores the snapshot
taken when the stroke began (vertices, faces, rest, frame count) and cuts
the recording back to it; the backstop ran after that snapshot and recorded
no frame, so undo is exact, and redo starts a fresh session on the
resolved shape.

The CGAL module of libigl is GPL: using it makes CurlSculpt
GPL-3.0-or-later (see LICENSE).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from curlsculpt.core.constants import NUMBA_FLAGS
from curlsculpt.core.geometry.kernel_primitives import face_volumes
from curlsculpt.core.geometry.crossings import find_crossings
from curlsculpt.core.geometry.mesh import closed_manifold_problems, vertex_normals

__all__ = ["BackstopResult", "resolve_crossings", "BACKSTOP_RINGS", "BACKSTOP_TRIES", "BACKSTOP_ROUNDS",
           "SLIVER_RATIO", "SLIVER_ANGLE_DEG"]

#: Vertex rings around the crossing pairs' faces that the first region takes.
BACKSTOP_RINGS = 2
#: Regions tried (rings doubling each time) before the whole mesh's self-union.
BACKSTOP_TRIES = 4
#: Passes of remesh, slivers and volume over the pairs that the previous pass left.
BACKSTOP_ROUNDS = 5
#: Edges and triangle heights shorter than this times the mesh's median edge are slivers.
SLIVER_RATIO = 1e-2
#: Triangles of the region with an angle under this (degrees) are slivers too.
SLIVER_ANGLE_DEG = 5.0
#: How far off a face its winding number is sampled, as a fraction of the face's inradius.
_WINDING_OFFSET = 1e-3
#: How far a pinched vertex's copies move towards the mean of their fans' corners.
_PINCH_PULL = 0.05
#: Why a region is left as it is: CGAL's exact predicates find no intersection in it.
_NOT_EXACT = "the exact check finds no intersection among the pairs' faces"
#: ``remesh_self_intersections``' cap on the intersecting pairs it resolves (default 1,000): none.
_NO_CUTOFF = 2 ** 31 - 1


@dataclass(frozen=True)
class BackstopResult:
    """What :func:`resolve_crossings` made.

    Attributes
    ----------
    vertices : (n', 3) float64
    faces : (m', 3) int64
        The resolved mesh: the faces outside the region first, in their
        input order (vertex ids renumbered where vertices were dropped),
        then the region's.
    source : (n',) int64
        For each vertex, the input vertex it is (same position, to the
        bit), or -1 for a vertex the backstop created or moved.
    changed_faces : (c,) int64
        Sorted ids of the faces (into ``faces``) that are not input faces.
    pairs_before : int
        The crossing pairs given.
    pairs_after : int
        Crossing pairs left with a changed face or a face of a region (0
        unless it failed).
    resolved : int
        ``pairs_before - pairs_after`` (at least 0).
    region_faces : int
        Input faces in the region of the last pass (the whole mesh after
        the fallback).
    grown : int
        Times a region had to grow, over all passes.
    whole_mesh : bool
        Whether the whole mesh's self-union was needed.
    rounds : int
        Passes run.
    collapses, flips : int
        Sliver edges collapsed and cap edges flipped.
    volume_before, volume_after : float
        Signed volume (about ``origin``) of the input and of the result.
    offset : float
        The normal offset that put the volume back (scene units, at the
        region's inner vertices; 0 if none was needed).
    manifold : bool
        Whether the result is closed, manifold and outward (it is, unless
        every region and the whole mesh's self-union failed, and then the
        result is the input).
    ok : bool
        Closed, manifold, outward, the volume restored and no pair left.
    message : str
        Empty when ``ok``; else what is wrong.
    """

    vertices: np.ndarray
    faces: np.ndarray
    source: np.ndarray
    changed_faces: np.ndarray
    pairs_before: int
    pairs_after: int
    resolved: int
    region_faces: int
    grown: int
    whole_mesh: bool
    rounds: int
    collapses: int
    flips: int
    volume_before: float
    volume_after: float
    offset: float
    manifold: bool
    ok: bool
    message: str

    @property
    def changed(self) -> bool:
        """Whether the mesh differs from the input."""
        return len(self.changed_faces) > 0 or not np.array_equal(self.source, np.arange(len(self.source)))


# ----------------------------------------------------------------------------------------------------------
# Input checks
# ----------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class BackstopJob:
    """A crossing backstop to run elsewhere (a worker process) on a copy of the mesh: :func:`run_backstop_job`.

    Made by :meth:`curlsculpt.core.sculpt.session.SculptSession.backstop_job`,
    whose :meth:`~curlsculpt.core.sculpt.session.SculptSession.apply_backstop`
    takes the result back.  It pickles: plain arrays and numbers.

    Attributes
    ----------
    vertices : (n, 3) float64
    faces : (m, 3) int64
        A copy of the mesh when the job was made.
    pairs : (p, 2) int64
        Its crossing face pairs (p >= 1).
    volume : float
        The volume to restore (the session's, before the backstop).
    origin : (3,) float64
        Origin of the volume's tetrahedra.
    token : int
        Which of the session's jobs this is (a result is taken back only for the job still open).
    find_pairs : bool
        Whether the job finds the crossing pairs itself, over the whole mesh
        (``pairs`` is then empty): an edit that moved every vertex (an effect)
        leaves no region to check, and the check of a large mesh takes
        seconds, too long for the window's tick (124,722 triangles: 2.0 s).
    """

    vertices: np.ndarray
    faces: np.ndarray
    pairs: np.ndarray
    volume: float
    origin: np.ndarray
    token: int
    find_pairs: bool = False


def run_backstop_job(job: BackstopJob) -> BackstopResult:
    """:func:`resolve_crossings` of ``job``'s mesh and pairs, keeping its volume (a module-level function: it pickles).

    With ``job.find_pairs`` the pairs are those :func:`find_crossings` finds over the whole mesh first
    (none: the mesh comes back unchanged).
    """
    pairs = find_crossings(job.vertices, job.faces) if job.find_pairs else job.pairs
    return resolve_crossings(job.vertices, job.faces, pairs, volume=job.volume, origin=job.origin)


def _check_inputs(vertices, faces, pairs):
    V = np.asarray(vertices)
    if V.ndim != 2 or V.shape[1] != 3 or not (np.issubdtype(V.dtype, np.floating)
                                              or np.issubdtype(V.dtype, np.integer)):
        raise ValueError(f"vertices must be an (n, 3) array of real numbers, got shape {V.shape} dtype {V.dtype}")
    V = np.ascontiguousarray(V, dtype=np.float64)
    if not np.isfinite(V).all():
        bad = int((~np.isfinite(V)).any(axis=1).sum())
        raise ValueError(f"vertices must be finite, got {bad} of {len(V)} with NaN or infinite coordinates")
    F = np.asarray(faces)
    if F.ndim != 2 or F.shape[1] != 3 or not np.issubdtype(F.dtype, np.integer) or len(F) == 0:
        raise ValueError(f"faces must be a non-empty (m, 3) integer array, got shape {F.shape} dtype {F.dtype}")
    F = np.ascontiguousarray(F, dtype=np.int64)
    if F.min() < 0 or F.max() >= len(V):
        raise ValueError(f"faces must index the {len(V)} vertices, got ids from {F.min()} to {F.max()}")
    P = np.asarray(pairs)
    if P.size == 0:
        return V, F, np.empty((0, 2), np.int64)
    if P.ndim != 2 or P.shape[1] != 2 or not np.issubdtype(P.dtype, np.integer):
        raise ValueError(f"pairs must be a (p, 2) integer array of face ids, got shape {P.shape} dtype {P.dtype}")
    P = np.ascontiguousarray(P, dtype=np.int64)
    if P.min() < 0 or P.max() >= len(F):
        raise ValueError(f"pairs must hold face ids in [0, {len(F)}), got ids from {P.min()} to {P.max()}")
    return V, F, P


def _check_count(value, name, least):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < least:
        raise ValueError(f"{name} must be an integer >= {least}, got {value!r}")
    return int(value)


# ----------------------------------------------------------------------------------------------------------
# Small mesh helpers
# ----------------------------------------------------------------------------------------------------------
def _volume(V, F, origin) -> float:
    """Signed volume about ``origin``: the face tetrahedra of the session's books, summed exactly."""
    return math.fsum(face_volumes(V, F, origin))


def _grow(F, mask, rings, n):
    """``mask`` (m,) bool of faces grown by ``rings`` vertex rings."""
    mask = mask.copy()
    for _ in range(rings):
        mark = np.zeros(n, bool)
        mark[F[mask].ravel()] = True
        mask |= mark[F].any(axis=1)
    return mask


def _edge_keys(F, n):
    """Undirected keys (3m,) of the face edges, in corner order (edge j of face f at 3 f + j)."""
    a = F.ravel()
    b = F[:, [1, 2, 0]].ravel()
    return np.minimum(a, b) * np.int64(n) + np.maximum(a, b)


def _fans(F, n, check):
    """Fans of the vertices with ``check`` (n,) bool: (fid (k,), label (3 k,)).

    ``fid`` are the faces with such a vertex and ``label[3 i + j]`` the fan
    of corner j of face ``fid[i]``: corners of one vertex with one label are
    joined through the faces' shared edges.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    fid = np.flatnonzero(check[F].any(axis=1))
    sub = F[fid]
    m = len(sub)
    if m == 0:
        return fid, np.empty(0, np.int64)
    # Half-edge c = 3 i + j runs sub[i, j] -> sub[i, j + 1]; its twin joins
    # the corners at both of its ends to the twin's.
    tail = sub.ravel()
    head = sub[:, [1, 2, 0]].ravel()
    key = tail * np.int64(n) + head
    twin_key = head * np.int64(n) + tail
    order = np.argsort(key)
    pos = np.minimum(np.searchsorted(key[order], twin_key), len(key) - 1)
    h = np.flatnonzero(key[order[pos]] == twin_key)
    t = order[pos[h]]
    corner = np.arange(3 * m)
    nxt = 3 * (corner // 3) + (corner % 3 + 1) % 3
    rows = np.concatenate([h, nxt[h]])
    cols = np.concatenate([nxt[t], t])
    g = coo_matrix((np.ones(len(rows), np.int8), (rows, cols)), shape=(3 * m, 3 * m))
    return fid, connected_components(g, directed=False)[1]


def _pinches(F, n, check):
    """Vertices (k,) with ``check`` where two or more fans of faces meet (a pinch)."""
    fid, label = _fans(F, n, check)
    if len(fid) == 0:
        return np.empty(0, np.int64)
    v = F[fid].ravel()
    pairs = np.unique(np.stack([v, label], axis=1), axis=0)
    fans = np.bincount(pairs[:, 0], minlength=n)
    return np.flatnonzero(check & (fans > 1))


def _split_pinches(V, F, source, movable):
    """Give each fan of a pinched movable vertex its own vertex, pulled into its fan.

    Where the union's outer surface touches itself at a point (a folded fan
    whose faces cross each other at their shared corner), the vertex there
    is split, one copy per fan, and each copy moves ``_PINCH_PULL`` of the
    way to the mean of its fan's other corners, so the sheets part.
    Returns (V, F, source, movable, splits).
    """
    bad = _pinches(F, len(V), movable)
    if len(bad) == 0:
        return V, F, source, movable, 0
    is_bad = np.zeros(len(V), bool)
    is_bad[bad] = True
    fid, label = _fans(F, len(V), is_bad)
    F = F.copy()
    sub = F[fid]
    nv = len(V)
    V0 = V                                  # positions before any copy moves
    copy_of: list[int] = []                 # the vertex each copy was split off
    pulled_at: dict[int, np.ndarray] = {}
    for v in bad:
        corners = np.flatnonzero(sub.ravel() == v)
        for k, fan in enumerate(np.unique(label[corners])):
            mine = corners[label[corners] == fan]
            rows = fid[mine // 3]
            ring = np.unique(F[rows].ravel())
            ring = ring[ring != v]
            ring = np.where(ring < nv, ring, np.array(copy_of + [0], np.int64)[np.maximum(ring - nv, 0)])
            target = v if k == 0 else nv + len(copy_of)
            pulled_at[int(target)] = V0[v] + _PINCH_PULL * (V0[ring].mean(axis=0) - V0[v])
            if k:                                   # the first fan keeps the vertex, the others get copies
                F[rows, mine % 3] = target
                copy_of.append(int(v))
    V = np.concatenate([V0, V0[np.array(copy_of, np.int64)]]) if copy_of else V0.copy()
    for t, p in pulled_at.items():
        V[t] = p
    source = np.concatenate([source, np.full(len(copy_of), -1, np.int64)])
    source[bad] = -1
    movable = np.concatenate([movable, np.ones(len(copy_of), bool)])
    return V, F, source, movable, len(bad)


def _problems(V, F, check):
    problems = closed_manifold_problems(V, F)
    if not problems and len(_pinches(F, len(V), check)):
        problems.append("a vertex of the region is non-manifold (two fans of faces meet there)")
    return problems


@nb.njit(**NUMBA_FLAGS)
def _boxes_meeting(faces, lo, hi, alive, qlo, qhi, pad):
    """Ids (k,) of ``faces`` (alive) whose boxes ``lo``, ``hi`` (f, 3) meet the box ``qlo``, ``qhi`` grown by ``pad``."""
    out = np.empty(len(faces), np.int64)
    k = 0
    for i in range(len(faces)):
        f = faces[i]
        if not alive[f]:
            continue
        if (lo[i, 0] <= qhi[0] + pad and lo[i, 1] <= qhi[1] + pad and lo[i, 2] <= qhi[2] + pad
                and hi[i, 0] >= qlo[0] - pad and hi[i, 1] >= qlo[1] - pad and hi[i, 2] >= qlo[2] - pad):
            out[k] = f
            k += 1
    return out[:k]


def _face_mask(m, pairs):
    mask = np.zeros(m, bool)
    mask[np.asarray(pairs).ravel()] = True
    return mask


def _inner(F, region, n):
    """(n,) bool: vertices of the ``region`` faces that no other face uses."""
    inside = np.zeros(n, bool)
    inside[F[region].ravel()] = True
    outside = np.zeros(n, bool)
    outside[F[~region].ravel()] = True
    return inside & ~outside


def _compact(V, F, source, movable):
    """Drop unreferenced vertices: (V, F, source, movable) renumbered."""
    used = np.zeros(len(V), bool)
    used[F.ravel()] = True
    if used.all():
        return V, F, source, movable
    new = np.cumsum(used) - 1
    return V[used], new[F], source[used], movable[used]


# ----------------------------------------------------------------------------------------------------------
# Winding numbers
# ----------------------------------------------------------------------------------------------------------
def _winding(V, F, Q, near=None):
    """Integer winding numbers (q,) of the mesh V, F at points ``Q`` (q, 3).

    The faces ``near`` (a face mask; default all) are summed exactly
    (``igl.winding_number``, solid angles), the others by libigl's fast
    winding number, whose far field is accurate there (the points are off
    those faces by at least a ring of the region).  Where the sum is not
    within 0.1 of an integer, it is redone exactly over every face.
    """
    import igl
    if len(Q) == 0:
        return np.empty(0, np.int64)
    Q = np.ascontiguousarray(Q)
    if near is None or near.all():
        w = np.asarray(igl.winding_number(V, F, Q), dtype=np.float64)
    else:
        w = np.asarray(igl.winding_number(V, np.ascontiguousarray(F[near]), Q), dtype=np.float64)
        w += np.asarray(igl.fast_winding_number(V, np.ascontiguousarray(F[~near]), Q), dtype=np.float64)
    unclear = ~(np.abs(w - np.round(w)) < 0.1)
    if unclear.any():
        w[unclear] = np.asarray(igl.winding_number(V, F, np.ascontiguousarray(Q[unclear])))
    return np.round(w).astype(np.int64)


def _incircle(P):
    """Incentres (k, 3), inradii (k,) and unit normals (k, 3) of triangles ``P`` (k, 3, 3)."""
    a = np.linalg.norm(P[:, 1] - P[:, 2], axis=1)
    b = np.linalg.norm(P[:, 2] - P[:, 0], axis=1)
    c = np.linalg.norm(P[:, 0] - P[:, 1], axis=1)
    s = a + b + c
    cross = np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0])
    area2 = np.linalg.norm(cross, axis=1)
    safe = np.where(s > 0, s, 1.0)
    centre = (a[:, None] * P[:, 0] + b[:, None] * P[:, 1] + c[:, None] * P[:, 2]) / safe[:, None]
    radius = np.where(s > 0, area2 / safe, 0.0)
    normal = cross / np.where(area2 > 0, area2, 1.0)[:, None]
    return centre, radius, normal


def _patches(FF, nv):
    """Patch label (k,) of faces ``FF`` joined across edges that exactly two of them share."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    k = len(FF)
    key = _edge_keys(FF, nv)
    order = np.argsort(key, kind="stable")
    sk = key[order]
    start = np.flatnonzero(np.r_[True, sk[1:] != sk[:-1]])
    count = np.diff(np.r_[start, len(sk)])
    two = start[count == 2]
    f0, f1 = order[two] // 3, order[two + 1] // 3
    g = coo_matrix((np.ones(len(f0), np.int8), (f0, f1)), shape=(k, k))
    return connected_components(g, directed=False)[1]


def _select_outer(V, F, VV, FF, near):
    """(k,) bool: faces ``FF`` on ``VV`` (a cut region of mesh V, F) that bound the union {w >= 1}.

    Each patch is sampled at the incentre of its widest face, a
    thousandth of its inradius off both sides; where the two winding
    numbers do not differ by one (the offset crossed another sheet, or the
    face is flat to rounding) the next widest faces of the patch are tried,
    then offsets a thousand times smaller.  A patch with no clean sample is
    dropped (the manifold check then grows the region).  ``near`` (m,) bool
    marks the input faces summed exactly (the region's).
    """
    label = _patches(FF, len(VV))
    centre, radius, normal = _incircle(VV[FF])
    scale = max(1.0, float(np.abs(VV).max()))
    order = np.lexsort((-radius, label))
    lab = label[order]
    start = np.flatnonzero(np.r_[True, lab[1:] != lab[:-1]])
    count = np.diff(np.r_[start, len(order)])
    decided = np.zeros(len(start), bool)
    keep_patch = np.zeros(label.max() + 1, bool)
    for rank in range(3):
        for offset in (_WINDING_OFFSET, 1e-3 * _WINDING_OFFSET):
            todo = np.flatnonzero(~decided & (count > rank))
            if len(todo) == 0:
                break
            f = order[start[todo] + rank]
            eps = offset * radius[f]
            good = eps > 1e-13 * scale
            todo, f, eps = todo[good], f[good], eps[good]
            if len(todo) == 0:
                continue
            w = _winding(V, F, np.concatenate([centre[f] + eps[:, None] * normal[f],
                                               centre[f] - eps[:, None] * normal[f]]), near)
            w_out, w_in = w[:len(f)], w[len(f):]
            clean = w_in - w_out == 1
            decided[todo[clean]] = True
            keep_patch[label[f[clean]]] = w_out[clean] == 0
    return keep_patch[label]


# ----------------------------------------------------------------------------------------------------------
# One region
# ----------------------------------------------------------------------------------------------------------
def _local_union(V, F, region):
    """The union's outer surface with only the faces ``region`` (m,) bool cut and selected.

    Returns (V', F', source (n',), movable (n',) bool, note): ``source`` the
    input vertex (or -1 for a new one), ``movable`` the region's inner
    vertices; or None and why when an intersecting face touches the
    region's boundary (grow it).
    """
    import igl.copyleft.cgal as cgal
    n = len(V)
    fid = np.flatnonzero(region)
    rest_f = np.flatnonzero(~region)
    used = np.unique(F[fid])
    outside = np.zeros(n, bool)
    outside[F[rest_f].ravel()] = True
    loc = np.full(n, -1, np.int64)
    loc[used] = np.arange(len(used))
    VV, FF, IF, _, IM = cgal.remesh_self_intersections(V[used], loc[F[fid]], cutoff=_NO_CUTOFF)
    IF = np.asarray(IF, np.int64).reshape(-1, 2)
    if len(IF) == 0:
        return None, _NOT_EXACT
    cut = np.unique(IF)
    if outside[used[loc[F[fid]][cut]]].any():
        return None, "an intersecting face touches the region's boundary"
    FF = np.asarray(IM, np.int64)[FF]
    FF = FF[(FF[:, 0] != FF[:, 1]) & (FF[:, 1] != FF[:, 2]) & (FF[:, 2] != FF[:, 0])]
    keep = _select_outer(V, F, VV, FF, region)
    kept = FF[keep]
    nl = len(used)
    new_local = np.unique(kept[kept >= nl])
    gid = np.full(len(VV), -1, np.int64)
    gid[:nl] = used
    gid[new_local] = n + np.arange(len(new_local))
    V2 = np.concatenate([V, VV[new_local]])
    F2 = np.concatenate([F[rest_f], gid[kept]])
    source = np.concatenate([np.arange(n), np.full(len(new_local), -1, np.int64)])
    movable = np.zeros(len(V2), bool)
    movable[used] = ~outside[used]
    movable[n:] = True
    V2, F2, source, movable = _compact(V2, F2, source, movable)
    return _split_pinches(V2, F2, source, movable)[:4], ""


def _whole_union(V, F, rings):
    """The whole mesh's self-union (libigl, CGAL): (V', F', source, movable).

    ``movable`` are the inner vertices of the faces it changed grown by ``rings``.
    """
    import igl.copyleft.cgal as cgal
    VV, FF, _ = cgal.mesh_boolean(V, F, np.empty((0, 3)), np.empty((0, 3), np.int64), "union")
    VV = np.ascontiguousarray(VV, np.float64)
    FF = np.ascontiguousarray(FF, np.int64)
    # Output vertices at an input vertex's exact position are that vertex.
    both = np.concatenate([V, VV])
    _, first, inverse = np.unique(both, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    at = first[inverse[len(V):]]
    source = np.where(at < len(V), at, -1).astype(np.int64)
    # The region: the faces that are not input faces, and rings around them.
    region = _grow(FF, ~_same_faces(FF, source, F), rings, len(VV))
    return _split_pinches(VV, FF, source, _inner(FF, region, len(VV)))[:4]


def _same_faces(F2, source, F):
    """(m',) bool: faces of F2 (on vertices with ``source``) that are faces of F (same orientation)."""
    def canon(T):
        r = np.argmin(T, axis=1)
        idx = (r[:, None] + np.arange(3)[None, :]) % 3
        return np.take_along_axis(T, idx, axis=1)
    T = source[F2]
    ok = (T >= 0).all(axis=1)
    a = canon(F)
    b = canon(np.where(ok[:, None], T, 0))
    n = np.int64(max(int(F.max()), int(b.max()) if len(b) else 0) + 1)
    ka = (a[:, 0] * n + a[:, 1]) * n + a[:, 2]
    kb = (b[:, 0] * n + b[:, 1]) * n + b[:, 2]
    return ok & np.isin(kb, ka)


def _union(V, F, pairs, rings, tries, whole_ok):
    """The union's outer surface around ``pairs``: the region grown until it is clean, else the whole mesh.

    Returns ((V', F', source, movable), region faces, grown, whole, message).
    """
    n, m = len(V), len(F)
    seed = np.zeros(m, bool)
    seed[pairs.ravel()] = True
    note = ""
    for k in range(tries):
        region = _grow(F, seed, rings * 2 ** k, n)
        if region.all():
            break
        got, note = _local_union(V, F, region)
        if got is None:
            if note == _NOT_EXACT:
                return None, int(region.sum()), k, False, note
            continue
        problems = _problems(got[0], got[1], got[3])
        if not problems:
            return got, int(region.sum()), k, False, ""
        note = "; ".join(problems)
    if not whole_ok:
        return None, m, tries, False, note
    got = _whole_union(V, F, rings)
    problems = _problems(got[0], got[1], got[3])
    if problems:
        return None, m, tries, True, "the whole mesh's self-union: " + "; ".join(problems)
    return got, m, tries, True, ""


# ----------------------------------------------------------------------------------------------------------
# Slivers
# ----------------------------------------------------------------------------------------------------------
class _Patch:
    """The region's faces, edited in place by edge collapses, flips and valence-3 removals.

    Each edit writes a journal, so that one that makes a crossing can be
    taken back (:meth:`rollback`).  Plain Python: the region holds tens to
    a few thousand faces.
    """

    def __init__(self, V, F, source, movable):
        self.V = V.copy()
        self.F = F.copy()
        self.source = source.copy()
        self.movable = movable
        self.alive = np.ones(len(F), bool)
        self.region = movable[F].any(axis=1)
        keys = np.zeros(len(V), bool)
        keys[F[self.region].ravel()] = True
        self.vf: dict[int, set] = {int(v): set() for v in np.flatnonzero(keys)}
        for f in np.flatnonzero(keys[F].any(axis=1)):
            for v in F[f]:
                if keys[v]:
                    self.vf[int(v)].add(int(f))
        self.touched: set = set()
        self.journal: list = []

    # The journal: every write goes through these.
    def _set_face(self, f, row):
        self.journal.append(("F", f, self.F[f].copy()))
        self.F[f] = row

    def _kill(self, f):
        self.journal.append(("alive", f, True))
        self.alive[f] = False

    def _set_vertex(self, v, pos):
        self.journal.append(("V", v, self.V[v].copy(), self.source[v]))
        self.V[v] = pos
        self.source[v] = -1

    def _save_vf(self, v):
        self.journal.append(("vf", v, set(self.vf[v]) if v in self.vf else None))

    def begin(self):
        self.journal = []
        self._touched_before = set(self.touched)

    def rollback(self):
        for entry in reversed(self.journal):
            kind, key = entry[0], entry[1]
            if kind == "F":
                self.F[key] = entry[2]
            elif kind == "alive":
                self.alive[key] = True
            elif kind == "V":
                self.V[key], self.source[key] = entry[2], entry[3]
            elif entry[2] is None:
                self.vf.pop(key, None)
            else:
                self.vf[key] = entry[2]
        self.journal = []
        self.touched = self._touched_before

    def edited_faces(self):
        faces = {e[1] for e in self.journal if e[0] == "F"}
        for e in self.journal:
            if e[0] == "V":
                faces |= self.vf.get(e[1], set())
        return np.array(sorted(f for f in faces if self.alive[f]), dtype=np.int64)

    # Edits.
    def ring(self, v):
        return {int(u) for f in self.vf[v] for u in self.F[f]} - {v}

    def normal(self, f, at=None):
        """Face f's area vector (twice the area, outwards), with the vertices in ``at`` moved there."""
        a, b, c = (at[v] if at is not None and v in at else self.V[v] for v in (int(u) for u in self.F[f]))
        ux, uy, uz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
        vx, vy, vz = c[0] - a[0], c[1] - a[1], c[2] - a[2]
        return np.array([uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx])

    def collapse(self, a, b, depth=0):
        """Collapse edge (a, b) into one vertex; False where that is not safe."""
        mv = self.movable
        if not (mv[a] or mv[b]) or a not in self.vf or b not in self.vf:
            return False
        both = self.vf[a] & self.vf[b]
        if len(both) != 2:
            return False
        opposite = {int(u) for f in both for u in self.F[f]} - {a, b}
        extra = (self.ring(a) & self.ring(b)) - opposite
        if extra and depth == 0 and all(self.remove_valence3(x) for x in extra):
            return self.collapse(a, b, 1)           # a valence-3 vertex was in the way
        if extra or any(len(self.ring(o)) < 4 for o in opposite):
            return False
        if not mv[a]:
            keep, gone, pos = a, b, self.V[a]
        elif not mv[b]:
            keep, gone, pos = b, a, self.V[b]
        elif (self.source[a] < 0) != (self.source[b] < 0):     # keep the point of an intersection curve
            keep, gone = (a, b) if self.source[a] < 0 else (b, a)
            pos = self.V[keep]
        else:
            keep, gone, pos = a, b, 0.5 * (self.V[a] + self.V[b])
        at = {a: pos, b: pos}
        for f in (self.vf[a] | self.vf[b]) - both:
            old, new = self.normal(f), self.normal(f, at)
            if not np.dot(old, new) > 0.0:
                return False
        for v in {a, b} | opposite:
            self._save_vf(v)
        for f in both:
            self._kill(f)
            for u in self.F[f]:
                self.vf.get(int(u), set()).discard(f)
        for f in self.vf[gone]:
            row = self.F[f].copy()
            row[row == gone] = keep
            self._set_face(f, row)
            self.vf[keep].add(f)
        del self.vf[gone]
        if not np.array_equal(pos, self.V[keep]):
            self._set_vertex(keep, pos.copy())
        self.touched |= {keep} | opposite
        return True

    def remove_valence3(self, x):
        """Replace the three faces around vertex ``x`` by one (its ring); False where that is not safe."""
        if not self.movable[x] or x not in self.vf or len(self.vf[x]) != 3:
            return False
        fs = sorted(self.vf[x])
        nxt = {}
        for f in fs:
            row = [int(u) for u in self.F[f]]
            k = row.index(x)
            nxt[row[(k + 1) % 3]] = row[(k + 2) % 3]
        if len(nxt) != 3:
            return False
        a = next(iter(nxt))
        b = nxt[a]
        c = nxt.get(b, -1)
        if nxt.get(c, -1) != a or any(u not in self.vf for u in (a, b, c)):
            return False
        if (self.vf[a] & self.vf[b] & self.vf[c]) - set(fs):
            return False                     # the ring is a face already
        if any(len(self.ring(u)) < 4 for u in (a, b, c)):
            return False
        q = self.V[[a, b, c]]
        new = np.cross(q[1] - q[0], q[2] - q[0])
        if not np.dot(new, sum(self.normal(f) for f in fs)) > 0:
            return False
        for v in (a, b, c, x):
            self._save_vf(v)
        keep, *gone = fs
        self._set_face(keep, (a, b, c))
        for f in gone:
            self._kill(f)
            for u in self.F[f]:
                self.vf.get(int(u), set()).discard(f)
        for u in (a, b, c):
            self.vf[u].add(keep)
        del self.vf[x]
        self.touched |= {a, b, c}
        return True

    def flip(self, t, j):
        """Flip the edge opposite corner j of face t; False where that is not safe."""
        F = self.F
        a, b, c = int(F[t, j]), int(F[t, (j + 1) % 3]), int(F[t, (j + 2) % 3])
        if any(u not in self.vf for u in (a, b, c)):
            return False
        other = (self.vf[b] & self.vf[c]) - {t}
        if len(other) != 1:
            return False
        g = other.pop()
        if not self.region[g]:
            return False
        d = [int(u) for u in F[g] if u != b and u != c][0]
        if d == a or d not in self.vf or d in self.ring(a):
            return False
        ng = self.normal(g)
        for tri in ((a, b, d), (a, d, c)):
            q = self.V[list(tri)]
            nt = np.cross(q[1] - q[0], q[2] - q[0])
            if not np.dot(nt, ng) > 0.5 * np.linalg.norm(nt) * np.linalg.norm(ng):
                return False
        for v in (a, b, c, d):
            self._save_vf(v)
        self._set_face(t, (a, b, d))
        self._set_face(g, (a, d, c))
        self.vf[c].discard(t)
        self.vf[b].discard(g)
        self.vf[a].add(g)
        self.vf[d].add(t)
        self.touched |= {a, b, c, d}
        return True


def _clean_slivers(V, F, source, movable, tol, angle_deg=SLIVER_ANGLE_DEG, passes=4, tolerated=False):
    """Collapse needles' short edges and flip caps' long edges among the region's faces.

    A sliver is a region face (one with a movable vertex) with an edge or a
    height under ``tol`` or an angle under ``angle_deg``; a needle (its
    shortest edge under ``tol`` or under 0.3 of the next) loses its shortest
    edge, a cap has its longest edge flipped.  Each edit is taken back if it makes a
    crossing (checked at once against the faces near the region), a pass
    is taken back if it leaves the mesh not manifold.  With ``tolerated``
    the crossing pairs already there are the faces to take out first and
    an edit is taken back only for a pair that was not there.  Returns (V,
    F, source, movable, collapses, flips).
    """
    collapses = flips = 0
    for _ in range(passes):
        region = np.flatnonzero(movable[F].any(axis=1))
        if len(region) == 0:
            break
        P = V[F[region]]
        e = np.stack([np.linalg.norm(P[:, (j + 2) % 3] - P[:, (j + 1) % 3], axis=1) for j in range(3)], axis=1)
        area2 = np.linalg.norm(np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]), axis=1)
        es = np.sort(e, axis=1)
        height = area2 / np.maximum(es[:, 2], 1e-300)
        sine = area2 / np.maximum(es[:, 1] * es[:, 2], 1e-300)        # of the smallest angle
        bad = (es[:, 0] < tol) | (height < tol) | (sine < np.sin(np.radians(angle_deg)))
        allowed = set()
        if tolerated:
            there = _crossings_near(V, F, movable)
            allowed = {(int(a), int(b)) for a, b in there}
            flagged = np.zeros(len(F), bool)
            flagged[there.ravel()] = True
            bad |= flagged[region]
            sine = np.where(flagged[region], -1.0, sine)             # those first
        if not bad.any():
            break
        # The faces whose boxes meet the region's: only they can cross an edit's faces.
        lo, hi = P.reshape(-1, 3).min(axis=0), P.reshape(-1, 3).max(axis=0)
        pad = 1e-6 * float(np.max(hi - lo))
        Q = V[F]
        near_all = np.flatnonzero(((Q.min(axis=1) <= hi + pad) & (Q.max(axis=1) >= lo - pad)).all(axis=1))
        flo, fhi = Q[near_all].min(axis=1), Q[near_all].max(axis=1)
        patch = _Patch(V, F, source, movable)
        c0 = f0 = 0
        for k in np.flatnonzero(bad)[np.argsort(sine[bad])]:
            t = int(region[k])
            if not patch.alive[t] or patch.touched & {int(u) for u in patch.F[t]}:
                continue
            patch.begin()
            j = int(np.argmin(e[k]))      # the corner opposite the shortest edge
            needle = es[k, 0] < tol or es[k, 0] < 0.3 * es[k, 1]
            if needle:
                done = patch.collapse(int(patch.F[t, (j + 1) % 3]), int(patch.F[t, (j + 2) % 3]))
            else:
                done = patch.flip(t, int(np.argmax(e[k])))
            if not done:
                patch.rollback()
                continue
            query = patch.edited_faces()
            if len(query):
                q = patch.V[patch.F[query]]
                qlo, qhi = q.min(axis=(0, 1)), q.max(axis=(0, 1))
                pad = 1e-9 * float(np.max(qhi - qlo)) + 1e-300
                near = _boxes_meeting(near_all, flo, fhi, patch.alive, qlo, qhi, pad)
                found = find_crossings(patch.V, patch.F, query, near)
                if any((int(a), int(b)) not in allowed for a, b in found):
                    patch.rollback()
                    continue
                at = np.searchsorted(near_all, query)
                hit = (at < len(near_all)) & (near_all[np.minimum(at, len(near_all) - 1)] == query)
                flo[at[hit]], fhi[at[hit]] = q[hit].min(axis=1), q[hit].max(axis=1)
            if needle:
                c0 += 1
            else:
                f0 += 1
        if c0 + f0 == 0:
            break
        V2, F2, src2, mov2 = _compact(patch.V, patch.F[patch.alive], patch.source, movable)
        if _problems(V2, F2, mov2):
            break
        V, F, source, movable = V2, F2, src2, mov2
        collapses += c0
        flips += f0
    return V, F, source, movable, collapses, flips


def _smooth_apart(V, F, source, movable, pairs):
    """Part ``pairs`` that libigl's tolerances count as crossing and exact predicates do not.

    For each pair, the movable corners of its two faces (all of them, then
    each alone) take a Laplacian step towards the mean of their neighbours
    (weights 0.5, 0.1, 0.01, then -0.1: away): the first step that takes
    the pair away and adds no pair is kept.  Returns (V, source, pairs left).
    """
    known = {(int(a), int(b)) for a, b in pairs}
    ring_sum = np.zeros((len(V), 3))
    ring_n = np.zeros(len(V))
    for j in range(3):
        for k in (1, 2):
            np.add.at(ring_sum, F[:, j], V[F[:, (j + k) % 3]])
            np.add.at(ring_n, F[:, j], 1.0)
    V = V.copy()
    source = source.copy()
    for pair in sorted(known):
        if pair not in known:
            continue
        corners = np.unique(F[list(pair)].ravel())
        corners = corners[movable[corners]]
        done = False
        for sub in [corners] + [corners[k:k + 1] for k in range(len(corners))]:
            for weight in (0.5, 0.1, 0.01, -0.1):
                if len(sub) == 0:
                    continue
                W = V.copy()
                W[sub] += weight * (ring_sum[sub] / ring_n[sub, None] - V[sub])
                now = {(int(a), int(b)) for a, b in _crossings_near(W, F, movable)}
                if pair not in now and now <= known:
                    V, known, done = W, now, True
                    source[sub] = -1
                    break
            if done:
                break
    return V, source, known


# ----------------------------------------------------------------------------------------------------------
# Volume
# ----------------------------------------------------------------------------------------------------------
def _taper(F, movable, n, width=2):
    """(n,) weights: 0 off the movable set, 1 from ``width`` edges inside it, linear between."""
    from scipy.sparse import coo_matrix
    a = F.ravel()
    b = F[:, [1, 2, 0]].ravel()
    g = coo_matrix((np.ones(2 * len(a), np.int32), (np.r_[a, b], np.r_[b, a])), shape=(n, n)).tocsr()
    dist = np.where(movable, np.inf, 0.0)
    frontier = ~movable
    for step in range(1, width + 1):
        reach = (g @ frontier.astype(np.int32)) > 0
        new = reach & np.isinf(dist)
        dist[new] = step
        frontier = new
    dist[np.isinf(dist)] = width
    return np.where(movable, np.minimum(dist, width) / width, 0.0)


def _creases(V, F, movable, cos_limit):
    """(n,) bool: movable vertices with a face turned more than the angle of ``cos_limit`` from their normal."""
    normal = vertex_normals(V, F)
    near = np.flatnonzero(movable[F].any(axis=1))
    P = V[F[near]]
    fn = np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0])
    fn /= np.maximum(np.linalg.norm(fn, axis=1), 1e-300)[:, None]
    worst = np.full(len(V), 1.0)
    for j in range(3):
        v = F[near, j]
        np.minimum.at(worst, v, np.einsum("ij,ij->i", fn, normal[v]))
    return movable & (worst < cos_limit)


def _offset_to_volume(V, F, idx, direction, target, origin):
    """Newton's method for the offset ``delta`` along ``direction`` (k, 3) at ``idx`` that gives ``target``."""
    near = np.flatnonzero(np.isin(F, idx).any(axis=1))
    Fn = F[near]
    delta = 0.0
    W = V
    for _ in range(12):
        W = V.copy()
        W[idx] += delta * direction
        err = _volume(W, F, origin) - target
        if abs(err) <= 1e-14 * abs(target):
            return W, delta, True
        # dV/dx_i is a third of the area vectors of i's faces.
        P = W[Fn]
        area = 0.5 * np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0])
        grad = np.zeros_like(W)
        for j in range(3):
            np.add.at(grad, Fn[:, j], area / 3.0)
        slope = float(np.einsum("ij,ij->", grad[idx], direction))
        if not slope != 0.0:
            break
        delta -= err / slope
    return W, delta, abs(_volume(W, F, origin) - target) <= 1e-12 * abs(target)


def _restore_volume(V, F, movable, target, origin, attempts=6, widen=2):
    """Move the movable vertices along their normals until the volume is ``target``.

    The offset tapers from 0 at the fixed vertices (the region's boundary)
    and at creases (an intersection curve, a pinch: where a face turns more
    than 45 degrees from the vertex normal) to 1 two edges in.  Where the
    move makes a crossing (one that was not there before it: a pair the
    rounding left is the next pass's), the vertices of the crossing faces
    are held fixed too and it is tried again; after ``attempts`` tries the
    movable set widens by 4 rings (up to ``widen`` times: a smaller offset
    over more vertices).  Returns (V, offset, ok, movable used).
    """
    if abs(_volume(V, F, origin) - target) <= 1e-14 * abs(target):
        return V, 0.0, True, movable
    normal = vertex_normals(V, F)
    region = movable[F].all(axis=1)
    for _ in range(widen + 1):
        free = movable & ~_creases(V, F, movable, np.cos(np.radians(45.0)))
        there = {(int(a), int(b)) for a, b in _crossings_near(V, F, movable)}
        for _ in range(attempts):
            phi = _taper(F, free, len(V))
            idx = np.flatnonzero(phi > 0)
            if len(idx) == 0:
                break
            W, delta, ok = _offset_to_volume(V, F, idx, normal[idx] * phi[idx, None], target, origin)
            if not ok:
                break
            q = np.array([pq for pq in _crossings_near(W, F, movable).tolist() if tuple(pq) not in there],
                         np.int64).reshape(-1, 2)
            if len(q) == 0:
                return W, delta, True, movable
            free[F[q].ravel()] = False
        region = _grow(F, region | movable[F].any(axis=1), 4, len(V))
        movable = _inner(F, region, len(V))
    return V, 0.0, False, movable


# ----------------------------------------------------------------------------------------------------------
# The backstop
# ----------------------------------------------------------------------------------------------------------
def resolve_crossings(vertices, faces, pairs, rings: int = BACKSTOP_RINGS, tries: int = BACKSTOP_TRIES,
                      sliver_ratio: float = SLIVER_RATIO, volume: float | None = None, origin=None,
                      whole_mesh: bool = True) -> BackstopResult:
    """Resolve crossing triangle pairs exactly, on the region around them: the outer surface of the union.

    Parameters
    ----------
    vertices : (n, 3) float64
    faces : (m, 3) int64
        A closed, manifold, outward-oriented mesh, crossing itself in ``pairs``.
    pairs : (p, 2) int
        Crossing face pairs (e.g. from
        :func:`curlsculpt.core.geometry.crossings.find_crossings`); every
        crossing of the faces near them must be among them.  Empty: the
        mesh comes back unchanged.
    rings : int, >= 1
        Vertex rings around the pairs' faces in the first region.
    tries : int, >= 1
        Regions tried, the rings doubling each time, before the whole
        mesh's self-union.
    sliver_ratio : float, in [0, 0.5)
        Edges and heights shorter than this times the mesh's median edge
        length are slivers to clean (0: only the angle criterion).
    volume : float, optional
        The volume to restore (default: the input's, about ``origin``).
    origin : (3,) float64, optional
        Origin of the volume's tetrahedra (default: the vertices' mean); the
        session passes its mesh's.
    whole_mesh : bool
        Whether the whole mesh's self-union may be the last resort.

    Returns
    -------
    BackstopResult

    Raises
    ------
    ValueError
        On arrays of the wrong shape or type, non-finite vertices, ids out
        of range, or bad parameters; the message quotes what was given.
    """
    V, F, P = _check_inputs(vertices, faces, pairs)
    rings = _check_count(rings, "rings", 1)
    tries = _check_count(tries, "tries", 1)
    try:
        sliver_ratio = float(sliver_ratio)
    except (TypeError, ValueError):
        raise ValueError(f"sliver_ratio must be a number in [0, 0.5), got {sliver_ratio!r}") from None
    if not (0.0 <= sliver_ratio < 0.5):
        raise ValueError(f"sliver_ratio must be a number in [0, 0.5), got {sliver_ratio!r}")
    if origin is None:
        origin = V.mean(axis=0)
    origin = np.asarray(origin, dtype=np.float64)
    if origin.shape != (3,) or not np.isfinite(origin).all():
        raise ValueError(f"origin must be a finite (3,) point, got {origin!r}")
    origin = np.ascontiguousarray(origin)
    v0 = _volume(V, F, origin)
    if volume is not None:
        if not (isinstance(volume, (int, float, np.integer, np.floating)) and np.isfinite(volume)):
            raise ValueError(f"volume must be a finite number or None, got {volume!r}")
        target = float(volume)
    else:
        target = v0
    n, m = len(V), len(F)
    if len(P) == 0:
        return BackstopResult(V.copy(), F.copy(), np.arange(n, dtype=np.int64), np.empty(0, np.int64), 0, 0, 0,
                              0, 0, False, 0, 0, 0, v0, v0, 0.0, True, True, "")
    pairs_before = len(np.unique(np.sort(P, axis=1), axis=0))
    cur_V, cur_F, cur_src = V, F, np.arange(n, dtype=np.int64)
    pending = P
    grown = collapses = flips = rounds = region_faces = 0
    used_whole = False
    offset = 0.0
    message = ""
    zone_in = np.zeros(n, bool)       # input vertices in some pass's region
    # The sliver length: a fraction of the mesh's median edge (the pairs' own faces can be far finer
    # than the mesh's when an earlier resolution's rounding left them).
    tol = sliver_ratio * float(np.median(np.linalg.norm(V[F] - V[np.roll(F, 1, axis=1)], axis=2)))
    for _ in range(BACKSTOP_ROUNDS):
        rounds += 1
        got, region_faces, g, whole, note = _union(cur_V, cur_F, pending, rings, tries, whole_mesh)
        grown += g
        used_whole |= whole
        tolerated = False
        if got is None and note == _NOT_EXACT:
            # Pairs that libigl's tolerances count and exact predicates do not: slivers
            # folded onto each other.  The clean-up below takes them out.
            region = _grow(cur_F, _face_mask(len(cur_F), pending), rings, len(cur_V))
            got, tolerated = (cur_V, cur_F, np.arange(len(cur_V)), _inner(cur_F, region, len(cur_V))), True
        if got is None:
            message = note
            break
        V2, F2, src2, movable = got
        src2 = np.where(src2 >= 0, cur_src[np.maximum(src2, 0)], -1)
        zone_in[src2[movable & (src2 >= 0)]] = True
        # Slivers, kept if they make no crossing.
        V3, F3, src3, mov3, c, f = _clean_slivers(V2, F2, src2, movable, tol, tolerated=tolerated)
        V2, F2, src2, movable = V3, F3, src3, mov3
        collapses += c
        flips += f
        if tolerated:
            left = _crossings_near(V2, F2, movable)
            if len(left):
                V2, src2, _ = _smooth_apart(V2, F2, src2, movable, left)
        # Volume, kept if it makes no crossing.
        W, delta, ok, movable = _restore_volume(V2, F2, movable, target, origin)
        if ok:
            src2 = np.where(np.any(W != V2, axis=1), -1, src2)
            V2 = W
            offset += delta
            message = ""
        else:
            message = "the volume could not be restored without a crossing"
        cur_V, cur_F, cur_src = V2, F2, src2
        zone = (cur_src < 0) | zone_in[np.maximum(cur_src, 0)] & (cur_src >= 0)
        pending = _crossings_near(cur_V, cur_F, zone)
        if len(pending) == 0:
            break
    else:
        message = message or f"{len(pending)} crossing pairs left after {BACKSTOP_ROUNDS} passes"
    same = _same_faces(cur_F, cur_src, F)
    changed = np.flatnonzero(~same)
    # What is left: pairs with a changed face or a face around a vertex of any pass's region.
    touched = (cur_src < 0) | (zone_in[np.maximum(cur_src, 0)] & (cur_src >= 0))
    query = np.union1d(changed, np.flatnonzero(touched[cur_F].any(axis=1)))
    after = find_crossings(cur_V, cur_F, query) if len(query) else np.empty((0, 2), np.int64)
    problems = closed_manifold_problems(cur_V, cur_F) if len(changed) else []
    ok = len(after) == 0 and not problems and not message
    if problems:
        message = "; ".join([message] * bool(message) + problems)
    if len(after) and not message:
        message = f"{len(after)} crossing pairs left"
    return BackstopResult(np.ascontiguousarray(cur_V), np.ascontiguousarray(cur_F), cur_src, changed,
                          pairs_before, int(len(after)), max(0, pairs_before - int(len(after))), region_faces,
                          grown, used_whole, rounds, collapses, flips, v0, _volume(cur_V, cur_F, origin), offset,
                          not problems, ok, message)


def _crossings_near(V, F, mask):
    """Crossing pairs with a face that has a vertex in ``mask`` (n,) bool."""
    q = np.flatnonzero(mask[F].any(axis=1))
    if len(q) == 0:
        return np.empty((0, 2), np.int64)
    return find_crossings(V, F, q)
