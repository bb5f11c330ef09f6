"""The panel shows the scene's lengths with their scale and refuses an R that cannot work (issue 14)."""
import numpy as np
import pytest
import trimesh

from curlsculpt.app.panel import R_EDGE_FRACTION, R_refusal
from curlsculpt.core.geometry.io import save_mesh
from curlsculpt.core.geometry.shapes import earth_slab
from curlsculpt.core.tool.spec import make_tool


def _refusals(window, monkeypatch):
    said = []
    monkeypatch.setattr(window, "_error", lambda title, text: said.append((title, text)))
    return said


def _slide_to(window, R):
    lo, _, step = window.controller.R_range
    window.panel.r_slider.setValue(round((R - lo) / step))     # as a click on the groove does


def test_the_panel_states_the_lengths_in_scene_units_with_the_targets_size(window, tmp_path):
    text = window.panel.scale_label.text()
    assert "scene units" in text and "2.87 across" in text and "defaults scaled" not in text
    v, f = earth_slab()
    path = tmp_path / "slab_mm.ply"
    save_mesh(path, v * 1e-3, f)
    assert window.load_target_file(str(path))
    text = window.panel.scale_label.text()
    assert "0.00287 across" in text and "defaults scaled by 0.001" in text
    assert f"{window.controller.base_length:.3g}" in text


def test_an_R_under_the_tools_grid_spacing_is_refused_with_the_reason(window, monkeypatch):
    c = window.controller
    c.set_tool(make_tool("sphere", size=1.0, max_band=0.2))         # grid spacing 1/16
    window._sync_widgets()
    said = _refusals(window, monkeypatch)
    R = c.R
    _slide_to(window, 0.04)
    assert c.R == R and window.panel.slider_R() == pytest.approx(R)  # unchanged, and shown so
    assert len(said) == 1 and "grid spacing (0.0625" in said[0][1]
    _slide_to(window, 0.08)                                          # above the spacing: still editable
    assert c.R == pytest.approx(0.08) and len(said) == 1


def test_an_R_far_under_the_targets_edges_is_refused_with_the_reason(window, monkeypatch, tmp_path):
    m = trimesh.creation.icosphere(subdivisions=1, radius=1.0)      # edges about 0.6
    path = tmp_path / "coarse.ply"
    save_mesh(path, m.vertices, m.faces)
    assert window.load_target_file(str(path))
    c = window.controller
    edge = c.base_length
    said = _refusals(window, monkeypatch)
    R = c.R
    low = c.R_range[0]
    assert low < R_EDGE_FRACTION * edge
    _slide_to(window, low)
    assert c.R == R and len(said) == 1
    assert "quarter of the target's edge length" in said[0][1] and f"{edge:.3g}" in said[0][1]
    assert R_refusal(c, R_EDGE_FRACTION * edge * 1.01) is None


def test_the_refusals_follow_the_scene_not_fixed_numbers(window):
    c = window.controller
    spacing = float(c.tool.sdf.spacing)
    assert R_refusal(c, 0.99 * spacing) is not None and R_refusal(c, max(spacing, 0.25 * c.base_length)) is None
    assert np.isfinite(c.base_length)


def test_the_size_field_shows_the_tools_size_and_rebuilds_it_at_a_new_one(window, qtbot):
    from curlsculpt.core.tool.spec import tool_size
    c, spin = window.controller, window.panel.size_spin
    assert spin.value() == pytest.approx(tool_size(c.tool), abs=1e-4) and spin.isEnabled()
    spin.setValue(0.2)
    spin.editingFinished.emit()                                 # the sphere rebuilds at once
    assert c.tool.name == "sphere" and c.tool.sdf.radius == pytest.approx(0.2)
    window.choose_tool("foot_left")
    qtbot.waitUntil(lambda: window._job is None and c.tool.name == "foot_left", timeout=120_000)
    assert spin.value() == pytest.approx(0.8, abs=1e-3)         # the library size, longest side
    spin.setValue(1.2)        # larger, not smaller: the grid's band is R's widest, so a small tool's grid costs more
    spin.editingFinished.emit()                                 # a mesh tool: built on the worker thread
    qtbot.waitUntil(lambda: window._job is None and tool_size(c.tool) == pytest.approx(1.2, rel=1e-6),
                    timeout=120_000)
    assert c.tool.name == "foot_left" and spin.value() == pytest.approx(1.2, abs=1e-4)
