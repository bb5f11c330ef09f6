"""Signed distance of a tool, in the tool's own frame.

Sign convention: ``d > 0`` outside the tool, ``d < 0`` inside (the opposite
of ``trimesh.proximity.signed_distance``).  Units are scene units.

Two kinds of tool distance exist:

* :class:`SphereSDF`: the analytic ``d = |x| - radius`` (centred on the tool's
  pivot).
* :class:`SignedDistanceGrid`: any closed mesh, sampled once on a regular grid
  (libigl, pseudonormal signs) and interpolated by a cubic B-spline with
  prefiltered coefficients.  Value and gradient both come from the spline, so
  ``d`` is C2 and the curl field built on it is exactly divergence free.

Both expose ``evaluate(points) -> (d, grad)`` (the numpy reference used by the
tests) and ``kernel_args()``, the flat arrays the numba kernels read.
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np

from curlsculpt.core import constants
from curlsculpt.core.constants import SDF_BVH_LEAF_SIZE, SDF_EXACT_CELLS, SDF_SIGN_SAFE_CELLS, SDF_TOL_CELLS
from curlsculpt.core.geometry.io import write_atomically
from curlsculpt.core.geometry.mesh import MeshError, as_faces, as_vertices, closed_manifold_problems
from curlsculpt.core.tool._sdf_kernels import _bvh_bounds, _bvh_build, _grid_unsigned_distance
from curlsculpt.core.tool.tool_arrays import ToolAtPose, ToolShape, TriangleBvh


def _unit_axis(axis) -> np.ndarray:
    """``axis`` as a (3,) float64 unit vector; ValueError for anything else."""
    a = np.asarray(axis, dtype=np.float64)
    n = float(np.linalg.norm(a)) if a.shape == (3,) else 0.0
    if not (np.isfinite(n) and n > 0.0):
        raise ValueError(f"revolution_axis must be a finite non-zero 3-vector, got {axis!r}")
    return a / n


class SphereSDF:
    """Analytic signed distance of a sphere centred on the tool pivot.

    Parameters
    ----------
    radius : float
        Sphere radius, scene units, ``> 0``.
    """

    kind = constants.TOOL_SPHERE

    def __init__(self, radius: float):
        radius = float(radius)
        if not np.isfinite(radius) or radius <= 0:
            raise ValueError(f"sphere radius must be a positive finite number, got {radius!r}")
        self.radius = radius
        self.bounding_radius = radius
        self.max_band = np.inf
        #: The sphere turns into itself about every axis through its centre (the session knows it by ``kind``).
        self.revolution_axis = None
        self.spacing = radius / 16.0  # feature size used for detail refinement
        # Built once: the kernels read them every frame.
        self._args = ToolShape(self.kind, np.array([radius]), np.zeros((1, 1, 1)), np.zeros(3), 1.0)

    def evaluate(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distance ``d`` (n,) float64 and its gradient ``grad`` (n, 3) float64, unit length (zero at the
        centre), at ``points`` (n, 3) float64 in the tool frame."""
        r = np.linalg.norm(points, axis=1)
        safe = np.where(r > 0, r, 1.0)
        grad = np.where((r > 0)[:, None], points / safe[:, None], 0.0)
        return r - self.radius, grad

    def kernel_args(self) -> ToolShape:
        return self._args

    def __repr__(self) -> str:
        return f"SphereSDF(radius={self.radius:g})"


