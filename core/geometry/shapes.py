"""Procedural targets and tools, as (vertices, faces) arrays.

All shapes are closed, manifold and oriented outwards (positive volume).
Units are scene units; z is up.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from curlsculpt.core.geometry.mesh import MeshError, as_vertices, closed_manifold_problems, signed_volume


def _grid_faces(nu: int, nv: int, offset: int = 0, flip: bool = False) -> np.ndarray:
    """Faces of a (nu+1) x (nv+1) vertex grid indexed ``offset + i*(nv+1) + j``."""
    i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    a = (i * (nv + 1) + j).ravel() + offset
    b = a + (nv + 1)
    c = b + 1
    d = a + 1
    # Alternate the diagonal for a less anisotropic triangulation.
    alt = ((i + j) % 2 == 0).ravel()
    f1 = np.where(alt[:, None], np.stack([a, b, c], 1), np.stack([a, b, d], 1))
    f2 = np.where(alt[:, None], np.stack([a, c, d], 1), np.stack([b, c, d], 1))
    faces = np.concatenate([f1, f2])
    if flip:
        faces = faces[:, ::-1]
    return np.ascontiguousarray(faces, dtype=np.int64)


def earth_slab(n: int = 76, size: float = 2.0, thickness: float = 0.5,
               size_y: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """A closed box of "earth" whose top face is finely tessellated.

    The top (z = 0) is an ``n x ny`` grid of squares of side ``h = size / n``,
    each cut into two triangles; the four walls have rows about ``3 h`` tall
    and the bottom (z = -thickness) is a coarse grid that conforms to the
    walls, so almost all triangles are on top.

    Parameters
    ----------
    n : int
        Squares along x on the top face (``>= 2``).
    size, size_y : float
        Extent along x and y, centred on the origin (``size_y`` defaults to
        ``size``; the y resolution follows from the same spacing ``h``).
    thickness : float
        Depth of the slab below z = 0.

    Returns
    -------
    vertices : (k, 3) float64
    faces : (m, 3) int64, outward oriented
    """
    if int(n) != n or n < 2:
        raise ValueError(f"n must be an integer >= 2, got {n!r}")
    if not (size > 0 and thickness > 0):
        raise ValueError(f"size and thickness must be positive, got {size!r}, {thickness!r}")
    n = int(n)
    size_y = size if size_y is None else float(size_y)
    h = size / n
    ny = max(2, int(round(size_y / h)))
    hx, hy = size / 2, ny * h / 2
    # Boundary ring of the top grid, counter-clockwise seen from above.
    xs = np.linspace(-hx, hx, n + 1)
    ys = np.linspace(-hy, hy, ny + 1)
    rows = max(1, int(round(thickness / (3 * h))))
    zs = np.linspace(0.0, -thickness, rows + 1)

    # Top grid: vertex (i, j) at (xs[i], ys[j], 0).
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    top = np.stack([X.ravel(), Y.ravel(), np.zeros(X.size)], 1)
    faces = [_grid_faces(n, ny)]   # normals +z: a(i,j), b(i+1,j), c(i+1,j+1)
    top_index = lambda i, j: i * (ny + 1) + j  # noqa: E731

    ring_ij = ([(i, 0) for i in range(n)] + [(n, j) for j in range(ny)]
               + [(i, ny) for i in range(n, 0, -1)] + [(0, j) for j in range(ny, 0, -1)])
    ring_xy = np.array([[xs[i], ys[j]] for i, j in ring_ij])
    nring = len(ring_ij)
    verts = [top]
    base = top.shape[0]
    # Wall rows below the top ring: row r (1..rows) at z = zs[r].
    ring_ids = [np.array([top_index(i, j) for i, j in ring_ij], dtype=np.int64)]
    for r in range(1, rows + 1):
        pts = np.column_stack([ring_xy, np.full(nring, zs[r])])
        verts.append(pts)
        ring_ids.append(np.arange(base, base + nring, dtype=np.int64))
        base += nring
    for r in range(rows):
        up, lo = ring_ids[r], ring_ids[r + 1]
        up2, lo2 = np.roll(up, -1), np.roll(lo, -1)
        # Ring runs counter-clockwise seen from above: outward normal needs
        # (up, lo, lo2) and (up, lo2, up2).
        faces.append(np.stack([up, lo, lo2], 1))
        faces.append(np.stack([up, lo2, up2], 1))
    # Bottom: Delaunay of the bottom ring plus a coarse interior grid.
    from scipy.spatial import Delaunay
    step = 3 * h
    gx = np.arange(-hx + step, hx - step / 2, step)
    gy = np.arange(-hy + step, hy - step / 2, step)
    GX, GY = np.meshgrid(gx, gy, indexing="ij")
    inner = np.column_stack([GX.ravel(), GY.ravel()])
    pts2 = np.concatenate([ring_xy, inner])
    tri = Delaunay(pts2)
    simp = tri.simplices
    # Drop slivers Delaunay may create along the straight boundary.
    p = pts2[simp]
    area2 = ((p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1])
             - (p[:, 1, 1] - p[:, 0, 1]) * (p[:, 2, 0] - p[:, 0, 0]))
    simp = simp[np.abs(area2) > 1e-12 * size * size]
    area2 = area2[np.abs(area2) > 1e-12 * size * size]
    simp = np.where((area2 > 0)[:, None], simp[:, ::-1], simp)  # normals -z
    bottom_ids = np.concatenate([ring_ids[-1], base + np.arange(len(inner), dtype=np.int64)])
    verts.append(np.column_stack([inner, np.full(len(inner), -thickness)]))
    faces.append(bottom_ids[simp])
    vertices = np.ascontiguousarray(np.concatenate(verts), dtype=np.float64)
    faces = np.ascontiguousarray(np.concatenate(faces), dtype=np.int64)
    return vertices, faces


# ---------------------------------------------------------------------------
# Boxes, rods, cube and sphere targets
# ---------------------------------------------------------------------------

def _merge_exact(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Merge vertices with bit-identical coordinates, keeping first-seen order."""
    uniq, first, inverse = np.unique(vertices, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first)                 # new index -> unique row, in first-seen order
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    new_faces = rank[inverse.ravel()][faces]
    return (np.ascontiguousarray(uniq[order], dtype=np.float64),
            np.ascontiguousarray(new_faces, dtype=np.int64))


