"""The command line: JSON outputs carry the promised keys and true values."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from curlsculpt.app.cli import main
from curlsculpt.core.geometry.io import load_mesh
from curlsculpt.core.geometry.mesh import closed_manifold_problems, signed_volume


def run_json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out.strip().splitlines()[-1])


def test_run_press_json_and_output_file(capsys, tmp_path):
    out = tmp_path / "pressed.ply"
    r = run_json(capsys, ["run", "press", "--frames", "20", "--out", str(out), "--json"])
    for key in ("tris_before", "tris_after", "volume_before", "volume_after", "drift_pct", "frames",
                "engine_ms_per_frame"):
        assert key in r
    v, f = load_mesh(out)
    assert len(f) == r["tris_after"]
    assert closed_manifold_problems(v, f) == []
    assert signed_volume(v, f) == pytest.approx(r["volume_after"], rel=1e-12)
    assert r["drift_pct"] == pytest.approx(100 * (r["volume_after"] - r["volume_before"]) / r["volume_before"])


def test_run_without_remesh_keeps_triangles(capsys):
    r = run_json(capsys, ["run", "press", "--frames", "10", "--no-remesh", "--json"])
    assert r["tris_before"] == r["tris_after"]


def test_bench_quick_json_rows(capsys):
    assert main(["bench", "--quick", "--tool", "sphere", "--json"]) == 0
    rows = [json.loads(line) for line in capsys.readouterr().out.strip().splitlines()]
    assert [r["scenario"] for r in rows] == ["sphere-press-11k", "sphere-press-45k"]
    for r in rows:
        for key in ("scenario", "tris", "frames", "engine_ms_per_frame", "fps", "vertices_moved_per_frame",
                    "ns_per_vertex_substep", "volume_before", "volume_after", "drift_pct"):
            assert key in r
        assert r["fps"] == pytest.approx(1000.0 / r["engine_ms_per_frame"])
        assert r["vertices_moved_per_frame"] > 0


def test_info_reports_good_and_bad_files(capsys, tmp_path):
    from curlsculpt.core.geometry.io import save_mesh
    from curlsculpt.core.geometry.shapes import earth_slab
    v, f = earth_slab(10)
    good = tmp_path / "slab.obj"
    save_mesh(good, v, f)
    r = run_json(capsys, ["info", str(good), "--json"])
    assert r["usable"] and r["closed"] and r["triangles"] == len(f)
    assert r["volume"] == pytest.approx(2.0, rel=1e-12)
    bad = tmp_path / "open.obj"
    save_mesh(bad, v, f[:-1])
    assert main(["info", str(bad)]) == 2
    assert "hole" in capsys.readouterr().err.lower()


def test_unknown_tool_is_a_clear_error(capsys):
    assert main(["run", "press", "--tool", "teapot", "--frames", "4"]) == 2
    err = capsys.readouterr().err
    assert "teapot" in err and "Traceback" not in err


def test_cli_module_runs_as_console_script():
    out = subprocess.run([sys.executable, "-m", "curlsculpt.app.cli", "run", "press", "--frames", "6", "--json"],
                         capture_output=True, text=True, check=True)
    assert json.loads(out.stdout)["frames"] == 6


def test_app_without_display_falls_back_to_headless_press(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main([]) == 0
    out = capsys.readouterr().out
    assert "GUI unavailable" in out and "volume" in out


def test_bench_drag_table_rows(capsys, monkeypatch, tmp_path):
    """A shallow drag (depth < R) stays free of self-intersections, nothing inside the tool; nothing is
    written where the command runs."""
    import curlsculpt.core.studies.bench as bench
    real = bench.drag_table
    monkeypatch.setattr(bench, "drag_table", lambda: real(depths=(0.08,), length=0.2, frames=40))
    monkeypatch.chdir(tmp_path)
    assert main(["bench", "--drag-table", "--json"]) == 0
    assert list(tmp_path.iterdir()) == []
    rows = [json.loads(line) for line in capsys.readouterr().out.strip().splitlines()]
    assert [r["scenario"] for r in rows] == ["sphere-drag-0.08"]
    r = rows[0]
    assert r["tris_after"] > r["tris_before"]
    assert r["self_intersections"] == 0 and r["vertices_inside_tool"] == 0 and r["closed_manifold"]
    assert abs(r["drift_pct"]) < 0.05


def test_run_twist_and_rotate_json(capsys, tmp_path):
    out = tmp_path / "twisted.ply"
    r = run_json(capsys, ["run", "twist", "--angle", "180", "--json", "--out", str(out)])
    assert (r["scene"], r["target"], r["axis"]) == ("twist", "rod", "x")
    assert r["tris_after"] > r["tris_before"] and r["splits"] > 0
    assert abs(r["drift_pct"]) < 0.05 and r["self_intersections"] == 0
    v, f = load_mesh(out)
    assert len(f) == r["tris_after"] and closed_manifold_problems(v, f) == []
    assert signed_volume(v, f) == pytest.approx(r["volume_after"], rel=1e-12)
    rigid = run_json(capsys, ["run", "rotate", "--angle", "90", "--json"])
    assert rigid["splits"] == 0 and abs(rigid["drift_pct"]) < 1e-9      # a rigid turn stretches nothing


def test_run_refuses_options_of_the_other_kind_of_scene(capsys):
    assert main(["run", "twist", "--depth", "0.1"]) == 2
    assert "--depth does not apply to twist" in capsys.readouterr().err
    assert main(["run", "press", "--angle", "30", "--axis", "z"]) == 2
    assert "--angle, --axis apply only to twist" in capsys.readouterr().err
    assert main(["run", "bend", "--frames", "0"]) == 2
    assert "frames must be a positive integer" in capsys.readouterr().err


def test_out_is_checked_before_the_scene_runs(tmp_path, capsys, monkeypatch):
    """Regression: --out was checked only after the whole scene had run."""
    import curlsculpt.app.cli as cli
    ran = []
    monkeypatch.setattr(cli, "play", lambda name, **k: ran.append(k))
    for out, cause in ((tmp_path / "missing" / "x.ply", "does not exist"), (tmp_path / "x.xyz", "cannot write"),
                       (tmp_path, "is a folder")):
        assert cli.main(["run", "press", "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert str(out) in err and cause in err, err
    assert not ran and list(tmp_path.iterdir()) == []


def test_a_target_the_press_would_miss_says_so_and_json_stays_valid(tmp_path, capsys):
    import json

    import trimesh

    import curlsculpt.app.cli as cli
    ring = tmp_path / "ring.ply"
    trimesh.creation.annulus(r_min=0.8, r_max=1.0, height=0.2).export(ring)
    assert cli.main(["run", "press", "--target", str(ring), "--json"]) == 2
    err = capsys.readouterr()
    assert "would miss" in err.err and err.out == ""
    assert json.loads(cli.to_json({"a": float("nan"), "b": [1.0, float("inf")]})) == {"a": None, "b": [1.0, None]}


def test_a_target_far_from_the_origin_is_pressed_where_it_is(tmp_path, capsys):
    import json

    import curlsculpt.app.cli as cli
    from curlsculpt.core.geometry.io import save_mesh
    from curlsculpt.core.geometry.shapes import earth_slab
    v, f = earth_slab(24)
    results = []
    for name, shift in (("here.ply", [0.0, 0.0, 0.0]), ("far.ply", [1000.0, -500.0, 20.0])):
        save_mesh(tmp_path / name, v + shift, f)
        assert cli.main(["run", "press", "--target", str(tmp_path / name), "--frames", "30", "--json"]) == 0
        results.append(json.loads(capsys.readouterr().out))
    here, far = results
    assert far["aim"] == pytest.approx([1000.0, -500.0]) and here["aim"] == pytest.approx([0.0, 0.0])
    assert here["print_depth"] > 0.05
    assert far["print_depth"] == pytest.approx(here["print_depth"], abs=1e-6)
    assert abs(far["tris_after"] - here["tris_after"]) <= 0.01 * here["tris_after"]
    assert far["drift_pct"] == pytest.approx(here["drift_pct"], abs=1e-3)


def _wound_ball(path):
    import trimesh
    m = trimesh.creation.icosphere(subdivisions=2, radius=0.4)
    faces = m.faces.copy()
    faces[:40] = faces[:40, ::-1]                       # inconsistent winding: safe repair fixes it
    trimesh.Trimesh(m.vertices, faces, process=False).export(path)
    return path


def test_info_lists_what_repair_would_change_and_repair_writes_the_fixed_mesh(tmp_path, capsys):
    bad = _wound_ball(tmp_path / "wound.ply")
    before = bad.read_bytes()
    assert main(["info", str(bad), "--json"]) == 2
    info = json.loads(capsys.readouterr().out)
    assert not info["usable"] and info["repair"]["usable_after"] and info["repair"]["changes"]
    out = tmp_path / "fixed.ply"
    assert main(["info", str(bad), "--repair", "--out", str(out), "--json"]) == 0
    fixed = json.loads(capsys.readouterr().out)
    assert fixed["usable"] and fixed["repaired"] and fixed["volume"] > 0
    v, f = load_mesh(out)
    assert closed_manifold_problems(v, f) == [] and signed_volume(v, f) > 0
    assert bad.read_bytes() == before                   # the file itself is not changed


def test_run_repair_uses_a_repairable_target_and_refuses_an_unrepairable_one(tmp_path, capsys):
    import trimesh
    bad = _wound_ball(tmp_path / "wound.ply")
    assert main(["run", "press", "--target", str(bad), "--frames", "10", "--json"]) == 2
    assert "repair" in capsys.readouterr().err
    assert main(["run", "press", "--target", str(bad), "--frames", "10", "--repair", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["tris_before"] == 320
    m = trimesh.creation.icosphere(subdivisions=4, radius=0.4)
    bowl = tmp_path / "bowl.ply"
    trimesh.Trimesh(m.vertices, m.faces[m.triangles_center[:, 2] < 0], process=False).export(bowl)
    assert main(["run", "press", "--target", str(bowl), "--repair", "--json"]) == 2
    assert "hole" in capsys.readouterr().err


def test_a_huge_mesh_prints_no_numpy_warnings(tmp_path, capfd):
    """Regression: a 1e200-scale mesh printed 20 lines of numpy warnings."""
    import trimesh

    from curlsculpt.core.geometry.io import save_mesh
    m = trimesh.creation.icosphere(subdivisions=1)
    save_mesh(tmp_path / "huge.ply", np.asarray(m.vertices) * 1e200, np.asarray(m.faces))
    main(["info", str(tmp_path / "huge.ply"), "--json"])
    out, err = capfd.readouterr()
    assert "Warning" not in err and "warn" not in err.lower()
    json.loads(out)                                    # strict JSON whatever the figures


@pytest.mark.parametrize("scale", [1e-200, 1e200])
def test_info_at_extreme_scales_says_closed_and_usable_without_a_traceback(tmp_path, capsys, scale):
    import trimesh

    from curlsculpt.core.geometry.io import save_mesh
    m = trimesh.creation.icosphere(subdivisions=1)
    save_mesh(tmp_path / "m.ply", np.asarray(m.vertices) * scale, np.asarray(m.faces))
    assert main(["info", str(tmp_path / "m.ply"), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["usable"] and info["closed"] and info["problems"] == [] and info["volume"] is None


def test_max_triangles_ends_the_stroke_at_the_budget_with_the_reason(tmp_path, capsys):
    out = tmp_path / "capped.ply"
    assert main(["run", "press", "--max-triangles", "17000", "--out", str(out), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["tris_after"] <= 17000 and "17,000 triangles reached" in result["stopped"]
    v, f = load_mesh(out)
    assert closed_manifold_problems(v, f) == [] and abs(result["drift_pct"]) < 0.05


def test_run_press_at_a_place_presses_there_and_refuses_one_beside_the_target(capsys, tmp_path):
    assert main(["run", "press", "--at", "0.5", "0.3", "--json", "--frames", "20"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["aim"] == [0.5, 0.3] and r["print_depth"] > 0.5 * r["press_depth"] and r["crossings"] == 0
    out = tmp_path / "x.ply"
    assert main(["run", "press", "--at", "5", "0", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "x=5, y=0" in err and "would miss it" in err and "spans x -1 to 1" in err
    assert not out.exists()
    assert main(["run", "twist", "--at", "0", "0"]) == 2
    assert "--at does not apply to twist" in capsys.readouterr().err


@pytest.fixture
def scan_in_millimetres(tmp_path):
    """A closed tool file 127 units across, away from the origin: a scan in millimetres, for the
    unit slab (2 across).  At its own size it printed nothing (print depth 0.0000)."""
    from curlsculpt.core.geometry.io import save_mesh
    from curlsculpt.core.tool.library import load_tool
    path = tmp_path / "scan_mm.ply"
    bunny = load_tool("bunny_low", size=127.0)
    save_mesh(path, bunny.vertices + [500.0, 200.0, 40.0], bunny.faces)
    return path


def test_tool_scale_mismatch_is_brought_to_the_targets_scale_with_a_message(capsys, scan_in_millimetres):
    """Regression: a closed tool 127 units across pressed into the unit slab said nothing of its
    scale (the issue's scan printed nothing: ``print depth 0.0000 of 0.1500 pressed``)."""
    assert main(["run", "press", "--tool", str(scan_in_millimetres), "--frames", "20", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["tool_scale"] == pytest.approx(0.6 / 127.0)
    assert r["tool_scaled"] == ("tool scan_mm scaled by 0.004724 to 0.6 across: its file is 127 across, 212 "
                                "times larger than a tool for this target (0.6; the target is 2 across), in "
                                "other units?")
    assert r["print_depth"] > 0.5 * r["press_depth"] > 0           # the bunny, 0.6 across, prints
    assert main(["run", "press", "--tool", str(scan_in_millimetres), "--frames", "20"]) == 0
    out = capsys.readouterr().out
    assert f"  tool scaled    {r['tool_scaled']} (--tool-size sets its size)\n" in out


def test_a_tool_size_given_is_used_as_given_even_far_from_the_targets_scale(capsys, scan_in_millimetres):
    # 1.2 across, not the 0.6 that scaling gives: a grid for a tool this size is built in a second (at 0.3,
    # its band as wide as the tool, the grid took 8 s).
    assert main(["run", "press", "--tool", str(scan_in_millimetres), "--tool-size", "1.2", "--frames", "20",
                 "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert "tool_scaled" not in r and "tool_scale" not in r
    assert r["print_depth"] > 0.5 * r["press_depth"] > 0           # the file's bunny, 1.2 across, prints


def test_run_brush_strokes_a_groove_along_the_surface_and_reports_trail_depth(capsys):
    r = run_json(capsys, ["run", "brush", "--path", "-0.3", "0.1", "0.3", "0.1", "--depth", "0.05",
                          "--frames", "80", "--json"])
    assert r["scene"] == "brush" and r["mode"] == "carve"
    assert r["path"] == [-0.3, 0.1, 0.3, 0.1] and r["distance"] == pytest.approx(0.6)
    assert r["trail_depth"] >= 0.8 * 0.05
    assert r["crossings"] == 0 and abs(r["drift_pct"]) <= 0.05


def test_run_drag_reports_its_mode_and_trail_depth(capsys):
    r = run_json(capsys, ["run", "drag", "--mode", "paper", "--frames", "40", "--distance", "0.3", "--json"])
    assert r["mode"] == "paper" and np.isfinite(r["trail_depth"])


def test_run_brush_needs_a_path_on_the_target_and_mode_applies_only_to_strokes(capsys):
    assert main(["run", "brush"]) == 2
    assert "run brush needs --path X0 Y0 X1 Y1" in capsys.readouterr().err
    assert main(["run", "brush", "--path", "0", "0", "3", "0"]) == 2
    assert "leaves the target at x=" in capsys.readouterr().err
    assert main(["run", "press", "--mode", "carve"]) == 2
    assert "--mode applies only to drag and brush" in capsys.readouterr().err
    assert main(["run", "drag", "--path", "0", "0", "1", "0"]) == 2
    assert "--path applies only to brush" in capsys.readouterr().err


def test_bench_write_docs_needs_a_file_with_the_markers_before_it_runs(capsys, monkeypatch, tmp_path):
    import curlsculpt.core.studies.bench as bench
    monkeypatch.setattr(bench, "drag_table", lambda: pytest.fail("the table ran"))
    monkeypatch.chdir(tmp_path)
    assert main(["bench", "--drag-table", "--write-docs", "benchmarks.md"]) == 2
    assert "--write-docs benchmarks.md: no such file" in capsys.readouterr().err
    with pytest.raises(SystemExit):                    # FILE is required: no default in the working folder
        main(["bench", "--drag-table", "--write-docs"])
    assert list(tmp_path.iterdir()) == []


def test_defaults_do_not_depend_on_the_working_folder(monkeypatch, tmp_path, capsys):
    """The installed package reads its resources from itself and writes only where it is told."""
    import inspect

    from curlsculpt.core.studies.bench import growth_table
    from curlsculpt.core.tool.library import RESOURCES
    bend = inspect.signature(growth_table).parameters["bend_target"].default
    assert Path(bend).is_absolute() and Path(bend) == RESOURCES / "bunny.off" and Path(bend).is_file()
    monkeypatch.chdir(tmp_path)
    assert main(["run", "press", "--frames", "6", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["frames"] == 6
    assert list(tmp_path.iterdir()) == []
