"""The controller's parts and the window's action mixins read only what they declare.

Each part of ``curlsculpt.app.controller`` takes the controller as ``host`` and declares what it
reads of it in a ``...Host`` protocol (built on the shared ``Stage``); each action mixin of the main window declares what it reads
of the window in a ``...Window`` protocol (``curlsculpt.app.window_core``).  Checked here from the
source: every member a part or mixin reads of its host is declared, every declared member is
there on the host (the controller, the main window), and a part declares nothing it does not read.
"""
import ast
import importlib
import inspect
import typing
from pathlib import Path

import pytest

APP = Path(__file__).resolve().parents[1] / "app"

#: (part module, part class, host protocol) of every controller part.
PARTS = [
    ("loaded_target", "LoadedTarget", "TargetHost"),
    ("tool_rack", "ToolRack", "RackHost"),
    ("mirror", "Mirror", "MirrorHost"),
    ("field_choice", "FieldChoice", "FieldHost"),
    ("input_goals", "InputGoals", "GoalsHost"),
    ("surface_brush", "SurfaceBrush", "BrushHost"),
    ("effect_keys", "EffectKeys", "EffectsHost"),
    ("playback", "Playback", "PlaybackHost"),
    ("print_demos", "PrintDemos", "DemoHost"),
    ("history", "UndoHistory", "HistoryHost"),
    ("live_crossings", "LiveCrossings", "CrossingsHost"),
    ("stroke_backstop", "StrokeBackstop", "BackstopHost"),
    ("limit_notices", "LimitNotices", "NoticesHost"),
]

#: (module, mixin class, window protocol) of every action mixin of the main window.
MIXINS = [
    ("files", "FileActions", "FileWindow"),
    ("view_actions", "ViewActions", "ViewWindow"),
    ("tool_actions", "ToolActions", "ToolWindow"),
    ("recording", "RecordingActions", "RecordingWindow"),
    ("brush_actions", "BrushActions", "BrushWindow"),
]


def _class(tree: ast.Module, name: str) -> ast.ClassDef:
    return next(n for n in ast.walk(tree) if isinstance(n, ast.ClassDef) and n.name == name)


def _own(cls: ast.ClassDef) -> set[str]:
    """Names a class body defines (methods, properties, class attributes)."""
    names = set()
    for n in cls.body:
        if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)):
            names.add(n.name)
        elif isinstance(n, ast.Assign):
            names.update(t.id for t in n.targets if isinstance(t, ast.Name))
        elif isinstance(n, ast.AnnAssign) and isinstance(n.target, ast.Name):
            names.add(n.target.id)
    return names


def _declared(protocol: type, bases: bool = True) -> set[str]:
    """The members a protocol declares (``bases``: its bases' too): annotations, methods and properties."""
    names = set()
    for klass in protocol.__mro__ if bases else (protocol,):
        if klass is object or klass is typing.Protocol or klass.__module__ == "typing":
            continue
        names.update(getattr(klass, "__annotations__", {}))
        names.update(k for k, v in vars(klass).items()
                     if inspect.isfunction(v) or isinstance(v, property))
    return names - {"__init__", "__init_subclass__", "_is_protocol", "__subclasshook__"}


def _host_reads(cls: ast.ClassDef, field: str = "_c") -> set[str]:
    """Names a part reads of its host: ``self._c.NAME``, and ``c.NAME`` where ``c = self._c`` (or
    ``c`` is ``__init__``'s argument that becomes ``self._c``); ``field``: the attribute other than ``_c``."""
    reads = set()
    for fn in (n for n in cls.body if isinstance(n, ast.FunctionDef)):
        aliases = set()
        for n in ast.walk(fn):
            if not isinstance(n, ast.Assign):
                continue
            pairs = [(t, n.value) for t in n.targets]
            pairs += [(t, v) for t in n.targets if isinstance(t, ast.Tuple) and isinstance(n.value, ast.Tuple)
                      for t, v in zip(t.elts, n.value.elts)]
            aliases.update(t.id for t, v in pairs if isinstance(t, ast.Name) and isinstance(v, ast.Attribute)
                           and v.attr == field and isinstance(v.value, ast.Name) and v.value.id == "self")
            if (fn.name == "__init__" and isinstance(n.value, ast.Name)
                    and any(isinstance(t, ast.Attribute) and t.attr == field for t in n.targets)):
                aliases.add(n.value.id)
        for n in ast.walk(fn):
            if not isinstance(n, ast.Attribute):
                continue
            v = n.value
            if isinstance(v, ast.Attribute) and v.attr == field and isinstance(v.value, ast.Name) and v.value.id == "self":
                reads.add(n.attr)
            elif isinstance(v, ast.Name) and v.id in aliases:
                reads.add(n.attr)
    return reads


