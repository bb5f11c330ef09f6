"""Loop subdivision of closed triangle meshes (a tool's faceted surface made smooth).

The field follows its tool's signed distance, facets included: a low-poly
tool prints its facets.  The library's feet (2,684 triangles, edges 0.04
long at the heel, a median) left a sawtooth of ribs along the footprint's
heel wall, one tooth per heel facet (docs/limits.md, "A tool prints its
facets"): two Loop steps remove it.
"""
from __future__ import annotations

import numpy as np

from curlsculpt.core.geometry.mesh import MeshError, as_faces, as_vertices


def _loop_step(v: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One Loop step of a closed, manifold, consistently oriented mesh (checked by the caller)."""
    n, m = len(v), len(f)
    # Half-edge j of face t runs from corner j to corner j + 1; the third corner is opposite it.
    a = f.reshape(-1)
    b = f[:, [1, 2, 0]].reshape(-1)
    opp = f[:, [2, 0, 1]].reshape(-1)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    key = lo * n + hi
    order = np.argsort(key, kind="stable")
    ks = key[order]
    if len(ks) % 2 or not (np.all(ks[0::2] == ks[1::2]) and np.all(ks[1:-1:2] != ks[2::2])):
        raise MeshError("Loop subdivision needs a closed mesh whose every edge has exactly two faces")
    first, second = order[0::2], order[1::2]
    edge_of = np.empty(3 * m, np.int64)
    edge_of[first] = np.arange(len(first))
    edge_of[second] = np.arange(len(first))
    e0, e1 = lo[first], hi[first]
    odd = 0.375 * (v[e0] + v[e1]) + 0.125 * (v[opp[first]] + v[opp[second]])
    # Even vertices: (1 - k beta) v + beta (sum of the k neighbours), Loop's beta.
    k = np.bincount(e0, minlength=n) + np.bincount(e1, minlength=n)
    ring = np.zeros_like(v)
    np.add.at(ring, e0, v[e1])
    np.add.at(ring, e1, v[e0])
    kf = k.astype(np.float64)
    beta = (40.0 - (2.0 * np.cos(2.0 * np.pi / kf) + 3.0) ** 2) / (64.0 * kf)
    even = (1.0 - kf * beta)[:, None] * v + beta[:, None] * ring
    mid = n + edge_of.reshape(m, 3)          # mid[t, j]: the new vertex on half-edge j of face t
    c0, c1, c2 = f[:, 0], f[:, 1], f[:, 2]
    m01, m12, m20 = mid[:, 0], mid[:, 1], mid[:, 2]
    faces = np.concatenate([np.stack([c0, m01, m20], 1), np.stack([c1, m12, m01], 1),
                            np.stack([c2, m20, m12], 1), np.stack([m01, m12, m20], 1)])
    return np.concatenate([even, odd]), faces


def loop_subdivide(vertices: np.ndarray, faces: np.ndarray, levels: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Loop subdivision (Loop 1987) of a closed triangle mesh, ``levels`` times.

    Each step puts a vertex on every edge at 3/8 of each end plus 1/8 of
    each opposite corner, moves every old vertex of valence k to
    ``(1 - k beta) v + beta (sum of its neighbours)`` with
    ``beta = (5/8 - (3/8 + cos(2 pi / k) / 4)^2) / k``, and cuts every
    triangle into four, keeping its orientation.  The result approximates
    the mesh (it lies inside where the mesh is convex).

    Parameters
    ----------
    vertices : (n, 3) float64
    faces : (m, 3) int64, closed, every edge on exactly two faces
    levels : int, >= 0

    Returns
    -------
    vertices : (n + e, 3) float64 per step (old vertices first, then one per edge)
    faces : (4 m, 3) int64 per step

    Raises
    ------
    ValueError
        If ``levels`` is not an integer >= 0.
    MeshError
        If an edge is not on exactly two faces.
    """
    if isinstance(levels, bool) or not isinstance(levels, (int, np.integer)) or levels < 0:
        raise ValueError(f"levels must be an integer >= 0, got {levels!r}")
    v = as_vertices(vertices)
    f = as_faces(faces, len(v))
    for _ in range(int(levels)):
        v, f = _loop_step(v, f)
    return v, f
