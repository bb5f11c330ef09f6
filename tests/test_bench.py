"""curlsculpt.core.studies.bench: the tables the bench commands write into docs/benchmarks.md."""
import numpy as np
import pytest

from curlsculpt.core.studies.bench import markdown_table, write_docs_table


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


# ----------------------------------------------------------------------
# The integrity cases' helpers (bench --integrity): geometry only, no strokes played.

def test_the_press_grid_has_nine_centres_0_36_apart_around_the_middle():
    from curlsculpt.core.studies.bench import GRID_PRESS, grid_centres
    c = grid_centres(GRID_PRESS["rows"], GRID_PRESS["spacing"])
    assert c.shape == (9, 2)
    assert c.mean(axis=0) == pytest.approx([0.0, 0.0], abs=1e-15)
    assert sorted(set(np.round(c[:, 0], 12))) == pytest.approx([-0.36, 0.0, 0.36])
    assert sorted(set(np.round(c[:, 1], 12))) == pytest.approx([-0.36, 0.0, 0.36])
    d = np.linalg.norm(c[:, None] - c[None], axis=2)
    assert d[d > 0].min() == pytest.approx(0.36)               # nearest neighbours 0.36 apart
    assert (np.sort(d, axis=1)[:, 1] == pytest.approx(0.36))   # every centre has one that near
    assert np.allclose(grid_centres(3, 0.36, (0.5, -1.0)), c + [0.5, -1.0])
    # Every press fits on the default slab (2 x 2) with the sphere (radius 0.3) and R = 0.1 to spare.
    assert np.abs(c).max() + 0.3 + 0.1 < 1.0
    with pytest.raises(ValueError):
        grid_centres(0, 0.36)


def test_the_thin_target_is_closed_0_33_thick_with_9856_triangles_top_at_zero():
    from curlsculpt.core.studies.bench import thin_target
    from curlsculpt.core.geometry.mesh import closed_manifold_problems, signed_volume
    v, f = thin_target()
    assert len(f) == 9856
    assert closed_manifold_problems(v, f) == []
    assert v[:, 2].max() == 0.0 and v[:, 2].min() == pytest.approx(-0.33)
    assert v[:, :2].min(axis=0) == pytest.approx([-1.0, -1.0]) and v[:, :2].max(axis=0) == pytest.approx([1.0, 1.0])
    assert signed_volume(v, f) == pytest.approx(2.0 * 2.0 * 0.33)   # outward
    # The foot (0.8 long) spun about the middle stays over the target.
    from curlsculpt.core.scenes import aim_site
    x, y, top = aim_site(v, 0.5)
    assert (x, y, top) == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)


def test_the_deep_slab_holds_a_press_0_45_deep_with_more_than_R_to_spare():
    from curlsculpt.core.studies.bench import deep_slab
    from curlsculpt.core.geometry.mesh import closed_manifold_problems
    from curlsculpt.core.geometry.shapes import earth_slab
    v, f = deep_slab()
    assert closed_manifold_problems(v, f) == []
    assert v[:, 2].max() == 0.0 and v[:, 2].min() - (-0.45) < -0.1 - 0.3   # floor below depth + R + margin
    top = earth_slab()[0]
    assert np.array_equal(np.unique(v[v[:, 2] == 0.0][:, :2], axis=0),
                          np.unique(top[top[:, 2] == 0.0][:, :2], axis=0))   # the default slab's top grid


def _pitted_slab(depth: float, radius: float):
    """The default slab with a smooth bowl ``depth`` deep and ``radius`` wide pushed into its top at the origin."""
    from curlsculpt.core.geometry.shapes import earth_slab
    v, f = earth_slab(40)
    r2 = (v[:, 0] ** 2 + v[:, 1] ** 2) / radius ** 2
    bowl = (v[:, 2] == 0.0) & (r2 < 1.0)
    v[bowl, 2] = -depth * (1.0 - r2[bowl])
    return v, f


def test_pit_measure_sees_an_open_pit_down_to_its_floor():
    from curlsculpt.core.studies.bench import pit_measure
    v, f = _pitted_slab(0.45, 0.3)
    is_open, d = pit_measure(v, f, 0.0, 0.0, 0.0, 0.45)
    assert is_open and d == pytest.approx(0.45)
    # A shallower pit than 0.8 of the depth is not open; off the pit the ray meets the top.
    assert pit_measure(v, f, 0.0, 0.0, 0.0, 0.6) == (False, pytest.approx(0.45))
    assert pit_measure(v, f, 0.6, 0.6, 0.0, 0.45) == (False, pytest.approx(0.0))
    # A ray straight through a grid vertex or along an edge still hits.
    assert pit_measure(v, f, 0.05, 0.0, 0.0, 0.45)[1] == pytest.approx(0.45 * (1 - (0.05 / 0.3) ** 2))


