"""Path lines of the curl field: RK4 through one frame or a recorded path.

A frame is integrated in ``plan.substeps`` RK4 substeps of length
``h = 1 / substeps`` (time in frames), with the field evaluated at the
substep's start, middle and end poses (docs/method.md, "Path lines").  Points outside the
frame's bounding sphere of the swept band cannot move and are skipped.
"""
from __future__ import annotations

import time

import numpy as np

from curlsculpt.core import constants
from curlsculpt.core.flow import _advect_kernels, _field_kernels
from curlsculpt.core.flow.field_arrays import FieldParams, FrameArrays, PathBatch
from curlsculpt.core.flow.fields import (CarveWindow, LeverBand, carve_kernel_args, falloff_code, lever_kernel_args,
                                         tool_field)
from curlsculpt.core.flow.motion import FramePlan, Recording
from curlsculpt.core.tool.tool_arrays import ToolShape


class _ThreadChoice:
    """Serial or parallel advection, whichever has been the faster per point-substep lately.

    The two kernels give the same bits, so the choice changes only the
    time.  Two threads pay on two free cores (headless: about 1.8x at the
    footprint's peak); in the window, whose other core is busy between and
    during frames (the X server's copy of the last frame, the live crossing
    check), a ``prange`` region waits for the half that shares that core
    and can be slower than one thread (docs/benchmarks.md, "The window").
    So each kind of call (one live frame, a replay) keeps a running mean of
    the time per point-substep of each kernel, uses the faster, and tries
    the other every ``EXPLORE`` calls in case things changed.  Each
    kernel's first call is not timed: it may load the kernel or start the
    thread pool.
    """

    EXPLORE = 16
    WEIGHT = 0.3            # of the newest timing in the running mean

    def __init__(self):
        self.cost: dict[bool, float] = {}
        self.warm: set[bool] = set()
        self.calls = 0

    def parallel(self) -> bool:
        self.calls += 1
        for choice in (True, False):
            if choice not in self.cost:
                return choice
        best = self.cost[True] <= self.cost[False]
        return (not best) if self.calls % self.EXPLORE == 0 else best

    def note(self, parallel: bool, seconds: float, work: int) -> None:
        if parallel not in self.warm:
            self.warm.add(parallel)
            return
        per = seconds / max(work, 1)
        old = self.cost.get(parallel)
        self.cost[parallel] = per if old is None else (1.0 - self.WEIGHT) * old + self.WEIGHT * per


#: The choices of :func:`advect_recorded`: live frames (one frame) and replays (several).
_CHOICES = {True: _ThreadChoice(), False: _ThreadChoice()}


def advect_reference(points, plan: FramePlan, sdf, R: float, falloff: str = "paper",
                     lever: LeverBand | None = None, carve: CarveWindow | None = None) -> np.ndarray:
    """Plain numpy RK4 through one frame (the reference of :func:`advect`).

    Parameters
    ----------
    points : (n, 3) float64, world coordinates at the start of the frame

    Returns
    -------
    (n, 3) float64, positions at the end of the frame
    """
    x = np.array(points, dtype=np.float64)
    b = plan.bound
    live = ((x - b[:3]) ** 2).sum(axis=1) < b[3] ** 2
    y = x[live]
    h = 1.0 / plan.substeps
    v, w = plan.velocity, plan.omega
    for s in range(plan.substeps):
        c0, c1, c2 = plan.centres[2 * s:2 * s + 3]
        q0, q1, q2 = plan.rotations[2 * s:2 * s + 3]
        k1 = tool_field(y, c0, q0, v, w, sdf, R, falloff, lever, carve)
        k2 = tool_field(y + 0.5 * h * k1, c1, q1, v, w, sdf, R, falloff, lever, carve)
        k3 = tool_field(y + 0.5 * h * k2, c1, q1, v, w, sdf, R, falloff, lever, carve)
        k4 = tool_field(y + h * k3, c2, q2, v, w, sdf, R, falloff, lever, carve)
        y = y + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    x[live] = y
    return x


def field_params(sdf, R: float, falloff: str = "paper", lever: LeverBand | None = None,
                 carve: CarveWindow | None = None) -> FieldParams:
    """The field kernels' bundle of the band and mode (checks ``falloff``, ``lever`` and ``carve``)."""
    kappa2, delta2 = lever_kernel_args(lever, R)
    ring2 = lever.ring2(sdf.bounding_radius) if kappa2 > 0.0 else 0.0
    return FieldParams(float(R), falloff_code(falloff), kappa2, delta2, float(sdf.bounding_radius),
                       carve_kernel_args(carve), float(ring2))


