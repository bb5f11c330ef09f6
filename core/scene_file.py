"""Scene files: a scene (target, tools and their keyframed motion, field, effects) as a TOML file.

The format is documented in ``docs/scene_files.md``; this module reads it
(:func:`load_scene`, with Python's ``tomllib``), writes it
(:func:`save_scene`, atomically, with the small TOML writer below: the
format needs only tables, arrays of tables, inline tables, arrays, strings,
numbers and booleans, so no dependency is added) and plays it
(:func:`play_scene`).

Decisions
---------
* TOML (``format = "curlsculpt-scene"``), versions 1, 2 and 3
  (:data:`VERSIONS`); any other version is refused.  Version 2 is version 1
  and a tool's ``mirror`` field (below); a version 1 file naming it is
  refused (a version 1 reader would not know it).  Version 3 adds
  ``field = "paper" | "lever"`` to the ``[field]`` table (the session's
  field: ``curlsculpt.core.flow.fields.LeverBand``); it defaults to
  ``"lever"``, the product's field, while a file of version 1 or 2 plays
  the paper's field it was written for (so an old file replays as it did).
  Version 4 adds ``mode = "paper" | "carve"`` to the ``[field]`` table
  (the session's mode: carve windows the field to the tool's leading side,
  ``curlsculpt.core.flow.fields.CarveWindow``); an absent ``mode`` is
  ``"paper"``, and files of versions 1 to 3 play the paper's mode they
  were written for.
  :func:`scene_to_dict` writes the lowest version that holds the scene:
  1 for the paper's field and no mirrored tool, 2 with a mirrored one, 3
  for the lever field, 4 for carve mode (the built-in scene files are
  version 3).
* ``mirror = "x"`` on a tool (version 2): the tool named by its ``name`` or
  ``file`` (and ``size``, ``max_band``), reflected across its own x = 0
  plane by ``curlsculpt.core.tool.spec.mirrored_tool``, the mirror image
  the app's mirror mode uses: its distance grid reflected exactly (a grid
  built again from the reflected mesh would put its cells elsewhere and
  differ by more than rounding).  Its keys are the mirror image's own
  poses.  "x" is the only plane: the app mirrors across x.
* Time is counted in frames (one engine step each).  A tool's first key is
  at frame 0 (its starting pose); a key's ``engaged`` flag applies to the
  frames moving *into* it (as ``SculptSession.step(pose, engaged)``): keys
  ``0 (lifted), 30 (engaged), 60 (lifted)`` press for 30 frames and lift for
  30.  Between keys the position is linear and the rotation a slerp (so two
  keys' rotations must differ by less than 180 degrees to turn the short
  way); a key's frame itself is the key's pose exactly.  After its last key
  a tool stays where it is, lifted.
* Rotations are an axis (3 numbers, any length but zero) and an angle in
  degrees (right-hand rule), in world axes: a tool point ``p`` is at
  ``Q p + position``; no ``rotation`` is no turn.
* ``origin = "world"`` (default): positions are world coordinates.
  ``origin = "target_top"``: they are stated for a target whose top is at
  z = 0 under the tool and are moved to where the headless scenes aim
  (``curlsculpt.core.scenes.aim_site``: the middle of the target's box, at
  the highest point within the first tool's reach); the built-in scene
  files use it, as ``curlsculpt run press --target sphere`` does.
* Lengths are used as written (no scaling to the target's units, unlike the
  named scenes' defaults).
* A scene has tools (a sculpt) or effects (twist, bend, rotate, applied one
  after the other), not both.
* Not in the format (versions 1 and 2): the substep fraction (``constants.SUBSTEP_FRACTION``,
  which ``play_stroke`` and the app use too), the remesher's other ratios
  and the distance grid's resolution: the engine's defaults.
* Errors: every malformed field is found (not only the first) and reported
  in one :class:`SceneFileError`, one line each, naming the file, the
  field's path (``tools[0].keys[3].position``), what is wrong and the value.
"""
from __future__ import annotations

import json
import math
import os
import tomllib
from dataclasses import asdict, dataclass
from dataclasses import field as dc_field
from pathlib import Path

import numpy as np

from curlsculpt.core import constants
from curlsculpt.core.constants import FALLOFFS
from curlsculpt.core.flow.effects import EFFECT_AXES, EFFECT_REGIONS, EFFECTS
from curlsculpt.core.flow.motion import Pose, rotation_matrix, slerp
from curlsculpt.core.geometry.io import write_atomically
from curlsculpt.core.geometry.shapes import earth_slab
from curlsculpt.core.scenes import StrokeSettings, aim_site, play_stroke, play_tool_frames, run_effect
from curlsculpt.core.sculpt.remesher import DEFAULT_MAX_TRIANGLES, DEFAULT_STROKE_TRIANGLES, Remesher
from curlsculpt.core.sculpt.session import SculptSession
from curlsculpt.core.tool.library import TARGETS, TOOL_ALIASES, TOOLS, load_target
from curlsculpt.core.tool.spec import ToolSpec, make_tool, mirrored_tool

