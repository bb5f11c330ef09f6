"""Self-intersection checks of the target in a worker process.

The exact-predicate test (``curlsculpt.core.geometry.mesh.self_intersections``, libigl) holds
Python's GIL for its whole run, which in a thread would still freeze the
window (docs/app.md, "Crossings").  Each check runs in a fresh
``python -m curlsculpt.app.crossings_worker`` process instead, fed through a
temporary ``.npz`` file.  A plain subprocess, not ``multiprocessing``:
its spawn start method re-imports the launching script, which a script
without a ``__main__`` guard would run again.  The window submits the
target after each stroke (tool lifted) and polls on its timer.  The file is
written on the caller's thread: it costs a copy of the arrays, far less than
the check (at the 2,000,000-triangle cap it is some 70 MB, a noticeable pause).
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time

import numpy as np

#: A check still running after this many seconds is killed and reported as failed.
CHECK_TIMEOUT_S = 120.0


class IntersectionCheck:
    """One window's check: submit a shape, poll for its count of crossing triangle pairs.

    ``version`` is any value the caller changes when the shape changes; a
    result comes back with the version it was computed for, so a stale
    answer is recognisable.
    """

    def __init__(self):
        self._proc: subprocess.Popen | None = None
        self._path: str | None = None
        self._version = None
        self._failed = False
        self._started = 0.0

    @property
    def busy(self) -> bool:
        return self._proc is not None or self._failed

    def submit(self, version, vertices: np.ndarray, faces: np.ndarray) -> None:
        """Start checking ``vertices`` (n, 3) and ``faces`` (m, 3); ignored while busy."""
        if self.busy:
            return
        self._version = version
        try:
            fd, self._path = tempfile.mkstemp(prefix="curlsculpt-check-", suffix=".npz")
            with os.fdopen(fd, "wb") as fh:
                np.savez(fh, vertices=np.asarray(vertices, np.float64), faces=np.asarray(faces, np.int64))
            # stderr is dropped: a pipe nobody reads until the exit could
            # fill up and block the worker; the window only needs the count.
            self._proc = subprocess.Popen([sys.executable, "-m", "curlsculpt.app.crossings_worker", self._path],
                                          stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                                          stdin=subprocess.DEVNULL)
            self._started = time.monotonic()
        except OSError:
            self._cleanup()
            self._failed = True          # reported by the next poll

    def poll(self):
        """``(version, pairs)`` once a check finished, else None; ``pairs`` is None if it failed."""
        if self._failed:
            self._failed = False
            return self._version, None
        if self._proc is None:
            return None
        if self._proc.poll() is None:
            if time.monotonic() - self._started < CHECK_TIMEOUT_S:
                return None
            self.cancel()                     # hung: give up on this shape
            return self._version, None
        out, _ = self._proc.communicate()
        ok = self._proc.returncode == 0
        self._proc = None
        self._cleanup()
        try:
            return self._version, int(out) if ok else None
        except ValueError:
            return self._version, None

    def cancel(self) -> None:
        """Stop a running check (the window is closing)."""
        if self._proc is not None:
            self._proc.kill()
            self._proc.communicate()
            self._proc = None
        self._cleanup()

    def _cleanup(self) -> None:
        if self._path is not None:
            try:
                os.unlink(self._path)
            except OSError:
                pass
            self._path = None