def field(points, centre, rotation, velocity, omega, sdf, R: float, falloff: str = "paper",
          lever: LeverBand | None = None, carve: CarveWindow | None = None) -> np.ndarray:
    """The numba field at world points for one pose; same maths as ``fields.tool_field``."""
    rot = np.ascontiguousarray(rotation, dtype=np.float64).reshape(9)
    return _field_kernels.field_many(np.ascontiguousarray(points, dtype=np.float64),
                                     np.asarray(centre, np.float64), rot,
                                     np.asarray(velocity, np.float64), np.asarray(omega, np.float64),
                                     sdf.kernel_args(), field_params(sdf, R, falloff, lever, carve))


def advect_batch(batch: PathBatch, first: int, stop: int, frames: FrameArrays, tool: ToolShape,
                 field: FieldParams, parallel: bool) -> None:
    """The path-line kernel itself, on one thread or numba's threads: advect ``batch`` in place through
    frames ``first..stop-1`` (no checks; :func:`advect_recorded` is the checked entry point)."""
    kernel = _advect_kernels.advect_frames if parallel else _advect_kernels.advect_frames_serial
    kernel(batch, first, stop, frames, tool, field)


def advect_recorded(points: np.ndarray, index: np.ndarray, recording: Recording, first: int,
                    stop: int, sdf, field: FieldParams, return_work: bool = False):
    """Advect ``points[index]`` in place through recorded frames ``first..stop-1``.

    This one fused kernel serves both the live frame (one frame, the
    culled vertices) and the replay of new vertices' rest positions (all
    frames), so both follow bit-identical path lines.  From
    ``constants.PARALLEL_MIN_WORK`` point-substeps on it runs on one thread
    or two, whichever has been the faster lately (:class:`_ThreadChoice`;
    the same bits either way).

    Parameters
    ----------
    points : (n, 3) float64, C-contiguous, modified in place
    index : (k,) int64, rows of ``points`` to advect
    sdf : SphereSDF or SignedDistanceGrid, the tool
    field : FieldParams, the band and mode (:func:`field_params`: R, falloff, the lever band, carve mode)

    Returns
    -------
    changed : (k,) bool, whether each advected point moved at all
    work : int, only with ``return_work``: the point-substeps integrated
        (a point outside a frame's bounding sphere skips that frame and
        does not count)
    """
    if not isinstance(field, FieldParams):
        raise TypeError(f"field must be a FieldParams (integrate.field_params), got {type(field).__name__}")
    frames = recording.arrays()
    sub = frames.substeps
    index = np.ascontiguousarray(index, dtype=np.int64)
    first, stop = int(first), int(stop)
    changed = np.zeros(len(index), dtype=np.bool_)
    done = np.zeros(len(index), dtype=np.int64)
    if len(index) == 0 or first >= stop:
        return (changed, 0) if return_work else changed
    if stop - first == 1:
        work = len(index) * int(sub[first])
    else:
        # Frames before the first one whose bounding sphere meets the box
        # of the points cannot move any of them: start there (exact, and it
        # keeps a long recording's replay from testing every frame).
        # Later frames are still tested point by point, since the points
        # move.  The reached substeps bound the work.
        reached, first = _advect_kernels.reached_frames(points, index, sub, frames.bound, first, stop)
        if first >= stop:
            return (changed, 0) if return_work else changed
        work = len(index) * int(reached)
    choice = _CHOICES[stop - first == 1] if work >= constants.PARALLEL_MIN_WORK else None
    parallel = choice is not None and choice.parallel()
    t0 = time.perf_counter()
    advect_batch(PathBatch(points, index, changed, done), first, stop, frames, sdf.kernel_args(), field, parallel)
    if choice is not None:
        choice.note(parallel, time.perf_counter() - t0, work)
    return (changed, int(done.sum())) if return_work else changed


def advect(points, plan: FramePlan, sdf, R: float, falloff: str = "paper",
           lever: LeverBand | None = None, carve: CarveWindow | None = None) -> np.ndarray:
    """Numba RK4 through one frame for all ``points``; returns new positions (n, 3)."""
    rec = Recording()
    rec.append(plan)
    out = np.array(points, dtype=np.float64, order="C")
    advect_recorded(out, np.arange(len(out), dtype=np.int64), rec, 0, 1, sdf,
                    field_params(sdf, R, falloff, lever, carve))
    return out
