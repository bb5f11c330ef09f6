"""The window's menu bar: File, Edit, View, Tool, Demos, Help.

Each entry runs a window action (:meth:`MainWindow.trigger`).  Entries that
have a key show it, taken from :data:`curlsculpt.app.keymap.KEYMAP`, in the
menu's shortcut column; the key itself stays bound by
:mod:`curlsculpt.app.input` (a QAction shortcut beside those bindings
would make Qt report the key as ambiguous and run neither).

Mnemonics: a menu title's ``&`` letter makes Alt+letter open that menu,
and Qt's shortcut map gives it that key before the viewport sees it.  No
mnemonic may be a key of the keymap (:func:`mnemonic_clashes`): "&Help"
took Alt+H, the keymap's show / hide the tool, opened the Help menu and
left the keyboard focus in the menu bar.  Help's mnemonic is therefore
L ("He&lp").  Whenever a menu closes with the focus left in the menu bar,
the focus goes back to the viewport (:func:`return_focus`), so the next
keys sculpt again.
"""
from __future__ import annotations

import os
from typing import TYPE_CHECKING, Protocol

from PySide6 import QtCore, QtGui, QtWidgets

from curlsculpt.core.scene_registry import scenes_of

from . import keymap, settings
from .panel import TOOL_NAMES

if TYPE_CHECKING:
    from .viewport import Viewport

#: Menu title, then entries: an action name, None (a separator), "@recent"
#: (the recent files), "@tools" (the built-in tools) or "@figures" (the
#: paper's figure scenes, :mod:`curlsculpt.app.figure_demos`).
MENUS: tuple[tuple[str, tuple], ...] = (
    ("&File", ("load_target_dialog", "@recent", "load_tool_dialog", None, "save_dialog", "screenshot_dialog",
               None, "record_dialog", "play_scene_dialog", None, "close")),
    ("&Edit", ("undo", "redo", None, "reset")),
    ("&View", ("toggle_wireframe", "toggle_tool_visible", "toggle_band", "toggle_antialiasing", None,
               "view_front", "view_right",
               "view_top", "reset_camera")),
    ("&Tool", ("@tools", None, "load_tool_dialog", None, "add_tool", "switch_tool", "remove_parked_tools", "toggle_mirror", None,
               "smaller_R", "larger_R", None, "toggle_sculpt_mode", "toggle_band_detail")),
    ("&Demos", ("footprint_demo", "handprint_demo", None, "@figures", None, "stop_stroke")),
    ("He&lp", ("show_shortcuts", "about")),       # not &Help: Alt+H is the keymap's (show / hide the tool)
)

#: Texts of the entries no key runs.
TEXTS = {"close": "Quit", "about": "About CurlSculpt", "remove_parked_tools": "Remove the parked tools",
         "record_dialog": "Record strokes to a scene file...", "play_scene_dialog": "Play a scene file..."}

#: Entries with a check mark: action -> name of the window property it shows (declared by :class:`MenuWindow`).
CHECKED = {"toggle_antialiasing": "antialiasing", "toggle_wireframe": "wireframe", "toggle_tool_visible": "tool_visible", "toggle_band": "band_visible",
           "toggle_sculpt_mode": "sculpt_mode", "toggle_band_detail": "band_detail", "toggle_mirror": "mirror"}


def entry_text(action: str) -> str:
    """The menu text of ``action``: its keymap description, capitalised, and its keys after a tab."""
    if action in TEXTS:
        return TEXTS[action]
    row = keymap.entry(action)
    text = row.description[0].upper() + row.description[1:]
    return f"{text}\t{keymap.hint(action)}"


class MenuWindow(Protocol):
    """What the menus need of the window: its menu bar, the actions they run, and what the
    check marks show (:data:`CHECKED`'s properties)."""

    viewport: Viewport
    settings: QtCore.QSettings
    antialiasing: bool
    wireframe: bool
    tool_visible: bool
    band_visible: bool
    sculpt_mode: bool
    band_detail: bool
    mirror: bool

    def menuBar(self) -> QtWidgets.QMenuBar:  # noqa: N802 - Qt API
        """The window's menu bar."""

    def trigger(self, action: str) -> None:
        """Run the action an entry names (``curlsculpt.app.keymap``)."""

    def choose_tool(self, name: str, then=None) -> None: ...

    def figure_demo(self, name: str) -> bool: ...

    def load_target_file(self, path: str, background: bool | None = None) -> bool: ...


