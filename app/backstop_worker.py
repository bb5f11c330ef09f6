"""The crossing backstop at a stroke's end, in a worker process, off the window's thread.

A stroke that left crossing pairs gets the exact backstop at its end
(:func:`curlsculpt.core.sculpt.backstop.resolve_crossings`; issue 22).  For
a few pairs it takes milliseconds, but a stroke that pleated the surface
can leave thousands, and the backstop then takes seconds (soak seed 1: a
foot dragged 0.22 deep while turning 162 degrees at R 0.067 left 7,905
pairs, 22.7 s).  Run in the tick, that froze the window for as long.
:class:`BackstopRunner` runs it in a worker process instead (CGAL's exact
remesh holds Python's GIL, so a thread would freeze the window just the
same), on the copy of the mesh that
:meth:`~curlsculpt.core.sculpt.session.SculptSession.backstop_job` makes,
and the controller takes the result back at a later tick
(:meth:`~curlsculpt.core.sculpt.session.SculptSession.apply_backstop`).
The worker also finds the rest positions of the vertices the backstop made
or moved (``unreplay``: the recording run backwards, about a millisecond a
point, too long for a tick when there are hundreds), on a copy of the
session pickled with the job (a few MB, some 20 ms, by the executor's
feeder thread), so that taking the result in is only the mesh's
replacement.

Decisions:

- While a job is out the engine holds the tool where it is (no engaged
  frame may run on a shape about to be replaced) and the status bar says
  "resolving N crossings"; the camera, the menus and the panel work.  An
  action that changes the target (undo, redo, reset, a new tool, R, a
  save) first waits for the job: it is about to land, and what it gives is
  what the action must act on.
- One worker process for the whole app, made on first use ("spawn": a fork
  of a process running Qt and numba threads is not safe) and kept; its
  first job pays for the process start and imports (about 2-5 s here).
- The worker dies with the app (Linux: the parent-death signal, ``prctl(PR_SET_PDEATHSIG,
  SIGKILL)``, set as it starts): a job of pleats runs for minutes inside CGAL, holding the
  worker's GIL, and an app killed meanwhile (a crash, ``kill``) left it running to the end
  (two such workers held a core of the 2 for 90 minutes). Elsewhere it ends once its job
  does, as before.
- ``inline=True`` runs each job at once in the calling thread, exactly as
  the session's own backstop would (tests; machines where a process cannot
  start).  A worker that fails to start or dies falls back to it, once,
  with the job run again inline.
"""
from __future__ import annotations

import multiprocessing
import signal
import sys
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout

import numpy as np

from curlsculpt.core.sculpt.backstop import BackstopJob, BackstopResult
from curlsculpt.core.sculpt.session import SculptSession, run_session_backstop

_POOL: ProcessPoolExecutor | None = None
#: The job the worker runs or was last given (a runner that forgot it, a controller gone, leaves it running).
_RUNNING: Future | None = None


def die_with_parent() -> None:
    """Ask the kernel to kill this process when its parent dies (Linux; elsewhere nothing): the worker's
    initializer."""
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, int(signal.SIGKILL))    # 1: PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _pool() -> ProcessPoolExecutor:
    """The app's one backstop worker process (made on first use)."""
    global _POOL
    if _POOL is None:
        _POOL = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"),
                                    initializer=die_with_parent)
    return _POOL


def shutdown(kill: bool = False) -> None:
    """Stop the worker process, if there is one (the next job starts a new one); ``kill``: now, mid-job."""
    global _POOL, _RUNNING
    if _POOL is not None:
        if kill:
            for process in list(getattr(_POOL, "_processes", {}).values()):
                process.terminate()
        _POOL.shutdown(wait=False, cancel_futures=True)
        _POOL = None
    _RUNNING = None


def _submit(job: BackstopJob, session: SculptSession) -> Future:
    """Hand ``job`` to the worker; a job nobody waits for any more that still runs there is killed first
    (decision: one worker, so a forgotten job would otherwise hold every later one back)."""
    global _RUNNING
    if _RUNNING is not None and not _RUNNING.done():
        shutdown(kill=True)
    _RUNNING = _pool().submit(run_session_backstop, job, session)
    return _RUNNING


class BackstopRunner:
    """One backstop job at a time, run in the worker process (or inline).

    Parameters
    ----------
    inline : bool
        Run each job at once in the calling thread instead.
    """

    def __init__(self, inline: bool = False):
        self.inline = bool(inline)
        self.job: BackstopJob | None = None
        self._future: Future | None = None
        self._done: tuple[BackstopResult, np.ndarray] | None = None
        self._session: SculptSession | None = None

    @property
    def busy(self) -> bool:
        """Whether a job is out (running, or done and not yet taken with :meth:`take`)."""
        return self.job is not None

    @property
    def pairs(self) -> int:
        """How many crossing pairs the job out resolves (0 when none is out)."""
        return 0 if self.job is None else int(len(self.job.pairs))

    def submit(self, job: BackstopJob, session: SculptSession) -> None:
        """Start ``job``, made by ``session``; a job already out is forgotten (its session dropped it).

        ``session`` must not change until the result is taken (:meth:`take`).
        """
        if not isinstance(job, BackstopJob):
            raise TypeError(f"submit takes a BackstopJob, got {type(job).__name__}")
        if not isinstance(session, SculptSession):
            raise TypeError(f"submit takes the SculptSession that made the job, got {type(session).__name__}")
        self._forget()
        self.job, self._session = job, session
        if not self.inline:
            try:
                self._future = _submit(job, session)
                return
            except Exception:  # noqa: BLE001 - no worker here: run it inline from now on
                self.inline = True
        self._done = run_session_backstop(job, session)

    def done(self) -> bool:
        """Whether the job out has its result (False when none is out)."""
        if self.job is None:
            return False
        return self._done is not None or (self._future is not None and self._future.done())

    def take(self, wait: bool = False, timeout: float | None = None) -> tuple[BackstopJob, BackstopResult, np.ndarray] | None:
        """The job out, its result and the rest positions of the vertices it made or moved, once it has them
        (with ``wait``, after waiting for them, at most ``timeout`` seconds if given); None otherwise.

        The runner is then free.  A worker that died is replaced by an
        inline run of the same job.
        """
        if self.job is None or not (wait or self.done()):
            return None
        job, done = self.job, self._done
        if done is None:
            try:
                done = self._future.result(timeout=timeout)
            except FutureTimeout:
                return None
            except Exception:  # noqa: BLE001 - the worker died (or could not start): run it here
                shutdown()
                self.inline = True
                done = run_session_backstop(job, self._session)
        self._forget()
        return job, done[0], done[1]

    def cancel(self) -> None:
        """Forget the job out and stop the worker running it (the next job starts a new worker)."""
        if self._future is not None and not self._future.done():
            shutdown(kill=True)
        self._forget()

    def _forget(self) -> None:
        self.job, self._future, self._done, self._session = None, None, None, None
