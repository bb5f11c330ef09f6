"""Triangle-mesh measures and topology checks on plain arrays.

Conventions
-----------
vertices : (n, 3) float64
faces : (m, 3) int64, counter-clockwise seen from outside, so that the
    signed volume of a closed mesh is positive.
"""
from __future__ import annotations

import numpy as np

from curlsculpt.core.geometry import _mesh_kernels


class MeshError(ValueError):
    """A mesh that cannot be used, with a message a person understands."""


def as_vertices(vertices, what: str = "vertices") -> np.ndarray:
    """Return ``vertices`` as a C-contiguous (n, 3) float64 array or raise.

    Raises
    ------
    TypeError
        If the input is not array-like numeric data.
    ValueError
        If the shape is not (n, 3) or a coordinate is NaN or infinite.
    """
    try:
        arr = np.ascontiguousarray(vertices, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{what} must be a numeric (n, 3) array, got {type(vertices).__name__}") from exc
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{what} must have shape (n, 3), got {arr.shape}")
    if not np.isfinite(arr).all():
        bad = int((~np.isfinite(arr)).any(axis=1).sum())
        raise ValueError(f"{what} has {bad} point(s) with NaN or infinite coordinates")
    return arr


def as_faces(faces, n_vertices: int, what: str = "faces") -> np.ndarray:
    """Return ``faces`` as a C-contiguous (m, 3) int64 array or raise."""
    arr = np.asarray(faces)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{what} must have shape (m, 3), got {arr.shape}")
    if arr.shape[0] == 0:
        raise ValueError(f"{what} is empty: the mesh has no triangles")
    if not np.issubdtype(arr.dtype, np.integer):
        raise TypeError(f"{what} must hold integer vertex indices, got dtype {arr.dtype}")
    arr = np.ascontiguousarray(arr, dtype=np.int64)
    lo, hi = int(arr.min()), int(arr.max())
    if lo < 0 or hi >= n_vertices:
        raise ValueError(f"{what} index vertices 0..{n_vertices - 1}, got indices from {lo} to {hi}")
    return arr


def _as_points(points, what: str) -> np.ndarray:
    """``points`` as a C-contiguous (n, 3) float64 array (no copy when it is one); shape and type checked,
    the coordinates not (a hot path's vertices are the session's own, finite by construction)."""
    if not isinstance(points, np.ndarray):
        raise TypeError(f"{what} must be a numpy (n, 3) array, got {type(points).__name__}")
    if points.ndim != 2 or points.shape[1] != 3:
        raise ValueError(f"{what} must have shape (n, 3), got {points.shape}")
    return np.ascontiguousarray(points, dtype=np.float64)


def bounding_box(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lo (3,), hi (3,)): the smallest and largest coordinates of ``points`` (n, 3) float64 along x, y, z.

    The same as ``points.min(axis=0), points.max(axis=0)`` in one pass (the window clamps the tool's goal
    to the target's box at every pointer or key move).  Raises ValueError for no points.
    """
    p = _as_points(points, "points")
    if len(p) == 0:
        raise ValueError("points is empty: a bounding box needs at least one point")
    lo, hi = np.empty(3), np.empty(3)
    _mesh_kernels.bounding_box(p, lo, hi)
    return lo, hi


def highest_vertex_below(points: np.ndarray, x: float, y: float, radius: float, z_max: float = np.inf) -> int:
    """Index of the highest of ``points`` (n, 3) within horizontal distance ``radius`` of (x, y), at or below
    height ``z_max``; the first in index order on a tie, -1 when none is.

    Scene units; z is up.  The window's touch cursor (where a tool lowered straight down meets the
    surface) and the headless scenes' start height (:func:`curlsculpt.core.scenes.highest_under`) use it.
    """
    p = _as_points(points, "points")
    numbers = all(isinstance(a, (int, float, np.integer, np.floating)) for a in (x, y, radius, z_max))
    if not numbers or not (np.isfinite([x, y, radius]).all() and radius >= 0 and not np.isnan(z_max)):
        raise ValueError(f"x, y must be finite, radius a finite length >= 0 and z_max a height, got "
                         f"{x!r}, {y!r}, {radius!r}, {z_max!r}")
    return int(_mesh_kernels.highest_below(p, float(x), float(y), float(radius) * float(radius), float(z_max)))


def signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Volume enclosed by a closed, consistently oriented mesh.

    ``sum_f p0 . (p1 x p2) / 6``: positive for outward-facing triangles.
    Computed relative to the centroid of the vertices to limit rounding.
    """
    return float(_mesh_kernels.signed_volume(vertices, faces, vertices.mean(axis=0)))


def unit_frame(points: np.ndarray) -> tuple[np.ndarray, float]:
    """(centre (3,), size): ``(p - centre) / size`` puts ``points`` (k, 3) in the box [-1, 1]^3.

    ``centre`` is the middle of their box and ``size`` the largest distance
    of a coordinate from it.  Geometry judged in that frame neither
    overflows (coordinates near 1e200) nor underflows (near 1e-200).
    ``size`` is 0 for a single point and not finite when the points are not.
    """
    p = np.asarray(points, dtype=np.float64)
    centre = 0.5 * (p.min(axis=0) + p.max(axis=0))
    return centre, float(np.abs(p - centre).max())


def face_areas(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(m,) float64 triangle areas."""
    p0, p1, p2 = (vertices[faces[:, i]] for i in range(3))
    return 0.5 * np.linalg.norm(np.cross(p1 - p0, p2 - p0), axis=1)


def median_edge_length(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Median length of the unique edges of a mesh (scene units)."""
    v = as_vertices(vertices)
    edges, _ = unique_edges(as_faces(faces, len(v)))
    return float(np.median(np.linalg.norm(v[edges[:, 0]] - v[edges[:, 1]], axis=1)))


def vertex_normals(vertices: np.ndarray, faces: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Unit vertex normals: the incident face normals weighted by the face's angle at the vertex.

    Parameters
    ----------
    vertices : (n, 3) float64
    faces : (m, 3) int64, counter-clockwise seen from outside
    out : (n, 3) float64, optional, filled and returned (saves an allocation a frame)

    Returns
    -------
    (n, 3) float64, pointing outwards; zero rows for vertices without an area.
    """
    vertices = as_vertices(vertices)
    faces = as_faces(faces, len(vertices))
    if out is None:
        out = np.empty_like(vertices)
    elif not (isinstance(out, np.ndarray) and out.shape == vertices.shape and out.dtype == np.float64
              and out.flags.c_contiguous and out.flags.writeable):
        raise ValueError("out must be a writeable C-contiguous float64 array of shape "
                         f"{vertices.shape}, got {getattr(out, 'dtype', type(out).__name__)} "
                         f"{getattr(out, 'shape', '')}")
    return _mesh_kernels.vertex_normals(vertices, faces, out)


def crease_split_normals(vertices: np.ndarray, faces: np.ndarray,
                         feature_deg: float = 60.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Shading normals that keep creases sharp: vertices split where faces meet at an angle.

    Around each vertex, faces that share an edge through it and whose
    normals are within ``feature_deg`` of each other form a group; each
    group is one render vertex with the group's angle-weighted normal
    (a vertex off any crease keeps one, equal to :func:`vertex_normals`).

    Parameters
    ----------
    vertices : (n, 3) float64
    faces : (m, 3) int64, counter-clockwise seen from outside
    feature_deg : float, in [0, 180]

    Returns
    -------
    src : (r,) int64, ascending, the source vertex of each render vertex
        (draw at ``vertices[src]``)
    render_faces : (m, 3) int64, the faces on the render vertices
    normals : (r, 3) float64, unit (zero where undefined)
    """
    vertices = as_vertices(vertices)
    faces = as_faces(faces, len(vertices))
    if not (np.isfinite(feature_deg) and 0.0 <= feature_deg <= 180.0):
        raise ValueError(f"feature_deg must be an angle in [0, 180] degrees, got {feature_deg!r}")
    return _mesh_kernels.crease_split(vertices, faces, float(np.cos(np.radians(feature_deg))),
                                 float(np.cos(np.radians(0.5 * feature_deg))))


def unique_edges(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Undirected edges of a triangle mesh.

    Returns
    -------
    edges : (k, 2) int64, sorted so that ``edges[:, 0] < edges[:, 1]``
    counts : (k,) int64, number of faces that use each edge
    """
    half = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    half.sort(axis=1)
    n = int(half.max()) + 1 if len(half) else 1
    keys, counts = np.unique(half[:, 0] * n + half[:, 1], return_counts=True)
    edges = np.stack([keys // n, keys % n], axis=1)
    return edges, counts


def min_angles_deg(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(m,) smallest interior angle of each triangle, in degrees."""
    p = vertices[faces]
    angles = []
    for i in range(3):
        a = p[:, (i + 1) % 3] - p[:, i]
        b = p[:, (i + 2) % 3] - p[:, i]
        cos = np.einsum("ij,ij->i", a, b) / np.maximum(
            np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1), 1e-300)
        angles.append(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))
    return np.min(angles, axis=0)


def closed_manifold_problems(vertices: np.ndarray, faces: np.ndarray) -> list[str]:
    """Why a mesh is not a closed, consistently oriented 2-manifold.

    Returns an empty list for a usable mesh.  Each entry is one sentence.
    """
    problems: list[str] = []
    edges, counts = unique_edges(faces)
    n_open = int((counts == 1).sum())
    n_nonmanifold = int((counts > 2).sum())
    if n_open:
        problems.append(f"it has holes: {n_open} boundary edge(s) belong to a single triangle")
    if n_nonmanifold:
        problems.append(f"it is non-manifold: {n_nonmanifold} edge(s) are shared by more than two triangles")
    # Orientation: every directed edge must appear exactly once.
    directed = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    n = int(faces.max()) + 1
    _, dcounts = np.unique(directed[:, 0] * n + directed[:, 1], return_counts=True)
    n_bad = int((dcounts > 1).sum())
    if n_bad and not n_nonmanifold:
        problems.append(f"its orientation is inconsistent: {n_bad} edge(s) are traversed twice in the same direction")
    if not problems:
        vol = signed_volume(vertices, faces)
        if vol <= 0:
            problems.append(f"it is inside out: its signed volume is {vol:.6g} (faces point inwards)")
    return problems


def require_closed_manifold(vertices: np.ndarray, faces: np.ndarray, what: str = "mesh") -> None:
    """Raise :class:`MeshError` unless the mesh is closed, manifold and outward-oriented."""
    problems = closed_manifold_problems(vertices, faces)
    if problems:
        raise MeshError(f"The {what} cannot be used: " + "; ".join(problems) + ".")


def self_intersections(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Pairs of triangles that cross each other, by exact predicates (libigl).

    Parameters
    ----------
    vertices : (n, 3) float64
    faces : (m, 3) int64

    Returns
    -------
    (k, 2) int64, face index pairs (neighbours that only share an edge or a
    vertex do not count).  It holds Python's GIL throughout, so the GUI
    runs it in another process.
    """
    import igl.predicates

    vertices = as_vertices(vertices)
    faces = as_faces(faces, len(vertices))
    _, pairs, _ = igl.predicates.find_self_intersections(vertices, faces)
    return np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