FORMAT = "curlsculpt-scene"
#: The newest version of the format; :data:`VERSIONS` are those read.
VERSION = 4
VERSIONS = (1, 2, 3, 4)
#: The version each field first appears in (a file of an older version naming it is refused).
FIELD_VERSIONS = {"mirror": 2, "field": 3, "mode": 4}
#: The planes ``tools[i].mirror`` reflects a tool across: its own x = 0 plane.
MIRRORS = ("x",)
#: The file name ending scene files have (``curlsculpt run FILE`` tells a file from a name by it).
SUFFIX = ".toml"
ORIGINS = ("world", "target_top")


class SceneFileError(ValueError):
    """A scene file that cannot be used; ``problems`` lists one message per malformed field."""

    def __init__(self, problems: list[str]):
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


# ---------------------------------------------------------------------------
# The scene as dataclasses
# ---------------------------------------------------------------------------

@dataclass
class Key:
    """A keyframe: the tool's pose at ``frame``; ``engaged``: the frames into it sculpt.

    ``axis`` None (no rotation) or 3 numbers; ``degrees`` the turn about it.
    """

    frame: int
    position: tuple[float, float, float]
    engaged: bool = False
    axis: tuple[float, float, float] | None = None
    degrees: float = 0.0

    def pose(self) -> Pose:
        if self.axis is None:
            return Pose(self.position)
        return Pose(self.position, rotation_matrix(self.axis, math.radians(self.degrees)))


@dataclass
class ToolEntry:
    """A tool: a library ``name`` or a mesh ``file`` (relative to the scene file), and its motion.

    ``size``: the sphere's radius or a mesh tool's longest side (None: the
    library size; a file keeps its own).  ``max_band``: the largest R its
    distance grid supports (None: the larger of R and 0.2, as the headless scenes).
    ``mirror``: None, or ``"x"``: the tool reflected across its own x = 0
    plane (``mirrored_tool``, the app's mirror image; version 2).
    """

    keys: list[Key]
    name: str | None = None
    file: str | None = None
    size: float | None = None
    max_band: float | None = None
    mirror: str | None = None


@dataclass
class Slab:
    """An earth slab target (``curlsculpt.core.geometry.shapes.earth_slab``'s parameters).

    ``size_y`` None: square (``size`` by ``size``).
    """

    n: int = 76
    size: float = 2.0
    thickness: float = 0.5
    size_y: float | None = None


@dataclass
class TargetEntry:
    """The target: a library ``name``, a mesh ``file`` (relative to the scene file) or a ``slab``."""

    name: str | None = None
    file: str | None = None
    slab: Slab | None = None


@dataclass
class FieldSettings:
    """The curl field and remeshing: R, falloff, remeshing, band detail, triangle budgets, base length.

    ``max_triangles``: the target's budget; ``stroke_triangles``: what one
    stroke may add (``Remesher``'s).  ``base_length`` None: the target's
    median edge length (the remesher's default).
    """

    R: float = 0.1
    falloff: str = "paper"
    #: The session's field (``SculptSession(field=...)``): ``"lever"`` or ``"paper"``.
    field: str = constants.DEFAULT_FIELD
    #: The session's mode (``SculptSession(mode=...)``): ``"paper"`` or ``"carve"``.
    mode: str = "paper"
    remesh: bool = True
    band_detail: bool = False
    max_triangles: int = DEFAULT_MAX_TRIANGLES
    stroke_triangles: int = DEFAULT_STROKE_TRIANGLES
    base_length: float | None = None


@dataclass
class EffectEntry:
    """A global effect (``curlsculpt.core.scenes.run_effect``'s parameters)."""

    kind: str
    axis: str = "auto"
    region: str = "whole"
    angle_deg: float = 180.0
    frames: int = 60
    remesh: bool = True
    stretch_ratio: float = 1.5


@dataclass
class Scene:
    """A whole scene file.  ``base`` is the folder relative file names are read from (not saved)."""

    target: TargetEntry
    tools: list[ToolEntry] = dc_field(default_factory=list)
    effects: list[EffectEntry] = dc_field(default_factory=list)
    field: FieldSettings = dc_field(default_factory=FieldSettings)
    name: str = ""
    description: str = ""
    origin: str = "world"
    base: str = dc_field(default=".", compare=False)

    @property
    def frames(self) -> int:
        """Frames the tools' motion lasts (the latest last key), or the effects' frames together."""
        if self.tools:
            return max(t.keys[-1].frame for t in self.tools)
        return sum(e.frames for e in self.effects)

    def resolve(self, file: str) -> Path:
        """A file named in the scene, relative to the scene file's folder."""
        p = Path(file)
        return p if p.is_absolute() else Path(self.base) / p


