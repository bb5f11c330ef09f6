"""Argument bundles of the field and path-line kernels (:mod:`curlsculpt.core.flow.integrate`).

NamedTuples of arrays and scalars, which numba takes as one argument each; the tool's own bundle is
:class:`curlsculpt.core.tool.tool_arrays.ToolShape`.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np


class FieldParams(NamedTuple):
    """The field's band and mode, the same for every frame of a recording."""

    R: float                # band radius (scene units; with a lever band, at the pivot)
    falloff: int            # fields.falloff_code
    kappa2: float           # lever band k^2 (fields.LeverBand.kernel_args); 0 for the paper's band
    delta2: float           # lever band D = R_max^2 - R^2; 0 for the paper's band
    rho: float              # the tool's bounding radius
    carve: np.ndarray       # (6,) float64, carve window [ramp, side, drop, blend, floor, width]; ramp 0 for none (fields.NO_CARVE)
    ring2: float = 0.0      # the lever band's sole-gauge ring c^2 (fields.LeverBand.ring2); 0 for none


class FrameArrays(NamedTuple):
    """A recording's frames packed (:meth:`curlsculpt.core.flow.motion.Recording.arrays`)."""

    pose_off: np.ndarray    # (f,) int64, index of each frame's first pose
    substeps: np.ndarray    # (f,) int64, RK4 substeps of each frame
    velocity: np.ndarray    # (f, 3) float64, the pivot's velocity (per frame)
    omega: np.ndarray       # (f, 3) float64, angular velocity (radians per frame)
    bound: np.ndarray       # (f, 4) float64, bounding sphere (centre, radius) of each frame's band
    centres: np.ndarray     # (p, 3) float64, tool positions at the substeps' start, middle and end
    rots: np.ndarray        # (p, 9) float64, tool rotations there, row-major (local -> world)


class PathBatch(NamedTuple):
    """The points to advect and what the kernel writes back about them."""

    points: np.ndarray      # (n, 3) float64, C-contiguous, advected in place
    index: np.ndarray       # (k,) int64, the rows of ``points`` to advect
    changed: np.ndarray     # (k,) bool, out: whether each point moved at all
    work: np.ndarray        # (k,) int64, out: the substeps integrated for each point


class EffectParams(NamedTuple):
    """An effect (:class:`curlsculpt.core.flow.effects.Effect`) over a time, as its flow kernels take it.

    Scalars only (the kernels read them once a call); ``lo`` / ``hi`` are ``-inf`` / ``inf`` for no limit.
    """

    ax: float               # unit axis
    ay: float
    az: float
    ox: float               # pivot
    oy: float
    oz: float
    kind: int               # effect_flow_kernels.ROTATE, TWIST or BEND
    lo: float               # window along the axis
    hi: float
    ramp: float
    kt: float               # the rate times the time
