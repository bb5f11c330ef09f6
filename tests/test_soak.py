"""curlsculpt.app.studies.soak: random strokes through the controller, headless."""
import pytest

from curlsculpt.app.studies.soak import soak


def test_a_short_soak_runs_every_kind_of_stroke_without_an_exception():
    # R from the upper half of the slider and strokes at most 0.3 of the tool's height deep: the stroke
    # kinds are what this test is for, not the pleats of a deep drag at a small R, whose backstop takes
    # minutes in the worker (docs/benchmarks.md, "Soak"); `bench --soak` draws from the whole range.
    # Seed 1 draws a drag, a press, a drag, a reset and an effect: four of the six kinds in five strokes.
    result = soak(strokes=5, seed=1, tools=["sphere"], warm=False, r_range=(0.1, 0.2), depth_range=(0.05, 0.3))
    rows = result["rows"]
    assert result["exceptions"] == 0, result["exception_samples"]
    assert len(rows) == 5 and {r["kind"] for r in rows} >= {"press", "drag", "reset", "effect"}
    assert result["not_closed"] == 0 and all(r["closed"] for r in rows)
    assert result["most_triangles"] == max([16654] + [r["tris"] for r in rows])   # the default slab, then each stroke
    assert result["worst_stroke_drift_pct"] == max(abs(r["stroke_drift_pct"]) for r in rows)
    assert 0 <= result["crossed"] <= sum(1 for r in rows if r["crossings"])


@pytest.mark.parametrize("kwargs, match", [
    (dict(r_range=(0.5, 0.1)), "r_range"),
    (dict(depth_range=(0.0, 0.5)), "depth_range"),
    (dict(depth_range=(0.2, 1.5)), "depth_range"),
    (dict(strokes=0), "strokes"),
])
def test_bad_soak_settings_raise_value_error_saying_what_it_got(kwargs, match):
    with pytest.raises(ValueError, match=match):
        soak(warm=False, **kwargs)