# ---------------------------------------------------------------------------
# Validation: dict -> Scene
# ---------------------------------------------------------------------------

class _Checker:
    """Collects one message per malformed field."""

    def __init__(self, source: str):
        self.source = source
        self.problems: list[str] = []

    def bad(self, path: str, what: str, value=None, show: bool = True) -> None:
        got = f", got {value!r}" if show else ""
        self.problems.append(f"{self.source}: {path}: {what}{got}")

    def table(self, doc: dict, path: str, known: tuple[str, ...]) -> None:
        for key in doc:
            if key not in known:
                self.bad(f"{path}.{key}" if path else key, f"unknown key (known here: {', '.join(known)})",
                         show=False)

    def _given(self, value, path: str, what: str, required: bool) -> bool:
        """Whether ``value`` is given; a ``required`` one that is not is reported missing (``what``: what it is)."""
        if value is None and required:
            self.bad(path, f"missing ({what})", show=False)
        return value is not None

    def _checked(self, value, path: str, ok: bool, what: str, default):
        """``value`` if ``ok``, else ``default`` with ``what`` reported (``"must be ..."``)."""
        if not ok:
            self.bad(path, what, value)
            return default
        return value

    def number(self, value, path, positive=False, minimum=None, default=None, required=False):
        if not self._given(value, path, "a number", required):
            return default
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            self.bad(path, "must be a finite number", value)
            return default
        if positive and not value > 0:
            self.bad(path, "must be a positive number", value)
            return default
        if minimum is not None and value <= minimum:
            self.bad(path, f"must be greater than {minimum:g}", value)
            return default
        return float(value)

    def integer(self, value, path, minimum=0, default=None, required=False):
        if not self._given(value, path, "an integer", required):
            return default
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            self.bad(path, f"must be an integer >= {minimum}", value)
            return default
        return int(value)

    def boolean(self, value, path, default=None, required=False):
        if not self._given(value, path, "true or false", required):
            return default
        return self._checked(value, path, isinstance(value, bool), "must be true or false", default)

    def choice(self, value, path, choices, default=None):
        if value is None:
            return default
        return self._checked(value, path, value in choices, f"must be one of {', '.join(map(repr, choices))}", default)

    def string(self, value, path, default=None):
        if value is None:
            return default
        return self._checked(value, path, isinstance(value, str), "must be a string", default)

    def vector(self, value, path, nonzero=False):
        ok = (isinstance(value, list) and len(value) == 3
              and all(not isinstance(x, bool) and isinstance(x, (int, float)) and math.isfinite(x) for x in value))
        if not ok:
            self.bad(path, "must be 3 finite numbers [x, y, z]", value)
            return None
        if nonzero and not any(value):
            self.bad(path, "must not be the zero vector", value)
            return None
        return tuple(float(x) for x in value)

    def subtable(self, doc: dict, key: str, path: str, required=False):
        value = doc.get(key)
        if not self._given(value, path, "a table", required):
            return None
        return self._checked(value, path, isinstance(value, dict), "must be a table", None)

    def list_of_tables(self, doc: dict, key: str):
        value = doc.get(key)
        if value is None:
            return []
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            self.bad(key, "must be a list of tables", value)
            return []
        return value


_TOP_KEYS = ("format", "version", "name", "description", "origin", "target", "field", "tools", "effects")
_TARGET_KEYS = ("name", "file", "slab")
_FIELD_KEYS = ("R", "falloff", "field", "mode",
               "remesh", "band_detail", "max_triangles", "stroke_triangles", "base_length")
_TOOL_KEYS = ("name", "file", "size", "max_band", "mirror", "keys")
_KEY_KEYS = ("frame", "position", "rotation", "engaged")
_EFFECT_KEYS = ("kind", "axis", "region", "angle_deg", "frames", "remesh", "stretch_ratio")


def _exactly_one(ck: _Checker, doc: dict, path: str, options: tuple[str, ...]) -> str | None:
    given = [k for k in options if k in doc]
    if len(given) != 1:
        ck.bad(path, f"needs exactly one of {', '.join(options)}"
               + (f" (got {', '.join(given)})" if given else ""), show=False)
        return None
    return given[0]


def _check_file(ck: _Checker, value, path: str, base: str) -> str | None:
    name = ck.string(value, path)
    if name is None:
        return None
    full = Path(name) if Path(name).is_absolute() else Path(base) / name
    if not full.is_file():
        ck.bad(path, f"no such file ({full})", name)
        return None
    return name


