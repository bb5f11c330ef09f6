"""Adaptive remeshing: split long edges, collapse short ones (docs/remeshing.md).

Both operations are pure functions on arrays and keep a closed, manifold,
consistently oriented mesh closed, manifold and consistently oriented.

Conventions
-----------
vertices, rest : (n, 3) float64 -- current and rest position of each vertex.
faces : (m, 3) int64, counter-clockwise seen from outside.
An *edge-length function* is a callable ``f(p0, p1, r0, r1) -> (k,)`` taking
the current (p) and rest (r) positions of the two ends of k edges, each
(k, 3); a plain positive number stands for the constant function.

Splitting (:func:`split_long_edges`) is longest-edge bisection (Rivara): a
triangle is only ever cut from the midpoint of its longest edge to the
opposite corner.  A long edge that is not the longest edge of a triangle it
borders first has that triangle's longest edge split (and so on along the
"longest-edge propagation path"), so every split is 2-to-4 and conforming.
Each pass splits every *terminal* edge (the longest edge of both of its
triangles) at once: no triangle holds two of them, so the splits of a pass
are independent.  Because every triangle descends from an input triangle by
longest-edge bisections, no angle falls below half the smallest angle of the
input (Rosenberg & Stenger 1975) as long as the new vertices stay at the
midpoints of the current positions.  A midpoint split keeps the polyhedron,
hence its volume, exactly.

Collapsing (:func:`collapse_short_edges`) merges both ends of an edge at its
midpoint, under the link condition, valence bounds and a normal-turn test,
for an independent set of edges per pass.  It changes the polyhedron: the
caller should measure the volume cost.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from curlsculpt.core.constants import DEGENERATE_AREA_REL
from curlsculpt.core.geometry import _remesh_kernels as _array_remesh_kernels
from curlsculpt.core.geometry.mesh import MeshError, as_faces, as_vertices

__all__ = ["SplitResult", "CollapseResult", "split_long_edges", "collapse_short_edges"]


@dataclass(frozen=True)
class SplitResult:
    """Outcome of :func:`split_long_edges`.

    Attributes
    ----------
    vertices, rest : (n', 3) float64
        The input vertices first (same indices), then the new ones.
    faces : (m', 3) int64
    new_vertices : (k,) int64
        Indices of the created vertices, ``n .. n' - 1`` in creation order.
    parents : (k, 2) int64
        The edge each new vertex was created on, as indices into the
        returned arrays (a parent may itself be an earlier new vertex; it
        then comes before its child in ``new_vertices``).
    n_splits : int
        Number of edges split (= k).
    n_passes : int
        Passes that split something.
    converged : bool
        True when no considered edge exceeds its limit any more; False when
        ``max_passes`` ran out first.
    """

    vertices: np.ndarray
    faces: np.ndarray
    rest: np.ndarray
    new_vertices: np.ndarray
    parents: np.ndarray
    n_splits: int
    n_passes: int
    converged: bool


@dataclass(frozen=True)
class CollapseResult:
    """Outcome of :func:`collapse_short_edges`.

    Attributes
    ----------
    vertices, rest : (n', 3) float64
        Compacted: the surviving vertices in their old order.
    faces : (m', 3) int64
    old_to_new : (n,) int64
        New index of each input vertex, -1 for a removed one (the survivor
        of a collapse keeps an entry, now at the midpoint).
    merged_vertices : (k,) int64
        Sorted new indices of the vertices placed at an edge midpoint
        (candidates for an exact replay of the motion).
    n_collapses : int
    n_passes : int
        Passes that collapsed something.
    """

    vertices: np.ndarray
    faces: np.ndarray
    rest: np.ndarray
    old_to_new: np.ndarray
    merged_vertices: np.ndarray
    n_collapses: int
    n_passes: int


# --------------------------------------------------------------------------
# Input checks
# --------------------------------------------------------------------------

def _is_plain(arr, dtype):
    return (type(arr) is np.ndarray and arr.dtype == dtype and arr.ndim == 2 and arr.shape[1] == 3
            and arr.flags.c_contiguous)


def _plain_mesh_ok(vertices, faces, rest):
    """Fast test (one numba sweep) that the arrays need no conversion and
    pass every check of :func:`as_vertices` / :func:`as_faces`."""
    return (_is_plain(vertices, np.float64) and _is_plain(rest, np.float64) and _is_plain(faces, np.int64)
            and rest.shape == vertices.shape and faces.shape[0] > 0
            and _array_remesh_kernels.mesh_arrays_ok(vertices, rest, faces))


def _check_mesh(vertices, faces, rest, active):
    """Validated copies-or-views: (n,3) f64, (m,3) i64, (n,3) f64, (n,) bool."""
    if not _plain_mesh_ok(vertices, faces, rest):
        # Slow path: converts, and raises the detailed errors.
        vertices = as_vertices(vertices)
        faces = as_faces(faces, vertices.shape[0])
        rest = as_vertices(rest, "rest")
        if rest.shape != vertices.shape:
            raise ValueError(f"rest must have the same shape as vertices {vertices.shape}, got {rest.shape}")
    n = vertices.shape[0]
    if active is None:
        active = np.ones(n, dtype=bool)
    else:
        active = np.asarray(active)
        if active.dtype != np.bool_:
            raise TypeError(f"active must be a boolean mask, got dtype {active.dtype}")
        if active.shape != (n,):
            raise ValueError(f"active must have shape ({n},), got {active.shape}")
    return vertices, faces, rest, active


def _as_length_fn(limit, what):
    """Turn a positive number or a callable into an edge-length function."""
    if callable(limit):
        return limit
    try:
        value = float(limit)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{what} must be a positive number or a callable, got {type(limit).__name__}") from exc
    if not value > 0:        # also rejects NaN
        raise ValueError(f"{what} must be positive, got {limit!r}")
    return _Constant(value)


class _Constant:
    """The constant edge-length function ``value`` (> 0, inf allowed).

    The passes recognise it and compare lengths with ``value`` directly
    instead of gathering the end positions of every candidate edge.
    """

    __slots__ = ("value",)

    def __init__(self, value):
        self.value = value

    def __call__(self, p0, p1, r0, r1):
        return np.full(p0.shape[0], self.value)


def _constant(fn):
    """The value of a :class:`_Constant` edge-length function, else 0.0."""
    return fn.value if isinstance(fn, _Constant) else 0.0


def _eval_lengths(fn, what, p0, p1, r0, r1):
    """(k,) float64 value of an edge-length function on k edges, checked."""
    out = np.asarray(fn(p0, p1, r0, r1), dtype=np.float64)
    k = p0.shape[0]
    if out.shape != (k,):
        raise ValueError(f"{what} returned shape {out.shape} for {k} edges, expected ({k},)")
    if np.isnan(out).any() or (out <= 0).any():
        raise ValueError(f"{what} must return positive lengths (inf allowed), got NaN or values <= 0")
    return out


def _eval_on_edges(fn, what, vertices, rest, a, b):
    """:func:`_eval_lengths` on the edges (a[i], b[i]) of a mesh."""
    return _eval_lengths(fn, what, vertices[a], vertices[b], rest[a], rest[b])


def _edge_lengths(vertices, a, b):
    d = vertices[b] - vertices[a]
    return np.sqrt(np.einsum("ij,ij->i", d, d))


# --------------------------------------------------------------------------
# Splitting
# --------------------------------------------------------------------------

@dataclass
class _Local:
    """Half-edge view of some triangles (see :func:`_array_remesh_kernels.local_halfedges`).

    Half-edge ``h = 3 i + j`` of local triangle i runs from corner j to
    corner j + 1 of ``faces[fids[i]]``.
    """

    fids: np.ndarray      # (k,) global indices of the local triangles
    a: np.ndarray         # (3k,) tail vertex of each half-edge
    b: np.ndarray         # (3k,) head vertex
    twin: np.ndarray      # (3k,) opposite half-edge, -1 if not local
    length: np.ndarray    # (3k,) current length
    longest: np.ndarray   # (k,) longest half-edge of each triangle


def _local_halfedges(vertices, faces, fids):
    """:class:`_Local` for the triangles ``fids``; MeshError on a non-manifold edge."""
    a, b, twin, length, longest, bad = _array_remesh_kernels.local_halfedges(vertices, faces, fids)
    if bad:
        raise MeshError("The mesh cannot be remeshed: some edge is shared by more than two triangles.")
    return _Local(fids, a, b, twin, length, longest)


_HOLES = "The mesh cannot be remeshed: it has holes (an edge belongs to a single triangle)."
_KEY = np.int64(1) << 32      # edge key: min vertex * _KEY + max vertex


def _edge_keys(a, b):
    """(k,) int64 key of each undirected edge (a[i], b[i])."""
    return np.minimum(a, b) * _KEY + np.maximum(a, b)


def _long_halfedges(loc, vertices, rest, test, pending, limit_fn):
    """(3k,) bool: both half-edges of each long edge.

    An edge is long if it is in ``pending`` (sorted (p,) keys of edges known
    to be long) or has an end where ``test`` (n,) is set and is longer than
    its limit.
    """
    cand = _array_remesh_kernels.long_candidates(loc.a, loc.b, test)      # each local edge once
    value = _constant(limit_fn)
    if value > 0:
        hit = loc.length[cand] > value
    elif cand.size:
        lim = _eval_on_edges(limit_fn, "edge_limit", vertices, rest, loc.a[cand], loc.b[cand])
        hit = loc.length[cand] > lim
    else:
        hit = np.zeros(0, dtype=bool)
    long_h, holes = _array_remesh_kernels.mark_long(loc.a, loc.b, loc.twin, cand, hit, pending)
    if holes:
        raise MeshError(_HOLES)
    return long_h


def _long_edge_ends(vertices, rest, faces, fids, test, limit_fn):
    """(n,) bool: the ends of the edges of triangles ``fids`` that have an end
    where ``test`` is set and are longer than their limit."""
    a, b, length = _array_remesh_kernels.edges_at(vertices, faces, fids, test)
    value = _constant(limit_fn)
    if value > 0:
        hit = length > value
    elif a.size:
        hit = length > _eval_on_edges(limit_fn, "edge_limit", vertices, rest, a, b)
    else:
        hit = np.zeros(0, dtype=bool)
    ends = np.zeros(vertices.shape[0], dtype=bool)
    ends[a[hit]] = True
    ends[b[hit]] = True
    return ends


def _plan_pass(vertices, faces, rest, region, candidates, test, pending, limit_fn):
    """Half-edges, long and wanted sets of one pass, or None if no edge is long.

    Parameters
    ----------
    region : (n,) bool
        Vertices around which to look; it must include an end of every edge
        that can be long (see :func:`_long_halfedges` for ``test`` and
        ``pending``), and ``candidates`` (c,) every triangle around it.

    If a longest-edge path leaves the triangles around the region, the
    region grows by the ends of the edges where it left and the plan is
    redone (a scan of all triangles, rarely needed).
    """
    fids = _array_remesh_kernels.faces_touching(faces, candidates, region)
    all_around_region = False  # fids holds every triangle around the region
    while True:
        loc = _local_halfedges(vertices, faces, fids)
        long_h = _long_halfedges(loc, vertices, rest, test, pending, limit_fn)
        if not long_h.any():
            return None
        wanted = long_h.copy()
        outside = _array_remesh_kernels.propagate_wanted(loc.longest, loc.twin, wanted)
        if outside.size == 0:
            return loc, long_h, wanted
        ends = np.concatenate([loc.a[outside], loc.b[outside]])
        if region[ends].all():
            # The first look only took the candidate triangles around the
            # region; a path can leave through a region vertex's other
            # triangles.  Only with all of them is a missing twin a hole.
            if all_around_region:
                raise MeshError(_HOLES)
        else:
            region = region.copy()
            region[ends] = True
        fids = _array_remesh_kernels.faces_touching_all(faces, region)
        all_around_region = True


def _apply_splits(vertices, faces, rest, loc, long_h, wanted):
    """Split every terminal wanted edge 2-to-4; ``faces`` rows are replaced in place.

    A terminal edge is the longest edge of both of its triangles, so no
    triangle has two.  Each cut triangle (a, b, c), a->b its terminal
    half-edge and m the new vertex, becomes (a, m, c) in place plus (m, b, c).

    Returns new vertices (t, 3), their rest (t, 3), parents (t, 2), the
    extra triangles (2t, 3) and the sorted keys of the long edges left
    unsplit; new vertex i gets index ``len(vertices) + i``.
    """
    pa, pb, extra, pending = _array_remesh_kernels.apply_splits(loc.a, loc.b, loc.twin, loc.longest, loc.fids,
                                             wanted, long_h, vertices.shape[0], faces)
    new_v = 0.5 * (vertices[pa] + vertices[pb])
    new_r = 0.5 * (rest[pa] + rest[pb])
    return new_v, new_r, np.stack([pa, pb], axis=1), extra, pending


def _reserve(buf, used, extra):
    """``buf`` with room for ``used + extra`` rows (amortised doubling)."""
    if used + extra <= buf.shape[0]:
        return buf
    grown = np.empty((max(2 * buf.shape[0], used + extra),) + buf.shape[1:], dtype=buf.dtype)
    grown[:used] = buf[:used]
    return grown


def _with_room(arr, extra):
    """A copy of ``arr`` with ``extra`` spare rows at the end."""
    out = np.empty((arr.shape[0] + extra,) + arr.shape[1:], dtype=arr.dtype)
    out[:arr.shape[0]] = arr
    return out


def split_long_edges(vertices, faces, rest, edge_limit, active=None, max_passes=8) -> SplitResult:
    """Split every edge longer than its limit, by longest-edge bisection.

    Parameters
    ----------
    vertices : (n, 3) float64
        Current positions.
    faces : (m, 3) int64
        Closed, manifold, outward-oriented triangles (not re-checked here:
        an open or non-manifold edge met on the way raises MeshError).
    rest : (n, 3) float64
        Rest position of each vertex.
    edge_limit : callable or float
        ``edge_limit(p0, p1, r0, r1) -> (k,)`` largest allowed current length
        of each edge; p0, p1 current and r0, r1 rest positions of its ends,
        each (k, 3).  Must return positive values (inf allowed).  A pure
        stretch-ratio limit (ratio x rest length) never converges where the
        stretch exceeds the ratio, since halving an edge halves both
        lengths: combine it with an absolute size (e.g. a maximum).
    active : (n,) bool, optional
        Only edges with at least one active end are tested (default: all).
        New vertices are active.  Edges elsewhere may still be split to keep
        the bisection conforming.
    max_passes : int
        Most passes of simultaneous terminal-edge splits.

    Returns
    -------
    SplitResult
        New vertices are appended; old indices are unchanged.  A new vertex
        has rest = midpoint of its edge's rest positions and current position
        = midpoint of the current positions.  When nothing is split the
        returned arrays are the (validated) inputs themselves, not copies;
        otherwise they are new arrays that share nothing with the inputs.

    Raises
    ------
    ValueError, TypeError
        Bad shapes, NaN/inf coordinates, bad indices, bad limit values.
    MeshError
        An open or non-manifold edge met while splitting.

    Notes
    -----
    Cost per pass is proportional to the triangles around the active
    vertices, plus one scan of all triangles at the start.
    """
    vertices, faces, rest, active = _check_mesh(vertices, faces, rest, active)
    limit_fn = _as_length_fn(edge_limit, "edge_limit")
    if int(max_passes) != max_passes or max_passes < 0:
        raise ValueError(f"max_passes must be a non-negative integer, got {max_passes!r}")
    n0, m0 = vertices.shape[0], faces.shape[0]
    V, R, F, act = vertices, rest, faces, active
    nv, nf = n0, m0
    candidates = _array_remesh_kernels.faces_touching_all(F, act)
    copied = False
    # Pass 1 tests every edge with an active end; a later pass only the new
    # edges (all at new vertices, which are active) and the long edges left.
    # Pass 1 builds its half-edges only around the ends of the long edges
    # found by a quick look at the edges around the active vertices (the
    # plan depends only on the long edges and their longest-edge paths).
    region = _long_edge_ends(V, R, F, candidates, act, limit_fn)
    test, pending = act, np.empty(0, dtype=np.int64)
    parents, n_passes, converged = [], 0, False
    for p in range(int(max_passes) + 1):
        plan = _plan_pass(V[:nv], F[:nf], R[:nv], region, candidates, test, pending, limit_fn)
        if plan is None:
            converged = True
            break
        if p == max_passes:
            break
        loc = plan[0]
        if not copied:                        # first split: leave the inputs alone
            F = _with_room(F[:nf], m0 // 4)
            V, R, act = (_with_room(x[:nv], n0 // 8) for x in (V, R, act))
            copied = True
        new_v, new_r, par, extra, pending = _apply_splits(V[:nv], F[:nf], R[:nv], *plan)
        t = new_v.shape[0]
        V, R, act = (_reserve(x, nv, t) for x in (V, R, act))
        F = _reserve(F, nf, 2 * t)
        V[nv:nv + t], R[nv:nv + t], act[nv:nv + t] = new_v, new_r, True
        F[nf:nf + 2 * t] = extra
        candidates = np.concatenate([loc.fids, np.arange(nf, nf + 2 * t)])
        nv, nf = nv + t, nf + 2 * t
        test = np.zeros(nv, dtype=bool)
        test[nv - t:] = True
        region = test.copy()
        pa, pb = pending // _KEY, pending % _KEY
        region[np.where(act[pa], pa, pb)] = True
        parents.append(par)
        n_passes += 1
    parents = np.concatenate(parents) if parents else np.empty((0, 2), dtype=np.int64)
    return SplitResult(vertices=V[:nv], faces=F[:nf], rest=R[:nv],
                       new_vertices=np.arange(n0, nv, dtype=np.int64),
                       parents=parents, n_splits=int(parents.shape[0]),
                       n_passes=n_passes, converged=converged)


# --------------------------------------------------------------------------
# Collapsing
# --------------------------------------------------------------------------

class _ShortEdges:
    """Short-edge candidates among the half-edges of triangles ``fids``, kept up to date.

    Half-edge ``3 i + j`` runs from corner j to corner j + 1 of triangle
    ``fids[i]``; it stands for its undirected edge when its tail is the lower
    index (so each edge of a closed mesh once).  An edge is a candidate when
    both ends are active and it is shorter than ``min_fn``.  After a pass of
    collapses only the triangles around the merged vertices (and the dead
    ones) are looked at again: nothing else moved or changed ends.
    """

    def __init__(self, vertices, faces, rest, active, fids, min_fn):
        self.fids, self.min_fn = fids, min_fn
        nh = 3 * fids.shape[0]
        self.a = np.empty(nh, dtype=np.int64)
        self.b = np.empty(nh, dtype=np.int64)
        self.length = np.empty(nh, dtype=np.float64)
        self.short = np.zeros(nh, dtype=bool)
        self._refresh(vertices, faces, rest, active, active, True)

    def _refresh(self, vertices, faces, rest, active, touched, everything):
        value = _constant(self.min_fn)
        cand = _array_remesh_kernels.short_refresh(vertices, faces, self.fids, active, touched, everything, value,
                                self.a, self.b, self.length, self.short)
        if value <= 0 and cand.size:
            lim = _eval_on_edges(self.min_fn, "min_length", vertices, rest, self.a[cand], self.b[cand])
            self.short[cand] = self.length[cand] < lim

    def update(self, vertices, faces, rest, active, merged_at):
        """Redo the triangles around the vertices ``merged_at`` (and drop dead ones)."""
        touched = np.zeros(vertices.shape[0], dtype=bool)
        touched[merged_at] = True
        self._refresh(vertices, faces, rest, active, touched, False)

    def edges(self):
        """a, b (c,) int64 with a < b and length (c,) of the candidates, in half-edge order."""
        h = np.flatnonzero(self.short)
        return self.a[h], self.b[h], self.length[h]


def _new_edges_ok(vertices, faces, rest, offsets, vf, a, b, max_fn):
    """(c,) bool: no edge from the midpoint of (a, b) to its ring exceeds max_fn."""
    value = _constant(max_fn)
    if value > 0:
        return _array_remesh_kernels.new_edges_ok_const(vertices, faces, offsets, vf, a, b, value)
    cand, u = _array_remesh_kernels.ring_pairs(faces, offsets, vf, a, b)
    mid_v = 0.5 * (vertices[a] + vertices[b])[cand]
    mid_r = 0.5 * (rest[a] + rest[b])[cand]
    d = vertices[u] - mid_v
    length = np.sqrt(np.einsum("ij,ij->i", d, d))
    limit = _eval_lengths(max_fn, "max_new_length", mid_v, vertices[u], mid_r, rest[u])
    too_long = np.zeros(a.shape[0], dtype=bool)
    np.logical_or.at(too_long, cand, length > limit)
    return ~too_long


def _collapse_pass(V, F, R, active, merged, outer, max_fn, cos_min, short):
    """One pass of independent collapses, applied in place.

    ``short`` is the :class:`_ShortEdges` of the triangles around active
    vertices, ``outer`` (K,) the triangles around their vertices (so the
    valence of every vertex a collapse looks at is known).  Dead triangles
    are marked, not removed; removed vertices get ``active`` False.
    Returns the number of collapses and the indices of the kept and of the
    removed vertices.
    """
    a, b, length = short.edges()
    if a.size == 0:
        return 0, a, b
    # Triangles around the ends and their neighbours only (all a pass looks at).
    offsets, vf = _array_remesh_kernels.ring_csr(F, outer, a, b, V.shape[0])
    ok = _array_remesh_kernels.collapse_ok(V, F, offsets, vf, a, b, cos_min, DEGENERATE_AREA_REL)
    a, b, length = a[ok], b[ok], length[ok]
    if max_fn is not None and a.size:
        ok = _new_edges_ok(V, F, R, offsets, vf, a, b, max_fn)
        a, b, length = a[ok], b[ok], length[ok]
    if a.size == 0:
        return 0, a, b
    chosen = _array_remesh_kernels.select_independent(F, offsets, vf, a, b, np.argsort(length, kind="stable"), V.shape[0])
    a, b = a[chosen], b[chosen]
    V[a] = 0.5 * (V[a] + V[b])
    R[a] = 0.5 * (R[a] + R[b])
    merged[a] = True
    active[b] = False
    _array_remesh_kernels.apply_collapses(F, offsets, vf, a, b)
    return int(a.size), a, b


def _compact(V, F, R, merged, removed):
    """Drop dead triangles and removed vertices; returns the arrays, merged indices and old_to_new.

    ``V``, ``F``, ``R`` are scratch copies: compacted in place, the results
    are their leading rows.
    """
    nv, nf, merged_new, old_to_new = _array_remesh_kernels.compact_mesh_inplace(V, F, R, merged, removed)
    return V[:nv], F[:nf], R[:nv], merged_new, old_to_new


def collapse_short_edges(vertices, faces, rest, min_length, active=None, max_new_length=None,
                         max_normal_turn_deg=60.0, max_passes=8) -> CollapseResult:
    """Collapse edges shorter than ``min_length`` to their midpoints.

    Parameters
    ----------
    vertices : (n, 3) float64
    faces : (m, 3) int64
        Closed, manifold, outward-oriented (not re-checked here).
    rest : (n, 3) float64
    min_length : float or callable
        Edge-length function (see module docstring): an edge collapses when
        its current length is below it.
    active : (n,) bool, optional
        Only edges with both ends active collapse (default: all).
    max_new_length : float or callable, optional
        Reject a collapse that would make an edge from the midpoint longer
        than this (pass the split limit to avoid split/collapse ping-pong).
    max_normal_turn_deg : float
        Reject a collapse that turns the normal of a surviving triangle
        around either end by more than this angle (0 < angle <= 180), or
        makes one degenerate.
    max_passes : int
        Most passes; each applies an independent set of collapses (no two
        sharing a vertex of the triangles around their ends), shortest first.

    Returns
    -------
    CollapseResult
        Each collapse keeps the lower-index end at the midpoint of the
        current positions (rest: midpoint of the rest positions) and removes
        the other end and the two triangles on the edge.  When no edge is
        short the returned arrays are the (validated) inputs themselves;
        otherwise new arrays that share nothing with the inputs.

    Raises
    ------
    ValueError, TypeError
        Bad shapes, NaN/inf coordinates, bad indices or parameters.

    Notes
    -----
    A collapse is accepted only if the link condition holds (the two ends
    share exactly the two opposite vertices as neighbours), no vertex is
    left with fewer than three neighbours, and no surviving triangle turns
    its normal too far or becomes degenerate; so the result stays closed,
    manifold and oriented.  Passes cost in proportion to the triangles near
    the active vertices; the final compaction is one O(n + m) step.
    """
    vertices, faces, rest, active = _check_mesh(vertices, faces, rest, active)
    min_fn = _as_length_fn(min_length, "min_length")
    max_fn = None if max_new_length is None else _as_length_fn(max_new_length, "max_new_length")
    turn = float(max_normal_turn_deg)
    if not 0 < turn <= 180:
        raise ValueError(f"max_normal_turn_deg must be in (0, 180], got {max_normal_turn_deg!r}")
    if int(max_passes) != max_passes or max_passes < 0:
        raise ValueError(f"max_passes must be a non-negative integer, got {max_passes!r}")
    cos_min = float(np.cos(np.radians(turn)))
    n = vertices.shape[0]
    inner = _array_remesh_kernels.faces_touching_all(faces, active)
    short = _ShortEdges(vertices, faces, rest, active, inner, min_fn)
    if not short.short.any() or max_passes == 0:
        return CollapseResult(vertices=vertices, faces=faces, rest=rest,
                              old_to_new=np.arange(n, dtype=np.int64),
                              merged_vertices=np.empty(0, dtype=np.int64), n_collapses=0, n_passes=0)
    V, F, R, active = vertices.copy(), faces.copy(), rest.copy(), active.copy()
    ring = np.zeros(n, dtype=bool)
    ring[F[inner].ravel()] = True
    outer = _array_remesh_kernels.faces_touching_all(F, ring)
    merged = np.zeros(n, dtype=bool)
    total, n_passes, removed = _collapse_passes(V, F, R, active, merged, short, outer, max_fn, cos_min,
                                                int(max_passes))
    V, F, R, merged_new, old_to_new = _compact(V, F, R, merged, removed)
    return CollapseResult(vertices=V, faces=F, rest=R, old_to_new=old_to_new,
                          merged_vertices=merged_new.astype(np.int64),
                          n_collapses=total, n_passes=n_passes)


def _collapse_passes(V, F, R, active, merged, short, outer, max_fn, cos_min, max_passes):
    """Passes of :func:`_collapse_pass` until none collapses; returns (count, passes, removed (r,))."""
    removed, total, n_passes, kept = [], 0, 0, None
    for p in range(max_passes):
        if p:
            short.update(V, F, R, active, kept)      # around the survivors of the last pass
        count, kept, gone = _collapse_pass(V, F, R, active, merged, outer, max_fn, cos_min, short)
        if count == 0:
            break
        removed.append(gone)
        total += count
        n_passes += 1
    removed = np.concatenate(removed) if removed else np.empty(0, dtype=np.int64)
    return total, n_passes, removed
