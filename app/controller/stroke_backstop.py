"""The backstop at a stroke's end, run in a worker process (``curlsculpt.app.backstop_worker``).

The sessions defer it: while it runs the tool holds still, and the controller's ``session``
waits for it.
"""
from __future__ import annotations

import time
from typing import TYPE_CHECKING, Protocol

from curlsculpt.core.sculpt.session import SculptSession

from ..backstop_worker import BackstopRunner
from .stage import Stage

if TYPE_CHECKING:
    from .live_crossings import LiveCrossings


class BackstopHost(Stage, Protocol):
    """What :class:`StrokeBackstop` needs of the controller."""

    session_now: SculptSession
    crossings: LiveCrossings


class StrokeBackstop:
    """Hands a stroke's backstop to the :attr:`runner` and takes its result back into the session."""

    def __init__(self, host: BackstopHost):
        self._c = host
        self.runner = BackstopRunner()
        #: Seconds the longest stroke-end backstop took, from its stroke's end to its landing.
        self.longest_s = 0.0
        self._started = 0.0

    @property
    def busy(self) -> bool:
        """Whether a stroke's backstop is running in the worker (the tool holds still meanwhile)."""
        return self.runner.busy

    @property
    def status(self) -> str | None:
        """What the status bar says while the backstop runs ("resolving 416 crossings...", or "checking for
        crossings..." after an effect, whose job finds its pairs); None otherwise."""
        if not self.busy:
            return None
        n = self.runner.pairs
        if not n:                               # a job that finds its pairs (after an effect)
            return "checking for crossings..."
        return f"resolving {n:,} crossing{'s' if n != 1 else ''}..."

    def start(self) -> None:
        """Hand a stroke's due backstop (its pairs found here) to the worker; nothing if none is due or no pair."""
        s = self._c.session_now
        if not s.backstop_due or self.busy:
            return
        job = s.backstop_job()
        if job is not None:
            self._started = time.perf_counter()
            self.runner.submit(job, s)

    def land(self, wait: bool = False) -> int:
        """Take the worker's result into the session once it has come (with ``wait``, wait for it);
        the pairs resolved."""
        done = self.runner.take(wait=wait)
        if done is None:
            return 0
        job, result, new_rest = done
        self.longest_s = max(self.longest_s, time.perf_counter() - self._started)
        try:
            resolved = self._c.session_now.apply_backstop(job, result, new_rest)
        except ValueError:                      # the shape changed since (a new session): nothing to take
            return 0
        self._c.crossings.stroke_resolved += resolved
        return resolved