def _target(ck: _Checker, doc: dict, base: str) -> TargetEntry:
    t = ck.subtable(doc, "target", "target", required=True)
    if t is None:
        return TargetEntry(name="slab")
    ck.table(t, "target", _TARGET_KEYS)
    which = _exactly_one(ck, t, "target", _TARGET_KEYS)
    if which == "name":
        return TargetEntry(name=ck.choice(ck.string(t["name"], "target.name"), "target.name", tuple(TARGETS)))
    if which == "file":
        return TargetEntry(file=_check_file(ck, t["file"], "target.file", base))
    if which == "slab":
        slab = ck.subtable(t, "slab", "target.slab")
        if slab is not None:
            ck.table(slab, "target.slab", ("n", "size", "thickness", "size_y"))
            d = Slab()
            return TargetEntry(slab=Slab(
                ck.integer(slab.get("n"), "target.slab.n", minimum=2, default=d.n),
                ck.number(slab.get("size"), "target.slab.size", positive=True, default=d.size),
                ck.number(slab.get("thickness"), "target.slab.thickness", positive=True, default=d.thickness),
                ck.number(slab.get("size_y"), "target.slab.size_y", positive=True)))
    return TargetEntry()


def _field(ck: _Checker, doc: dict, version: int) -> FieldSettings:
    f = ck.subtable(doc, "field", "field") or {}
    ck.table(f, "field", _FIELD_KEYS)
    d = FieldSettings()
    # What files of versions 1 and 2 were written for (a scene of effects has no field to play).
    kind = "paper" if doc.get("tools") else d.field
    if version >= FIELD_VERSIONS["field"]:
        kind = ck.choice(f.get("field"), "field.field", constants.FIELDS, d.field)
    elif "field" in f:
        ck.bad("field.field", f"needs version = {FIELD_VERSIONS['field']} (version {version} plays the paper's "
               "field)", f["field"])
    mode = "paper"
    if version >= FIELD_VERSIONS["mode"]:
        mode = ck.choice(f.get("mode"), "field.mode", constants.MODES, d.mode)
    elif "mode" in f:
        ck.bad("field.mode", f"needs version = {FIELD_VERSIONS['mode']} (version {version} plays the paper's "
               "mode)", f["mode"])
    return FieldSettings(
        R=ck.number(f.get("R"), "field.R", positive=True, default=d.R),
        falloff=ck.choice(f.get("falloff"), "field.falloff", tuple(FALLOFFS), d.falloff),
        field=kind,
        mode=mode,
        remesh=ck.boolean(f.get("remesh"), "field.remesh", d.remesh),
        band_detail=ck.boolean(f.get("band_detail"), "field.band_detail", d.band_detail),
        max_triangles=ck.integer(f.get("max_triangles"), "field.max_triangles", minimum=1, default=d.max_triangles),
        stroke_triangles=ck.integer(f.get("stroke_triangles"), "field.stroke_triangles", minimum=1,
                                    default=d.stroke_triangles),
        base_length=ck.number(f.get("base_length"), "field.base_length", positive=True))


def _key(ck: _Checker, k: dict, path: str) -> Key | None:
    ck.table(k, path, _KEY_KEYS)
    frame = ck.integer(k.get("frame"), f"{path}.frame", required=True)
    pos = None
    if "position" in k:
        pos = ck.vector(k["position"], f"{path}.position")
    else:
        ck.bad(f"{path}.position", "missing ([x, y, z])", show=False)
    engaged = ck.boolean(k.get("engaged"), f"{path}.engaged", required=True)
    axis, degrees = None, 0.0
    rot = ck.subtable(k, "rotation", f"{path}.rotation")
    if rot is not None:
        ck.table(rot, f"{path}.rotation", ("axis", "degrees"))
        if "axis" not in rot:
            ck.bad(f"{path}.rotation.axis", "missing ([x, y, z], the turn's axis)", show=False)
        else:
            axis = ck.vector(rot["axis"], f"{path}.rotation.axis", nonzero=True)
        degrees = ck.number(rot.get("degrees"), f"{path}.rotation.degrees", required=True, default=0.0)
    if frame is None or pos is None or engaged is None:
        return None
    return Key(frame, pos, engaged, axis, degrees)