def build_menus(main: MenuWindow) -> dict[str, QtGui.QAction]:
    """Fill ``main``'s menu bar; returns its actions by name."""
    bar = main.menuBar()
    actions: dict[str, QtGui.QAction] = {}
    for title, entries in MENUS:
        menu = bar.addMenu(title)
        for name in entries:
            if name is None:
                menu.addSeparator()
            elif name == "@recent":
                recent = menu.addMenu("Open &recent")
                recent.aboutToShow.connect(lambda recent=recent: _fill_recent(main, recent))
                actions["@recent"] = recent.menuAction()
            elif name == "@figures":
                figures = menu.addMenu("The paper's &figures")
                for scene, entry in scenes_of("figure").items():
                    act = figures.addAction(f"{entry.figure}: {entry.what}")
                    act.triggered.connect(lambda _=False, scene=scene: main.figure_demo(scene))
                    actions[f"figure:{scene}"] = act
            elif name == "@tools":
                for tool in TOOL_NAMES:
                    act = menu.addAction(tool.replace("_", " ").capitalize())
                    act.triggered.connect(lambda _=False, tool=tool: main.choose_tool(tool))
                    actions[f"tool:{tool}"] = act
            elif name not in actions:
                act = menu.addAction(entry_text(name))
                act.setCheckable(name in CHECKED)
                act.triggered.connect(lambda _=False, name=name: main.trigger(name))
                actions[name] = act
            else:
                menu.addAction(actions[name])
        menu.aboutToShow.connect(lambda: sync_checks(main, actions))
        menu.aboutToHide.connect(lambda: QtCore.QTimer.singleShot(0, main, lambda: return_focus(main)))
    return actions


def mnemonic_clashes(bar: QtWidgets.QMenuBar, table=keymap.KEYMAP) -> list[tuple[str, str]]:
    """(menu text, key) of every mnemonic in ``bar``'s menus, at any depth, that is a key of ``table``.

    Empty when the menus and the keymap agree.  Qt matches a mnemonic as
    Alt+letter (``QKeySequence.mnemonic``), whatever the letter's case.
    """
    keys = {QtGui.QKeySequence(k).toString(): k for row in table for k in row.keys}
    clashes = []
    pending = list(bar.actions())
    while pending:
        act = pending.pop()
        seq = QtGui.QKeySequence.mnemonic(act.text())
        if not seq.isEmpty() and seq.toString() in keys:
            clashes.append((act.text(), keys[seq.toString()]))
        if act.menu() is not None:
            pending.extend(act.menu().actions())
    return clashes


def return_focus(main: MenuWindow) -> None:
    """Give the keyboard focus back to the viewport when a closed menu left it in the menu bar.

    Runs just after a menu hides; a menu still open (the arrow keys walk
    from one menu to the next), or the focus anywhere else (a dialog the
    entry opened, a panel field), is left as it is.
    """
    if QtWidgets.QApplication.activePopupWidget() is not None:
        return
    if QtWidgets.QApplication.focusWidget() is main.menuBar() or main.menuBar().hasFocus():
        main.viewport.widget.setFocus(QtCore.Qt.OtherFocusReason)


def sync_checks(main: MenuWindow, actions) -> None:
    """Tick the check-mark entries as the window's state is now."""
    for name, prop in CHECKED.items():
        if name in actions:
            actions[name].setChecked(bool(getattr(main, prop)))


def _fill_recent(main: MenuWindow, menu: QtWidgets.QMenu) -> None:
    menu.clear()
    files = settings.recent_files(main.settings)
    if not files:
        menu.addAction("(none)").setEnabled(False)
    for path in files:
        act = menu.addAction(os.path.basename(path))
        act.setToolTip(path)
        act.triggered.connect(lambda _=False, path=path: main.load_target_file(path))
