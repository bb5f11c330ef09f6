"""The paper's Table 1 and figures as scenes (curlsculpt.core.studies.paper), and their command lines."""
from __future__ import annotations

import json

import numpy as np
import pytest

from curlsculpt.app.cli import main
from curlsculpt.core import scene_registry
from curlsculpt.core.studies import paper
from curlsculpt.core.geometry.crossings import find_crossings
from curlsculpt.core.geometry.mesh import closed_manifold_problems, signed_volume
from curlsculpt.core.geometry.shapes import box_grid, capsule

#: The drift every figure scene stays within (percent): the issue's Table 1 bar.
DRIFT_BOUND_PCT = 0.05
#: The figure keys every ``run`` scene reports.
SCENE_KEYS = {"scene", "tool", "target", "frames", "tris_before", "tris_after", "volume_before", "volume_after",
              "drift_pct", "crossings"}


@pytest.fixture(scope="module")
def scenes():
    return {fig.name: scene_registry.play(fig.name, quick=True) for fig in paper.FIGURES}


@pytest.mark.parametrize("name", [fig.name for fig in paper.FIGURES])
def test_figure_scene_runs_to_its_end_closed_without_crossings(scenes, name):
    r = scenes[name]
    v, f = r["vertices"], r["faces"]
    assert SCENE_KEYS <= set(r)
    assert not closed_manifold_problems(v, f) and r["closed_manifold"]
    assert r["tris_after"] == len(f)
    assert r["volume_after"] == pytest.approx(signed_volume(v, f), rel=1e-12)
    assert abs(r["drift_pct"]) <= DRIFT_BOUND_PCT
    pairs = find_crossings(v, f)                      # exact predicates, the whole mesh
    assert r["crossings"] == len(pairs)
    assert r["crossings_input"] == 0 and len(pairs) == 0


def test_figure_scenes_move_the_surface(scenes):
    # Each scene deforms something: the result is not the target as loaded.
    for name, r in scenes.items():
        assert r["tris_after"] != r["tris_before"] or r["volume_after"] != r["volume_before"], name


def test_the_registry_names_every_figure_and_refuses_unknown_names():
    assert scene_registry.names("figure") == tuple(fig.name for fig in paper.FIGURES)
    assert all(scene_registry.named_scene(fig.name).figure == fig.figure for fig in paper.FIGURES)
    with pytest.raises(ValueError, match="unknown scene 'fig99': known are press, drag, .*, fig5_sphere"):
        scene_registry.play("fig99")
    with pytest.raises(TypeError, match="scene must be a PaperScene"):
        paper.play_figure("fig5_sphere")


def test_capsule_is_a_closed_rod_along_x():
    v, f = capsule(1.0, 0.1, n_theta=64, n_profile=128)
    assert not closed_manifold_problems(v, f)
    np.testing.assert_allclose(v.min(axis=0), [-0.5, -0.1, -0.1], atol=1e-3)
    np.testing.assert_allclose(v.max(axis=0), [0.5, 0.1, 0.1], atol=1e-3)
    exact = np.pi * 0.1 ** 2 * 0.8 + 4.0 / 3.0 * np.pi * 0.1 ** 3
    assert signed_volume(v, f) == pytest.approx(exact, rel=5e-3)      # inscribed polygons: a little less
    assert signed_volume(v, f) < exact
    with pytest.raises(ValueError, match="length > 2 radius, got length=0.1, radius=0.1"):
        capsule(0.1, 0.1)


def test_rod_tool_is_the_capsule_with_its_lowest_point():
    spec = paper.rod_tool(length=0.8, radius=0.1)
    assert spec.name == "rod"
    assert spec.lowest == pytest.approx(-0.1, abs=1e-3)
    d, _ = spec.sdf.evaluate(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.3]]))
    assert d[0] == pytest.approx(-0.1, abs=0.01) and d[1] == pytest.approx(0.2, abs=0.01)


def test_disc_target_is_a_closed_round_disc_with_the_cylinders_volume():
    from curlsculpt.core.geometry.shapes import disc_target
    v, f = disc_target(0.9, 0.3, 45)
    assert not closed_manifold_problems(v, f)
    r = np.linalg.norm(v[:, :2], axis=1)
    assert r.max() == pytest.approx(0.9) and v[:, 2].max() == 0.0 and v[:, 2].min() == pytest.approx(-0.3)
    # a 270-gon of radius 0.9, 0.3 thick: its area times the thickness
    n = 6 * 45
    assert signed_volume(v, f) == pytest.approx(0.5 * n * 0.81 * np.sin(2 * np.pi / n) * 0.3, rel=1e-12)
    with pytest.raises(ValueError, match="rings"):
        disc_target(rings=0)



