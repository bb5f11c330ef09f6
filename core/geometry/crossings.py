"""Crossing triangles of a mesh: a global check, or a local one around an edited band.

:func:`find_crossings` reports the same pairs as libigl's
``igl.predicates.find_self_intersections`` (exact orientation predicates for
triangles that share no vertex; libigl's own tolerances for neighbours), but
with ``query`` faces its cost follows the band, not the mesh.  What counts
as a crossing is written out in :mod:`curlsculpt.core.geometry._crossing_kernels`.
"""
from __future__ import annotations

import numpy as np

from curlsculpt.core.constants import (
    CROSSING_CELL_FACTOR,
    CROSSING_PARALLEL_MIN_QUERY,
    CROSSING_STEP_FACES,
    CROSSING_STEP_QUERY,
)
from curlsculpt.core.geometry import _crossing_kernels as _ck
from curlsculpt.core.geometry._crossing_kernels import crossing_pairs, crossing_pairs_parallel, merge_stream


def _as_mesh(V, F):
    V = np.asarray(V)
    F = np.asarray(F)
    if V.ndim != 2 or V.shape[1] != 3 or not (
            np.issubdtype(V.dtype, np.floating)
            or np.issubdtype(V.dtype, np.integer)):
        raise ValueError(
            f"V must be an (n, 3) array of real numbers; got shape "
            f"{V.shape}, dtype {V.dtype}")
    if F.ndim != 2 or F.shape[1] != 3 or not np.issubdtype(F.dtype,
                                                           np.integer):
        raise ValueError(
            f"F must be an (m, 3) integer array; got shape {F.shape}, "
            f"dtype {F.dtype}")
    V = np.ascontiguousarray(V, dtype=np.float64)
    F = np.ascontiguousarray(F, dtype=np.int64)
    if not np.isfinite(V).all():
        bad = int(np.count_nonzero(~np.isfinite(V).all(axis=1)))
        raise ValueError(f"V must be finite; got {bad} vertices with NaN/inf")
    if F.size and (F.min() < 0 or F.max() >= len(V)):
        raise ValueError(
            f"F must index V's {len(V)} vertices; got ids in "
            f"[{F.min()}, {F.max()}]")
    return V, F


def _as_face_ids(ids, m, name):
    ids = np.asarray(ids)
    if ids.ndim != 1 or not (np.issubdtype(ids.dtype, np.integer)
                             or ids.size == 0):
        raise ValueError(
            f"{name} must be a 1-D array of face ids; got shape {ids.shape}, "
            f"dtype {ids.dtype}")
    ids = ids.astype(np.int64, copy=False)
    if ids.size and (ids.min() < 0 or ids.max() >= m):
        raise ValueError(
            f"{name} must hold face ids in [0, {m}); got ids in "
            f"[{ids.min()}, {ids.max()}]")
    return np.unique(ids)


#: Query size from which :func:`find_crossings` uses numba's threads by
#: default; below it one thread is faster (no wake-up / barrier cost).


class TooManyCrossings(Exception):
    """Raised by :func:`find_crossings` given ``max_pairs`` once it knows of more pairs than that.

    ``at_least``: how many it had counted then (more than ``max_pairs``).
    """

    def __init__(self, at_least: int, max_pairs: int):
        super().__init__(f"more than {max_pairs:,} crossing pairs (at least {at_least:,})")
        self.at_least = int(at_least)
        self.max_pairs = int(max_pairs)


def find_crossings(V, F, query=None, candidates=None, parallel=None, pause=None, max_pairs=None):
    """Pairs of crossing triangles, as libigl's find_self_intersections.

    Parameters
    ----------
    V : (n, 3) float
        Vertex positions, finite.
    F : (m, 3) int
        Triangles, ids into V.
    query : (k,) int, optional
        Face ids of the edited band.  Only pairs with at least one face in
        ``query`` are returned.  None (default): all faces, a global check.
    candidates : (c,) int, optional
        Face ids that may cross a query face (e.g. the faces within reach of
        the band).  Pairs whose other face is not in ``query`` or
        ``candidates`` are missed, so this must be a superset of them; it
        saves the O(m) box pass over all faces.  Ignored when ``query`` is
        None.
    parallel : bool, optional
        Use numba's threads.  None (default): when the query has at least
        ``CROSSING_PARALLEL_MIN_QUERY`` faces.
    pause : callable, optional
        Run on the calling thread in short steps (``parallel`` is then
        ignored; see ``CROSSING_STEP_FACES``), calling ``pause()`` before
        each: a background check that must give the CPU back to
        other work waits there (the window's live check waits while the
        frame is computed).  The same pairs.
    max_pairs : int, optional
        Raise :class:`TooManyCrossings` when there are more pairs than this
        (with ``pause``, as soon as a part's count passes it, before its
        pairs are written).  None (default): no bound.

    Returns
    -------
    (p, 2) int64
        Pairs ``i < j`` of crossing faces, sorted, unique.

    Raises
    ------
    ValueError
        On arrays of the wrong shape or type, non-finite V, or ids out of
        range.
    """
    V, F = _as_mesh(V, F)
    m = len(F)
    if query is None:
        q = np.arange(m, dtype=np.int64)
        stream = q
        is_query = np.ones(m, dtype=np.bool_)
    else:
        q = _as_face_ids(query, m, "query")
        if candidates is None:
            stream = np.arange(m, dtype=np.int64)
            is_query = np.zeros(m, dtype=np.bool_)
            is_query[q] = True
        else:
            c = _as_face_ids(candidates, m, "candidates")
            stream, is_query = merge_stream(q, c)
    if len(q) == 0:
        return np.empty((0, 2), dtype=np.int64)
    if max_pairs is not None and not (isinstance(max_pairs, (int, np.integer)) and max_pairs >= 0):
        raise ValueError(f"max_pairs must be an int >= 0 or None, got {max_pairs!r}")
    if pause is not None:
        return _crossing_pairs_in_steps(V, F, q, stream, is_query, pause, max_pairs)
    if parallel is None:
        parallel = len(q) >= CROSSING_PARALLEL_MIN_QUERY
    kernel = crossing_pairs_parallel if parallel else crossing_pairs
    pairs = kernel(V, F, q, stream, is_query, CROSSING_CELL_FACTOR)
    if max_pairs is not None and len(pairs) > max_pairs:
        raise TooManyCrossings(len(pairs), max_pairs)
    return pairs


