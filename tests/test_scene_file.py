"""Scene files (core/scene_file.py): round trip, validation messages, built-in scenes, playback, the CLI."""
import copy
import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from curlsculpt.app.cli import main
from curlsculpt.core import scene_file as sf
from curlsculpt.core import scene_registry, scenes
from curlsculpt.core.flow.motion import rotation_matrix
from curlsculpt.core.geometry.io import save_mesh
from curlsculpt.core.geometry.shapes import earth_slab
from curlsculpt.core.sculpt.session import SculptSession
from curlsculpt.core.tool.spec import make_tool

ROOT = Path(__file__).resolve().parents[1]


def small_press(origin="world", frames=12) -> sf.Scene:
    """A short press into a 20 x 20 slab (fast), keys written by hand."""
    keys = [sf.Key(0, (0.0, 0.0, 0.405)), sf.Key(frames // 2, (0.0, 0.0, 0.2), True),
            sf.Key(frames, (0.0, 0.0, 0.405), False)]
    return sf.Scene(sf.TargetEntry(slab=sf.Slab(20)), [sf.ToolEntry(keys, name="sphere")], name="small press",
                    origin=origin)


#: Stand-ins for the non-finite numbers a scene file refuses (the writer cannot write them; TOML can).
NON_FINITE = {1.25e300: "inf", 1.5e300: "nan"}


def stand_in(value):
    """``value`` with inf and nan as their stand-ins (in lists too)."""
    if isinstance(value, list):
        return [stand_in(x) for x in value]
    if isinstance(value, float) and not math.isfinite(value):
        return 1.5e300 if math.isnan(value) else 1.25e300
    return value


def write(tmp_path, doc, name="scene.toml") -> Path:
    text = sf.to_toml(doc)
    for stand_in, literal in NON_FINITE.items():
        text = text.replace(repr(stand_in), literal)
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


# ---------------------------------------------------------------------------- round trip

def test_round_trip_of_a_scene_with_every_kind_of_field(tmp_path):
    tool_file = tmp_path / "meshes" / "tool.ply"
    tool_file.parent.mkdir()
    save_mesh(tool_file, *earth_slab(4, size=0.3, thickness=0.2))
    keys = [sf.Key(0, (0.1, -0.2, 0.5)), sf.Key(7, (0.1 + 1e-13, 1 / 3, math.pi), True, (1.0, 2.0, -0.5), 33.3),
            sf.Key(9, (2.0, 0.0, 1e-300), False, (0.0, 0.0, 1.0), -179.0)]
    scene = sf.Scene(sf.TargetEntry(name="sphere"),
                     [sf.ToolEntry(keys, name="bunny", size=0.45, max_band=0.3),
                      sf.ToolEntry(copy.deepcopy(keys), file="meshes/tool.ply")],
                     field=sf.FieldSettings(R=0.125, falloff="smooth", remesh=False, band_detail=True,
                                            max_triangles=12345, stroke_triangles=99, base_length=0.0101),
                     name='quotes " and \\ and ünïcode', description="two\nlines", origin="target_top",
                     base=str(tmp_path))
    path = sf.save_scene(scene, tmp_path / "all.toml")
    back = sf.load_scene(path)
    assert back == scene
    assert sf.scene_to_dict(back) == sf.scene_to_dict(scene)
    assert back.resolve(back.tools[1].file) == tool_file
    # The text is TOML any reader takes, and the floats come back to the bit.
    doc = tomllib.loads(path.read_text(encoding="utf-8"))
    assert doc["tools"][0]["keys"][1]["position"] == [0.1 + 1e-13, 1 / 3, math.pi]
    effects = sf.Scene(sf.TargetEntry(file="meshes/tool.ply"),
                       effects=[sf.EffectEntry("bend", "z", "upper half", -45.5, 7, False, 2.5),
                                sf.EffectEntry("rotate")], base=str(tmp_path))
    assert sf.load_scene(sf.save_scene(effects, tmp_path / "fx.toml")) == effects


def test_a_mirrored_tool_round_trips_in_a_version_2_file(tmp_path):
    tool_file = tmp_path / "stamp.ply"
    save_mesh(tool_file, *earth_slab(4, size=0.3, thickness=0.2))
    keys = [sf.Key(0, (-0.4, 0.1, 0.5)), sf.Key(5, (-0.4, 0.1, 0.3), True, (0.0, 0.0, 1.0), 20.0)]
    mirrored = [sf.Key(0, (0.4, 0.1, 0.5)), sf.Key(5, (0.4, 0.1, 0.3), True, (0.0, 0.0, 1.0), -20.0)]
    scene = sf.Scene(sf.TargetEntry(name="slab"),
                     [sf.ToolEntry(keys, name="foot", size=0.8, max_band=0.3),
                      sf.ToolEntry(mirrored, name="foot", size=0.8, max_band=0.3, mirror="x"),
                      sf.ToolEntry(copy.deepcopy(mirrored), file="stamp.ply", mirror="x")],
                     field=sf.FieldSettings(field="paper"), name="mirrored", base=str(tmp_path))
    path = sf.save_scene(scene, tmp_path / "mirrored.toml")
    back = sf.load_scene(path)
    assert back == scene and [t.mirror for t in back.tools] == [None, "x", "x"]
    doc = tomllib.loads(path.read_text(encoding="utf-8"))
    assert doc["version"] == 2 and "mirror" not in doc["tools"][0] and doc["tools"][1]["mirror"] == "x"
    # Without a mirrored tool the file stays version 1 (what a version 1 reader takes), and version 2
    # reads it all the same.
    scene.tools = scene.tools[:1]
    assert tomllib.loads(sf.save_scene(scene, tmp_path / "plain.toml").read_text())["version"] == 1
    doc = set_path(sf.scene_to_dict(scene), "version", 2)
    assert sf.load_scene(write(tmp_path, doc)) == scene


def test_a_mirrored_tool_is_the_apps_mirror_image_to_the_bit(tmp_path):
    """scene_tool builds ``mirror = "x"`` with mirrored_tool: the reflected grid, not one built again."""
    from curlsculpt.core.tool.spec import make_tool, mirrored_tool
    save_mesh(tmp_path / "stamp.ply", *earth_slab(4, size=0.3, thickness=0.2))
    keys = [sf.Key(0, (0.0, 0.0, 0.5)), sf.Key(2, (0.0, 0.0, 0.3), True)]
    scene = sf.Scene(sf.TargetEntry(name="slab"), [sf.ToolEntry(keys, file="stamp.ply", max_band=0.2),
                                                   sf.ToolEntry(keys, file="stamp.ply", max_band=0.2, mirror="x")],
                     base=str(tmp_path))
    plain, image = sf.scene_tool(scene, 0), sf.scene_tool(scene, 1)
    want = mirrored_tool(make_tool(str(tmp_path / "stamp.ply"), max_band=0.2))
    assert np.array_equal(image.sdf.coeffs, want.sdf.coeffs) and np.array_equal(image.sdf.origin, want.sdf.origin)
    assert np.array_equal(image.sdf.coeffs, plain.sdf.coeffs[::-1])
    assert np.array_equal(image.vertices, want.vertices) and np.array_equal(image.faces, want.faces)
    p = np.array([[0.05, 0.02, -0.01], [-0.12, 0.07, 0.03]])
    d, d_reflected = image.sdf.evaluate(p)[0], plain.sdf.evaluate(p * [-1.0, 1.0, 1.0])[0]
    assert np.all(np.isfinite(d)) and np.abs(d - d_reflected).max() <= 1e-12      # d'(x, y, z) = d(-x, y, z)


def test_save_is_atomic_and_checks_the_name(tmp_path):
    path = tmp_path / "s.toml"
    sf.save_scene(small_press(), path)
    before = path.read_bytes()
    with pytest.raises(ValueError, match=r"s\.json: a scene file's name ends in \.toml"):
        sf.save_scene(small_press(), tmp_path / "s.json")
    with pytest.raises(OSError, match="could not be written"):
        sf.save_scene(small_press(), tmp_path / "missing" / "s.toml")
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["s.toml"]       # no temporary file left


# ---------------------------------------------------------------------------- validation

def base_doc() -> dict:
    """The small press with the paper's field: a version 1 file."""
    scene = small_press()
    scene.field.field = "paper"
    return sf.scene_to_dict(scene)


def v2_doc() -> dict:
    """The small press as a version 2 file (the version with mirrored tools)."""
    return set_path(base_doc(), "version", 2)


def fx_doc() -> dict:
    return sf.scene_to_dict(sf.Scene(sf.TargetEntry(name="rod"), effects=[sf.EffectEntry("twist")]))


def set_path(doc, path, value):
    """Set (or with value ... delete) the entry at a dotted path with [i] indices."""
    parts = path.replace("[", ".").replace("]", "").split(".")
    obj = doc
    for p in parts[:-1]:
        obj = obj[int(p)] if p.isdigit() else obj[p]
    last = int(parts[-1]) if parts[-1].isdigit() else parts[-1]
    if value is ...:
        del obj[last]
    else:
        obj[last] = value
    return doc


BROKEN = [
    # (base, field path to change, new value (... deletes), path in the message, words in the message)
    ("tool", "origin", "centre", "origin", "must be one of 'world', 'target_top'"),
    ("tool", "name", 3, "name", "must be a string"),
    ("tool", "colour", "red", "colour", "unknown key"),
    ("tool", "target", ..., "target", "missing (a table)"),
    ("tool", "target", "slab", "target", "must be a table"),
    ("tool", "target.slab", ..., "target", "needs exactly one of name, file, slab"),
    ("tool", "target.name", "slab", "target", "needs exactly one of name, file, slab (got name, slab)"),
    ("tool", "target.slab.n", 1, "target.slab.n", "must be an integer >= 2"),
    ("tool", "target.slab.n", 2.5, "target.slab.n", "must be an integer >= 2"),
    ("tool", "target", {"name": "teapot"}, "target.name", "must be one of"),
    ("tool", "target", {"file": "nowhere.ply"}, "target.file", "no such file"),
    ("tool", "field", {"R": -0.1}, "field.R", "must be a positive number"),
    ("tool", "field", {"R": "0.1"}, "field.R", "must be a finite number"),
    ("tool", "field", {"R": True}, "field.R", "must be a finite number"),
    ("tool", "field", {"falloff": "gauss"}, "field.falloff", "must be one of 'paper', 'smooth'"),
    ("tool", "field", {"remesh": "yes"}, "field.remesh", "must be true or false"),
    ("tool", "field", {"band_detail": 1}, "field.band_detail", "must be true or false"),
    ("tool", "field", {"max_triangles": 0}, "field.max_triangles", "must be an integer >= 1"),
    ("tool", "field", {"base_length": 0.0}, "field.base_length", "must be a positive number"),
    ("tool", "field", {"stroke_triangles": 2.0}, "field.stroke_triangles", "must be an integer >= 1"),
    ("tool", "field", {"radius": 0.1}, "field.radius", "unknown key"),
    ("tool", "tools", "sphere", "tools", "must be a list of tables"),
    ("tool", "tools", [], "tools", "a scene needs at least one tool"),
    ("tool", "tools[0].name", "teapot", "tools[0].name", "unknown tool"),
    ("tool", "tools[0].name", ..., "tools[0]", "needs exactly one of name, file"),
    ("tool", "tools[0].file", "tool.ply", "tools[0]", "needs exactly one of name, file (got name, file)"),
    ("tool", "tools[0].size", -1, "tools[0].size", "must be a positive number"),
    ("tool", "tools[0].max_band", "wide", "tools[0].max_band", "must be a finite number"),
    ("v2", "tools[0].mirror", "y", "tools[0].mirror", "must be one of 'x'"),
    ("v2", "tools[0].mirror", True, "tools[0].mirror", "must be one of 'x'"),
    ("v2", "tools[0].mirror", "X", "tools[0].mirror", "must be one of 'x'"),
    ("tool", "tools[0].mirror", "x", "tools[0].mirror", "needs version = 2 (version 1 has no mirrored tools)"),
    ("tool", "tools[0].keys", ..., "tools[0].keys", "must be a list of at least 2 keyframes"),
    ("tool", "tools[0].keys", [{"frame": 0, "position": [0, 0, 1], "engaged": False}], "tools[0].keys",
     "at least 2 keyframes"),
    ("tool", "tools[0].keys[1].frame", ..., "tools[0].keys[1].frame", "missing (an integer)"),
    ("tool", "tools[0].keys[1].frame", -3, "tools[0].keys[1].frame", "must be an integer >= 0"),
    ("tool", "tools[0].keys[1].frame", 0, "tools[0].keys[1].frame", "greater than the previous key's frame (0)"),
    ("tool", "tools[0].keys[2].frame", 6, "tools[0].keys[2].frame", "greater than the previous key's frame (6)"),
    ("tool", "tools[0].keys[0].frame", 1, "tools[0].keys[0].frame", "the first key must be at frame 0"),
    ("tool", "tools[0].keys[1].position", [0, 0], "tools[0].keys[1].position", "must be 3 finite numbers"),
    ("tool", "tools[0].keys[1].position", [0, 0, "z"], "tools[0].keys[1].position", "must be 3 finite numbers"),
    ("tool", "tools[0].keys[1].position", [0, 0, math.inf], "tools[0].keys[1].position", "3 finite numbers"),
    ("tool", "tools[0].keys[1].position", ..., "tools[0].keys[1].position", "missing ([x, y, z])"),
    ("tool", "tools[0].keys[1].engaged", ..., "tools[0].keys[1].engaged", "missing (true or false)"),
    ("tool", "tools[0].keys[1].engaged", "on", "tools[0].keys[1].engaged", "must be true or false"),
    ("tool", "tools[0].keys[1].rotation", [0, 0, 1, 30], "tools[0].keys[1].rotation", "must be a table"),
    ("tool", "tools[0].keys[1].rotation", {"axis": [0, 0, 0], "degrees": 30}, "tools[0].keys[1].rotation.axis",
     "must not be the zero vector"),
    ("tool", "tools[0].keys[1].rotation", {"degrees": 30}, "tools[0].keys[1].rotation.axis", "missing"),
    ("tool", "tools[0].keys[1].rotation", {"axis": [0, 0, 1]}, "tools[0].keys[1].rotation.degrees",
     "missing (a number)"),
    ("tool", "tools[0].keys[1].rotation", {"axis": [0, 0, 1], "degrees": 30, "order": "xyz"},
     "tools[0].keys[1].rotation.order", "unknown key"),
    ("tool", "tools[0].keys[1].time", 0.5, "tools[0].keys[1].time", "unknown key"),
    ("tool", "effects", [{"kind": "twist"}], "effects", "tools (a sculpt) or effects, not both"),
    ("fx", "effects[0].kind", "melt", "effects[0].kind", "must be one of 'twist', 'bend', 'rotate'"),
    ("fx", "effects[0].kind", ..., "effects[0].kind", "missing (one of twist, bend, rotate)"),
    ("fx", "effects[0].axis", "w", "effects[0].axis", "must be one of 'auto', 'x', 'y', 'z'"),
    ("fx", "effects[0].region", "lower half", "effects[0].region", "must be one of 'whole', 'upper half'"),
    ("fx", "effects[0].angle_deg", math.nan, "effects[0].angle_deg", "must be a finite number"),
    ("fx", "effects[0].frames", 0, "effects[0].frames", "must be an integer >= 1"),
    ("fx", "effects[0].remesh", 0, "effects[0].remesh", "must be true or false"),
    ("fx", "effects[0].stretch_ratio", 1.0, "effects[0].stretch_ratio", "must be greater than 1"),
]


@pytest.mark.parametrize("base, path, value, where, words", BROKEN, ids=[f"{b[3]}:{b[4][:24]}" for b in BROKEN])
def test_each_malformed_field_gets_its_own_message(tmp_path, base, path, value, where, words):
    doc = set_path({"tool": base_doc, "v2": v2_doc, "fx": fx_doc}[base](), path, stand_in(value))
    file = write(tmp_path, doc)
    with pytest.raises(sf.SceneFileError) as info:
        sf.load_scene(file)
    problems = info.value.problems
    assert len(problems) == 1, problems
    assert problems[0].startswith(f"{file}: {where}: ")
    assert words in problems[0]
    if value is not ... and not isinstance(value, (dict, list)) and "unknown key" not in words \
            and "exactly one" not in words and "not both" not in words:
        assert repr(value) in problems[0]          # the value received is quoted


def test_every_malformed_field_is_reported_at_once(tmp_path):
    doc = base_doc()
    for path, value in (("field.R", 0), ("tools[0].keys[1].position", [1, 2]), ("tools[0].keys[2].engaged", 2),
                        ("origin", "up")):
        set_path(doc, path, value)
    with pytest.raises(sf.SceneFileError) as info:
        sf.load_scene(write(tmp_path, doc))
    assert [p.split(": ")[1] for p in info.value.problems] == [
        "origin", "field.R", "tools[0].keys[1].position", "tools[0].keys[2].engaged"]


@pytest.mark.parametrize("version", [5, 0, "1", 2.0, True, ...])
def test_other_versions_are_refused(tmp_path, version):
    doc = set_path(base_doc(), "version", version)
    with pytest.raises(sf.SceneFileError, match="version: this CurlSculpt reads scene files of version 1, 2, 3 or 4, got "
                       + ("None" if version is ... else repr(version).replace(".", r"\."))):
        sf.load_scene(write(tmp_path, doc))


def test_what_is_not_a_scene_file_is_named(tmp_path):
    with pytest.raises(sf.SceneFileError, match=r"format: not a CurlSculpt scene file .* got 'other'"):
        sf.load_scene(write(tmp_path, set_path(base_doc(), "format", "other")))
    bad = tmp_path / "bad.toml"
    bad.write_text("version = = 1\n")
    with pytest.raises(sf.SceneFileError, match=r"bad\.toml: not valid TOML: .*line 1"):
        sf.load_scene(bad)
    bad.write_bytes(b"name = \"\xff\"\n")
    with pytest.raises(sf.SceneFileError, match="bad.toml: not UTF-8 text"):
        sf.load_scene(bad)
    with pytest.raises(OSError, match="nothing.toml: could not be read"):
        sf.load_scene(tmp_path / "nothing.toml")


def test_relative_files_are_read_beside_the_scene_file(tmp_path):
    (tmp_path / "sub").mkdir()
    save_mesh(tmp_path / "sub" / "slab.ply", *earth_slab(12))
    doc = set_path(base_doc(), "target", {"file": "slab.ply"})
    scene = sf.load_scene(write(tmp_path / "sub", doc))
    v, f = sf.scene_target(scene)
    assert np.array_equal(f, earth_slab(12)[1]) and np.array_equal(v, earth_slab(12)[0])
    with pytest.raises(sf.SceneFileError, match="target.file: no such file"):
        sf.load_scene(write(tmp_path, doc))           # beside this one there is no slab.ply


# ---------------------------------------------------------------------------- motion

def test_keys_interpolate_linearly_and_by_slerp():
    q1 = rotation_matrix((0.0, 0.0, 1.0), math.radians(90.0))
    tool = sf.ToolEntry([sf.Key(0, (0.0, 0.0, 1.0)), sf.Key(10, (1.0, 2.0, -1.0), True, (0.0, 0.0, 2.0), 90.0),
                         sf.Key(14, (1.0, 2.0, 3.0), False, (0.0, 0.0, 1.0), 90.0)])
    frames = sf.tool_frames(tool, 16)
    assert len(frames) == 17
    pose, on = frames[4]
    assert np.allclose(pose.position, [0.4, 0.8, 0.2], rtol=0, atol=1e-15) and on
    assert np.allclose(pose.rotation, rotation_matrix((0, 0, 1), math.radians(36.0)), rtol=0, atol=1e-15)
    assert np.array_equal(frames[10][0].rotation, q1) and frames[10][1]
    assert [on for _, on in frames[11:]] == [False] * 6                 # lifted after the key, and held
    assert np.array_equal(frames[12][0].rotation, q1)                   # equal rotations: no slerp at all
    assert frames[12][0].position == pytest.approx([1, 2, 1])
    assert all(np.array_equal(p.position, [1, 2, 3]) for p, _ in frames[14:])


@pytest.mark.parametrize("name", ["press", "drag"])
def test_keys_from_a_stroke_give_it_back_to_the_bit(name):
    spec = scenes._tool_field_depth("sphere", None, None, None)[0]
    stroke = (scenes.press_stroke(spec, 0.1, 0.1, 60) if name == "press"
              else scenes.drag_stroke(spec, 0.1, 0.1, 1.2, 160, lift_frames=20))
    keys = sf.keys_from_stroke(stroke)
    again = sf.tool_frames(sf.ToolEntry(keys))
    assert len(again) == len(stroke)
    assert all(np.array_equal(a.position, b.position) and np.array_equal(a.rotation, b.rotation)
               for (a, _), (b, _) in zip(again, stroke))
    assert [e for _, e in again[1:]] == [e for _, e in stroke[1:]]
    if name == "press":
        assert [k.frame for k in keys] == [0, 30, 60]
    # Within a tolerance the drag is its four turning points.
    assert [k.frame for k in sf.keys_from_stroke(stroke, 1e-12)] == ([0, 30, 60] if name == "press"
                                                                     else [0, 40, 160, 180])


# ---------------------------------------------------------------------------- built-in scenes

def named_result(name):
    return scene_registry.result_mesh(scene_registry.play(name))


@pytest.mark.parametrize("name", scene_registry.FILE_SCENES)
def test_built_in_scene_file_plays_the_named_scene(name):
    path = sf.builtin_scene_path(name)
    assert path == ROOT / "resources" / "scenes" / f"{name}.toml"
    scene = sf.load_scene(path)
    # The file is the scene's export.
    assert sf.scene_to_dict(scene) == sf.scene_to_dict(scene_registry.builtin_scene(name))
    result = sf.play_scene(scene)
    v, f = named_result(name)
    assert result["scene"] == name
    assert len(result["faces"]) == len(f) and np.array_equal(result["faces"], f)
    scale = np.abs(v).max()
    assert np.abs(result["vertices"] - v).max() <= 1e-12 * scale


def test_built_in_scene_files_are_package_data():
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    assert "scenes/*.toml" in data["curlsculpt.resources"]
    assert sorted(p.stem for p in (ROOT / "resources" / "scenes").glob("*.toml")) == sorted(scene_registry.FILE_SCENES)


def test_target_top_aims_at_another_target_as_the_named_scene_does():
    scene = sf.load_scene(sf.builtin_scene_path("press"))
    scene.target = sf.TargetEntry(name="sphere")
    result = sf.play_scene(scene)
    named = scenes.run_press(target="sphere")["session"]
    assert np.array_equal(result["faces"], named.faces)
    assert np.abs(result["vertices"] - named.vertices).max() <= 1e-12


# ---------------------------------------------------------------------------- playing

def test_world_and_target_top_origins_play_the_same_on_a_slab_with_its_top_at_zero():
    world = sf.play_scene(small_press("world"))
    top = sf.play_scene(small_press("target_top"))
    assert world["tris_after"] > world["tris_before"]          # it pressed
    assert np.array_equal(world["faces"], top["faces"])
    assert np.abs(world["vertices"] - top["vertices"]).max() <= 1e-15
    assert world["drift_pct"] == pytest.approx(100 * (world["volume_after"] - world["volume_before"])
                                               / world["volume_before"])


def test_a_second_tool_lifted_far_away_changes_nothing():
    one = small_press()
    two = copy.deepcopy(one)
    far = [sf.Key(0, (5.0, 5.0, 3.0)), sf.Key(4, (5.0, 4.0, 3.0), False)]   # moves, never engaged, ends early
    two.tools.append(sf.ToolEntry(far, name="sphere", size=0.2))
    a, b = sf.play_scene(one), sf.play_scene(two)
    assert b["frames"] == a["frames"] == 12
    assert np.array_equal(a["faces"], b["faces"]) and np.array_equal(a["vertices"], b["vertices"])


def test_several_tools_without_step_tools_are_refused(monkeypatch):
    scene = small_press()
    scene.tools.append(copy.deepcopy(scene.tools[0]))
    monkeypatch.delattr(SculptSession, "step_tools", raising=False)
    with pytest.raises(ValueError, match="moves 2 tools: several tools need SculptSession.step_tools"):
        sf.play_scene(scene)


def test_crossings_are_counted_when_asked():
    r = sf.play_scene(small_press(), check_crossings=True)
    assert r["crossing_frames"] == 0 and r["first_crossing_frame"] is None


# ---------------------------------------------------------------------------- the command line

def test_run_file_json_and_out(capsys, tmp_path):
    path = sf.save_scene(small_press(), tmp_path / "p.toml")
    out = tmp_path / "p.ply"
    assert main(["run", str(path), "--json", "--out", str(out)]) == 0
    r = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    direct = sf.play_scene(small_press())
    assert r["tris_after"] == direct["tris_after"] and r["drift_pct"] == direct["drift_pct"]
    assert r["crossings"] == 0 and r["file"] == str(path) and r["scene"] == "small press"
    assert out.is_file()


def test_run_refuses_what_is_neither_a_name_nor_a_file_and_options_a_file_sets(capsys, tmp_path):
    assert main(["run", "pres"]) == 2
    err = capsys.readouterr().err
    assert "'pres' is neither a scene name (press, drag, brush, footprint" in err and "(not a file)" in err
    assert main(["run", str(tmp_path / "gone.toml")]) == 2
    assert "nor a scene file (no such file)" in capsys.readouterr().err
    path = sf.save_scene(small_press(), tmp_path / "p.toml")
    assert main(["run", str(path), "--tool", "bunny", "-R", "0.2"]) == 2
    assert "--tool, --radius do not apply to a scene file" in capsys.readouterr().err
    bad = write(tmp_path, set_path(base_doc(), "field", {"R": 0}), "bad.toml")
    assert main(["run", str(bad)]) == 2
    assert f"{bad}: field.R: must be a positive number, got 0" in capsys.readouterr().err


def test_export_scene_writes_the_built_in_scene(capsys, tmp_path):
    out = tmp_path / "mine.toml"
    assert main(["run", "footprint", "--export-scene", str(out)]) == 0
    assert sf.load_scene(out) == scene_registry.builtin_scene("footprint")
    assert main(["run", "footprint", "--export-scene", str(out), "--frames", "20"]) == 2
    assert "--frames is not written into it" in capsys.readouterr().err


def test_the_examples_in_the_format_reference_are_valid_scene_files(tmp_path):
    text = (ROOT / "docs" / "scene_files.md").read_text(encoding="utf-8")
    blocks = [b.split("```", 1)[0] for b in text.split("```toml\n")[1:]]
    assert len(blocks) == 3
    drag = sf.load_scene(write_text(tmp_path, blocks[0]))
    assert [k.frame for k in drag.tools[0].keys] == [0, 40, 160, 180] and drag.origin == "target_top"
    frames = sf.tool_frames(drag.tools[0])
    assert np.allclose(frames[100][0].rotation, rotation_matrix((0, 0, 1), math.radians(45.0)), atol=1e-15)
    assert [on for _, on in frames[1:]] == [True] * 160 + [False] * 20
    twist = sf.load_scene(write_text(tmp_path, blocks[1]))
    assert twist.effects == [sf.EffectEntry("twist")]
    feet = sf.load_scene(write_text(tmp_path, blocks[2]))
    assert [(t.name, t.mirror) for t in feet.tools] == [("foot", None), ("foot", "x")]


def write_text(tmp_path, text) -> Path:
    path = tmp_path / "example.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_a_ring_plays_in_world_coordinates_and_refuses_target_top(tmp_path):
    import trimesh
    ring = trimesh.creation.torus(major_radius=0.8, minor_radius=0.25, major_sections=160, minor_sections=64)
    save_mesh(tmp_path / "ring.ply", np.asarray(ring.vertices), np.asarray(ring.faces))
    top = float(np.asarray(ring.vertices)[:, 2].max())
    keys = [sf.Key(0, (0.8, 0.0, top + 0.405)), sf.Key(6, (0.8, 0.0, top + 0.25), True)]
    scene = sf.Scene(sf.TargetEntry(file="ring.ply"), [sf.ToolEntry(keys, name="sphere")], base=str(tmp_path))
    result = sf.play_scene(scene)                    # pressed into the tube, nothing under the hole's middle
    assert result["frames"] == 6 and result["tris_after"] > result["tris_before"]
    assert abs(result["drift_pct"]) < 0.05
    scene.origin = "target_top"
    with pytest.raises(ValueError, match="is it a ring"):
        sf.play_scene(scene)


def test_the_lever_field_is_written_as_version_3_and_older_files_play_the_papers_field(tmp_path):
    """Version 3 holds ``field = "lever" | "paper"`` (default lever); a version 1 or 2 file plays the
    paper's field it was written for, and naming ``field`` in one is refused."""
    scene = small_press()
    assert scene.field.field == "lever"
    path = sf.save_scene(scene, tmp_path / "lever.toml")
    doc = tomllib.loads(path.read_text(encoding="utf-8"))
    assert doc["version"] == 3 and doc["field"]["field"] == "lever"
    assert sf.load_scene(path) == scene
    paper = set_path(copy.deepcopy(doc), "field.field", "paper")
    assert sf.load_scene(write(tmp_path, paper)).field.field == "paper"
    old = set_path(set_path(copy.deepcopy(doc), "field.field", ...), "version", 1)
    assert sf.load_scene(write(tmp_path, old)).field.field == "paper"
    with pytest.raises(sf.SceneFileError, match=r"field.field: needs version = 3"):
        sf.load_scene(write(tmp_path, set_path(copy.deepcopy(doc), "version", 2)))
    with pytest.raises(sf.SceneFileError, match=r"field.field: must be one of"):
        sf.load_scene(write(tmp_path, set_path(copy.deepcopy(doc), "field.field", "wide")))
    # and the field plays: the same stroke with each gives the session of that field
    for kind in ("lever", "paper"):
        scene.field.field = kind
        assert sf.play_scene(scene)["field"] == kind


def test_carve_mode_is_written_as_version_4_and_older_files_play_the_papers_mode(tmp_path):
    """Version 4 holds ``mode = "paper" | "carve"`` (absent: paper); files of versions 1 to 3 play the
    paper's mode they were written for, and naming ``mode`` in one is refused."""
    scene = small_press()
    assert scene.field.mode == "paper" and sf.scene_version(scene) == 3
    scene.field.mode = "carve"
    path = sf.save_scene(scene, tmp_path / "carve.toml")
    doc = tomllib.loads(path.read_text(encoding="utf-8"))
    assert doc["version"] == 4 and doc["field"]["mode"] == "carve"
    assert sf.load_scene(path) == scene
    assert sf.load_scene(write(tmp_path, set_path(copy.deepcopy(doc), "field.mode", ...))).field.mode == "paper"
    old = set_path(set_path(copy.deepcopy(doc), "field.mode", ...), "version", 3)
    assert sf.load_scene(write(tmp_path, old)).field.mode == "paper"
    with pytest.raises(sf.SceneFileError, match=r"field.mode: needs version = 4 \(version 3 plays the paper's mode\)"):
        sf.load_scene(write(tmp_path, set_path(copy.deepcopy(doc), "version", 3)))
    with pytest.raises(sf.SceneFileError, match=r"field.mode: must be one of"):
        sf.load_scene(write(tmp_path, set_path(copy.deepcopy(doc), "field.mode", "clay")))
    assert "mode" not in tomllib.loads(sf.save_scene(small_press(), tmp_path / "paper.toml")
                                       .read_text(encoding="utf-8"))["field"]
    for mode in ("carve", "paper"):
        scene.field.mode = mode
        assert sf.play_scene(scene)["mode"] == mode
