"""The scale check of a tool file (curlsculpt.core.tool.scale)."""
import numpy as np
import pytest
import trimesh

from curlsculpt.core.tool import scale
from curlsculpt.core.tool.scale import KEPT, SCALE_MISMATCH, check_tool_scale, fit_tool_file, scene_tool_size


def test_a_tool_within_ten_times_of_the_scenes_tool_keeps_its_size():
    ref = scene_tool_size(1.0)
    assert ref == pytest.approx(0.6)
    for longest in (ref / SCALE_MISMATCH, 0.15, ref, 5.0, ref * SCALE_MISMATCH):
        assert check_tool_scale("t", longest, 1.0, 2.0) is KEPT


@pytest.mark.parametrize("longest, unit", [(127.0, 1.0), (0.01, 1.0), (1.0, 1000.0), (0.6, 0.01)])
def test_a_tool_more_than_ten_times_off_is_brought_to_the_scenes_tool_size_with_a_message(longest, unit):
    ref = scene_tool_size(unit)
    got = check_tool_scale("scan", longest, unit, 2.0 * unit)
    assert got.size == pytest.approx(ref)
    assert got.factor == pytest.approx(ref / longest)
    assert got.message.startswith(f"tool scan scaled by {ref / longest:.4g} to {ref:.4g} across: its file is "
                                  f"{longest:.4g} across, ")
    assert ("times larger" if longest > ref else "times smaller") in got.message


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_sizes_are_refused_with_what_was_given(bad):
    with pytest.raises(ValueError, match="longest must be a positive number"):
        check_tool_scale("t", bad, 1.0, 2.0)
    with pytest.raises(ValueError, match="unit must be a positive number"):
        scene_tool_size(bad)
    with pytest.raises(TypeError, match="got str"):
        check_tool_scale("t", "1", 1.0, 2.0)


def test_library_tools_are_never_checked_and_files_are(tmp_path):
    assert fit_tool_file("foot", 1.0, 2.0) is KEPT and fit_tool_file("sphere", 1000.0, 2000.0) is KEPT
    path = tmp_path / "scan_mm.ply"
    trimesh.creation.icosphere(subdivisions=2, radius=63.5).export(path)
    got = fit_tool_file(str(path), 1.0, 2.0)
    assert got.size == pytest.approx(0.6) and "its file is 127 across" in got.message
    assert scale.is_tool_file(str(path)) and not scale.is_tool_file("foot")


def test_target_extent_is_the_longest_box_side():
    v = np.array([[0, 0, 0], [2.0, 1.0, 0.5]])
    assert scale.target_extent(v) == 2.0
    with pytest.raises(ValueError, match=r"got shape \(0, 3\)"):
        scale.target_extent(np.zeros((0, 3)))
