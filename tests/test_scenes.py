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