def _tool(ck: _Checker, t: dict, path: str, base: str, version: int) -> ToolEntry:
    ck.table(t, path, _TOOL_KEYS)
    which = _exactly_one(ck, t, path, ("name", "file"))
    name = file = None
    if which == "name":
        name = ck.string(t["name"], f"{path}.name")
        if name is not None and TOOL_ALIASES.get(name, name) not in TOOLS:
            ck.bad(f"{path}.name", f"unknown tool (known: {', '.join([*TOOLS, *TOOL_ALIASES])})", name)
            name = None
    elif which == "file":
        file = _check_file(ck, t["file"], f"{path}.file", base)
    size = ck.number(t.get("size"), f"{path}.size", positive=True)
    max_band = ck.number(t.get("max_band"), f"{path}.max_band", positive=True)
    mirror = None
    if "mirror" in t:
        if version < FIELD_VERSIONS["mirror"]:
            ck.bad(f"{path}.mirror", f"needs version = {FIELD_VERSIONS['mirror']} (version {version} has no "
                   "mirrored tools)", t["mirror"])
        else:
            mirror = ck.choice(t["mirror"], f"{path}.mirror", MIRRORS)
    raw = t.get("keys")
    keys: list[Key] = []
    if not isinstance(raw, list) or not all(isinstance(k, dict) for k in raw) or len(raw) < 2:
        ck.bad(f"{path}.keys", "must be a list of at least 2 keyframes (tables)", raw, show=raw is not None)
    else:
        for i, k in enumerate(raw):
            key = _key(ck, k, f"{path}.keys[{i}]")
            if key is None:
                continue
            if i == 0 and key.frame != 0:
                ck.bad(f"{path}.keys[0].frame", "the first key must be at frame 0 (the starting pose)", key.frame)
            if keys and key.frame <= keys[-1].frame:
                ck.bad(f"{path}.keys[{i}].frame",
                       f"must be greater than the previous key's frame ({keys[-1].frame})", key.frame)
            keys.append(key)
    return ToolEntry(keys, name, file, size, max_band, mirror)


def _effect(ck: _Checker, e: dict, path: str) -> EffectEntry:
    ck.table(e, path, _EFFECT_KEYS)
    d = EffectEntry("twist")
    if "kind" not in e:
        ck.bad(f"{path}.kind", f"missing (one of {', '.join(EFFECTS)})", show=False)
    return EffectEntry(
        kind=ck.choice(e.get("kind"), f"{path}.kind", EFFECTS, "twist"),
        axis=ck.choice(e.get("axis"), f"{path}.axis", EFFECT_AXES, d.axis),
        region=ck.choice(e.get("region"), f"{path}.region", EFFECT_REGIONS, d.region),
        angle_deg=ck.number(e.get("angle_deg"), f"{path}.angle_deg", default=d.angle_deg),
        frames=ck.integer(e.get("frames"), f"{path}.frames", minimum=1, default=d.frames),
        remesh=ck.boolean(e.get("remesh"), f"{path}.remesh", d.remesh),
        stretch_ratio=ck.number(e.get("stretch_ratio"), f"{path}.stretch_ratio", minimum=1.0,
                                default=d.stretch_ratio))


def scene_from_dict(doc: dict, source: str = "<scene>", base: str = ".") -> Scene:
    """A :class:`Scene` from a parsed document; raises :class:`SceneFileError` listing every problem.

    ``source`` names the file in the messages; ``base`` is the folder
    relative file names are read from.
    """
    if not isinstance(doc, dict):
        raise SceneFileError([f"{source}: the document must be a table, got {type(doc).__name__}"])
    ck = _Checker(source)
    if doc.get("format") != FORMAT:
        raise SceneFileError([f"{source}: format: not a CurlSculpt scene file (it needs format = "
                              f"\"{FORMAT}\"), got {doc.get('format')!r}"])
    version = doc.get("version")
    if isinstance(version, bool) or not isinstance(version, int) or version not in VERSIONS:
        raise SceneFileError([f"{source}: version: this CurlSculpt reads scene files of version "
                              f"{', '.join(map(str, VERSIONS[:-1]))} or {VERSIONS[-1]}, got {version!r}"])
    ck.table(doc, "", _TOP_KEYS)
    name = ck.string(doc.get("name"), "name", "")
    description = ck.string(doc.get("description"), "description", "")
    origin = ck.choice(doc.get("origin"), "origin", ORIGINS, "world")
    target = _target(ck, doc, base)
    fieldset = _field(ck, doc, version)
    tools = [_tool(ck, t, f"tools[{i}]", base, version) for i, t in enumerate(ck.list_of_tables(doc, "tools"))]
    effects = [_effect(ck, e, f"effects[{i}]") for i, e in enumerate(ck.list_of_tables(doc, "effects"))]
    if not doc.get("tools") and not doc.get("effects"):
        ck.bad("tools", "a scene needs at least one tool (with keys) or one effect", show=False)
    if tools and effects:
        ck.bad("effects", "a scene has tools (a sculpt) or effects, not both", show=False)
    if ck.problems:
        raise SceneFileError(ck.problems)
    return Scene(target, tools, effects, fieldset, name, description, origin, base)


def _drop_none(value):
    if isinstance(value, dict):
        return {k: _drop_none(v) for k, v in value.items() if v is not None}
    if isinstance(value, (list, tuple)):
        return [_drop_none(v) for v in value]
    return value


def scene_version(scene: Scene) -> int:
    """The lowest format version that holds ``scene``: 4 for carve mode, 3 for the lever field, 2 when a tool
    is mirrored, else 1."""
    lever = [FIELD_VERSIONS["field"]] if scene.tools and scene.field.field != "paper" else []
    carve = [FIELD_VERSIONS["mode"]] if scene.tools and scene.field.mode != "paper" else []
    return max([1] + lever + carve + [FIELD_VERSIONS["mirror"] for t in scene.tools if t.mirror is not None])


