"""The window's file actions: load, save, repair, drops, screenshots, unsaved work and its autosave.

:class:`FileActions` is a mixin of :class:`curlsculpt.app.window.MainWindow`
(it uses the window's controller, viewport, settings and status helpers).
"""
from __future__ import annotations

import os
from typing import Protocol

from PySide6 import QtCore, QtWidgets
from PySide6.QtCore import Qt

from curlsculpt.core.geometry.io import save_mesh
from curlsculpt.core.geometry.validate import REPAIR_ADVICE, load_checked
from curlsculpt.core.tool.library import load_target

from . import settings
from .jobs import Job
from .window_core import JobWindow, SceneWindow

#: Mesh files larger than this load on a worker thread (bytes).
LARGE_FILE_BYTES = 8_000_000

MESH_FILTER = "Meshes (*.obj *.ply *.stl *.off);;All files (*)"


def user_reason(text: str) -> str:
    """A loader's refusal in a window's words: the safe repairs are the dialog's Repair."""
    return text.replace(REPAIR_ADVICE, "Repair (offered when it is enough) can")


class LoadTarget:
    """What to do when a background load of ``path`` is done (see :meth:`MainWindow.load_target_file`)."""

    def __init__(self, path: str):
        self.path = path

    def __call__(self, main, job) -> None:
        try:
            vertices, faces = job.result()
            main.controller.set_target((vertices, faces), name=os.path.basename(self.path))
        except (ValueError, OSError, TypeError) as exc:
            if not main._offer_repair(self.path, exc):
                return
        main._loaded(self.path)


class FileWindow(JobWindow, SceneWindow, Protocol):
    """What :class:`FileActions` needs of the window it is mixed into."""

    settings: QtCore.QSettings
    #: Ask before closing with unsaved changes (the tests' windows turn it off).
    confirm_close: bool
    #: The shape version last autosaved.
    _autosaved_shape: int

    def choose_tool(self, name: str, then=None) -> None:
        """Build tool ``name`` (a library name or a mesh file) and take it; ``then`` runs after."""