def _self_attributes(cls: ast.ClassDef) -> set[str]:
    """Names a class reads or writes as ``self.NAME``."""
    return {n.attr for n in ast.walk(cls)
            if isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name) and n.value.id == "self"}


def _assigned(cls: ast.ClassDef) -> set[str]:
    """Names a class assigns as ``self.NAME = ...``."""
    return {n.attr for n in ast.walk(cls) if isinstance(n, ast.Attribute) and isinstance(n.ctx, ast.Store)
            and isinstance(n.value, ast.Name) and n.value.id == "self"}


@pytest.mark.parametrize("module, part, host", PARTS)
def test_a_controller_part_reads_what_its_host_protocol_declares_and_the_controller_has_it(module, part, host):
    from curlsculpt.app.controller.sculpt_controller import SculptController
    mod = importlib.import_module(f"curlsculpt.app.controller.{module}")
    tree = ast.parse((APP / "controller" / f"{module}.py").read_text())
    declared = _declared(getattr(mod, host))
    reads = _host_reads(_class(tree, part))
    assert reads - declared == set(), f"{part} reads undeclared members of the controller"
    own = _declared(getattr(mod, host), bases=False)
    assert own - reads == set(), f"{host} declares members {part} does not read (beyond the shared stage)"
    controller = _assigned(_class(ast.parse((APP / "controller" / "sculpt_controller.py").read_text()),
                                  "SculptController"))
    missing = {name for name in declared if name not in controller and not hasattr(SculptController, name)}
    assert missing == set(), f"the controller lacks what {host} declares"


@pytest.mark.parametrize("module, mixin, protocol", MIXINS)
def test_a_window_mixin_reads_only_what_its_protocol_declares_and_the_window_has_it(module, mixin, protocol):
    from curlsculpt.app.window import MainWindow
    mod = importlib.import_module(f"curlsculpt.app.{module}")
    cls = _class(ast.parse((APP / f"{module}.py").read_text()), mixin)
    declared = _declared(getattr(mod, protocol))
    undeclared = _self_attributes(cls) - _own(cls) - declared
    assert undeclared == set(), f"{mixin} reads members of the window that {protocol} does not declare"
    window = _assigned(_class(ast.parse((APP / "window.py").read_text()), "MainWindow"))
    missing = {name for name in declared if name not in window and not hasattr(MainWindow, name)}
    assert missing == set(), f"the main window lacks what {protocol} declares"


def test_the_controller_parts_are_one_module_each_and_the_controller_only_composes_them():
    """Every module of the controller package is listed here, each part in its own module."""
    listed = {m for m, _, _ in PARTS} | {"limits", "tick_result", "stage", "sculpt_controller"}
    present = {p.stem for p in (APP / "controller").glob("*.py")} - {"__init__"}
    assert present == listed


def test_every_name_the_controller_forwards_is_there_on_its_part():
    from curlsculpt.app.controller import SculptController
    from curlsculpt.app.controller.sculpt_controller import _Forward
    c = SculptController()
    forwards = {name: f for name, f in vars(SculptController).items() if isinstance(f, _Forward)}
    assert len(forwards) > 80
    for name, f in forwards.items():
        part = getattr(c, f.part)
        assert hasattr(type(part), f.name) or f.name in vars(part), name


@pytest.mark.parametrize("module, widget, protocol", [("input", "InputHandler", "InputWindow"),
                                                      ("panel", "Panel", "PanelWindow")])
def test_the_input_handler_and_the_panel_read_only_what_they_declare_of_the_window(module, widget, protocol):
    from curlsculpt.app.window import MainWindow
    mod = importlib.import_module(f"curlsculpt.app.{module}")
    reads = _host_reads(_class(ast.parse((APP / f"{module}.py").read_text()), widget), field="main")
    declared = _declared(getattr(mod, protocol))
    assert reads - declared == set(), f"{widget} reads members of the window that {protocol} does not declare"
    assert _declared(getattr(mod, protocol), bases=False) - reads == set(), f"{protocol} declares what is not read"
    window = _assigned(_class(ast.parse((APP / "window.py").read_text()), "MainWindow"))
    missing = {name for name in declared if name not in window and not hasattr(MainWindow, name)}
    assert missing == set(), f"the main window lacks what {protocol} declares"


def test_the_menus_read_only_what_menu_window_declares_and_the_window_has_it():
    from curlsculpt.app import menus
    from curlsculpt.app.window import MainWindow
    tree = ast.parse((APP / "menus.py").read_text())
    reads = {n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute)
             and isinstance(n.value, ast.Name) and n.value.id == "main"}
    declared = _declared(menus.MenuWindow)
    assert reads | set(menus.CHECKED.values()) <= declared
    assert declared - reads - set(menus.CHECKED.values()) == set()
    window = _assigned(_class(ast.parse((APP / "window.py").read_text()), "MainWindow"))
    assert {name for name in declared if name not in window and not hasattr(MainWindow, name)} == set()
