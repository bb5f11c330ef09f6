"""Ray casts onto a triangle mesh: where the cursor's ray (or a ray straight down) first meets the surface.

:func:`first_hit` scans every face with Moller-Trumbore in a numba kernel, about 14-30 ms at 1.3M
faces on one thread of this project's shared 2-core machine (a 1.3M-face icosphere, median of 10
casts; the numpy reference takes 0.45-0.55 s).  One thread is the
default: with the other core busy (the engine, the renderer, another process) the threaded scan
measured 1.5-2x slower than the single-threaded one; ``parallel=True`` asks for numba's threads.
"""
from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from curlsculpt.core.constants import RAYCAST_BLOCKS_PER_THREAD
from curlsculpt.core.geometry._raycast_kernels import nearest_hit, nearest_hit_parallel

__all__ = ["RayHit", "first_hit"]


@dataclass(frozen=True)
class RayHit:
    """The first point where a ray meets a mesh.

    Attributes
    ----------
    point : (3,) float64
        The hit, ``origin + distance * direction`` (direction made unit).
    face : int
        The face hit (the lowest id among faces hit at the same distance, e.g. on a shared edge).
    normal : (3,) float64
        The face's unit normal, ``(b - a) x (c - a)`` normalised: outward on an outward-oriented
        mesh, whichever side the ray came from (a ray from inside sees ``dot(normal, direction) > 0``).
    distance : float
        ``>= 0``, along the unit direction, in the mesh's units.
    """

    point: np.ndarray
    face: int
    normal: np.ndarray
    distance: float


def _as_vector(value, name: str) -> np.ndarray:
    try:
        out = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be 3 real numbers; got {value!r}") from None
    if out.shape != (3,) or not np.isfinite(out).all():
        raise ValueError(f"{name} must be 3 finite real numbers; got {value!r}")
    return out


def _as_mesh(vertices, faces) -> tuple[np.ndarray, np.ndarray]:
    V = np.asarray(vertices)
    F = np.asarray(faces)
    if V.ndim != 2 or V.shape[1] != 3 or not (np.issubdtype(V.dtype, np.floating)
                                             or np.issubdtype(V.dtype, np.integer)):
        raise ValueError(f"vertices must be an (n, 3) array of real numbers; got shape {V.shape}, dtype {V.dtype}")
    if F.ndim != 2 or F.shape[1] != 3 or not (np.issubdtype(F.dtype, np.integer) or F.size == 0):
        raise ValueError(f"faces must be an (m, 3) integer array; got shape {F.shape}, dtype {F.dtype}")
    V = np.ascontiguousarray(V, dtype=np.float64)
    F = np.ascontiguousarray(F, dtype=np.int64)
    if F.size and (F.min() < 0 or F.max() >= len(V)):
        raise ValueError(f"faces must index the {len(V)} vertices; got ids in [{F.min()}, {F.max()}]")
    if not np.isfinite(V).all():
        bad = int(np.count_nonzero(~np.isfinite(V).all(axis=1)))
        raise ValueError(f"vertices must be finite; got {bad} vertices with NaN/inf")
    return V, F


def first_hit(vertices, faces, origin, direction, parallel: bool = False) -> RayHit | None:
    """The nearest point at or ahead of ``origin`` where the ray meets a face; None on a miss.

    Parameters
    ----------
    vertices : (n, 3) float64
        Vertex positions, finite.
    faces : (m, 3) int
        Triangles, ids into ``vertices``.  The normal is outward when they are oriented
        counter-clockwise seen from outside (the project's convention).
    origin : (3,) float64
        Where the ray starts.  A face through the origin is hit at distance 0.
    direction : (3,) float64
        The ray's direction, nonzero; made unit here (``distance`` is along the unit direction).
    parallel : bool
        Scan the faces on numba's threads (same answer).  Default False (see the module's note).

    Returns
    -------
    RayHit or None
        The hit (closed triangles: an edge or corner counts), or None when no face is met at
        ``t >= 0``.  Faces of zero area and rays in a face's plane do not hit that face.

    Raises
    ------
    ValueError
        On a malformed mesh, a non-finite origin or a zero, non-finite direction, quoting it.
    """
    V, F = _as_mesh(vertices, faces)
    o = _as_vector(origin, "origin")
    d = _as_vector(direction, "direction")
    length = float(np.linalg.norm(d))
    if not length > 0.0:
        raise ValueError(f"direction must be nonzero; got {direction!r}")
    d = d / length
    if len(F) == 0:
        return None
    if not isinstance(parallel, (bool, np.bool_)):
        raise TypeError(f"parallel must be a bool; got {parallel!r}")
    if parallel:
        t, f = nearest_hit_parallel(V, F, o, d, RAYCAST_BLOCKS_PER_THREAD * numba.get_num_threads())
    else:
        t, f = nearest_hit(V, F, o, d)
    if f < 0:
        return None
    a, b, c = V[F[f]]
    n = np.cross(b - a, c - a)
    n = n / np.linalg.norm(n)
    return RayHit(point=o + t * d, face=int(f), normal=n, distance=float(t))
