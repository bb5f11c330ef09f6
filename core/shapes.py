"""Procedural targets and tools, as (vertices, faces) arrays.

All shapes are closed, manifold and oriented outwards (positive volume).
Units are scene units; z is up.
"""
from __future__ import annotations

import numpy as np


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


def earth_slab(n: int = 75, size: float = 2.0, thickness: float = 0.5,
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
