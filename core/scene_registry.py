"""The named scenes: one registry that ``curlsculpt run``, ``render``, ``--export-scene``, the built-in scene
files and the window's demos use.

Each name (``curlsculpt run NAME``) maps to a :class:`NamedScene`: its
``kind`` (which options of ``run`` apply to it), a one-line ``what``, the
function that plays it headless (``play``), the scene's own ``settings``
(the prints, the walk, the clap) and, for the scenes that have one, its
scene-file form (``resources/scenes/NAME.toml``, :func:`builtin_scene`).
Nothing else maps names to scenes: name-to-scene dispatch is
``SCENES[name]``.

=========== ================================================================
kind        scenes
=========== ================================================================
``press``   ``press``: a tool pressed into a target and lifted
``drag``    ``drag``: pressed, dragged sideways while turning, lifted
``brush``   ``brush``: a stroke along a line on the surface (``--path``)
``print``   ``footprint``, ``handprint``: a press with the print's settings
``effect``  ``twist``, ``bend``, ``rotate``: a global effect, no tool
``tools``   ``walk``, ``clap``: several tools at once
``figure``  ``fig5_sphere`` ... ``fig14``: the paper's figures
            (:data:`curlsculpt.core.studies.paper.FIGURES`)
=========== ================================================================

Decision: the registry sits above the studies in the layers (it names the
paper's figures, which the studies play), so the engine and the headless
scenes below never import it; ``scenes.run_print`` keeps the two print
settings it plays (:data:`curlsculpt.core.scenes.FOOTPRINT`, ``HANDPRINT``),
which the registry's entries carry.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import partial
from types import MappingProxyType
from typing import Callable, Mapping

import numpy as np

from curlsculpt.core import constants
from curlsculpt.core.flow.effects import EFFECTS
from curlsculpt.core.scene_file import (
    EffectEntry,
    FieldSettings,
    Scene,
    Slab,
    TargetEntry,
    ToolEntry,
    keys_from_stroke,
)
from curlsculpt.core.scenes import (
    CLAP,
    FOOTPRINT,
    HANDPRINT,
    WALK,
    _tool_field_depth,
    clap_frames,
    drag_stroke,
    press_stroke,
    run_brush,
    run_clap,
    run_drag,
    run_effect,
    run_press,
    run_print,
    run_walk,
    walk_frames,
)
from curlsculpt.core.studies.paper import FIGURES, play_figure
from curlsculpt.core.tool.library import load_target
from curlsculpt.core.tool.spec import make_tool

#: The kinds of named scene (module docstring), in the order ``run`` lists them.
KINDS = ("press", "drag", "brush", "print", "effect", "tools", "figure")
#: The kinds that move one tool as ``run press`` does (its tool, target and field options apply).
STROKE_KINDS = ("press", "drag", "brush", "print")


@dataclass(frozen=True)
class NamedScene:
    """A scene ``curlsculpt run NAME`` plays.

    ``play(**overrides)`` plays it headless with its defaults, any keyword
    given replacing one (the keywords of the function it stands for:
    ``scenes.run_press``'s for a press, ``run_effect``'s for an effect,
    ``quick`` for a figure) and returns its figures: with a ``session``
    (the tool scenes) or with ``vertices`` and ``faces`` (effects and
    figures; :func:`result_mesh` takes either).  ``settings``: the scene's
    own settings (the prints', the walk's, the clap's), empty for the
    others.  ``figure``: the paper's figure (``"Fig. 5"``) of a figure
    scene.  ``file_form``: makes its scene-file form (None: it has none).
    """

    name: str
    kind: str
    what: str
    play: Callable[..., dict]
    settings: Mapping = field(default_factory=lambda: MappingProxyType({}))
    figure: str | None = None
    file_form: Callable[[], Scene] | None = None


# ---------------------------------------------------------------------------
# The scene-file forms (resources/scenes/NAME.toml)
# ---------------------------------------------------------------------------

_DRAG_KEYS_NOTE = (" (keys 0, 40, 160 and 180 are the motion; the keys between them hold the named scene's "
                   "rounding, which the remeshing of this symmetric drag follows to the bit)")


def _stroke_file(name: str, kind: str, what: str, settings: Mapping) -> Scene:
    """A press, a drag or a print as a scene file: its keys reproduce the named scene's stroke within rounding
    (:func:`keys_from_stroke`), stated for a target top at z = 0 (``origin = "target_top"``) on the slab."""
    tool = settings.get("tool", "sphere")
    frames = settings.get("frames", 160 if kind == "drag" else 60)
    spec, R, depth = _tool_field_depth(tool, None, settings.get("R"), settings.get("depth"))
    if kind == "drag":
        stroke = drag_stroke(spec, R, depth, 2.0 * spec.height, frames, lift_frames=max(2, frames // 8))
        what += _DRAG_KEYS_NOTE
    else:
        stroke = press_stroke(spec, R, depth, frames)
    entry = ToolEntry(keys_from_stroke(stroke), name=tool, max_band=max(R, constants.TOOL_GRID_BAND))
    mode = constants.DEFAULT_MODE if kind == "drag" else "paper"          # as run drag and run press
    fs = FieldSettings(R=R, falloff=settings.get("falloff", "paper"), band_detail=settings.get("band_detail", False),
                       mode=mode)
    return Scene(TargetEntry(name="slab"), [entry], field=fs, name=name,
                 description=f"curlsculpt run {name}: {what}", origin="target_top")


def _effect_file(name: str, what: str) -> Scene:
    return Scene(TargetEntry(name="rod"), effects=[EffectEntry(name)], name=name,
                 description=f"curlsculpt run {name}: {what}")


def _several_tools_file(name: str, what: str, cfg: Mapping) -> Scene:
    """``walk`` or ``clap`` (``curlsculpt.core.scenes``) with their defaults, in world coordinates."""
    R = float(cfg["R"])
    band = max(R, constants.TOOL_GRID_BAND)
    if name == "walk":
        left, right = (make_tool(n, max_band=band) for n in ("foot_left", "foot_right"))
        frames = walk_frames(left, right, cfg["steps"], cfg["stride"], cfg["gauge"], cfg["depth"], R,
                             cfg["press_frames"], cfg["swing_frames"])
        target = TargetEntry(slab=Slab(60, 2.0, size_y=cfg["steps"] * cfg["stride"] + 0.6))
        names = ("foot_left", "foot_right")
    else:
        fist = make_tool("fist", max_band=band)
        radius = float(np.linalg.norm(load_target("sphere")[0], axis=1).max())
        frames = clap_frames(fist, radius, cfg["depth"], R, cfg["frames"])
        target = TargetEntry(name="sphere")
        names = ("fist", "fist")
    tools = [ToolEntry(keys_from_stroke([f[t] for f in frames]), name=n, max_band=band) for t, n in enumerate(names)]
    return Scene(target, tools, field=FieldSettings(R=R, falloff=cfg["falloff"], band_detail=cfg["band_detail"]),
                 name=name, description=f"curlsculpt run {name}: {what}")


# ---------------------------------------------------------------------------
# The registry
# ---------------------------------------------------------------------------

def _stroke(name: str, kind: str, what: str, play, settings: Mapping = MappingProxyType({}),
            file_form: bool = True) -> NamedScene:
    settings = MappingProxyType(dict(settings))
    form = partial(_stroke_file, name, kind, what, settings) if file_form else None
    return NamedScene(name, kind, what, play, settings, file_form=form)


def _print(name: str, settings: Mapping) -> NamedScene:
    return _stroke(name, "print", f"a {settings['tool']} pressed {settings['depth']:g} into the slab and lifted",
                   partial(run_print, name), settings)


def _effect(name: str) -> NamedScene:
    what = f"a {name} of the rod, 180 degrees in 60 frames"
    return NamedScene(name, "effect", what, partial(run_effect, name), file_form=partial(_effect_file, name, what))


def _several(name: str, what: str, play, cfg: Mapping) -> NamedScene:
    cfg = MappingProxyType(dict(cfg))
    return NamedScene(name, "tools", what, play, cfg, file_form=partial(_several_tools_file, name, what, cfg))


def _figure(fig) -> NamedScene:
    return NamedScene(fig.name, "figure", fig.what, partial(play_figure, fig), figure=fig.figure)


#: Every named scene, in the order ``curlsculpt run`` lists them.
SCENES: Mapping[str, NamedScene] = MappingProxyType({s.name: s for s in (
    _stroke("press", "press", "the sphere pressed into the slab and lifted", run_press),
    _stroke("drag", "drag", "the sphere pressed, dragged sideways and lifted", run_drag),
    _stroke("brush", "brush", "the sphere stroked along a line on the surface (--path) and lifted", run_brush,
            file_form=False),
    _print("footprint", FOOTPRINT),
    _print("handprint", HANDPRINT),
    *(_effect(kind) for kind in EFFECTS),
    _several("walk", f"left and right foot stepping {WALK['steps']} times across a long slab, leaving a trail of "
             "prints", run_walk, WALK),
    _several("clap", "two fists pressing the ball from both sides at once, then lifting", run_clap, CLAP),
    *(_figure(fig) for fig in FIGURES),
)})

#: The named scenes that have a scene file (``resources/scenes/NAME.toml``, ``run NAME --export-scene``).
FILE_SCENES = tuple(name for name, s in SCENES.items() if s.file_form is not None)


def scenes_of(*kinds: str) -> dict[str, NamedScene]:
    """The named scenes of the given kinds (:data:`KINDS`; none given: all), by name, in registry order."""
    unknown = [k for k in kinds if k not in KINDS]
    if unknown:
        raise ValueError(f"kinds must be among {', '.join(KINDS)}, got {', '.join(map(repr, unknown))}")
    return {name: s for name, s in SCENES.items() if not kinds or s.kind in kinds}


def names(*kinds: str) -> tuple[str, ...]:
    """The names of the named scenes of the given kinds (none given: all), in registry order."""
    return tuple(scenes_of(*kinds))


def named_scene(name: str) -> NamedScene:
    """The :class:`NamedScene` called ``name``; ValueError naming the known ones otherwise."""
    if not isinstance(name, str) or name not in SCENES:
        raise ValueError(f"unknown scene {name!r}: known are {', '.join(SCENES)}")
    return SCENES[name]


def play(name: str, **overrides) -> dict:
    """Play the named scene ``name`` headless; returns its figures (:class:`NamedScene`'s ``play``).

    Overrides that are None are left out: the scene's default stands.
    """
    return named_scene(name).play(**{k: v for k, v in overrides.items() if v is not None})


def result_mesh(result: dict) -> tuple[np.ndarray, np.ndarray]:
    """The result's (vertices (n, 3) float64, faces (m, 3) int64) of a played scene's figures, copies."""
    if "session" in result:
        session = result["session"]
        return session.vertices.copy(), session.faces.copy()
    return np.array(result["vertices"]), np.array(result["faces"])


def builtin_scene(name: str) -> Scene:
    """The scene-file form of named scene ``name`` (one of :data:`FILE_SCENES`), with the defaults of
    ``curlsculpt run NAME``.

    The keys reproduce the named scene's stroke within rounding
    (``scene_file.keys_from_stroke``); a one-tool scene is stated for a
    target top at z = 0 (``origin = "target_top"``) on the default target,
    the several-tool ones in world coordinates; the tools' sizes and grid
    bands are those the named scene builds.
    """
    scene = SCENES.get(name) if isinstance(name, str) else None
    if scene is None or scene.file_form is None:
        raise ValueError(f"built-in scene files exist for {', '.join(FILE_SCENES)}, got {name!r}")
    return scene.file_form()