# Cubic B-spline basis on [0, 1) for the four coefficients i-1, i, i+1, i+2.
def _bspline_weights(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Weights (n, 4) and their derivatives (n, 4) for fractions ``t`` (n,)."""
    t2, t3 = t * t, t * t * t
    s = 1.0 - t
    w = np.stack([s * s * s / 6.0,
                  (3.0 * t3 - 6.0 * t2 + 4.0) / 6.0,
                  (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) / 6.0,
                  t3 / 6.0], axis=1)
    dw = np.stack([-0.5 * s * s,
                   0.5 * (3.0 * t2 - 4.0 * t),
                   0.5 * (-3.0 * t2 + 2.0 * t + 1.0),
                   0.5 * t2], axis=1)
    return w, dw


class SignedDistanceGrid:
    """Cubic B-spline interpolant of a sampled signed distance.

    Attributes
    ----------
    coeffs : (nx, ny, nz) float64
        Prefiltered B-spline coefficients; node ``(i, j, k)`` sits at
        ``origin + spacing * (i, j, k)``.
    origin : (3,) float64
    spacing : float
        Grid spacing: the tool's feature size for detail refinement.
    max_band : float
        Largest field radius R the grid supports: every point with
        ``|d| < max_band`` lies where the spline support is inside the grid.
        Samples are exact (to rounding, against libigl) where
        ``|d| < 3 spacing``, within 0.015 spacing of exact up to
        ``max_band + 3 spacing``, and clipped to that value beyond, which
        only affects points outside every band the grid supports.
    bounding_radius : float
        Largest distance from the pivot (origin of the tool frame) to the
        tool's surface.
    """

    kind = constants.TOOL_GRID

    def __init__(self, coeffs, origin, spacing, max_band, bounding_radius, revolution_axis=None):
        self.coeffs = np.ascontiguousarray(coeffs, dtype=np.float64)
        self.origin = np.ascontiguousarray(origin, dtype=np.float64).reshape(3)
        self.spacing = float(spacing)
        self.max_band = float(max_band)
        self.bounding_radius = float(bounding_radius)
        #: (3,) unit vector of the tool frame, the axis through the pivot of a tool that is a solid of
        #: revolution (the pawn), else None: a turn about it displaces nothing (the lever field leaves
        #: it out, ``SculptSession``).
        self.revolution_axis = None if revolution_axis is None else _unit_axis(revolution_axis)
        self._reach_down: float | None = None

    # -- construction -------------------------------------------------------------
    @classmethod
    def from_mesh(cls, vertices, faces, max_band: float = 0.2,
                  resolution: int = constants.SDF_DEFAULT_RESOLUTION) -> "SignedDistanceGrid":
        """Sample a closed mesh's signed distance and prefilter it.

        Parameters
        ----------
        vertices : (n, 3) float64, in the tool frame (pivot at the origin)
        faces : (m, 3) int64, outward oriented, closed
        max_band : float
            Largest field radius R the grid must support (scene units).
        resolution : int
            Cells along the longest side of the mesh's bounding box.

        Raises
        ------
        MeshError
            If the mesh is not closed, manifold and outward oriented.
        """
        vertices = as_vertices(vertices, "tool vertices")
        faces = as_faces(faces, len(vertices), "tool faces")
        if not (np.isfinite(max_band) and max_band > 0):
            raise ValueError(f"max_band must be a positive finite number, got {max_band!r}")
        if int(resolution) != resolution or resolution < 4:
            raise ValueError(f"resolution must be an integer >= 4, got {resolution!r}")
        problems = closed_manifold_problems(vertices, faces)
        if problems:
            raise MeshError("The tool mesh must be closed to have an inside: " + "; ".join(problems) + ".")
        lo, hi = vertices.min(axis=0), vertices.max(axis=0)
        h = float((hi - lo).max()) / int(resolution)
        extra = constants.SDF_GRID_EXTRA_CELLS
        pad = max_band + extra * h
        cap = max_band + (extra - 1) * h
        origin = lo - pad
        shape = np.ceil((hi - lo + 2 * pad) / h).astype(int) + 1
        values = _sample_band_distance(vertices, faces, origin, h, shape, cap)
        from scipy.ndimage import spline_filter
        coeffs = spline_filter(values, order=3, mode="mirror", output=np.float64)
        radius = float(np.linalg.norm(vertices, axis=1).max())
        # Points with |d| < max_band lie at least pad - max_band = extra cells
        # inside the grid, where the 4x4x4 spline support is complete.
        return cls(coeffs, origin, h, max_band, radius)

    # -- evaluation -------------------------------------------------------------
    def evaluate(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Spline distance and its analytic gradient at local points.

        Points whose spline support leaves the grid get ``d = +inf`` and a
        zero gradient (the field is zero there).

        Parameters
        ----------
        points : (n, 3) float64, tool frame

        Returns
        -------
        d : (n,) float64
        grad : (n, 3) float64
        """
        points = np.asarray(points, dtype=np.float64)
        n = len(points)
        shape = np.array(self.coeffs.shape)
        u = (points - self.origin) / self.spacing
        i = np.floor(u).astype(np.int64)
        inside = np.all((i >= 1) & (i <= shape - 3), axis=1)
        d = np.full(n, np.inf)
        grad = np.zeros((n, 3))
        if not inside.any():
            return d, grad
        ii, uu = i[inside], u[inside]
        t = uu - ii
        wx, dx = _bspline_weights(t[:, 0])
        wy, dy = _bspline_weights(t[:, 1])
        wz, dz = _bspline_weights(t[:, 2])
        off = np.arange(-1, 3)
        cx = (ii[:, 0:1] + off)[:, :, None, None]
        cy = (ii[:, 1:2] + off)[:, None, :, None]
        cz = (ii[:, 2:3] + off)[:, None, None, :]
        c = self.coeffs[cx, cy, cz]  # (k, 4, 4, 4)
        d[inside] = np.einsum("nijk,ni,nj,nk->n", c, wx, wy, wz)
        g = np.stack([np.einsum("nijk,ni,nj,nk->n", c, dx, wy, wz),
                      np.einsum("nijk,ni,nj,nk->n", c, wx, dy, wz),
                      np.einsum("nijk,ni,nj,nk->n", c, wx, wy, dz)], axis=1)
        grad[inside] = g / self.spacing
        return d, grad

    def kernel_args(self) -> ToolShape:
        return ToolShape(self.kind, np.zeros(1), self.coeffs, self.origin, self.spacing)

    def reach_down(self) -> float:
        """How far the tool reaches below its pivot along its own -z (scene units, >= 0), to a cell.

        Minus the z of the lowest layer of grid nodes (those :meth:`evaluate` covers) with a node
        inside the tool, or 0 when that layer lies above the pivot.  Computed once per grid: each
        carve-mode session asks for it (``flow.fields.carve_drop``), and a layer at a time through
        :meth:`evaluate` took some 50 ms a layer on a hand's grid.  The spline's value at a node
        is its coefficients' 3-tap filter (1, 4, 1) / 6 along each axis; the layers that filter
        puts clearly outside the tool (every node above ``constants.SDF_REACH_SKIP_CELLS`` of a cell)
        are skipped, and the layers from there up are tested through :meth:`evaluate` itself, so
        the answer is the layer-by-layer test's to the bit.
        """
        if self._reach_down is None:
            c = self.coeffs
            v = (c[:-2] + 4.0 * c[1:-1] + c[2:]) / 6.0
            v = (v[:, :-2] + 4.0 * v[:, 1:-1] + v[:, 2:]) / 6.0
            v = (v[:, :, :-2] + 4.0 * v[:, :, 1:-1] + v[:, :, 2:]) / 6.0
            v = v[:-1, :-1, :-1]                                  # nodes 1 .. n-3 along each axis
            below = np.flatnonzero(v.min(axis=(0, 1)) < constants.SDF_REACH_SKIP_CELLS * self.spacing)
            nx, ny, nz = c.shape
            x, y = np.meshgrid(self.origin[0] + self.spacing * np.arange(1, nx - 2),
                               self.origin[1] + self.spacing * np.arange(1, ny - 2), indexing="ij")
            best = 0.0
            for k in range(1 + (int(below[0]) if len(below) else nz - 3), nz - 2):   # bottom up
                z = self.origin[2] + self.spacing * k
                d, _ = self.evaluate(np.column_stack([x.ravel(), y.ravel(), np.full(x.size, z)]))
                if (d < 0).any():
                    best = max(0.0, -float(z))
                    break
            self._reach_down = best
        return self._reach_down

    # -- persistence -------------------------------------------------------------
    def to_npz(self, path: str | os.PathLike) -> None:
        """Write the grid atomically (temporary file, then rename)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        write_atomically(path, lambda fh: np.savez(fh, coeffs=self.coeffs, origin=self.origin,
                                                   meta=np.array([self.spacing, self.max_band,
                                                                  self.bounding_radius])))

    @classmethod
    def from_npz(cls, path: str | os.PathLike) -> "SignedDistanceGrid":
        """Read a grid written by :meth:`to_npz`; raises ValueError if corrupt."""
        try:
            with np.load(path, allow_pickle=False) as data:
                coeffs, origin, meta = data["coeffs"], data["origin"], data["meta"]
        except Exception as exc:  # zipfile, KeyError, OSError, ValueError ...
            raise ValueError(f"signed-distance cache {path} is unreadable: {exc}") from exc
        if coeffs.ndim != 3 or origin.shape != (3,) or meta.shape != (3,) \
                or not np.isfinite(coeffs).all():
            raise ValueError(f"signed-distance cache {path} holds malformed arrays")
        return cls(coeffs, origin, *meta)

    def __repr__(self) -> str:
        return (f"SignedDistanceGrid(shape={self.coeffs.shape}, spacing={self.spacing:.4g}, "
                f"max_band={self.max_band:.4g})")


def _sample_band_distance(vertices, faces, origin, h, shape, cap, stats=None):
    """Signed distance clipped to ``[-cap, cap]`` on a grid, exact near the surface.

    1. A numba bounding-volume tree over the triangles (each node bounded by
       a box and by a thick disc, which is tight on smooth surface patches)
       gives every node's unsigned distance: exact to rounding where it may
       be below ``3h``, and within ``SDF_TOL_CELLS * h`` above (the tree prunes
       what cannot be nearer by more than that).  Each query starts from the
       previous node's nearest triangle; a node at distance ``d >= cap``
       lets the next ``floor((d - cap) / h)`` nodes of its row be ``cap``.
    2. Nodes with ``|d| <= h/2`` (plus a margin) take value and sign from
       libigl (pseudonormal), so the zero level set is exactly libigl's.
    3. Every other node takes the sign of its connected component of
       ``{|d| > h/2}`` (6-connectivity): a grid edge between two such nodes
       cannot cross the surface, since each point of it lies within ``h/2``
       of an end.  A component's sign is one libigl query at its node
       farthest from the surface.

    Returns
    -------
    values : (nx, ny, nz) float64
    """
    import igl
    from scipy import ndimage

    shape = tuple(int(s) for s in shape)
    V = np.ascontiguousarray(vertices, dtype=np.float64)
    F = np.ascontiguousarray(faces, dtype=np.int64)
    origin = np.ascontiguousarray(origin, dtype=np.float64).reshape(3)
    h, cap = float(h), float(cap)

    def exact(points):
        s, _, _, _ = igl.signed_distance(
            np.ascontiguousarray(points, dtype=np.float64), V, F,
            sign_type=igl.SignedDistanceType.SIGNED_DISTANCE_TYPE_PSEUDONORMAL)
        return s

    tri = V[F]                                             # (m, 3, 3)
    child, start, count, order = _bvh_build(tri.mean(axis=1), SDF_BVH_LEAF_SIZE)
    tri = np.ascontiguousarray(tri[order])                 # subtrees are contiguous
    bounds = _bvh_bounds(tri, start, count)
    unsigned = np.empty(shape)
    _grid_unsigned_distance(origin, h, cap, SDF_TOL_CELLS * h, SDF_EXACT_CELLS * h,
                            TriangleBvh(bounds, child, start, count, tri), unsigned)

    values = np.empty(shape)
    near = unsigned <= SDF_SIGN_SAFE_CELLS * h
    near_idx = np.nonzero(near)
    rest = ~near
    labels, n_comp = ndimage.label(rest)                   # 6-connectivity
    reps = np.asarray(ndimage.maximum_position(unsigned, labels, np.arange(1, n_comp + 1)),
                      dtype=np.float64).reshape(-1, 3) if n_comp else np.empty((0, 3))
    # One libigl call (it builds its tree per call): the zero level set, value
    # and sign (the margin covers rounding), and one node per component.
    pts = np.concatenate([np.stack(near_idx, axis=1).astype(np.float64), reps])
    s = exact(origin + h * pts) if len(pts) else np.empty(0)
    n_near = len(near_idx[0])
    values[near_idx] = np.clip(s[:n_near], -cap, cap)
    if n_comp:
        comp_sign = np.zeros(n_comp + 1)
        comp_sign[1:] = np.where(s[n_near:] > 0, 1.0, -1.0)
        values[rest] = comp_sign[labels[rest]] * unsigned[rest]
    if stats is not None:
        stats["libigl_queries"] = int(len(pts))
        stats["exact_queries"] = int(np.count_nonzero(unsigned < (SDF_EXACT_CELLS + SDF_TOL_CELLS) * h))
        stats["sign_components"] = int(n_comp)
    return values


def _sample_band_distance_libigl(vertices, faces, origin, h, shape, cap, stats=None):
    """Reference sampler: exact libigl on every node whose Lipschitz bound allows |d| < cap.

    Slow; the tests and ``scripts/bench_sdf.py`` compare
    :func:`_sample_band_distance` against it.
    """
    import igl

    def exact(points):
        s, _, _, _ = igl.signed_distance(
            np.ascontiguousarray(points), vertices, faces,
            sign_type=igl.SignedDistanceType.SIGNED_DISTANCE_TYPE_PSEUDONORMAL)
        return s

    axes = [origin[a] + h * np.arange(shape[a]) for a in range(3)]
    step = 4
    cidx = [np.unique(np.append(np.arange(0, shape[a], step), shape[a] - 1)) for a in range(3)]
    cpts = np.stack(np.meshgrid(*[axes[a][cidx[a]] for a in range(3)], indexing="ij"), -1)
    cd = exact(cpts.reshape(-1, 3)).reshape(cpts.shape[:3])
    bound = np.full(tuple(shape), -np.inf)
    sign = np.ones(tuple(shape))
    cell = [np.clip(np.searchsorted(cidx[a], np.arange(shape[a]), side="right") - 1, 0, len(cidx[a]) - 2)
            for a in range(3)]
    for ox in (0, 1):
        for oy in (0, 1):
            for oz in (0, 1):
                jx, jy, jz = cell[0] + ox, cell[1] + oy, cell[2] + oz
                dist = np.sqrt(((cidx[0][jx] - np.arange(shape[0])) * h)[:, None, None] ** 2
                               + ((cidx[1][jy] - np.arange(shape[1])) * h)[None, :, None] ** 2
                               + ((cidx[2][jz] - np.arange(shape[2])) * h)[None, None, :] ** 2)
                dc = cd[jx[:, None, None], jy[None, :, None], jz[None, None, :]]
                lower = np.abs(dc) - dist
                better = lower > bound
                bound = np.where(better, lower, bound)
                sign = np.where(better, np.sign(dc), sign)
    far = bound >= cap
    values = np.where(far, sign * cap, 0.0)
    near = np.argwhere(~far)
    pts = origin + h * near
    values[~far] = np.clip(exact(pts), -cap, cap)
    if stats is not None:
        stats["libigl_queries"] = int(len(cpts.reshape(-1, 3)) + len(pts))
        stats["exact_queries"] = stats["libigl_queries"]
    return values


def _mesh_key(vertices: np.ndarray, faces: np.ndarray, max_band: float, resolution: int) -> str:
    digest = hashlib.sha256()
    digest.update(np.ascontiguousarray(vertices, dtype=np.float64).tobytes())
    digest.update(np.ascontiguousarray(faces, dtype=np.int64).tobytes())
    digest.update(np.array([max_band, resolution, constants.SDF_GRID_EXTRA_CELLS, 1.0]).tobytes())
    return digest.hexdigest()[:32]


def default_cache_dir() -> Path:
    """``$CURLSCULPT_CACHE`` or ``$XDG_CACHE_HOME/curlsculpt`` (``~/.cache/curlsculpt``)."""
    env = os.environ.get("CURLSCULPT_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "curlsculpt"


def cached_grid(vertices, faces, max_band: float = 0.2,
                resolution: int = constants.SDF_DEFAULT_RESOLUTION,
                cache_dir: str | os.PathLike | None = None) -> tuple[SignedDistanceGrid, bool]:
    """:meth:`SignedDistanceGrid.from_mesh` with an on-disk cache.

    The cache file is keyed by the mesh content, ``max_band`` and
    ``resolution``.  A corrupt or unreadable cache file is rebuilt.

    Returns
    -------
    grid : SignedDistanceGrid
    hit : bool
        True if the grid came from the cache.
    """
    vertices = as_vertices(vertices, "tool vertices")
    faces = as_faces(faces, len(vertices), "tool faces")
    cache_dir = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    path = cache_dir / f"sdf-{_mesh_key(vertices, faces, max_band, resolution)}.npz"
    if path.exists():
        try:
            return SignedDistanceGrid.from_npz(path), True
        except ValueError:
            pass  # corrupt: rebuild below and overwrite
    grid = SignedDistanceGrid.from_mesh(vertices, faces, max_band=max_band, resolution=resolution)
    try:
        grid.to_npz(path)
    except OSError:
        pass  # a read-only cache directory only costs speed
    return grid, False


def tool_at_pose(tool, position, rotation) -> ToolAtPose:
    """The kernels' bundle of a tool's distance at a pose.

    Parameters
    ----------
    tool : SphereSDF or SignedDistanceGrid
    position : (3,) float64, the tool's centre in scene coordinates
    rotation : (3, 3) float64, local -> scene rotation
    """
    kind, params, coeffs, origin, spacing = tool.kernel_args()
    return ToolAtPose(np.ascontiguousarray(position, dtype=np.float64).reshape(3),
                      np.ascontiguousarray(rotation, dtype=np.float64).reshape(9),
                      int(kind), params, coeffs, origin, float(spacing))
