"""curlsculpt.app.studies.soak: random strokes through the controller, headless."""
from curlsculpt.app.studies.soak import soak


def test_a_short_soak_runs_every_kind_of_stroke_without_an_exception():
    # R from the upper half of the slider: the stroke kinds are what this test is for, not the pleats of
    # a drag at R 0.02, whose backstop takes a minute (docs/benchmarks.md, "Soak").
    result = soak(strokes=8, seed=3, tools=["sphere"], warm=False, r_range=(0.1, 0.2))
    rows = result["rows"]
    assert result["exceptions"] == 0, result["exception_samples"]
    assert len(rows) == 8 and {r["kind"] for r in rows} >= {"press", "drag"}
    assert result["not_closed"] == 0 and all(r["closed"] for r in rows)
    assert result["most_triangles"] == max([16654] + [r["tris"] for r in rows])   # the default slab, then each stroke
    assert result["worst_stroke_drift_pct"] == max(abs(r["stroke_drift_pct"]) for r in rows)
    assert 0 <= result["crossed"] <= sum(1 for r in rows if r["crossings"])
