"""The keyboard shortcuts of the window: one table, and the text made from it.

:data:`KEYMAP` is the only place a shortcut is written down.  Each row gives
the key sequences (Qt's portable text, as ``QKeySequence`` reads it), the
action they run and what it does.  :mod:`curlsculpt.app.input` binds every row (the
Ctrl rows also as the window's QShortcuts); the panel's tooltips, its help
text and the status messages that name a key are made from it with
:func:`hint`, :func:`key` and :func:`help_html`.  ``python -m curlsculpt.app.keymap``
prints the table in Markdown, for the README.

Actions: a name in :data:`curlsculpt.app.controller.DIRECTIONS` moves the tool while
the key is held; ``effect`` and ``effect_reverse`` apply the chosen effect
while held; any other name is a method of the main window, run once per
press.
"""
from __future__ import annotations

import html
from typing import NamedTuple


class Shortcut(NamedTuple):
    """One row of the keymap."""

    keys: tuple[str, ...]      # key sequences, e.g. ("PgUp", "W")
    action: str
    description: str


KEYMAP: tuple[Shortcut, ...] = (
    Shortcut(("Space",), "toggle_engaged", "engage / lift the tool (field on / off)"),
    Shortcut(("Left",), "left", "move the tool left (camera relative)"),
    Shortcut(("Right",), "right", "move the tool right (camera relative)"),
    Shortcut(("Up",), "forward", "move the tool away from the camera"),
    Shortcut(("Down",), "back", "move the tool toward the camera"),
    Shortcut(("PgUp", "W"), "up", "move the tool up"),
    Shortcut(("PgDown", "S"), "down", "move the tool down"),
    Shortcut(("Q",), "turn_left", "rotate the tool about z (counter-clockwise)"),
    Shortcut(("E",), "turn_right", "rotate the tool about z (clockwise)"),
    Shortcut(("I",), "tilt_forward", "tilt the tool forward (its far side down)"),
    Shortcut(("K",), "tilt_back", "tilt the tool back (its near side down)"),
    Shortcut(("J",), "roll_left", "roll the tool to the left (its left side down)"),
    Shortcut(("L",), "roll_right", "roll the tool to the right (its right side down)"),
    Shortcut(("[",), "smaller_R", "shrink the field radius R by one step"),
    Shortcut(("]",), "larger_R", "grow the field radius R by one step"),
    Shortcut(("Alt+PgDown",), "brush_deeper", "press the surface brush one depth step deeper"),
    Shortcut(("Alt+PgUp",), "brush_shallower", "press the surface brush one depth step shallower"),
    Shortcut(("U",), "toggle_brush_normal", "surface brush: push along the surface normal / straight down "
                                            "(the tool upright)"),
    Shortcut(("Alt+[",), "smaller_tool", "shrink the tool by a tenth (a library tool)"),
    Shortcut(("Alt+]",), "larger_tool", "grow the tool by a tenth (a library tool)"),
    Shortcut(("T",), "effect", "apply the chosen effect while held"),
    Shortcut(("Shift+T",), "effect_reverse", "apply the chosen effect the other way while held"),
    Shortcut(("Ctrl+Z",), "undo", "undo the last engaged stroke or effect"),
    Shortcut(("Ctrl+Shift+Z", "Ctrl+Y"), "redo", "redo what Undo took back"),
    Shortcut(("Ctrl+R",), "reset", "reset the scene to the target as loaded"),
    Shortcut(("Ctrl+O",), "load_target_dialog", "load a closed mesh (OBJ, PLY, STL, OFF) as the target"),
    Shortcut(("Ctrl+S",), "save_dialog", "save the sculpted target as OBJ, PLY or STL"),
    Shortcut(("F",), "footprint_demo", "press a foot into the target and lift it"),
    Shortcut(("H",), "handprint_demo", "press an open hand, palm down, into the target and lift it"),
    Shortcut(("M",), "toggle_sculpt_mode", "sculpt mode on / off (a left drag on the target is the surface "
                                           "brush)"),
    Shortcut(("D",), "toggle_band_detail", "fine detail under the tool on / off"),
    Shortcut(("Home",), "reset_camera", "reset the camera"),
    Shortcut(("1",), "view_front", "view from the front (as Blender's numpad 1)"),
    Shortcut(("3",), "view_right", "view from the right (as Blender's numpad 3)"),
    Shortcut(("7",), "view_top", "view from the top (as Blender's numpad 7)"),
    Shortcut(("B",), "toggle_band", "show / hide the field band around the tool"),
    Shortcut(("Alt+H",), "toggle_tool_visible", "show / hide the tool"),
    Shortcut(("Alt+Z",), "toggle_wireframe", "show / hide the target's triangle edges"),
    Shortcut(("Alt+A",), "toggle_antialiasing", "anti-aliasing (FXAA) on / off (off: software OpenGL draws "
                                                 "twice as fast)"),
    Shortcut(("F12",), "screenshot_dialog", "save a screenshot of the viewport (PNG)"),
    Shortcut(("Ctrl+Shift+O",), "load_tool_dialog", "load a closed mesh file as the tool"),
    Shortcut(("Shift+A",), "add_tool", "add another tool beside this one (it moves; the other stays)"),
    Shortcut(("N",), "switch_tool", "move the next tool (the one moving now stays where it is)"),
    Shortcut(("X",), "toggle_mirror", "mirror on / off: the tool's mirror image across the target's middle "
                                      "sculpts with it"),
    Shortcut(("F1",), "show_shortcuts", "list the keys and mouse gestures"),
    Shortcut(("Esc",), "stop_stroke", "stop a playing stroke, lift the tool"),
)

