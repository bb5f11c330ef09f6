"""What the window remembers between runs: the last folder, recent files, the autosave.

Kept in a ``QSettings`` of organisation and application "CurlSculpt"
(``~/.config/CurlSculpt/CurlSculpt.conf`` on Linux) and, for the autosave,
in Qt's application data folder.  The tests switch Qt's standard paths to
test mode (``QStandardPaths.setTestModeEnabled``), so they never touch a
user's own settings.

Decisions: file dialogs open in the folder of the last file loaded or
saved, else in the Documents folder, else home (never the current folder:
from a clone that is the source tree).  The recent-files list keeps the
eight newest files that still exist.  The autosave is one PLY file,
written atomically at most every ``AUTOSAVE_S`` seconds while the target
has unsaved changes and removed when the window closes normally; one left
behind means the last session did not end normally, and the next start
offers to restore it.
"""
from __future__ import annotations

import os
from pathlib import Path

from PySide6 import QtCore

RECENT_MAX = 8
AUTOSAVE_S = 60.0


def app_settings() -> QtCore.QSettings:
    return QtCore.QSettings("CurlSculpt", "CurlSculpt")


def default_folder() -> str:
    """Documents if it exists, else the home folder."""
    docs = QtCore.QStandardPaths.writableLocation(QtCore.QStandardPaths.DocumentsLocation)
    return docs if docs and os.path.isdir(docs) else str(Path.home())


def last_folder(settings: QtCore.QSettings) -> str:
    """The folder a file dialog opens in (see the module's decisions)."""
    folder = settings.value("last_folder", "", type=str)
    return folder if folder and os.path.isdir(folder) else default_folder()


def remember_file(settings: QtCore.QSettings, path: str, recent: bool = True) -> None:
    """Note ``path``'s folder as the last one and, with ``recent``, put it first in the recent files."""
    path = os.path.abspath(path)
    settings.setValue("last_folder", os.path.dirname(path))
    if recent:
        files = [path] + [p for p in recent_files(settings) if p != path]
        settings.setValue("recent_files", files[:RECENT_MAX])
    settings.sync()


def recent_files(settings: QtCore.QSettings) -> list[str]:
    """The recent files that still exist, newest first."""
    files = settings.value("recent_files", [], type=list) or []
    return [str(p) for p in files if isinstance(p, str) and os.path.isfile(p)]


def autosave_path() -> Path:
    """Where the autosave of the target is written (the folder is made on demand)."""
    base = QtCore.QStandardPaths.writableLocation(QtCore.QStandardPaths.AppDataLocation)
    if not base:
        base = str(Path.home() / ".curlsculpt")
    return Path(base) / "autosave.ply"