def test_pit_measure_sees_a_lid_or_a_mound_over_the_pit_as_closed():
    from curlsculpt.core.studies.bench import pit_measure
    from curlsculpt.core.geometry.shapes import box_grid
    v, f = _pitted_slab(0.45, 0.3)
    # A lid of material across the pit's mouth, 0.05 below the top (a separate closed shell).
    lv, lf = box_grid((0.4, 0.4, 0.02), (4, 4, 1))
    lv = lv + [0.0, 0.0, -0.06]
    V, F = np.concatenate([v, lv]), np.concatenate([f, lf + len(v)])
    is_open, d = pit_measure(V, F, 0.0, 0.0, 0.0, 0.45)
    assert not is_open and d == pytest.approx(0.05)
    # A mound rising above the top at the centre: the first hit is above the top (negative depth).
    mv, mf = box_grid((0.1, 0.1, 0.1), (2, 2, 2))
    V, F = np.concatenate([v, mv + [0.0, 0.0, -0.02]]), np.concatenate([f, mf + len(v)])
    assert pit_measure(V, F, 0.0, 0.0, 0.0, 0.45) == (False, pytest.approx(-0.03))
    # A line that misses the mesh (a hole through it) is open, infinitely deep.
    assert pit_measure(v, f, 5.0, 5.0, 0.0, 0.45) == (True, float("inf"))
    with pytest.raises(ValueError):
        pit_measure(v, f, 0.0, 0.0, 0.0, 0.0)


def _fake_case(calls, extra):
    """An integrity case that records its keywords and returns a played box's figures without playing."""
    from curlsculpt.core.geometry.shapes import box_grid

    class _Session:
        vertices, faces = box_grid((1.0, 1.0, 1.0), (2, 2, 2))

    def play(c, **kw):
        calls.append((c, kw))
        return {"session": _Session(), "tris_before": 48, "tris_after": 48, "drift_pct": 0.0, "off_surface": 0,
                "stopped": None, "engine_ms_per_frame": 1.0, "max_frame_ms": 2.0, **extra}
    return play


def test_integrity_table_passes_field_only_when_given_and_copies_the_new_columns(monkeypatch):
    import curlsculpt.core.studies.bench as bench
    calls = []
    monkeypatch.setattr(bench, "INTEGRITY_CASES", (
        ("a", _fake_case(calls, {})),
        ("b", _fake_case(calls, {"crossings_resolved": 3, "spike_ratio": 0.5, "spike_height": 0.03,
                                 "pit_open": True, "pit_depth": 0.44}))))
    rows = bench.integrity_table(check_crossings=False)
    assert calls == [(False, {}), (False, {})]                # None: no field keyword at all
    assert rows[0]["crossings_resolved"] == 0 and "spike_ratio" not in rows[0] and "pit_open" not in rows[0]
    assert rows[0]["stopped"] is False and rows[0]["crossings"] == 0 and rows[0]["closed_manifold"] is True
    assert {k: rows[1][k] for k in ("crossings_resolved", "spike_ratio", "spike_height", "pit_open", "pit_depth")} \
        == {"crossings_resolved": 3, "spike_ratio": 0.5, "spike_height": 0.03, "pit_open": True, "pit_depth": 0.44}
    calls.clear()
    bench.integrity_table(check_crossings=False, names=["b"], field="lever")
    assert calls == [(False, {"field": "lever"})]


def test_the_integrity_cases_take_keywords_and_hold_the_four_new_strokes():
    import inspect

    from curlsculpt.core.studies.bench import INTEGRITY_CASES
    names = [n for n, _ in INTEGRITY_CASES]
    assert len(set(names)) == len(names)
    assert {"drag-hand-R-deep", "press-grid-3x3", "spin-foot-270-thin", "press-deep-0.45"} <= set(names)
    for name, play in INTEGRITY_CASES:
        assert any(p.kind is p.VAR_KEYWORD for p in inspect.signature(play).parameters.values()), name


def test_bench_integrity_field_option_reaches_the_table(capsys, monkeypatch):
    import curlsculpt.core.studies.bench as bench
    from curlsculpt.app.cli import main
    seen = []
    monkeypatch.setattr(bench, "integrity_table", lambda **kw: seen.append(kw) or [
        {"case": "x", "crossings_resolved": 0, "spike_ratio": 0.25, "pit_open": True}])
    assert main(["bench", "--integrity"]) == 0
    assert main(["bench", "--integrity", "--field", "lever"]) == 0
    assert seen == [{}, {"field": "lever"}]
    out = capsys.readouterr().out
    assert "spike_ratio" in out and "pit_open" in out and "crossings_resolved" in out
    assert main(["bench", "--field", "paper", "--quick"]) == 2         # --field is for --integrity only
    with pytest.raises(SystemExit):
        main(["bench", "--integrity", "--field", "other"])
