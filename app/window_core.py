"""What the main window's action mixins need of the window, declared.

:class:`curlsculpt.app.window.MainWindow` is composed of action mixins, one a file
(``files.py``, ``view_actions.py``, ``tool_actions.py``, ``recording.py``, ``brush_actions.py``).
Each declares the window's members it reads in a ``typing.Protocol`` beside it (``FileWindow``,
``ViewWindow``...), built on :class:`WindowCore`, the members nearly all of them use; a mixin
reads nothing of the window that its protocol does not declare, and the window provides
every member each protocol declares (``tests/test_window_parts.py`` checks both).
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

if TYPE_CHECKING:
    from .controller import SculptController
    from .viewport import Viewport


class WindowCore(Protocol):
    """The window's members every action mixin may use: the controller, the viewport, messages."""

    #: All sculpt state (no Qt).
    controller: SculptController
    viewport: Viewport
    #: Something changed that the next tick draws.
    _dirty: bool

    def _status(self, text: str, ms: int = 4000) -> None:
        """Show ``text`` in the status bar for ``ms`` milliseconds."""

    def _error(self, title: str, text: str) -> None:
        """Say what went wrong (a dialog, or stderr in a scripted run)."""

    def _sync_widgets(self) -> None:
        """Bring the panel, the parked tools and the mirror image up to the controller's state."""

    def _show_band(self) -> None:
        """Draw the field's band around the tool as the controller's R is now."""


class JobWindow(WindowCore, Protocol):
    """The window's tool builds and file loads, run off the GUI thread (``curlsculpt.app.jobs``)."""

    #: (job, name, then) of the build or load running, None when none is.
    _job: tuple | None

    def _start_job(self, job, name, then, message: str) -> None:
        """Run ``job`` off the GUI thread; ``then`` takes its result (the status bar shows ``message``)."""


class SceneWindow(WindowCore, Protocol):
    """The window's shape bookkeeping: what is shown, saved and autosaved."""

    #: Goes up whenever the target changes.
    _shape_version: int
    #: The shape version last saved or loaded.
    _saved_shape: int

    def _scene_replaced(self, reset_camera: bool = False, in_place: bool = False) -> None:
        """Show the controller's shape (a new target, or ``in_place`` the same one changed)."""
