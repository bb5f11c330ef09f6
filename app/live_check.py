"""The live crossing check: the faces a stroke's frames changed, checked on a thread, off the frame's path.

While a stroke goes on, the window shows how many triangle pairs cross.
Checking every frame on the GUI thread cost more than the rest of the
frame (66 ms median at the footprint's peak against some 20 ms for the
engine, docs/app.md "Speed of the window").  :class:`LiveCrossingCheck`
runs the same exact check (:func:`curlsculpt.core.geometry.crossings.find_crossings`,
a numba kernel that releases the GIL) on a worker thread, on a copy of the
mesh, for the faces with a vertex in the region the frames swept since
the last check (:meth:`SculptSession.take_unchecked_region`).  While a
check runs the region keeps growing, so no frame goes unchecked: a
crossing a frame makes has a face with a vertex in that frame's band, and
the next check covers it.  The figure therefore lags the stroke by a check
(a few frames) and is exact for the shape it was computed on.

A check gives the CPU back to the frame: it runs in steps of about a
millisecond (``find_crossings(..., pause=...)``) and waits before each
while the window holds it (:meth:`LiveCrossingCheck.hold`, from the start
of a tick until its draw).  On two cores a check beside the frame took a
core from the engine's kernels and doubled the frame's CPU time outside
the draw in the footprint demo; held, it runs while the frame is drawn
and between frames.  Decision: not a lower thread priority, which on a
busy machine can leave the check's thread preempted while it holds
Python's GIL, and so stall the window (a priority inversion).

Decision: the worker uses the serial kernel.  numba's default threading
layer does not take parallel kernels launched from two threads at once,
and the engine's own kernels run on the GUI thread.
"""
from __future__ import annotations

import threading

import numpy as np

from curlsculpt.core.geometry.crossings import TooManyCrossings, find_crossings


def crossings_in_region(vertices: np.ndarray, faces: np.ndarray, region, pause=None) -> int:
    """Crossing pairs with a face that has a vertex inside ``region`` = (cx, cy, cz, radius).

    Parameters
    ----------
    vertices : (n, 3) float64
    faces : (m, 3) int64
    pause : callable, optional
        Called before each step of the check (``find_crossings``'s ``pause``).
    """
    c, r = np.asarray(region[:3], dtype=np.float64), float(region[3])
    inside = ((vertices - c) ** 2).sum(axis=1) <= r * r
    if pause is not None:
        pause()
    query = np.flatnonzero(inside[faces].any(axis=1))
    if len(query) == 0:
        return 0
    if pause is not None:
        pause()
    return int(len(find_crossings(vertices, faces, query, parallel=False, pause=pause)))


class CheckCancelled(Exception):
    """Raised at a cancelled check's next step, on its thread (:meth:`LiveCrossingCheck.cancel`)."""


class LiveCrossingCheck:
    """One check at a time on a daemon thread; :meth:`poll` hands back the finished ones.

    ``generation`` is a value the caller changes when earlier results no
    longer apply (a new stroke, an undo): a result comes back with the
    generation it was started in.

    ``gate``: the event a check waits on before each step (:meth:`hold`
    clears it), shared with another check so that one hold holds both (the
    stroke-end check of the backstop shares the live check's); None: its own.
    """

    def __init__(self, gate: threading.Event | None = None):
        self._thread: threading.Thread | None = None
        self._box: dict = {}                       # the running check's result, once it has one
        self._cancelled = threading.Event()        # the running check's stop
        if gate is None:
            gate = threading.Event()
            gate.set()
        self._go = gate

    @property
    def gate(self) -> threading.Event:
        """The event the check waits on before each step (set: it runs)."""
        return self._go

    def hold(self) -> None:
        """Make a running check wait before its next step (within about a millisecond) until :meth:`release`."""
        self._go.clear()

    def release(self) -> None:
        """Let a held check go on."""
        self._go.set()

    @property
    def held(self) -> bool:
        return not self._go.is_set()

    @property
    def busy(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def submit(self, generation, vertices: np.ndarray, faces: np.ndarray, region) -> bool:
        """Start counting the crossing pairs of copies of the mesh in ``region``; False (nothing started) while busy."""
        if self.busy:
            return False
        v, f = np.array(vertices, dtype=np.float64), np.array(faces, dtype=np.int64)
        region = np.array(region, dtype=np.float64)
        return self._start(generation, lambda pause: crossings_in_region(v, f, region, pause=pause))

    def submit_pairs(self, generation, vertices: np.ndarray, faces: np.ndarray, query: np.ndarray,
                     max_pairs: int | None = None) -> bool:
        """Start finding the crossing pairs (p, 2) int64 of copies of the mesh with a face in ``query`` (k,) int64
        (``find_crossings(vertices, faces, query, max_pairs=max_pairs)``); False (nothing started) while busy.
        A check that finds more than ``max_pairs`` gives the :class:`TooManyCrossings` it raised as its pairs."""
        if self.busy:
            return False
        v, f = np.array(vertices, dtype=np.float64), np.array(faces, dtype=np.int64)
        q = np.array(query, dtype=np.int64)

        def work(pause):
            try:
                return find_crossings(v, f, q, pause=pause, max_pairs=max_pairs)
            except TooManyCrossings as too_many:
                return too_many

        return self._start(generation, work)

    def _start(self, generation, work) -> bool:
        """Run ``work(pause)`` on a new thread; ``pause()`` waits at the gate and raises
        :class:`CheckCancelled` once :meth:`cancel` was called."""
        if self.busy:
            return False
        cancelled = threading.Event()
        box: dict = {}

        def pause():
            self._go.wait()
            if cancelled.is_set():
                raise CheckCancelled

        def run():
            try:
                # Submitted from a tick, the check starts held: even its set-up (a few ms of
                # numpy) waits for the draw, never running beside the engine.
                pause()
                box["result"] = (generation, work(pause))
            except CheckCancelled:
                pass
            except Exception:  # noqa: BLE001 - a failed check reports None, the window says so
                box["result"] = (generation, None)

        self._box, self._cancelled = box, cancelled
        self._thread = threading.Thread(target=run, daemon=True, name="curlsculpt-live-check")
        self._thread.start()
        return True

    def cancel(self) -> None:
        """Stop the check running: its thread ends at its next step (within about a millisecond of work,
        or when the gate opens if it is held there), its result is dropped, and a new check may start at
        once.  A check of a pleated region ran for over 9 minutes (soak seed 11, stroke 186)."""
        if self._thread is None:
            return
        self._cancelled.set()
        self._thread, self._box = None, {}

    def poll(self):
        """``(generation, pairs)`` of a check that finished since the last poll, else None."""
        if self.busy or "result" not in self._box:
            return None
        result = self._box.pop("result")
        self._thread = None
        return result

    def wait(self, timeout: float | None = None) -> None:
        """Release a held check and block until it (if any) is done."""
        self.release()
        if self._thread is not None:
            self._thread.join(timeout)
