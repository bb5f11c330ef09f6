"""Argument bundles of the tool kernels: a tool's distance as flat arrays, at a pose."""
from __future__ import annotations

from typing import NamedTuple

import numpy as np


class ToolAtPose(NamedTuple):
    """A tool's distance and its pose, passed to the kernels as one argument."""

    centre: np.ndarray      # (3,) float64, tool position
    rot: np.ndarray         # (9,) float64, rotation matrix, row-major (local -> world)
    kind: int               # constants.TOOL_SPHERE or TOOL_GRID
    params: np.ndarray      # (p,) float64, the sphere's radius (kind sphere)
    coeffs: np.ndarray      # (nx, ny, nz) float64, B-spline coefficients (kind grid)
    origin: np.ndarray      # (3,) float64, grid origin in the tool's frame
    spacing: float          # grid spacing
