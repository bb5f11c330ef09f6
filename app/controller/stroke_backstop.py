"""The backstop at a stroke's end, run in a worker process (``curlsculpt.app.backstop_worker``).

The sessions defer it: while it runs the tool holds still, and the controller's ``session``
waits for it.

Its first part, the check of the stroke's region for crossing pairs, runs on a
thread (:class:`~curlsculpt.app.live_check.LiveCrossingCheck`, held with the live
check while a frame is computed) when the region holds
``BACKSTOP_THREAD_CHECK_MIN_FACES`` faces or more.  In the tick it took up to 453 ms
on a refined trail of 17,628 faces (soak seed 11, the slowest ticks there), and the
lifted frames that follow a stroke change nothing it reads, so the tool goes on
moving meanwhile; only an engaged frame (or an effect, or a scene's tick) waits for
it, holding the tool as a job out does.  A smaller region is checked in the tick,
as before.  Decision: the threshold keeps a small target's strokes exactly as they
were, tick for tick (most tests tick a fixed number of times).
"""
from __future__ import annotations

import time
from typing import TYPE_CHECKING, Protocol

from curlsculpt.core.constants import BACKSTOP_GIVE_UP_S, BACKSTOP_MAX_PAIRS, BACKSTOP_THREAD_CHECK_MIN_FACES
from curlsculpt.core.geometry.crossings import TooManyCrossings
from curlsculpt.core.sculpt.session import RegionCheck, SculptSession

from ..backstop_worker import BackstopRunner
from ..live_check import LiveCrossingCheck
from .stage import Stage

if TYPE_CHECKING:
    from .live_crossings import LiveCrossings


class BackstopHost(Stage, Protocol):
    """What :class:`StrokeBackstop` needs of the controller."""

    crossings: LiveCrossings


