"""The crossings figure of the stroke going on: counted live off the frame's path, and resolved ones."""
from __future__ import annotations

from typing import Protocol

from ..live_check import LiveCrossingCheck
from .stage import Stage


class CrossingsHost(Stage, Protocol):
    """What :class:`LiveCrossings` needs of the controller: the stage's session only."""


class LiveCrossings:
    """:attr:`stroke_crossings` (found live) and :attr:`stroke_resolved` (by the backstop) of the stroke."""

    def __init__(self, host: CrossingsHost):
        self._c = host
        #: The most crossing triangle pairs one frame of the current stroke
        #: left, by the session's per-frame check (``SculptSession``'s
        #: ``check_crossings``); 0 when a stroke begins and after undo, redo,
        #: reset or load.  Live feedback: the exact check of the whole
        #: target after the stroke is the window's second opinion.  Counted
        #: off the frame's path by :attr:`check` (a few frames behind).
        self.stroke_crossings = 0
        #: Crossing pairs the session's backstop resolved in the current (or
        #: last) stroke (``StepStats.crossings_resolved``; the status bar says
        #: "3 crossings resolved"); 0 with :attr:`stroke_crossings`.
        self.stroke_resolved = 0
        self.check = LiveCrossingCheck()
        self._generation = 0

    def clear(self) -> None:
        """A new stroke, an undo, a new session: the figure starts at 0, checks still running are stale."""
        self.stroke_crossings = 0
        self.stroke_resolved = 0
        self._generation += 1

    def update(self) -> None:
        """Take a finished live check's count and start the next on the region swept since (called each tick)."""
        done = self.check.poll()
        if done is not None and done[0] == self._generation and done[1] is not None:
            self.stroke_crossings = max(self.stroke_crossings, done[1])
        if not self.check.busy:
            session = self._c.session_now     # as it is: a tick does not wait for a stroke-end check
            region = session.take_unchecked_region()
            if region is not None:
                self.check.submit(self._generation, session.vertices, session.faces, region)

    def finish(self) -> int:
        """Wait for the live check to cover every frame so far; returns :attr:`stroke_crossings` (tests, scripts)."""
        for _ in range(3):        # the check running, the one on what is left, and its result
            self.check.wait()
            self.update()
        return self.stroke_crossings