def scene_to_dict(scene: Scene) -> dict:
    """The document of ``scene`` (what :func:`save_scene` writes, at :func:`scene_version`); defaults
    written out, None left out."""
    if not isinstance(scene, Scene):
        raise TypeError(f"scene must be a Scene, got {type(scene).__name__}")
    target = asdict(scene.target)
    tools = []
    for t in scene.tools:
        keys = []
        for k in t.keys:
            key = {"frame": k.frame, "position": list(k.position), "engaged": k.engaged}
            if k.axis is not None:
                key["rotation"] = {"axis": list(k.axis), "degrees": k.degrees}
            keys.append(key)
        tools.append({"name": t.name, "file": t.file, "size": t.size, "max_band": t.max_band, "mirror": t.mirror,
                      "keys": keys})
    doc = {"format": FORMAT, "version": scene_version(scene), "name": scene.name, "description": scene.description,
           "origin": scene.origin, "target": target}
    if scene.tools:
        doc["field"] = asdict(scene.field)
        if doc["version"] < FIELD_VERSIONS["field"]:
            del doc["field"]["field"]          # the paper's, what versions 1 and 2 play
        if doc["version"] < FIELD_VERSIONS["mode"]:
            del doc["field"]["mode"]           # the paper's, what versions 1 to 3 play
        doc["tools"] = tools
    if scene.effects:
        doc["effects"] = [asdict(e) for e in scene.effects]
    return _drop_none(doc)


# ---------------------------------------------------------------------------
# Files
# ---------------------------------------------------------------------------