class StrokeBackstop:
    """Hands a stroke's backstop to the :attr:`runner` and takes its result back into the session."""

    def __init__(self, host: BackstopHost):
        self._c = host
        self.runner = BackstopRunner()
        #: The stroke-end check of a large region, on a thread; it waits whenever the live check is held.
        self.check = LiveCrossingCheck(gate=host.crossings.check.gate)
        #: Seconds the longest stroke-end backstop took, from its stroke's end to its landing.
        self.longest_s = 0.0
        self._started = 0.0
        self._checking: tuple[SculptSession, RegionCheck] | None = None
        #: Seconds after its stroke's end that a job still running is given up (:attr:`overdue`).
        self.give_up_s = BACKSTOP_GIVE_UP_S
        #: Whether a result changed the mesh outside a tick (an action waited for it): the next tick says so.
        self.landed_unseen = False
        #: Crossing pairs a job could not resolve in time: with more than this the backstop is given up at once.
        self.max_pairs = BACKSTOP_MAX_PAIRS
        #: How many pairs (at least) the stroke's check found when over :attr:`max_pairs` (0: not over): the
        #: backstop is then :attr:`overdue` at once and given up.
        self.too_many = 0

    @property
    def busy(self) -> bool:
        """Whether a stroke's backstop is running in the worker (the tool holds still meanwhile)."""
        return self.runner.busy

    @property
    def active(self) -> bool:
        """Whether a stroke's backstop goes on: its region checked on the thread, its job in the worker, or
        a check over :attr:`max_pairs` waiting to be given up."""
        return self.busy or self.checking or self.too_many > 0

    @property
    def checking(self) -> bool:
        """Whether a stroke's region is being checked on the thread (lifted frames go on meanwhile)."""
        return self._checking is not None

    @property
    def status(self) -> str | None:
        """What the status bar says while the backstop runs ("resolving 416 crossings...", or "checking for
        crossings..." while a region is checked on the thread and after an effect, whose job finds its
        pairs); None otherwise."""
        if not self.busy:
            return "checking for crossings..." if self.checking else None
        n = self.runner.pairs
        if not n:                               # a job that finds its pairs (after an effect)
            return "checking for crossings..."
        return f"resolving {n:,} crossing{'s' if n != 1 else ''}..."

    def start(self) -> None:
        """Start a stroke's due backstop: the check of a large region on the thread, else the check here and
        its job (if it found pairs) in the worker; nothing if none is due, or one is out or being checked."""
        s = self._c.session_now
        if not s.backstop_due or self.busy or self.checking:
            return
        check = s.region_check()
        if check is not None and len(check.query) >= BACKSTOP_THREAD_CHECK_MIN_FACES:
            self._started = time.perf_counter()
            self._checking = (s, check)
            self.check.submit_pairs(check.version, s.vertices, s.faces, check.query, max_pairs=self.max_pairs)
            return
        self._submit(s, s.backstop_job())

    def take_check(self, wait: bool = False, timeout: float | None = None) -> None:
        """Take the thread's finished check (with ``wait``, wait for it, at most ``timeout`` seconds if given):
        its job to the worker if it found pairs.

        A check of a session since replaced is dropped; a failed one is made again here.
        """
        if self._checking is None:
            return
        if wait:
            self.check.wait(timeout)
        done = self.check.poll()
        if done is None:
            return
        session, check = self._checking
        self._checking = None
        if session is not self._c.session_now:
            return
        pairs = done[1]
        if isinstance(pairs, TooManyCrossings):   # no job could land in time: given up at once (overdue)
            session.drop_backstop()
            self.too_many = pairs.at_least
            return
        if pairs is None:                         # the check failed on the thread: the session checks itself
            job = session.backstop_job()
        else:
            job = session.backstop_job(check, pairs)
        self._submit(session, job, started=self._started)

    def _submit(self, s: SculptSession, job, started: float | None = None) -> None:
        """Hand ``job`` (None: nothing) to the worker; ``started``: when its stroke ended (now if None).  A job
        of more than :attr:`max_pairs` pairs is not handed out: the backstop is given up at once."""
        if job is not None and len(job.pairs) > self.max_pairs:
            s.drop_backstop()
            self.too_many = int(len(job.pairs))
            return
        if job is not None:
            self._started = time.perf_counter() if started is None else started
            self.runner.submit(job, s)

    @property
    def overdue(self) -> bool:
        """Whether the backstop has run :attr:`give_up_s` or more since its stroke ended, unfinished: its
        region still being checked on the thread, or its job out in the worker.  The check of a pleated
        region can itself run for minutes (soak seed 11, stroke 186: over 9), and was not given up."""
        if self.too_many:
            return True
        if time.perf_counter() - self._started < self.give_up_s:
            return False
        return self.checking or (self.runner.busy and not self.runner.done())

    def time_left(self) -> float:
        """Seconds until the backstop (its check, then its job) is given up (:attr:`give_up_s` after its
        stroke ended), at least 0."""
        return max(0.0, self.give_up_s - (time.perf_counter() - self._started))

    def cancel(self) -> None:
        """Stop the stroke's backstop (the worker's job, the thread's check) and forget it in the session."""
        if self.active:
            self.longest_s = max(self.longest_s, time.perf_counter() - self._started)
        self.runner.cancel()
        if self._checking is not None:
            self.check.cancel()
        self._checking = None
        self.too_many = 0
        self._c.session_now.drop_backstop()

    def land(self, wait: bool = False, timeout: float | None = None) -> int:
        """Take the worker's result into the session once it has come (with ``wait``, wait for it, at most
        ``timeout`` seconds if given); the pairs resolved."""
        done = self.runner.take(wait=wait, timeout=timeout)
        if done is None:
            return 0
        job, result, new_rest = done
        self.longest_s = max(self.longest_s, time.perf_counter() - self._started)
        try:
            resolved = self._c.session_now.apply_backstop(job, result, new_rest)
        except ValueError:                      # the shape changed since (a new session): nothing to take
            return 0
        self._c.crossings.stroke_resolved += resolved
        self.landed_unseen = self.landed_unseen or resolved > 0
        return resolved