def _crossing_pairs_in_steps(V, F, q, stream, is_query, pause, max_pairs=None):
    """:func:`curlsculpt.core.geometry._crossing_kernels.crossing_pairs` in steps, ``pause()`` before each.

    The query is cut into spatially coherent parts of
    ``CROSSING_STEP_QUERY`` faces (ordered along x), each with its own
    search grid and its own stream: the stream faces whose boxes meet the
    part's box (every face that may cross one of the part's faces does).
    Each part's two passes over its stream (count, then write) go in
    blocks of ``CROSSING_STEP_FACES`` faces: every step is one kernel call,
    which releases the GIL.  A pair of query faces in two parts is found
    from both; the union is made unique at the end, in a kernel (``_unique_pair_rows``): numpy's
    ``unique(axis=0)`` sorts rows holding the GIL, for seconds on a pleated region's millions of pairs,
    and the window's give-up waited for it (soak seed 11: a backstop given up after 234 s, not 60).
    """
    m = F.shape[0]
    pause()
    boxes, _, _ = _ck._query_boxes(V, F, stream)      # (ns, 6): lo, hi of each stream face
    lo, hi = boxes[:, :3], boxes[:, 3:]
    pause()
    where = np.full(m, -1, dtype=np.int64)
    where[stream] = np.arange(len(stream))
    # Parts along x: the query faces (all in the stream) ordered by a 1,024-bin key of their box's low x.
    x = lo[where[q], 0]
    span = float(x.max() - x.min())
    key = ((x - x.min()) * (1023.0 / span) if span > 0 else np.zeros_like(x)).astype(np.int16)
    order = q[np.argsort(key, kind="stable")]
    in_part = np.zeros(m, dtype=np.bool_)
    none = np.empty((0, 2), dtype=np.int64)
    found = []
    counted = 0
    for first in range(0, len(order), CROSSING_STEP_QUERY):
        pause()
        part = np.sort(order[first:first + CROSSING_STEP_QUERY])
        at = where[part]
        part_lo, part_hi = lo[at].min(axis=0), hi[at].max(axis=0)
        meets = (lo[:, 0] <= part_hi[0]) & (hi[:, 0] >= part_lo[0])
        meets &= (lo[:, 1] <= part_hi[1]) & (hi[:, 1] >= part_lo[1])
        meets &= (lo[:, 2] <= part_hi[2]) & (hi[:, 2] >= part_lo[2])
        near = stream[meets]
        in_part[part] = True
        part_is_query = in_part[near] & is_query[where[near]]
        in_part[part] = False
        pause()
        grid = _ck._query_grid(V, F, part, CROSSING_CELL_FACTOR)
        ns = len(near)
        counts = np.zeros(ns, dtype=np.int64)
        for begin in range(0, ns, CROSSING_STEP_FACES):
            pause()
            _ck._scan(V, F, near, part_is_query, counts, False, begin, min(ns, begin + CROSSING_STEP_FACES),
                      grid, _ck.ScanSink(counts, none, counts))
        offsets, hits = _ck._offsets_and_hits(counts)
        counted += int(offsets[ns])           # a pair of two query faces in two parts is counted twice:
        if max_pairs is not None and counted > 2 * max_pairs:    # an upper bound, so wait for twice the bound
            raise TooManyCrossings(counted // 2, max_pairs)
        pairs = np.empty((offsets[ns], 2), dtype=np.int64)
        for begin in range(0, len(hits), CROSSING_STEP_FACES):
            pause()
            _ck._scan(V, F, near, part_is_query, hits, True, begin, min(len(hits), begin + CROSSING_STEP_FACES),
                      grid, _ck.ScanSink(counts, pairs, offsets))
        found.append(pairs)
    pairs = np.concatenate(found) if found else none
    if len(pairs) == 0:
        return none
    pause()
    pairs = _ck._unique_pair_rows(pairs, m)
    if max_pairs is not None and len(pairs) > max_pairs:
        raise TooManyCrossings(len(pairs), max_pairs)
    return pairs
