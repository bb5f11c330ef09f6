"""curlsculpt.core.bench: the tables the bench commands write into docs/benchmarks.md."""
import pytest

from curlsculpt.core.bench import markdown_table, write_docs_table


def test_write_docs_table_replaces_only_its_block(tmp_path):
    doc = tmp_path / "b.md"
    doc.write_text("intro\n<!-- bench:a -->\nold a\n<!-- /bench:a -->\nmiddle\n<!-- bench:b -->\nold b\n<!-- /bench:b -->\n")
    table = markdown_table([{"x": 1.234567, "y": True}, {"x": 200000.4}], ["x", "y"])
    assert table == "| x | y |\n|---|---|\n| 1.235 | yes |\n| 200000 |  |\n"
    write_docs_table(doc, "a", table)
    assert doc.read_text() == ("intro\n<!-- bench:a -->\n" + table + "<!-- /bench:a -->\nmiddle\n"
                               "<!-- bench:b -->\nold b\n<!-- /bench:b -->\n")
    assert [p.name for p in tmp_path.iterdir()] == ["b.md"]          # no temporary file left


def test_write_docs_table_without_markers_says_so_and_keeps_the_file(tmp_path):
    doc = tmp_path / "b.md"
    doc.write_text("no markers here\n")
    with pytest.raises(ValueError, match="bench:drag-table"):
        write_docs_table(doc, "drag-table", "| x |\n")
    assert doc.read_text() == "no markers here\n"


def test_the_same_press_in_other_units_gives_the_same_result():
    """A target (and so its default tool, R and depth) scaled by 1e-3 or 1e3, or moved far away, is
    sculpted alike: triangles within 1 % (edges at the split length by rounding go either way),
    drift within 0.001 percentage points, the same print depth, no crossings."""
    from curlsculpt.core.geometry.mesh import self_intersections
    from curlsculpt.core.geometry.shapes import earth_slab
    from curlsculpt.core.scenes import run_press, scene_unit
    v, f = earth_slab()
    assert scene_unit(v) == 1.0 and scene_unit(v * 1e-3) == 1e-3 and scene_unit(v * 2e3) == 1e3
    results = {}
    for scale, offset in ((1.0, 0.0), (1e-3, 0.0), (1e3, 0.0), (1.0, 1e3)):
        r = run_press(target=(v * scale + offset, f))
        s = r.pop("session")
        assert len(self_intersections(s.vertices, s.faces)) == 0
        results[scale, offset] = r
    unit = results[1.0, 0.0]
    assert unit["print_depth"] > 0.05
    for (scale, offset), r in results.items():
        assert r["unit"] == scale
        assert abs(r["tris_after"] - unit["tris_after"]) <= 0.01 * unit["tris_after"], (scale, offset)
        assert r["drift_pct"] == pytest.approx(unit["drift_pct"], abs=1e-3)
        assert r["print_depth"] / scale == pytest.approx(unit["print_depth"], rel=1e-6)