def test_refine_to_keeps_the_surface():
    v, f = box_grid((1.0, 1.0, 1.0), (4, 4, 4))
    rv, rf = paper.refine_to(v, f, 4 * len(f))
    assert abs(len(rf) - 4 * len(f)) <= 0.1 * 4 * len(f)
    assert not closed_manifold_problems(rv, rf)
    assert signed_volume(rv, rf) == pytest.approx(signed_volume(v, f), rel=1e-12)
    assert np.abs(rv).max() == pytest.approx(0.5, abs=1e-12)           # every vertex on the box
    with pytest.raises(ValueError, match="triangles must be an integer >= the mesh's 192, got 10"):
        paper.refine_to(v, f, 10)


def test_union_surface_of_two_spheres_through_each_other_is_their_union():
    import trimesh

    a = trimesh.creation.icosphere(4, radius=0.5)
    v = np.concatenate([a.vertices, a.vertices + [0.5, 0.0, 0.0]])
    f = np.concatenate([a.faces, a.faces + len(a.vertices)])
    assert len(find_crossings(v, f)) > 0                     # one mesh, two spheres through each other
    for spacing in (0.02, 0.025):                            # 0.02 puts grid points on the surface
        V, F = paper.union_surface(v, f, spacing)
        assert not closed_manifold_problems(V, F) and len(find_crossings(V, F)) == 0
        r, d = 0.5, 0.5                                      # the union: two balls less their lens
        union = 2 * 4 / 3 * np.pi * r ** 3 - np.pi * (4 * r + d) * (2 * r - d) ** 2 / 12
        assert signed_volume(V, F) == pytest.approx(union, rel=5e-3)
    with pytest.raises(ValueError, match="spacing"):
        paper.union_surface(v, f, 0.0)


def test_the_venus_stand_in_is_man_off_as_one_surface_without_crossings():
    from curlsculpt.core.tool.library import RESOURCES, load_target

    man_v, man_f = load_target(RESOURCES / "man.off")
    v, f = load_target(RESOURCES / "man_union.ply")
    assert len(find_crossings(man_v, man_f)) > 0 and len(find_crossings(v, f)) == 0
    assert not closed_manifold_problems(v, f)
    assert signed_volume(v, f) == pytest.approx(signed_volume(man_v, man_f), rel=0.01)   # the overlaps, once
    np.testing.assert_allclose(v.min(axis=0), man_v.min(axis=0), atol=paper.MAN_UNION_SPACING)
    np.testing.assert_allclose(v.max(axis=0), man_v.max(axis=0), atol=paper.MAN_UNION_SPACING)


@pytest.mark.parametrize("row", paper.TABLE1_ROWS, ids=lambda r: r.key)
def test_table1_targets_have_the_papers_counts_and_volumes(row):
    v, f = paper.table1_target(row.target)
    assert not closed_manifold_problems(v, f)
    assert abs(len(f) - row.tris) <= 0.001 * row.tris
    if row.target in ("sphere", "cube"):           # the library's own: the paper's volume to 0.5 %
        assert signed_volume(v, f) == pytest.approx(row.volume_before, rel=5e-3)
    else:                                          # scaled to it
        assert signed_volume(v, f) == pytest.approx(row.volume_before, rel=1e-9)
    v[0] += 1.0                                    # a fresh copy: the cache is not touched
    assert not np.array_equal(paper.table1_target(row.target)[0], v)


def test_crossing_figures_tell_made_pairs_from_the_inputs():
    a, fa = box_grid((1.0, 1.0, 1.0), (2, 2, 2))
    b = a + 0.3                                    # a second box through the first: they cross
    v, f = np.concatenate([a, b]), np.concatenate([fa, fa + len(a)])
    n = len(find_crossings(v, f))
    assert n > 0
    same = paper.crossing_figures(v, f, v, n)
    assert same == {"crossings": n, "crossings_input": n, "crossings_made": 0, "made_near_input": 0}
    moved = v.copy()
    moved[len(a):] += 0.2                         # the second box moved further in: some pairs change
    fig = paper.crossing_figures(moved, f, v, n)
    assert fig["crossings"] == len(find_crossings(moved, f))
    at_rest = {tuple(p) for p in find_crossings(v, f).tolist()}
    assert fig["crossings_made"] == sum(tuple(p) not in at_rest for p in find_crossings(moved, f).tolist())
    clean = paper.crossing_figures(a, fa, a, 0)
    assert clean == {"crossings": 0, "crossings_input": 0, "crossings_made": 0, "made_near_input": 0}


@pytest.fixture(scope="module")
def quick_rows():
    return paper.table1(quick=True)


