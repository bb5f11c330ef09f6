"""Argument bundles of the tool kernels: a tool's distance as flat arrays, on its own and at a pose.

Both are NamedTuples, which numba takes as one argument (and which unpack like the tuples they
replace: ``kind, params, coeffs, origin, spacing = sdf.kernel_args()``).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np


class ToolShape(NamedTuple):
    """A tool's distance as the kernels read it (``SphereSDF.kernel_args()``, ``SignedDistanceGrid.kernel_args()``)."""

    kind: int               # constants.TOOL_SPHERE or TOOL_GRID
    params: np.ndarray      # (p,) float64, the sphere's radius (kind sphere)
    coeffs: np.ndarray      # (nx, ny, nz) float64, B-spline coefficients (kind grid)
    origin: np.ndarray      # (3,) float64, grid origin in the tool's frame
    spacing: float          # grid spacing


class ToolAtPose(NamedTuple):
    """A tool's distance and its pose, passed to the kernels as one argument."""

    centre: np.ndarray      # (3,) float64, tool position
    rot: np.ndarray         # (9,) float64, rotation matrix, row-major (local -> world)
    # then the fields of ToolShape
    kind: int
    params: np.ndarray
    coeffs: np.ndarray
    origin: np.ndarray
    spacing: float


class TriangleBvh(NamedTuple):
    """A bounding-volume tree over a mesh's triangles, as the distance-grid kernels read it
    (``tool/_sdf_kernels.py``: ``_bvh_build``, ``_bvh_bounds``)."""

    bounds: np.ndarray      # (nodes, 14) float64, per node: box lo, hi; disc centre, axis, radius, half thickness
    child: np.ndarray       # (nodes,) int64, first child (the second is child + 1); < 0 for a leaf
    start: np.ndarray       # (nodes,) int64, first triangle of the node (in tree order)
    count: np.ndarray       # (nodes,) int64, its number of triangles
    tri: np.ndarray         # (m, 3, 3) float64, the triangles' corners in tree order