#: What the modifiers and the mouse do: help text only (the camera is VTK's
#: trackball; the tool drags are bound in :mod:`curlsculpt.app.input`).
GESTURES: tuple[tuple[str, str], ...] = (
    ("Shift (held)", "fine motion: a quarter of the speed"),
    ("left drag, middle drag, wheel or right drag", "orbit, pan, zoom (in sculpt mode a right drag orbits)"),
    ("left drag on the target (sculpt mode)", "the surface brush: the press engages the tool at the set "
                                              "depth under the pointer, the drag strokes along the surface, "
                                              "the release lifts it; off the target a left drag orbits"),
    ("Ctrl+left drag", "move the tool in its horizontal plane; with Shift, in depth"),
    ("Ctrl+wheel", "move the tool up / down (in sculpt mode: the brush's depth)"),
    ("Ctrl+right drag", "turn the tool: sideways about the vertical, "
                        "up and down about the camera's horizontal axis"),
)


def entry(action: str) -> Shortcut:
    """The row of ``action``; KeyError if no key runs it."""
    for row in KEYMAP:
        if row.action == action:
            return row
    raise KeyError(f"no shortcut runs {action!r}")


def key(action: str) -> str:
    """The first key sequence of ``action``: the one a message names."""
    return entry(action).keys[0]


def hint(action: str) -> str:
    """All key sequences of ``action``, as a tooltip names them: ``Ctrl+Shift+Z or Ctrl+Y``."""
    return " or ".join(entry(action).keys)


def tooltip(action: str) -> str:
    """The description of ``action`` as a sentence, its keys in brackets."""
    text = entry(action).description
    return f"{text[0].upper()}{text[1:]} ({hint(action)})"


def _rows():
    """(keys, description) of every shortcut, then of every gesture."""
    return [(" / ".join(row.keys), row.description) for row in KEYMAP] + list(GESTURES)


def help_html() -> str:
    """The help text of the panel: a line a shortcut or gesture."""
    return "<b>Keys</b> (viewport) <b>and mouse</b><br>" + "<br>".join(
        f"<b>{html.escape(k)}</b>: {html.escape(d)}" for k, d in _rows())


def markdown_table() -> str:
    """The keymap and gestures as a Markdown table."""
    return "\n".join(["| input | action |", "|---|---|"] + [f"| {k} | {d} |" for k, d in _rows()])


if __name__ == "__main__":
    print(markdown_table())