def test_table1_quick_rows_have_the_columns_and_the_papers_figures(quick_rows):
    assert [r["row"] for r in quick_rows] == [r.paper for r in paper.TABLE1_ROWS]
    for r, row in zip(quick_rows, paper.TABLE1_ROWS):
        assert set(paper.TABLE1_COLUMNS) <= set(r)
        assert (r["paper_tris"], r["paper_volume_before"], r["paper_volume_after"], r["paper_fps"]) == \
            (row.tris, row.volume_before, row.volume_after, row.fps)
        assert r["paper_drift_pct"] == pytest.approx(100 * (row.volume_after / row.volume_before - 1))
        assert r["drift_pct"] == pytest.approx(100 * (r["volume_after"] / r["volume_before"] - 1))
        assert r["engine_vs_paper"] == pytest.approx(r["engine_fps"] / row.fps)
        assert r["meets_drift"] == (abs(r["drift_pct"]) <= paper.DRIFT_BAR_PCT)
        assert r["meets_fps"] == (r["engine_fps"] >= paper.FPS_FACTOR * row.fps)
        assert r["engine_fps"] > 0 and r["end_to_end_fps"] > 0
        assert r["closed_manifold"]
        assert r["frames"] == max(8, row.settings["frames"] // 4)
        assert bool(r["stand_in"]) == (row.stand_in is not None)
        assert "crossing_frames" not in r                 # the per-frame check is the full run's
        if r["crossings_input"] == 0:
            assert r["crossings"] == r["crossings_made"] == 0


def test_table1_markdown_says_it_is_generated(quick_rows):
    text = paper.table1_markdown(quick_rows)
    assert text.startswith("<!-- Generated by `curlsculpt bench --table1 --write-docs docs/table1.md`")
    assert "never edited by hand" in text
    assert "| " + " | ".join(paper.TABLE1_COLUMNS) + " |" in text
    for r in quick_rows:
        assert f"| {r['row']} | {r['tris_before']} | {r['tris_after']} | {r['volume_before']:.6g} |" in text
    for row in paper.TABLE1_ROWS:
        if row.stand_in:
            assert row.stand_in in text


def test_table1_refuses_unknown_rows():
    with pytest.raises(ValueError, match=r"unknown Table 1 rows \['teapot'\]"):
        paper.table1(rows=["teapot"])


def test_cli_bench_table1_quick_json(monkeypatch, tmp_path, capsys):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(paper, "TABLE1_ROWS", paper.TABLE1_ROWS[:1] + paper.TABLE1_ROWS[4:5])
    assert main(["bench", "--table1", "--quick", "--json"]) == 0
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [r["row"] for r in rows] == ["Sphere (C)", "Cube (R)"]
    for r in rows:
        assert set(paper.TABLE1_COLUMNS) <= set(r)
    assert not (tmp_path / "docs").exists()                 # a quick run writes no table


def test_cli_bench_table1_writes_only_the_file_named(monkeypatch, tmp_path, capsys):
    """``bench --table1`` writes nothing where it runs; ``--write-docs FILE`` writes FILE (and nothing else)."""
    here, docs = tmp_path / "here", tmp_path / "docs"
    here.mkdir()
    docs.mkdir()
    monkeypatch.chdir(here)
    table1 = paper.table1            # the cube row, quick: the command writes what the runner returns
    monkeypatch.setattr(paper, "table1", lambda quick=False, progress=None: table1(quick=True, rows=["cube"]))
    assert main(["bench", "--table1"]) == 0
    assert "Cube (R)" in capsys.readouterr().out
    assert list(here.iterdir()) == [] and list(docs.iterdir()) == []
    out = docs / "table1.md"
    assert main(["bench", "--table1", "--write-docs", str(out)]) == 0
    assert "Cube (R)" in out.read_text() and f"wrote {out}" in capsys.readouterr().out
    assert list(here.iterdir()) == [] and [p.name for p in docs.iterdir()] == ["table1.md"]     # no temporary left
    # Refused before the table runs: a quick table, a folder that does not exist.
    assert main(["bench", "--table1", "--quick", "--write-docs", str(out)]) == 2
    assert "a --quick run" in capsys.readouterr().err
    assert main(["bench", "--table1", "--write-docs", str(tmp_path / "nosuch" / "t.md")]) == 2
    assert "no folder" in capsys.readouterr().err


def test_cli_run_paper_scene_json_and_out(tmp_path, capsys):
    out = tmp_path / "fig9.ply"
    assert main(["run", "fig9", "--json", "--out", str(out)]) == 0
    r = json.loads(capsys.readouterr().out)
    assert SCENE_KEYS <= set(r) and r["scene"] == "fig9" and r["crossings"] == 0
    assert out.exists() and r["out"] == str(out)


def test_cli_run_paper_scene_refuses_options(capsys):
    assert main(["run", "fig11", "--frames", "3", "--angle", "10"]) == 2
    err = capsys.readouterr().err
    assert "--frames, --angle do not apply to fig11" in err and "Fig. 11" in err
