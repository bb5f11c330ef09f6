"""Work the window hands to a thread: a tool's grid build, a large file's load."""
from __future__ import annotations

import threading


class Job:
    """``fn(*args)`` on a daemon thread (an SDF build must not hold up quitting)."""

    def __init__(self, fn, *args):
        self._result = self._error = None
        self._done = threading.Event()
        threading.Thread(target=self._run, args=(fn, args), daemon=True,
                         name="curlsculpt-job").start()

    def _run(self, fn, args):
        try:
            self._result = fn(*args)
        except BaseException as exc:  # noqa: BLE001 - handed to the GUI thread
            self._error = exc
        self._done.set()

    def done(self) -> bool:
        return self._done.is_set()

    def result(self):
        if self._error is not None:
            raise self._error
        return self._result
