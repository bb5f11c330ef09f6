"""The controller's field choice (app/controller/field_choice.py): R, falloff and the split length
of the sessions it makes."""
import pytest

from curlsculpt.app.controller import FieldSettings, SculptController
from curlsculpt.core.geometry.mesh import median_edge_length
from curlsculpt.core.scenes import press_stroke
from curlsculpt.core.tool.spec import make_tool

from controller_ticks import play_to_end as _play


def test_new_session_on_a_refined_print_keeps_the_split_length():
    """Regression: a tool change after a detailed print started a session whose
    split length came from the print's fine edges; the next touch split the
    slab around it into 550,000 triangles."""
    c = SculptController(settings=FieldSettings(band_detail=True, R=0.15, falloff="smooth", field="paper"))   # refines most
    loaded = median_edge_length(*c.base)
    assert c.session.remesher.base_length == loaded
    top = float(c.session.vertices[:, 2].max())
    stroke = press_stroke(c.tool, c.R, 0.1, 30)
    _play(c, [(p.moved((0.0, 0.0, top)), e) for p, e in stroke])
    assert median_edge_length(c.session.vertices, c.session.faces) < 0.8 * loaded   # refined
    c.set_tool(make_tool("sphere", size=0.4))                                        # a new session
    assert c.session.remesher.base_length == loaded
    tris = c.tris
    x = 0.6                                              # press beside the first print
    stroke = press_stroke(c.tool, c.R, 0.05, 20, xy=(x, 0.0))
    _play(c, [(p.moved((0.0, 0.0, top)), e) for p, e in stroke])
    assert c.tris < tris + 20000


def test_loading_another_target_takes_its_own_split_length():
    """Regression: a new target's session kept the previous target's base length."""
    from curlsculpt.core.geometry.shapes import earth_slab
    c = SculptController()
    v, f = earth_slab(20, size=2.0, thickness=0.5)
    assert median_edge_length(v, f) > 2 * c.base_length
    c.set_target((v, f))
    assert c.base_length == c.session.remesher.base_length == median_edge_length(v, f)


def test_falloff_names_are_the_engine_s():
    from curlsculpt.app.controller import FALLOFF_NAMES
    from curlsculpt.core.constants import FALLOFFS
    assert FALLOFF_NAMES == tuple(FALLOFFS)
    with pytest.raises(ValueError, match="falloff"):
        SculptController().set_falloff("no-such-falloff")


def test_an_R_that_cannot_work_is_refused_by_the_controller_with_the_reason_and_changes_nothing():
    """Regression: only the panel's slider refused such an R; the [ ] keys and scripts went through."""
    from curlsculpt.core.geometry.shapes import earth_slab
    c = SculptController()
    c.set_target(earth_slab(8))                      # edges of 0.25: R under 0.0625 holds single vertices
    session, R = c.session, c.R
    with pytest.raises(ValueError, match="under a quarter of the target's edge length"):
        c.set_R(0.05)
    assert c.R == R and c.session is session
    c.set_R(0.07)                                    # above a quarter of the edges: taken
    assert c.R == 0.07


def test_a_window_stroke_that_refines_without_end_is_ended_by_its_triangle_budget(monkeypatch):
    """Soak seed 11, stroke 21: a deep drag refined the slab from 68,816 to 344,468 triangles at the split
    budget every tick (ticks of 255-429 ms) until its backstop was given up.  The window's remesher bounds
    what one stroke adds (``constants.WINDOW_STROKE_TRIANGLES``); past it the stroke ends with the reason."""
    from curlsculpt.core import constants
    c = SculptController()
    assert c.session.remesher.stroke_triangles == constants.WINDOW_STROKE_TRIANGLES
    monkeypatch.setattr(constants, "WINDOW_STROKE_TRIANGLES", 500)    # the press below adds about 1,800
    c.set_R(0.11)                                          # a fresh session: its remesher takes the budget
    assert c.session.remesher.stroke_triangles == 500
    top = float(c.session.vertices[:, 2].max())
    start = c.tris
    stroke = press_stroke(c.tool, c.R, 0.15, 30)
    _play(c, [(p.moved((0.0, 0.0, top)), e) for p, e in stroke])
    assert c.reports.take() == ["Stroke stopped: it added 500 triangles, the most one stroke may add "
                                "(lift the tool and stroke again to go on)"]
    assert start + 500 <= c.tris <= start + 500 + 2 * constants.WINDOW_SPLIT_BUDGET