def _check_counts(counts, what: str = "counts") -> tuple[int, int, int]:
    try:
        a, b, c = (int(x) for x in counts)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{what} must be three integers, got {counts!r}") from exc
    if tuple(counts) != (a, b, c) or min(a, b, c) < 1:
        raise ValueError(f"{what} must be three integers >= 1, got {counts!r}")
    return a, b, c


def box_grid(extent, counts) -> tuple[np.ndarray, np.ndarray]:
    """Closed box centred on the origin, each face a conforming regular grid.

    Parameters
    ----------
    extent : (3,) float
        Side lengths along x, y, z (all > 0).
    counts : (3,) int
        Grid cells along x, y, z.  The faces normal to z are ``counts[0] x
        counts[1]`` grids, and so on, so the grids meet edge to edge (no
        T-junctions) and the box has ``4 (a b + b c + c a)`` triangles.

    Returns
    -------
    vertices : (2 (ab + bc + ca) + 2, 3) float64
    faces : (4 (ab + bc + ca), 3) int64, outward oriented
    """
    ext = np.asarray(extent, dtype=np.float64)
    if ext.shape != (3,) or not np.all(np.isfinite(ext)) or np.any(ext <= 0):
        raise ValueError(f"extent must be three positive side lengths, got {extent!r}")
    n = _check_counts(counts)
    half = ext / 2
    axis_coords = [np.linspace(-half[k], half[k], n[k] + 1) for k in range(3)]
    verts, faces, base = [], [], 0
    for k in range(3):               # normal axis
        u, v = (k + 1) % 3, (k + 2) % 3      # (u, v, k) is a right-handed frame
        for sign in (1.0, -1.0):
            # Grid vertex (i, j) at coordinate u = cu[i], v = cv[j]; _grid_faces
            # makes triangles with normal e_u x e_v = +e_k.  Flip for -e_k.
            U, V = np.meshgrid(axis_coords[u], axis_coords[v], indexing="ij")
            p = np.empty((U.size, 3))
            p[:, u], p[:, v], p[:, k] = U.ravel(), V.ravel(), sign * half[k]
            verts.append(p)
            faces.append(_grid_faces(n[u], n[v], offset=base, flip=sign < 0))
            base += p.shape[0]
    return _merge_exact(np.concatenate(verts), np.concatenate(faces))


def cube_target(size: float = 2.0, counts=(50, 50, 59)) -> tuple[np.ndarray, np.ndarray]:
    """The paper's cube: a ``size``-sided cube centred on the origin.

    The default ``counts = (50, 50, 59)`` gives exactly 33,600 triangles (the
    paper's count; ``4 (50*50 + 50*59 + 59*50) = 33,600``).  33,600 is not
    ``12 n^2`` for any integer n, so the top and bottom are 50 x 50 square
    grids and the four walls 50 x 59 grids of cells 2/50 by 2/59 (aspect
    1.18), conforming at every cube edge.  Volume is ``size**3`` (8 for the
    default) to rounding.

    Returns
    -------
    vertices : (16,802, 3) float64 for the default
    faces : (33,600, 3) int64, outward oriented
    """
    if not (np.isfinite(size) and size > 0):
        raise ValueError(f"size must be a positive number, got {size!r}")
    return box_grid((size, size, size), counts)


def rod_target(length: float = 2.0, width: float = 0.4, n: int = 80,
               height: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """A rectangular rod: a box elongated along x, centred on the origin.

    Parameters
    ----------
    length : float
        Extent along x.
    width : float
        Extent along y.
    n : int
        Cells along the length (``>= 1``).  The cross-section gets cells of
        about the same size: ``max(2, round(width / (length / n)))`` along y
        and likewise along z, so a twist or bend has vertices to act on.
    height : float, optional
        Extent along z; defaults to ``width`` (square cross-section).

    Returns
    -------
    vertices : (k, 3) float64
    faces : (m, 3) int64, outward oriented; volume ``length * width * height``.
    """
    height = width if height is None else height
    for name, val in (("length", length), ("width", width), ("height", height)):
        if not (isinstance(val, (int, float, np.floating, np.integer)) and np.isfinite(val) and val > 0):
            raise ValueError(f"{name} must be a positive number, got {val!r}")
    if int(n) != n or n < 1:
        raise ValueError(f"n must be an integer >= 1, got {n!r}")
    h = length / int(n)
    ny = max(2, int(round(width / h)))
    nz = max(2, int(round(height / h)))
    return box_grid((length, width, height), (int(n), ny, nz))


def _icosahedron() -> tuple[np.ndarray, np.ndarray]:
    t = (1.0 + 5 ** 0.5) / 2
    v = np.array([[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0],
                  [0, -1, t], [0, 1, t], [0, -1, -t], [0, 1, -t],
                  [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]], dtype=np.float64)
    f = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11],
                  [1, 5, 9], [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8],
                  [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9],
                  [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]], dtype=np.int64)
    return v / np.linalg.norm(v, axis=1, keepdims=True), f