def load_scene(path) -> Scene:
    """Read and check a scene file; raises :class:`SceneFileError` (a ValueError) or OSError."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise type(exc)(exc.errno, f"{path}: could not be read: {exc.strerror or exc}") from exc
    try:
        doc = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise SceneFileError([f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start})"]) from exc
    except tomllib.TOMLDecodeError as exc:
        raise SceneFileError([f"{path}: not valid TOML: {exc}"]) from exc
    return scene_from_dict(doc, source=str(path), base=str(path.parent))


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"a scene file holds finite numbers only, got {v!r}")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {type(v).__name__} to a scene file")


def to_toml(doc: dict) -> str:
    """TOML text of a scene document (:func:`scene_to_dict`'s layout: scalars, tables, lists of tables
    whose ``keys`` list is written one inline table a line)."""
    lines = []
    tables = []
    for k, v in doc.items():
        if isinstance(v, dict):
            tables.append((k, v, False))
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            tables.append((k, v, True))
        else:
            lines.append(f"{k} = {_toml_value(v)}")
    for name, value, many in tables:
        for item in (value if many else [value]):
            lines.append("")
            lines.append(f"[[{name}]]" if many else f"[{name}]")
            for k, v in item.items():
                if isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
                    lines.append(f"{k} = [")
                    lines.extend(f"  {_toml_value(x)}," for x in v)
                    lines.append("]")
                else:
                    lines.append(f"{k} = {_toml_value(v)}")
    return "\n".join(lines) + "\n"


def save_scene(scene: Scene, path) -> Path:
    """Write ``scene`` to ``path`` (``.toml``), atomically; returns the path."""
    path = Path(path)
    if path.suffix.lower() != SUFFIX:
        raise ValueError(f"{path}: a scene file's name ends in {SUFFIX}")
    head = "# CurlSculpt scene file (docs/scene_files.md).\n"
    text = head + to_toml(scene_to_dict(scene))
    write_atomically(path, lambda fh: fh.write(text), mode="w")
    return path


# ---------------------------------------------------------------------------
# Motion: keys -> a pose and flag per frame
# ---------------------------------------------------------------------------

def _between(a: Pose, b: Pose, k: int, n: int) -> Pose:
    """The pose ``k`` frames of ``n`` from key pose ``a`` to key pose ``b``: ``a + k ((b - a) / n)``
    (``numpy.linspace``'s rounding, so a press of the named scenes is its keys to the bit) and a slerp."""
    if k == n:
        return b
    return Pose(a.position + k * ((b.position - a.position) / n), slerp(a.rotation, b.rotation, k / n))


def tool_frames(tool: ToolEntry, frames: int | None = None) -> list[tuple[Pose, bool]]:
    """``(Pose, engaged)`` for frames 0 .. ``frames`` (default: the tool's last key) of one tool.

    Frame 0 is the first key (its flag as written, which no step uses);
    after the last key the tool holds its pose, lifted.
    """
    keys = tool.keys
    last = keys[-1].frame
    frames = last if frames is None else int(frames)
    poses = [k.pose() for k in keys]
    out = [(poses[0], keys[0].engaged)]
    i = 0
    for f in range(1, frames + 1):
        if f > last:
            out.append((poses[-1], False))
            continue
        while keys[i + 1].frame < f:
            i += 1
        n = keys[i + 1].frame - keys[i].frame
        out.append((_between(poses[i], poses[i + 1], f - keys[i].frame, n), keys[i + 1].engaged))
    return out


def keys_from_stroke(stroke, tolerance: float = 0.0) -> list[Key]:
    """Few keys whose interpolation gives ``stroke`` (``[(Pose, engaged), ...]``, one per frame).

    From each key, the next is the farthest frame such that every frame
    between them has that frame's engaged flag and is interpolated within
    ``tolerance`` (scene units and rotation matrix entries; 0: to the bit,
    which a pose with a rotation is only at its own key).
    """
    from scipy.spatial.transform import Rotation

    def key(f):
        pose, on = stroke[f]
        if np.array_equal(pose.rotation, np.eye(3)):
            return Key(f, tuple(pose.position.tolist()), bool(on))
        rv = Rotation.from_matrix(pose.rotation).as_rotvec()
        angle = float(np.linalg.norm(rv))
        axis, degrees = rv / angle, math.degrees(angle)
        # A turn made as rotation_matrix(axis, angle) with a round axis and angle (a fist turned 90
        # degrees) is that axis and angle again to the bit: write those.
        round_axis, round_degrees = tuple((np.round(axis, 9) + 0.0).tolist()), round(degrees, 9)
        if np.array_equal(rotation_matrix(round_axis, math.radians(round_degrees)), pose.rotation):
            return Key(f, tuple(pose.position.tolist()), bool(on), round_axis, round_degrees)
        return Key(f, tuple(pose.position.tolist()), bool(on), tuple(axis.tolist()), degrees)

    def close(p: Pose, q: Pose) -> bool:
        if tolerance == 0:
            return np.array_equal(p.position, q.position) and np.array_equal(p.rotation, q.rotation)
        return max(np.abs(p.position - q.position).max(), np.abs(p.rotation - q.rotation).max()) <= tolerance

    def fits(a: int, b: int) -> bool:
        pa, pb = key(a).pose(), key(b).pose()
        return all(stroke[j][1] == stroke[b][1] and close(_between(pa, pb, j - a, b - a), stroke[j][0])
                   for j in range(a + 1, b))

    n = len(stroke)
    if n < 2:
        raise ValueError(f"a stroke needs at least 2 frames, got {n}")
    keys = [key(0)]
    keys[0].engaged = False      # the start pose: no step uses its flag
    start = 0
    while start < n - 1:
        run = start + 1          # frames (start, run] share a flag
        while run + 1 < n and stroke[run + 1][1] == stroke[start + 1][1]:
            run += 1
        end = next(b for b in range(run, start, -1) if b == start + 1 or fits(start, b))
        keys.append(key(end))
        start = end
    return keys


# ---------------------------------------------------------------------------
# Built-in scenes (their Scene objects: curlsculpt.core.scene_registry.builtin_scene)
# ---------------------------------------------------------------------------

def builtin_scene_path(name: str) -> Path:
    """The shipped file of built-in scene ``name`` (``curlsculpt.resources/scenes/NAME.toml``)."""
    from curlsculpt.core.tool.library import RESOURCES
    return RESOURCES / "scenes" / f"{name}{SUFFIX}"


# ---------------------------------------------------------------------------
# Playing
# ---------------------------------------------------------------------------

def scene_target(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """The target's (vertices (n, 3) float64, faces (m, 3) int64)."""
    t = scene.target
    if t.slab is not None:
        return earth_slab(t.slab.n, size=t.slab.size, thickness=t.slab.thickness, size_y=t.slab.size_y)
    return load_target(t.name if t.name is not None else scene.resolve(t.file))


def scene_tool(scene: Scene, index: int = 0) -> ToolSpec:
    """Tool ``index`` built (its distance grid is cached between runs); a mirrored one
    (``mirror = "x"``) is ``mirrored_tool`` of it, as the app's mirror image."""
    t = scene.tools[index]
    band = t.max_band if t.max_band is not None else max(scene.field.R, constants.TOOL_GRID_BAND)
    spec = make_tool(t.name if t.name is not None else str(scene.resolve(t.file)), size=t.size, max_band=band)
    if t.mirror is not None:
        if t.mirror not in MIRRORS:
            raise ValueError(f"tools[{index}].mirror must be one of {', '.join(map(repr, MIRRORS))}, got {t.mirror!r}")
        spec = mirrored_tool(spec)
    return spec


def scene_strokes(scene: Scene, vertices=None, specs=None) -> list[list[tuple[Pose, bool]]]:
    """Each tool's ``(Pose, engaged)`` per frame 0 .. ``scene.frames``, in world coordinates.

    With ``origin = "target_top"`` the poses are moved to the aim site of
    ``vertices`` (the target's, by default) for the first tool's reach.
    """
    frames = scene.frames
    strokes = [tool_frames(t, frames) for t in scene.tools]
    if scene.origin == "target_top":
        vertices = scene_target(scene)[0] if vertices is None else vertices
        spec = specs[0] if specs else scene_tool(scene, 0)
        offset = aim_site(vertices, spec.sdf.bounding_radius)
        strokes = [[(p.moved(offset), e) for p, e in s] for s in strokes]
    return strokes


def play_scene(scene: Scene, check_crossings: bool = False) -> dict:
    """Play ``scene`` headless; returns its figures.

    A one-tool scene plays through :func:`curlsculpt.core.scenes.play_stroke`
    and returns its figures (tris, volume, drift, ``crossing_frames`` with
    ``check_crossings``, the ``session``...); on a target with nothing under
    the middle of its box (a ring, where play_stroke cannot aim) a
    world-origin scene plays through ``play_tool_frames`` instead.  Several tools need
    ``SculptSession.step_tools``; an effects scene returns
    :func:`curlsculpt.core.scenes.run_effect`'s figures (several effects:
    the first's "before" and the last's "after" figures).  Every result
    has ``scene`` (the scene's name), ``vertices`` and ``faces``.
    """
    if not isinstance(scene, Scene):
        raise TypeError(f"scene must be a Scene, got {type(scene).__name__}")
    vertices, faces = scene_target(scene)
    if scene.effects:
        return _play_effects(scene, vertices, faces)
    if len(scene.tools) > 1 and not hasattr(SculptSession, "step_tools"):
        raise ValueError(f"{scene.name or 'this scene'} moves {len(scene.tools)} tools: several tools need "
                         "SculptSession.step_tools, which this engine does not have")
    specs = [scene_tool(scene, i) for i in range(len(scene.tools))]
    strokes = scene_strokes(scene, vertices, specs)
    fs = scene.field
    # The finest tool's grid spacing is the remesher's feature size (as scenes.play_tool_frames).
    remesher = (Remesher(min(s.sdf.spacing for s in specs), band_detail=fs.band_detail,
                         max_triangles=fs.max_triangles, stroke_triangles=fs.stroke_triangles,
                         base_length=fs.base_length) if fs.remesh else None)
    settings = StrokeSettings(R=fs.R, falloff=fs.falloff, field=fs.field, mode=fs.mode, remesh=fs.remesh,
                              band_detail=fs.band_detail, remesher=remesher, check_crossings=check_crossings,
                              max_triangles=fs.max_triangles, stroke_triangles=fs.stroke_triangles)
    aim = None
    if len(specs) == 1:
        try:
            aim = aim_site(vertices, specs[0].sdf.bounding_radius)
        except ValueError:          # nothing under the box's middle (a ring): world positions need no aim
            if scene.origin == "target_top":
                raise
    if aim is not None:
        # play_stroke aims a stroke stated for a target top at z = 0: the strokes here are in world
        # coordinates already, so they go in moved back by its aim site (exact to rounding).
        x, y, top = aim
        stroke = [(p.moved((-x, -y, -top)), e) for p, e in strokes[0]]
        result = play_stroke(specs[0], (vertices, faces), stroke, settings, loaded=(vertices, faces))
    else:
        frames = [[s[f] for s in strokes] for f in range(scene.frames + 1)]
        result = play_tool_frames(specs, vertices, faces, frames, settings)
    result["target"] = _target_label(scene)
    session = result["session"]
    result.update(scene=scene.name, vertices=session.vertices, faces=session.faces)
    return result


def _target_label(scene: Scene) -> str:
    t = scene.target
    return t.name if t.name is not None else ("slab" if t.slab is not None else t.file)


def _play_effects(scene: Scene, vertices, faces) -> dict:
    result = None
    first = None
    for e in scene.effects:
        result = run_effect(e.kind, target=(vertices, faces), axis=e.axis, region=e.region,
                            angle_deg=e.angle_deg, frames=e.frames, remesh=e.remesh, stretch_ratio=e.stretch_ratio)
        first = first or result
        vertices, faces = result["vertices"], result["faces"]
    v0 = first["volume_before"]
    result.update(tris_before=first["tris_before"], volume_before=v0,
                  drift_pct=float(100 * (result["volume_after"] - v0) / v0),
                  frames=scene.frames, target=_target_label(scene), effects=len(scene.effects),
                  scene=scene.name or "+".join(e.kind for e in scene.effects))
    return result


def is_scene_file(argument: str) -> bool:
    """Whether a ``curlsculpt run`` argument names a scene file (ends in ``.toml`` or is a file)."""
    return str(argument).lower().endswith(SUFFIX) or os.path.isfile(str(argument))
