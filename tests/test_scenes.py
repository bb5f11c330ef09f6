"""curlsculpt.core.scenes: the headless stroke players and their settings bundle."""
import pytest

from curlsculpt.core import scenes
from curlsculpt.core.geometry.shapes import earth_slab
from curlsculpt.core.tool.spec import make_tool


def test_stroke_settings_are_one_bundle_and_unknown_keywords_are_refused():
    with pytest.raises(TypeError, match="unexpected keyword argument.*'radius'.*settings are R, falloff"):
        scenes.run_press(radius=0.1)
    s = scenes.stroke_settings({"R": 0.2}, mode="carve")
    assert (s.R, s.mode, s.falloff, s.remesh) == (0.2, "carve", "paper", True)
    with pytest.raises(TypeError, match="settings must be StrokeSettings"):
        scenes.play_tool_frames([make_tool("sphere")], *earth_slab(4), [[None], [None]], {"R": 0.1})


def test_a_foot_turned_90_degrees_in_place_slides_over_its_print_instead_of_pleating_it(monkeypatch):
    """spin-foot-270-thin's stroke turned 90 degrees (the left foot 0.08 deep in the 0.33-thick box, R 0.1,
    the lever band) with the crossing backstop off, so that the pairs are the field's own: before the sole
    gauge (fields.sole_gauge) the sole carried the print's floor round and it pleated, 41,895 pairs; with
    it, 37.  The stroke runs to its end and keeps its volume."""
    from curlsculpt.core.geometry.crossings import find_crossings
    from curlsculpt.core.sculpt.session import SculptSession
    from curlsculpt.core.studies.bench import thin_target
    monkeypatch.setattr(SculptSession, "backstop", False)
    r = scenes.run_drag(mode="paper", tool="foot", target=thin_target(), depth=0.08, distance=0.0, spin_deg=90.0)
    s = r["session"]
    assert r["stopped"] is None and r["field"] == "lever"
    assert len(find_crossings(s.vertices, s.faces)) < 400
    assert abs(r["drift_pct"]) < 0.05