def _geodesic_sphere(frequency: int) -> tuple[np.ndarray, np.ndarray]:
    """Unit geodesic sphere: each icosahedron face cut into frequency^2 triangles."""
    ico_v, ico_f = _icosahedron()
    m = frequency
    verts, faces, base = [], [], 0
    # Barycentric lattice (i, j) with i + j <= m on each face.
    idx = {}
    pts = []
    for i in range(m + 1):
        for j in range(m + 1 - i):
            idx[i, j] = len(pts)
            pts.append((i, j))
    pts = np.array(pts, dtype=np.float64) / m
    tri = []
    for i in range(m):
        for j in range(m - i):
            tri.append((idx[i, j], idx[i + 1, j], idx[i, j + 1]))
            if i + j < m - 1:
                tri.append((idx[i + 1, j], idx[i + 1, j + 1], idx[i, j + 1]))
    tri = np.array(tri, dtype=np.int64)
    for a, b, c in ico_f:
        A, B, C = ico_v[a], ico_v[b], ico_v[c]
        p = (1 - pts[:, :1] - pts[:, 1:]) * A + pts[:, :1] * B + pts[:, 1:] * C
        # Snap the shared-edge points to a canonical form so duplicates are exact.
        verts.append(p)
        faces.append(tri + base)
        base += p.shape[0]
    v = np.concatenate(verts)
    v = np.round(v, 12)
    v, f = _merge_exact(v, np.concatenate(faces))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    return v, f


