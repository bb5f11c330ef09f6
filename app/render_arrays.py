"""Argument bundles of the render kernels (``app/_viewport_kernels.py``, ``app/_chunk_kernels.py``).

NamedTuples of the buffers the viewport's crease split (:class:`curlsculpt.app.viewport._RenderSplit`)
and the chunked render mesh (:class:`curlsculpt.app.render_chunks.ChunkedRenderMesh`) keep from one
frame to the next; numba takes each as one argument.  They are made again each frame (a buffer may
have grown), which costs a few microseconds.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np


class SeenMesh(NamedTuple):
    """The mesh as the last frame left it: the first ``n`` rows of ``vertices`` and ``m`` of ``faces``."""

    vertices: np.ndarray    # (>= n, 3) float64, brought up to date by the kernels
    faces: np.ndarray       # (>= m, 3) int32 or int64, brought up to date by the kernels
    n: int
    m: int


class FaceFrames(NamedTuple):
    """Each face's unit normal and corner angles, and what the angles are computed from."""

    normals: np.ndarray     # (>= m, 3) float64, unit (zero without area)
    area2: np.ndarray       # (>= m,) float64, twice the area
    dot0: np.ndarray        # (>= m,) float64, the dot products whose arctangents with area2 are the angles
    dot1: np.ndarray        # at corners 0 and 1
    ang0: np.ndarray        # (>= m,) float64, the corner angles
    ang1: np.ndarray
    ang2: np.ndarray


class VertexFans(NamedTuple):
    """The corners of the vertices whose fan is paired: ``order[start[v]:start[v] + count]`` ascending."""

    start: np.ndarray       # (>= n,) int64
    fill: np.ndarray        # (>= n,) int64, scratch
    pair: np.ndarray        # (>= n,) bool, scratch: whether the vertex's fan is paired
    order: np.ndarray       # (>= 3 m,) int64, corners (3 f + j)


class FanGroups(NamedTuple):
    """The pairing's scratch and its numbering of the render vertices."""

    parent: np.ndarray      # (>= paired corners,) int64, union-find scratch
    gid: np.ndarray         # (>= paired corners,) int64, scratch: a group's render vertex
    vid: np.ndarray         # (>= n,) int64, a one-group vertex's render vertex (-1 for a split one)
    crid: np.ndarray        # (>= 3 m,) int64, the render vertex of a split vertex's corner


class RenderBuffers(NamedTuple):
    """The render mesh as VTK draws it."""

    src: np.ndarray         # (>= r,) int64, source vertex of each render vertex
    points: np.ndarray      # (>= r, 3) float64, their positions
    conn: np.ndarray        # (>= 3 m,) int32, the render faces flattened
    normals: np.ndarray     # (>= r, 3) float64, unit normals


class RowChanges(NamedTuple):
    """What :func:`~curlsculpt.app._chunk_kernels.diff_mesh` lists of the face rows that changed."""

    rows: np.ndarray        # (>= max(m, m_seen),) int64, the rows changed, added or dropped
    old_bits: np.ndarray    # (same,) uint64, the chunks whose lists held them
    new_bits: np.ndarray    # (same,) uint64, the chunks that should hold them now (0: dropped)
    gainers: np.ndarray     # (>= n,) int64, the vertices that joined a chunk