class FileActions:
    """Loading, saving and keeping the user's work (a mixin of the main window; what it needs of
    the window: :class:`FileWindow`)."""

    def load_target_dialog(self) -> None:
        path, _ = QtWidgets.QFileDialog.getOpenFileName(
            self, "Load target", settings.last_folder(self.settings), MESH_FILTER)
        if path:
            self.load_target_file(path)

    def _offer_repair(self, path: str, exc: Exception) -> bool:
        """A file refused as a target: offer its safe repairs when they make it usable.

        The file itself is never changed; True when the repaired mesh was loaded.
        """
        reason = user_reason(str(exc))
        try:
            vertices, faces, report = load_checked(path, repair=True, role="target")
        except (ValueError, OSError, TypeError):
            self._error("Load target", f"Could not use {path} as a target:\n{reason}")
            return False
        repairs = "\n".join(f"- {r}" for r in report.repairs)
        answer = QtWidgets.QMessageBox.question(
            self, "Load target", f"{path} cannot be used as it is:\n{reason}\n\nThese safe repairs make it "
            f"usable:\n{repairs}\n\nRepair and load it? (The file is not changed.)",
            QtWidgets.QMessageBox.Yes | QtWidgets.QMessageBox.No, QtWidgets.QMessageBox.Yes)
        if answer != QtWidgets.QMessageBox.Yes:
            return False
        try:
            self.controller.set_target((vertices, faces), name=os.path.basename(path))
        except (ValueError, TypeError) as err:
            self._error("Load target", f"The repaired mesh of {path} cannot be used either:\n{err}")
            return False
        return True

    def load_tool_dialog(self) -> None:
        path, _ = QtWidgets.QFileDialog.getOpenFileName(
            self, "Load tool", settings.last_folder(self.settings), MESH_FILTER)
        if path:
            self.load_tool_file(path)

    def load_tool_file(self, path: str) -> None:
        """Use a closed mesh file as the tool (its distance grid is built off the GUI thread)."""
        settings.remember_file(self.settings, path, recent=False)
        self.choose_tool(path)

    def screenshot_dialog(self) -> None:
        path, _ = QtWidgets.QFileDialog.getSaveFileName(
            self, "Save screenshot", os.path.join(settings.last_folder(self.settings), "curlsculpt.png"),
            "PNG (*.png)")
        if path:
            self.save_screenshot(path if path.lower().endswith(".png") else path + ".png")

    def save_screenshot(self, path: str) -> bool:
        try:
            self.viewport.save_screenshot(path)
        except (ValueError, OSError) as exc:
            self._error("Screenshot", f"Could not save {path}:\n{exc}")
            return False
        settings.remember_file(self.settings, path, recent=False)
        self._status(f"Saved {path}")
        return True

    def dragEnterEvent(self, event):  # noqa: N802 - Qt API
        if self._dropped_path(event.mimeData()) is not None:
            event.acceptProposedAction()
        else:
            event.ignore()

    def dropEvent(self, event):  # noqa: N802 - Qt API
        """A mesh file dropped anywhere on the window loads as the target."""
        path = self._dropped_path(event.mimeData())
        if path is None:
            event.ignore()
            return
        event.acceptProposedAction()
        self.load_target_file(path)

    @staticmethod
    def _dropped_path(mime) -> str | None:
        urls = [u for u in mime.urls() if u.isLocalFile()] if mime.hasUrls() else []
        return urls[0].toLocalFile() if len(urls) == 1 else None

    def load_target_file(self, path: str, background: bool | None = None) -> bool:
        """Load a mesh file as the target; False (with a message) if it cannot be used.

        Files over ``LARGE_FILE_BYTES`` (or with ``background``) are read and
        checked on a worker thread with a progress bar and Cancel; then this
        returns True once the load has started, and the target changes when
        it is done.
        """
        if background is None:
            try:
                background = os.path.getsize(path) > LARGE_FILE_BYTES
            except OSError:
                background = False
        if background:
            if self._job is not None:
                self._status("Still busy with the previous build or load...")
                return False
            self._start_job(Job(load_target, path), path, LoadTarget(path),
                            f"Loading {os.path.basename(path)}...")
            return True
        QtWidgets.QApplication.setOverrideCursor(Qt.WaitCursor)
        try:
            self.controller.set_target(path, name=os.path.basename(path))
        except (ValueError, OSError, TypeError) as exc:
            QtWidgets.QApplication.restoreOverrideCursor()
            if not self._offer_repair(path, exc):
                return False
        else:
            QtWidgets.QApplication.restoreOverrideCursor()
        self._loaded(path)
        return True

    def _loaded(self, path: str) -> None:
        settings.remember_file(self.settings, path)
        self._saved_shape = self._shape_version + 1        # as loaded: nothing to save yet
        self._scene_replaced(reset_camera=True)
        self._status(f"Loaded {path}: {self.controller.tris:,} triangles")
        self._follow_unit()

    def _follow_unit(self) -> None:
        """After a target in other units: show the rescaled tool, and rebuild a mesh tool at the new scale."""
        c = self.controller
        self.viewport.set_tool(c.tool, c.pose, c.engaged)
        self._show_band()
        self._sync_widgets()
        if c.tool_to_rebuild is not None:
            name, c.tool_to_rebuild = c.tool_to_rebuild, None
            self.choose_tool(name)
            self._status(f"The target is {c.unit:g} times the unit scene: tool, R and speeds scaled to it; "
                         f"rebuilding {name} at that scale...", 8000)

    def save_dialog(self) -> None:
        path, selected = QtWidgets.QFileDialog.getSaveFileName(
            self, "Save result", os.path.join(settings.last_folder(self.settings), "sculpt.ply"),
            "PLY (*.ply);;OBJ (*.obj);;STL (*.stl)")
        if not path:
            return
        if not os.path.splitext(path)[1]:
            ext = {"OBJ": ".obj", "STL": ".stl"}.get((selected or "PLY")[:3], ".ply")
            path += ext
        self.save_result(path)

    def save_result(self, path: str) -> bool:
        s = self.controller.session
        try:
            written = save_mesh(path, s.vertices, s.faces)
        except (ValueError, OSError, TypeError) as exc:
            self._error("Save result", f"Could not save {path}:\n{exc}")
            return False
        settings.remember_file(self.settings, str(written))
        self._saved_shape = self._shape_version
        self._status(f"Saved {written} ({len(s.faces):,} triangles)")
        return True

    @property
    def unsaved(self) -> bool:
        """Whether the target changed since it was loaded or saved (and Undo has something to undo)."""
        return bool(self.controller.undo_stack) and self._shape_version != self._saved_shape

    def autosave(self) -> bool:
        """Write the target to the autosave file (atomically) if it changed since the last one."""
        if not self.unsaved or self._shape_version == self._autosaved_shape:
            return False
        path = settings.autosave_path()
        s = self.controller.session
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            save_mesh(path, s.vertices, s.faces)
        except (OSError, ValueError) as exc:
            self._status(f"Autosave failed: {exc}", 8000)
            return False
        self._autosaved_shape = self._shape_version
        return True

    def offer_recovery(self) -> bool:
        """After a session that did not end normally: offer its autosave as the target."""
        path = settings.autosave_path()
        if not path.is_file():
            return False
        answer = QtWidgets.QMessageBox.question(
            self, "Recover", "CurlSculpt did not close normally last time. Restore the sculpt it "
            f"saved automatically?\n({path})",
            QtWidgets.QMessageBox.Yes | QtWidgets.QMessageBox.No, QtWidgets.QMessageBox.Yes)
        if answer != QtWidgets.QMessageBox.Yes:
            path.unlink(missing_ok=True)
            return False
        try:
            self.controller.set_target(str(path), name="recovered")
        except (ValueError, OSError) as exc:
            self._error("Recover", f"The autosave could not be read:\n{exc}")
            return False
        path.unlink(missing_ok=True)
        self._scene_replaced(reset_camera=True)
        self._follow_unit()
        self._status("Restored the autosaved sculpt")
        return True

    def _confirm_close(self) -> bool:
        """Ask about unsaved changes; False keeps the window open."""
        if not (self.confirm_close and self.unsaved):
            return True
        answer = QtWidgets.QMessageBox.question(
            self, "Unsaved changes", "The sculpt has changes that are not saved. Save them before closing?",
            QtWidgets.QMessageBox.Save | QtWidgets.QMessageBox.Discard | QtWidgets.QMessageBox.Cancel,
            QtWidgets.QMessageBox.Save)
        if answer == QtWidgets.QMessageBox.Save:
            self.save_dialog()
            return not self.unsaved
        return answer == QtWidgets.QMessageBox.Discard