def icosphere_target(radius: float = 0.8, frequency: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The paper's sphere target: 11,200 triangles on a sphere of ``radius``.

    No geodesic (icosahedral) sphere has 11,200 triangles: those have
    ``20 T`` with ``T = a^2 + ab + b^2``, and 560 is not of that form (the
    prime 5 divides it once).  So the default (``frequency=None``) is a
    *spherified cube*: a box grid of 28 x 28 x 36 cells
    (``4 (28*28 + 28*36 + 36*28) = 11,200`` triangles) mapped with the
    equal-angle (tangent) warp and projected onto the sphere.  Every vertex
    lies on the sphere; cells are at most 1.29 : 1 in angle.

    With an integer ``frequency`` you get a true geodesic icosphere with
    ``20 frequency^2`` triangles instead (23 -> 10,580, 24 -> 11,520).

    The default radius 0.8 gives the paper's volume, 2.132 (Table 1): the
    polyhedron's volume lies in ``[4/3 pi h^3, 4/3 pi r^3]`` where ``h`` is
    the smallest distance from the centre to a face plane.

    Returns
    -------
    vertices : (n, 3) float64, all at distance ``radius`` from the origin
    faces : (m, 3) int64, outward oriented
    """
    if not (isinstance(radius, (int, float, np.floating, np.integer)) and np.isfinite(radius) and radius > 0):
        raise ValueError(f"radius must be a positive number, got {radius!r}")
    if frequency is None:
        v, f = box_grid((2.0, 2.0, 2.0), (28, 28, 36))
        w = np.tan(np.pi / 4 * v)            # equal-angle warp of each face
        v = w / np.linalg.norm(w, axis=1, keepdims=True)
    else:
        if int(frequency) != frequency or frequency < 1:
            raise ValueError(f"frequency must be an integer >= 1 or None, got {frequency!r}")
        v, f = _geodesic_sphere(int(frequency))
    return np.ascontiguousarray(v * radius), f


def uv_sphere(radius: float = 1.0, n_theta: int = 32, n_phi: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """Latitude-longitude sphere (for display of the analytic sphere tool).

    ``2 n_theta (n_phi - 1)`` triangles; vertices on the sphere; two poles.
    """
    z = np.cos(np.linspace(0, np.pi, n_phi + 1))[1:-1]
    r = np.sqrt(1 - z * z)
    profile = np.column_stack([r, z])[::-1]   # bottom to top, poles excluded
    return _revolve(profile * radius, -radius, radius, n_theta)


# ---------------------------------------------------------------------------
# Surfaces of revolution: the chess pawn
# ---------------------------------------------------------------------------

def _revolve(profile: np.ndarray, z_bottom: float, z_top: float, n_theta: int) -> tuple[np.ndarray, np.ndarray]:
    """Revolve an open profile about the z axis and close it with two poles.

    Parameters
    ----------
    profile : (k, 2) float
        ``(r, z)`` points from the bottom to the top, all with ``r > 0``.
    z_bottom, z_top : float
        Heights of the pole vertices on the axis.
    n_theta : int
        Vertices per ring (>= 3).

    Returns
    -------
    vertices : (k n_theta + 2, 3) float64; faces : (2 k n_theta, 3) int64
    """
    k = profile.shape[0]
    th = np.linspace(0.0, 2 * np.pi, n_theta, endpoint=False)
    ring = np.column_stack([np.cos(th), np.sin(th)])
    v = np.empty((k * n_theta + 2, 3))
    v[0] = (0.0, 0.0, z_bottom)
    v[1:-1, :2] = (profile[:, 0, None, None] * ring[None]).reshape(-1, 2)
    v[1:-1, 2] = np.repeat(profile[:, 1], n_theta)
    v[-1] = (0.0, 0.0, z_top)
    top = k * n_theta + 1
    j = np.arange(n_theta)
    jn = (j + 1) % n_theta
    faces = [np.column_stack([np.zeros(n_theta, np.int64), 1 + jn, 1 + j])]   # bottom fan, normal -z
    for r in range(k - 1):
        a, b = 1 + r * n_theta + j, 1 + r * n_theta + jn
        c, d = a + n_theta, b + n_theta
        # Quad a (theta, lower), b (theta+, lower), d (theta+, upper), c (theta, upper): outward.
        faces.append(np.column_stack([a, b, d]))
        faces.append(np.column_stack([a, d, c]))
    base = 1 + (k - 1) * n_theta
    faces.append(np.column_stack([base + j, base + jn, np.full(n_theta, top)]))
    return np.ascontiguousarray(v), np.ascontiguousarray(np.concatenate(faces), dtype=np.int64)


def _pawn_profile_polyline() -> np.ndarray:
    """Dense (r, z) outline of a Staunton-like pawn, base at z = 0, top at 0.97.

    Runs from the rim of the base to just below the top of the head; the two
    points on the axis are added by the caller.
    """
    def arc(cx, cz, rad, a0, a1, n=40):
        a = np.radians(np.linspace(a0, a1, n))
        return np.column_stack([cx + rad * np.cos(a), cz + rad * np.sin(a)])

    def line(p, q, n=10):
        s = np.linspace(0, 1, n)[:, None]
        return (1 - s) * np.asarray(p, float) + s * np.asarray(q, float)

    head_c, head_r, neck_r = 0.80, 0.17, 0.085
    z_neck = head_c - np.sqrt(head_r ** 2 - neck_r ** 2)
    a_neck = np.degrees(np.arctan2(z_neck - head_c, neck_r))
    t = np.linspace(0.0, 1.0, 60)
    parts = [
        line((0.33, 0.0), (0.33, 0.035)),                 # base side
        arc(0.30, 0.035, 0.03, 0.0, 90.0),                # base bevel
        line((0.30, 0.065), (0.265, 0.067)),              # step in
        arc(0.265, 0.095, 0.028, -90.0, 100.0),           # bead (a torus)
        line((0.2601, 0.1226), (0.22, 0.14)),
        np.column_stack([0.095 + 0.125 * (1 - t) ** 2.2,  # flared, concave stem
                         0.14 + 0.41 * t]),
        line((0.095, 0.55), (0.18, 0.575)),               # collar underside
        arc(0.18, 0.59, 0.015, -90.0, 90.0),              # collar rim
        line((0.18, 0.605), (0.095, 0.62)),               # collar top
        line((0.095, 0.62), (neck_r, z_neck)),            # neck
        arc(0.0, head_c, head_r, a_neck, 89.0, 80),       # head
    ]
    pts = np.concatenate(parts)
    keep = np.ones(len(pts), bool)
    keep[1:] = np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9
    return pts[keep]


def pawn(n_theta: int = 64, n_profile: int = 80, height: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """A chess pawn: a 2-D outline revolved about z, closed with pole vertices.

    Parameters
    ----------
    n_theta : int
        Vertices around each ring (``>= 3``).
    n_profile : int
        Rings along the outline, spaced evenly by arc length (``>= 2``).
    height : float
        Height from the base (z = 0) to the top of the head; the base
        diameter is ``0.66 height``.

    Returns
    -------
    vertices : (n_profile n_theta + 2, 3) float64
    faces : (2 n_profile n_theta, 3) int64, outward oriented (10,240 for the default)
    """
    if int(n_theta) != n_theta or n_theta < 3:
        raise ValueError(f"n_theta must be an integer >= 3, got {n_theta!r}")
    if int(n_profile) != n_profile or n_profile < 2:
        raise ValueError(f"n_profile must be an integer >= 2, got {n_profile!r}")
    if not (np.isfinite(height) and height > 0):
        raise ValueError(f"height must be a positive number, got {height!r}")
    dense = _pawn_profile_polyline()
    # Full outline includes the two axis points; resample the interior evenly.
    top = np.array([[0.0, 0.80 + 0.17]])
    full = np.concatenate([[[0.0, 0.0]], dense, top])
    s = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(full, axis=0), axis=1))])
    t = np.linspace(0, s[-1], int(n_profile) + 2)[1:-1]
    prof = np.column_stack([np.interp(t, s, full[:, 0]), np.interp(t, s, full[:, 1])])
    scale = height / top[0, 1]
    return _revolve(prof * scale, 0.0, top[0, 1] * scale, int(n_theta))


def capsule(length: float = 1.0, radius: float = 0.08, n_theta: int = 48,
            n_profile: int = 64) -> tuple[np.ndarray, np.ndarray]:
    """A capsule (a rod with hemispherical ends) along x, centred on the origin.

    Parameters
    ----------
    length : float
        Tip to tip, ``> 2 radius``.
    radius : float
        Of the cylinder and the two caps (``> 0``).
    n_theta : int
        Vertices around each ring (``>= 3``).
    n_profile : int
        Rings along the outline, spaced evenly by arc length (``>= 4``).

    Returns
    -------
    vertices : (n_profile n_theta + 2, 3) float64
    faces : (2 n_profile n_theta, 3) int64, outward oriented
    """
    if not (np.isfinite(radius) and radius > 0 and np.isfinite(length) and length > 2 * radius):
        raise ValueError(f"a capsule needs radius > 0 and length > 2 radius, got length={length!r}, "
                         f"radius={radius!r}")
    if int(n_theta) != n_theta or n_theta < 3:
        raise ValueError(f"n_theta must be an integer >= 3, got {n_theta!r}")
    if int(n_profile) != n_profile or n_profile < 4:
        raise ValueError(f"n_profile must be an integer >= 4, got {n_profile!r}")
    half = 0.5 * length - radius                      # half the cylinder's length
    cap = 0.5 * np.pi * radius
    # Arc length along the outline from the bottom pole: cap, cylinder, cap.
    t = np.linspace(0.0, 2 * cap + 2 * half, int(n_profile) + 2)[1:-1]
    a = np.where(t < cap, t / radius, np.where(t > cap + 2 * half, (t - 2 * half) / radius, 0.5 * np.pi))
    r = radius * np.sin(a)
    z = np.where(t < cap, -half - radius * np.cos(a),
                 np.where(t > cap + 2 * half, half - radius * np.cos(a), t - cap - half))
    v, f = _revolve(np.column_stack([r, z]), -half - radius, half + radius, int(n_theta))
    # About y by +90 degrees: the axis z goes to x, keeping the orientation.
    return np.ascontiguousarray(np.column_stack([v[:, 2], v[:, 1], -v[:, 0]])), f


# ---------------------------------------------------------------------------
# The open hand: an implicit function built from primitives
# ---------------------------------------------------------------------------
# A right hand seen from above (its back), in build units: the hand lies
# along the xy plane, fingers along +y, the palm facing -z, the thumb on the
# -x side.  About 1.74 long (y), 1.30 wide (x, thumb included) and 0.30
# thick (z, the flexed fingertips included); the palm is 0.9 from the heel
# to the knuckles.  Proportions follow an adult hand (1 unit ~ 11 cm).


class HandPalm(NamedTuple):
    """The palm's core, a doubly curved plate offset by ``radius``.

    The plate is the surface swept by an arc across the hand (in the xz
    plane: radius ``arch[0]``, from ``x = -half_width`` to ``+half_width``)
    turned about an axis parallel to x (radius ``arch[1]``) for ``y`` in
    ``y_range``; its apex, the highest point, is ``(0, apex_y, 0)``.  So the
    back of the hand is domed and the palm below it cupped, both ways.
    """

    arch: tuple[float, float]
    half_width: float
    y_range: tuple[float, float]
    apex_y: float
    radius: float


class HandFinger(NamedTuple):
    """One finger: three phalanges as round cones joined at the knuckles.

    ``mcp_xy`` is the knuckle joint (metacarpophalangeal) in the palm; its z
    follows the palm's arch (:func:`_hand_arch_z`).  The finger points
    ``spread_deg`` away from +y (positive towards +x), its phalanges are
    ``lengths`` long (proximal, middle, distal), its radii are given at the
    MCP, PIP and DIP joints and at the tip, and each joint bends the finger
    ``flexion_deg`` further towards the palm side (-z).
    """

    mcp_xy: tuple[float, float]
    spread_deg: float
    lengths: tuple[float, float, float]
    radii: tuple[float, float, float, float]
    flexion_deg: tuple[float, float, float]


#: The palm's core plate.
HAND_PALM = HandPalm(arch=(0.8, 3.0), half_width=0.25, y_range=(-0.34, 0.27), apex_y=-0.04, radius=0.09)
#: Fleshy pads on the palm, round cones ``(a (3,), b (3,), radius at a, radius at b)``: the heel
#: of the hand, the hypothenar (little-finger side) and the thenar eminence (the ball of the
#: thumb, up to the thumb's MCP joint).  They reach lower than the plate, so the palm is cupped.
HAND_PADS = (
    ((-0.10, -0.39, -0.02), (0.12, -0.40, -0.02), 0.115, 0.115),
    ((0.19, -0.38, -0.035), (0.26, 0.14, -0.035), 0.11, 0.085),
    ((-0.14, -0.34, -0.04), (-0.40, -0.04, -0.065), 0.125, 0.10),
)
#: Index, middle, ring, little finger (the middle is the longest, the little the shortest).
HAND_FINGERS = (
    HandFinger((-0.265, 0.35), -9.0, (0.345, 0.20, 0.135), (0.087, 0.081, 0.074, 0.066), (1.0, 7.0, 4.0)),
    HandFinger((-0.088, 0.38), -1.5, (0.39, 0.235, 0.15), (0.090, 0.084, 0.076, 0.068), (1.0, 7.0, 4.0)),
    HandFinger((0.088, 0.36), 7.0, (0.36, 0.225, 0.145), (0.086, 0.080, 0.072, 0.064), (1.0, 7.0, 4.0)),
    HandFinger((0.255, 0.30), 17.0, (0.28, 0.16, 0.13), (0.076, 0.070, 0.063, 0.057), (1.0, 6.0, 4.0)),
)
#: The finger joints sit this far above the palm plate's mid-surface.
HAND_MCP_LIFT = 0.02
#: The thumb's joints (CMC in the heel of the palm, MCP, IP, tip) and its radii there: the
#: metacarpal and two phalanges leave the palm's -x side at about 45 degrees to the fingers,
#: below the palm plane (towards the palm side).
HAND_THUMB = (np.array([(-0.16, -0.30, -0.04), (-0.45, -0.02, -0.08), (-0.62, 0.15, -0.085),
                        (-0.74, 0.28, -0.08)]), (0.105, 0.097, 0.090, 0.078))
#: The web between the thumb and the index finger, a thin round cone.
HAND_THUMB_WEB = ((-0.46, 0.02, -0.04), (-0.27, 0.30, -0.02), 0.045, 0.05)
#: Knuckle bulges, spheres at the joints: radius / the finger's radius there at the MCP joints
#: and at the others, and how far (in the same radii) they sit towards the back of the hand.
HAND_KNUCKLES = (1.12, 1.05, 0.2)
#: Polynomial smooth-union widths: the palm's pieces (plate, pads, MCP knuckles, the thumb's
#: root, the web), a finger's root, and the finger joints.
HAND_BLEND = (0.08, 0.06, 0.03)


def _hand_arch_z(x: float, y: float) -> float:
    """Height of the palm plate's mid-surface above (x, y) (0 at the apex), continued past its ends."""
    rx, ry = HAND_PALM.arch
    return float(np.sqrt(rx * rx - x * x) - rx + np.sqrt(ry * ry - (y - HAND_PALM.apex_y) ** 2) - ry)


def _rotate(v: np.ndarray, axis: np.ndarray, deg: float) -> np.ndarray:
    """``v`` turned about the unit vector ``axis`` by ``deg`` degrees (right-hand rule)."""
    t = np.radians(deg)
    return v * np.cos(t) + np.cross(axis, v) * np.sin(t) + axis * (axis @ v) * (1.0 - np.cos(t))


def hand_finger_joints(finger: HandFinger) -> np.ndarray:
    """Centres of a finger's MCP, PIP and DIP joints and of its tip, (4, 3) float64."""
    x, y = finger.mcp_xy
    s = np.radians(finger.spread_deg)
    d = np.array([np.sin(s), np.cos(s), 0.0])
    across = np.array([np.cos(s), -np.sin(s), 0.0])     # d x z: turning about it by -a bends towards -z
    joints = [np.array([x, y, _hand_arch_z(x, y) + HAND_MCP_LIFT])]
    bend = 0.0
    for length, flex in zip(finger.lengths, finger.flexion_deg):
        bend += flex
        joints.append(joints[-1] + length * _rotate(d, across, -bend))
    return np.array(joints)


def _hand_pieces() -> tuple:
    """The hand's primitives in union order: ``(kind, parameters, blend width)``."""
    k_palm, k_root, k_joint = HAND_BLEND
    mcp_bulge, bulge, lift = HAND_KNUCKLES
    up = np.array([0.0, 0.0, 1.0])
    pieces = [("cone", pad, k_palm) for pad in HAND_PADS]
    pieces.append(("cone", HAND_THUMB_WEB, k_palm))
    for finger in HAND_FINGERS:
        j, r = hand_finger_joints(finger), finger.radii
        pieces.append(("sphere", (j[0] + lift * r[0] * up, mcp_bulge * r[0]), k_palm))
        for i in range(3):
            pieces.append(("cone", (j[i], j[i + 1], r[i], r[i + 1]), k_root if i == 0 else k_joint))
        for i in (1, 2):
            pieces.append(("sphere", (j[i] + lift * r[i] * up, bulge * r[i]), k_joint))
    j, r = HAND_THUMB
    for i in range(3):
        pieces.append(("cone", (j[i], j[i + 1], r[i], r[i + 1]), k_palm if i == 0 else k_joint))
    for i in (1, 2):
        pieces.append(("sphere", (j[i] + lift * r[i] * up, bulge * r[i]), k_joint))
    return tuple(pieces)


def _sd_sphere(p: np.ndarray, c, r: float) -> np.ndarray:
    return np.linalg.norm(p - np.asarray(c, np.float64), axis=1) - r


def _sd_round_cone(p: np.ndarray, a, b, ra: float, rb: float) -> np.ndarray:
    """Exact signed distance to the convex hull of the spheres (a, ra) and (b, rb) (a tapered capsule)."""
    a = np.asarray(a, np.float64)
    ba = np.asarray(b, np.float64) - a
    l2 = float(ba @ ba)
    rr = ra - rb
    a2 = l2 - rr * rr                                 # > 0: neither sphere holds the other
    pa = p - a
    y = pa @ ba
    z = y - l2
    w = pa * l2 - y[:, None] * ba
    x2 = np.einsum("ij,ij->i", w, w)
    y2 = y * y * l2
    z2 = z * z * l2
    k = np.sign(rr) * rr * rr * x2
    to_b = np.sqrt(x2 + z2) / l2 - rb                 # nearest point on the cap of b
    to_a = np.sqrt(x2 + y2) / l2 - ra                 # on the cap of a
    side = (np.sqrt(x2 * a2 / l2) + y * rr) / l2 - ra  # on the cone between them
    return np.where(np.sign(z) * a2 * z2 > k, to_b, np.where(np.sign(y) * a2 * y2 < k, to_a, side))


def _sd_palm(p: np.ndarray) -> np.ndarray:
    """Exact signed distance to :data:`HAND_PALM`'s plate.

    The nearest point of a surface of revolution lies in the meridian plane
    of ``p`` (the plane through the axis) when ``p``'s angle about the axis
    is in the swept range, and otherwise in the plane at the nearer end; in
    that plane it is the nearest point of the arc.
    """
    rx, ry = HAND_PALM.arch
    phi0 = np.arcsin(HAND_PALM.half_width / rx)
    th0, th1 = (np.arcsin((y - HAND_PALM.apex_y) / ry) for y in HAND_PALM.y_range)
    vy = p[:, 1] - HAND_PALM.apex_y                   # from the axis, through (apex_y, -ry)
    vz = p[:, 2] + ry
    th = np.clip(np.arctan2(vy, vz), th0, th1)
    s = vy * np.sin(th) + vz * np.cos(th)             # in the meridian plane: (x, s)
    off = vy * np.cos(th) - vz * np.sin(th)           # out of it (0 inside the swept range)
    cu, cs = p[:, 0], s - (ry - rx)                   # from the arc's centre (0, ry - rx)
    on_arc = np.abs(np.arctan2(cu, cs)) <= phi0
    to_end = np.hypot(np.abs(cu) - rx * np.sin(phi0), cs - rx * np.cos(phi0))
    planar = np.where(on_arc, np.abs(np.hypot(cu, cs) - rx), to_end)
    return np.hypot(planar, off) - HAND_PALM.radius


def _smooth_min(a: np.ndarray, b: np.ndarray, k: float) -> np.ndarray:
    """Polynomial smooth minimum (quadratic, width k): equals min where |a-b| >= k."""
    h = np.maximum(k - np.abs(a - b), 0.0) / k
    return np.minimum(a, b) - h * h * k * 0.25


_HAND_PIECES = _hand_pieces()


def open_hand_sdf(points) -> np.ndarray:
    """Signed distance to an open right hand (fingers spread), positive outside.

    The palm is a doubly curved plate (:data:`HAND_PALM`, domed on the back,
    cupped underneath) with fleshy pads at the heel and under the thumb and
    the little finger (:data:`HAND_PADS`).  Each finger (:data:`HAND_FINGERS`)
    is three tapered capsules (round cones) bent slightly towards the palm at
    each joint, with a sphere bulging at every knuckle
    (:data:`HAND_KNUCKLES`) and a rounded tip; the thumb (:data:`HAND_THUMB`)
    is a metacarpal rooted in the thenar pad and two phalanges, angled below
    the palm plane, joined to the index by a web.  All pieces are joined by
    polynomial smooth unions (:data:`HAND_BLEND`).  Every piece's distance
    is exact, so outside the hand and away from the blend zones (where two
    pieces' distances differ by less than the blend width ``k``) this is the
    exact Euclidean distance to the union; inside overlaps it is a lower
    bound on the depth; in a blend it is smaller by at most ``k / 4`` for
    each blend acting there (it rounds the creases and webs the fingers).
    It is 1-Lipschitz everywhere.

    Build units: the hand is about 1.74 long (y), 1.30 wide (x, thumb
    included) and 0.30 thick (z); :func:`curlsculpt.core.tool.library.load_tool` rescales it.

    Parameters
    ----------
    points : (n, 3) array_like

    Returns
    -------
    (n,) float64
    """
    p = as_vertices(points, "points")
    d = _sd_palm(p)
    for kind, params, k in _HAND_PIECES:
        piece = _sd_round_cone(p, *params) if kind == "cone" else _sd_sphere(p, *params)
        d = _smooth_min(d, piece, k)
    return d


def mesh_implicit(sdf, lo, hi, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Marching cubes (``igl.marching_cubes``) of ``sdf = 0`` on a regular grid.

    Parameters
    ----------
    sdf : callable
        ``(k, 3) -> (k,)`` signed distance, positive outside.
    lo, hi : (3,) float
        Corners of the sampled box; the surface must lie strictly inside.
    spacing : float
        Grid spacing.

    Returns
    -------
    vertices : (n, 3) float64
    faces : (m, 3) int64, oriented outwards (positive volume)
    """
    import igl
    lo = np.asarray(lo, np.float64)
    hi = np.asarray(hi, np.float64)
    if not (spacing > 0):
        raise ValueError(f"spacing must be positive, got {spacing!r}")
    n = np.ceil((hi - lo) / spacing).astype(int) + 1
    xs = [lo[k] + spacing * np.arange(n[k]) for k in range(3)]
    Z, Y, X = np.meshgrid(xs[2], xs[1], xs[0], indexing="ij")   # x fastest
    grid = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
    values = np.asarray(sdf(grid), dtype=np.float64)
    border = np.concatenate([values.reshape(n[2], n[1], n[0])[idx].ravel() for idx in
                             (np.s_[0], np.s_[-1], np.s_[:, 0], np.s_[:, -1], np.s_[:, :, 0], np.s_[:, :, -1])])
    if border.min() <= 0:
        raise ValueError("the implicit surface reaches the border of the sampled box: enlarge lo/hi")
    V, F, _ = igl.marching_cubes(values, grid, int(n[0]), int(n[1]), int(n[2]), 0.0)
    V = np.ascontiguousarray(V, dtype=np.float64)
    F = np.ascontiguousarray(F, dtype=np.int64)
    if signed_volume(V, F) < 0:
        F = np.ascontiguousarray(F[:, ::-1])
    return V, F


def project_to_implicit(sdf, vertices: np.ndarray, steps: int = 4, h: float = 1e-5) -> np.ndarray:
    """Move points onto ``sdf = 0`` by Newton steps along the (central-difference) gradient.

    Returns a new (n, 3) float64 array; ``sdf`` must be close to a distance
    (unit gradient) near the points.
    """
    p = np.array(vertices, dtype=np.float64)
    eye = np.eye(3) * h
    for _ in range(steps):
        d = sdf(p)
        g = np.column_stack([(sdf(p + eye[k]) - sdf(p - eye[k])) / (2 * h) for k in range(3)])
        g2 = np.maximum(np.einsum("ij,ij->i", g, g), 1e-12)
        p -= (d / g2)[:, None] * g
    return p


def open_hand_mesh(spacing: float = 0.01, n_faces: int = 16000) -> tuple[np.ndarray, np.ndarray]:
    """Triangle mesh of :func:`open_hand_sdf` (build units).

    Marching cubes at ``spacing``, decimated with ``igl.decimate`` (shortest
    edge collapse) to at most ``n_faces`` triangles, then every vertex is
    projected back onto the implicit surface.  ``scripts/build_hand.py`` ships
    the result as ``resources/hand_open.ply``.

    Returns
    -------
    vertices : (n, 3) float64
    faces : (m <= n_faces, 3) int64, closed, manifold, outward oriented
    """
    import igl

    V, F = mesh_implicit(open_hand_sdf, (-0.95, -0.65, -0.3), (0.6, 1.35, 0.25), spacing)
    if F.shape[0] > n_faces:
        U, G, _, _ = igl.decimate(np.asfortranarray(V), np.asfortranarray(F.astype(np.int32)),
                                  int(n_faces), False)
        V = np.ascontiguousarray(U, dtype=np.float64)
        F = np.ascontiguousarray(G, dtype=np.int64)
        used = np.unique(F)
        remap = np.full(V.shape[0], -1, np.int64)
        remap[used] = np.arange(used.size)
        V, F = V[used], remap[F]
    V = project_to_implicit(open_hand_sdf, V)
    problems = closed_manifold_problems(V, F)
    if problems:
        raise MeshError("open hand mesh: " + "; ".join(problems))
    return V, F


def _zip_rings(inner, inner_angles, outer, outer_angles) -> list:
    """Triangles (counter-clockwise seen from +z) between two closed rings of vertex ids.

    Each ring's vertices are listed by increasing angle in [0, 2 pi); the
    strip is walked by angle, each step taking the ring whose next vertex
    comes first.
    """
    tris = []
    i = j = 0
    ni, no = len(inner), len(outer)
    while i < ni or j < no:
        a_in = inner_angles[(i + 1) % ni] + (2 * np.pi if i + 1 >= ni else 0.0)
        a_out = outer_angles[(j + 1) % no] + (2 * np.pi if j + 1 >= no else 0.0)
        if j < no and (i >= ni or a_out <= a_in):
            tris.append((inner[i % ni], outer[j % no], outer[(j + 1) % no]))
            j += 1
        else:
            tris.append((inner[i % ni], outer[j % no], inner[(i + 1) % ni]))
            i += 1
    return tris


def disc_target(radius: float = 0.9, thickness: float = 0.3, rings: int = 45) -> tuple[np.ndarray, np.ndarray]:
    """A closed round disc (a coin of clay), its top at z = 0, centred on the z axis.

    Top and bottom are polar grids: a centre vertex and ``rings`` rings,
    ring ``i`` at radius ``i h`` (``h = radius / rings``) with ``6 i``
    vertices, so the triangles are near-equilateral everywhere; the wall has
    rows about ``h`` tall.  A rotation about z maps the disc onto itself,
    which is what the Tai Chi scene (Fig. 12, a bend about z) needs.

    Returns
    -------
    vertices : (k, 3) float64
    faces : (m, 3) int64, outward oriented
    """
    if not (np.isfinite(radius) and radius > 0 and np.isfinite(thickness) and thickness > 0):
        raise ValueError(f"radius and thickness must be positive lengths, got {radius!r}, {thickness!r}")
    if int(rings) != rings or rings < 1:
        raise ValueError(f"rings must be an integer >= 1, got {rings!r}")
    rings = int(rings)
    h = radius / rings
    pts: list = []

    def polar(z):
        pts.append((0.0, 0.0, z))
        ids, angles = [[len(pts) - 1]], [[0.0]]
        for i in range(1, rings + 1):
            a = 2 * np.pi * np.arange(6 * i) / (6 * i)
            start = len(pts)
            pts.extend(zip(i * h * np.cos(a), i * h * np.sin(a), np.full(6 * i, z)))
            ids.append(list(range(start, start + 6 * i)))
            angles.append(list(a))
        tris = [(ids[0][0], ids[1][j], ids[1][(j + 1) % 6]) for j in range(6)]
        for i in range(1, rings):
            tris += _zip_rings(ids[i], angles[i], ids[i + 1], angles[i + 1])
        return ids[-1], tris

    top_rim, top = polar(0.0)
    bottom_rim, bottom = polar(-float(thickness))
    faces = top + [(a, c, b) for a, b, c in bottom]          # the bottom faces -z
    n_rows = max(1, int(np.ceil(thickness / h)))
    k = 6 * rings
    a = 2 * np.pi * np.arange(k) / k
    rows = [top_rim]
    for r in range(1, n_rows):
        start = len(pts)
        pts.extend(zip(radius * np.cos(a), radius * np.sin(a), np.full(k, -thickness * r / n_rows)))
        rows.append(list(range(start, start + k)))
    rows.append(bottom_rim)
    j = np.arange(k)
    jn = (j + 1) % k
    for up, lo in zip(rows[:-1], rows[1:]):
        up, lo = np.asarray(up), np.asarray(lo)
        faces += list(zip(up[j], lo[j], lo[jn])) + list(zip(up[j], lo[jn], up[jn]))
    return np.asarray(pts, dtype=np.float64), np.asarray(faces, dtype=np.int64)
