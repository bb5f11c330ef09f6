"""numba kernels of :mod:`curlsculpt.core.flow.integrate`: RK4 path lines of the curl field
(:mod:`curlsculpt.core.flow._field_kernels`) through recorded frames.  Private: they check nothing.

The field is inlined (numba IR) into these cached kernels, and numba's cache keys a cached kernel on its
own file only: after an edit of ``_field_kernels.py`` or ``_carve_kernels.py``, clear
``core/flow/__pycache__``.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from curlsculpt.core.constants import NUMBA_FLAGS, NUMBA_PARALLEL_FLAGS
from curlsculpt.core.flow._field_kernels import _carve_scalars, _field_point, _grid_scalars, _lever_coefficient


@nb.njit(inline="always", **NUMBA_FLAGS)
def _advect_points(batch, lo, hi, f0, f1, frames, tool, field):
    """RK4 through frames f0..f1-1 for ``batch.points[batch.index[lo:hi]]``, in place (see :func:`advect_frames`).

    ``batch.work[k]`` receives the substeps integrated for point k: frames
    whose bounding sphere the point is outside of are skipped and not
    counted.  The tool's kind (0 the sphere, 1 the grid) is read per
    evaluation (a branch the processor predicts), not made a constant of
    two inlined copies of the loop: numba's IR inliner took 22 of the 30 s
    of a cold compile of :func:`_advect_span` with two copies and 10 of
    14 s with one, and the copies bought no speed (engine ms a frame, this
    machine, best of 3 after warm-up: press 1.22 -> 1.24, footprint 14.9
    -> 9.7-12.0, handprint 25.3 -> 20.8).  The loop over points lives
    here, not in the kernels, because a function inlined into a loop's body
    holds references to its array arguments for each pass (two atomic
    reference counts each, some 20 a point, shared by the threads); inlined
    once per call, it holds them once.
    """
    kind = tool.kind
    points, index, changed, work = batch
    pose_off, substeps, fv, fw, fbound, centres, rots = frames
    coeffs = tool.coeffs
    grid = _grid_scalars(tool)
    R = field.R
    falloff = field.falloff
    kappa2 = field.kappa2
    delta2 = field.delta2
    rho = field.rho
    carve = _carve_scalars(field.carve)
    inv_r = 1.0 / R
    ring2 = field.ring2
    for k in range(lo, hi):
        i = index[k]
        x = points[i, 0]
        y = points[i, 1]
        z = points[i, 2]
        done = 0
        for f in range(f0, f1):
            bx = x - fbound[f, 0]
            by = y - fbound[f, 1]
            bz = z - fbound[f, 2]
            if bx * bx + by * by + bz * bz >= fbound[f, 3] * fbound[f, 3]:
                continue
            n = substeps[f]
            done += n
            h = 1.0 / n
            hh = 0.5 * h
            h6 = h / 6.0
            p = pose_off[f]
            motion = (fv[f, 0], fv[f, 1], fv[f, 2], fw[f, 0], fw[f, 1], fw[f, 2])
            clev = _lever_coefficient(kappa2, delta2, rho, motion)
            band = (R, inv_r, falloff, clev, delta2, ring2)
            for s in range(n):
                sx = 0.0
                sy = 0.0
                sz = 0.0
                kx = 0.0
                ky = 0.0
                kz = 0.0
                for stage in range(4):
                    if stage == 0:
                        px, py, pz, pi, wgt = x, y, z, p + 2 * s, 1.0
                    elif stage == 1:
                        px, py, pz, pi, wgt = x + hh * kx, y + hh * ky, z + hh * kz, p + 2 * s + 1, 2.0
                    elif stage == 2:
                        px, py, pz, pi, wgt = x + hh * kx, y + hh * ky, z + hh * kz, p + 2 * s + 1, 2.0
                    else:
                        px, py, pz, pi, wgt = x + h * kx, y + h * ky, z + h * kz, p + 2 * s + 2, 1.0
                    kx, ky, kz = _field_point((px, py, pz), pi, centres, rots, coeffs, motion, band, kind, grid,
                                              carve)
                    sx += wgt * kx
                    sy += wgt * ky
                    sz += wgt * kz
                x += h6 * sx
                y += h6 * sy
                z += h6 * sz
        work[k] = done
        changed[k] = x != points[i, 0] or y != points[i, 1] or z != points[i, 2]
        points[i, 0] = x
        points[i, 1] = y
        points[i, 2] = z


#: Points per task of :func:`advect_frames`: each task is one call of :func:`_advect_span`.
_CHUNK = 64


@nb.njit(**NUMBA_FLAGS)
def _advect_span(batch, lo, hi, f0, f1, frames, tool, field):
    """:func:`_advect_points` for ``batch.index[lo:hi]``: an ordinary (not inlined) kernel that both
    :func:`advect_frames` and :func:`advect_frames_serial` call.

    The inlined field is compiled once, here, not once in each caller, and
    the parallel loop around it stays small: numba's parfor passes on the
    whole inlined body took most of a cold start's compile time.  A call
    costs its reference counts once per chunk of ``_CHUNK`` points.
    """
    _advect_points(batch, lo, hi, f0, f1, frames, tool, field)


@nb.njit(**NUMBA_PARALLEL_FLAGS)
def advect_frames(batch, f0, f1, frames, tool, field):
    """Advect ``batch.points[batch.index]`` in place through recorded frames f0..f1-1.

    ``batch`` is a :class:`~curlsculpt.core.flow.field_arrays.PathBatch`: its ``changed`` (k,) bool
    receives whether each point moved at all, ``work`` (k,) int64 the substeps integrated for it.
    ``frames`` is a ``FrameArrays``, ``tool`` a ``ToolShape``, ``field`` a ``FieldParams``.
    The points go to the threads in chunks of ``_CHUNK``.
    """
    n = batch.index.shape[0]
    for c in nb.prange((n + _CHUNK - 1) // _CHUNK):
        _advect_span(batch, c * _CHUNK, min(n, (c + 1) * _CHUNK), f0, f1, frames, tool, field)


@nb.njit(**NUMBA_FLAGS)
def advect_frames_serial(batch, f0, f1, frames, tool, field):
    """:func:`advect_frames` on one thread, for small batches."""
    # np.int64(0), not 0: a literal 0 would compile _advect_span a second time, for Literal[int](0).
    _advect_span(batch, np.int64(0), batch.index.shape[0], f0, f1, frames, tool, field)


@nb.njit(**NUMBA_FLAGS)
def reached_frames(points, index, substeps, bound, first, stop):
    """(substeps, first frame) of the frames first..stop-1 whose bounding sphere meets the box of ``points[index]``.

    The first frame is ``stop`` when none does.
    """
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    for k in range(index.shape[0]):
        i = index[k]
        for c in range(3):
            lo[c] = min(lo[c], points[i, c])
            hi[c] = max(hi[c], points[i, c])
    total = 0
    start = stop
    for f in range(first, stop):
        g2 = 0.0
        for c in range(3):
            g = max(lo[c] - bound[f, c], 0.0) + max(bound[f, c] - hi[c], 0.0)
            g2 += g * g
        if g2 < bound[f, 3] * bound[f, 3]:
            total += substeps[f]
            if start == stop:
                start = f
    return total, start
