"""The controller's limit notices (app/controller/limit_notices.py): a stopped stroke, drift, each said once."""

from curlsculpt.app.controller import SculptController


def test_a_stroke_the_engine_stops_lifts_the_tool_and_says_why():
    """Regression: remeshing used to switch itself off for the session; now
    the stroke ends (the tool lifts) with a message and the next one remeshes."""
    c = SculptController()
    c.session.remesher.max_triangles = len(c.session.faces)      # the first split reaches the cap
    top = float(c.session.vertices[:, 2].max())
    c.goal = c.pose = c.pose.moved((0.0, 0.0, top + c.R - c.pose.position[2] - c.tool.lowest))
    c.session.pose = c.pose
    assert c.set_engaged(True)
    c.key_down("down")
    for _ in range(200):
        c.tick()
        if not c.engaged:
            break
    c.key_up("down")
    assert not c.engaged
    notices = c.limit_notices()
    assert any(n.startswith("Stroke stopped") and "triangles reached" in n for n in notices)
    assert c.limit_notices() == []
    assert c.session.remesher.stop_reason is not None       # until the next stroke begins


def test_limit_notices_report_each_limit_once():
    c = SculptController()
    assert c.limit_notices() == []
    c.reports.stop_notice = "stroke stopped: 2,000,000 triangles reached"
    notices = c.limit_notices()
    assert notices == ["Stroke stopped: 2,000,000 triangles reached"]
    assert c.limit_notices() == []


def test_drift_past_half_a_percent_with_remeshing_off_is_reported_once():
    from curlsculpt.app.controller import DRIFT_WARNING_PCT
    c = SculptController()
    mesh = c.session.mesh
    start = mesh.volume
    mesh.volume = start * (1 + 2 * DRIFT_WARNING_PCT / 100)       # remeshing on: drift is not the warning's business
    assert c.limit_notices() == []
    c.set_remesh(False)
    mesh = c.session.mesh
    mesh.volume = start * (1 - 2 * DRIFT_WARNING_PCT / 100)
    (notice,) = c.limit_notices()
    assert "-1.00 %" in notice and "remeshing off" in notice
    assert c.limit_notices() == []                                  # once, while it stays past the bound
    mesh.volume = start
    assert c.limit_notices() == []
    mesh.volume = start * (1 + 2 * DRIFT_WARNING_PCT / 100)
    assert len(c.limit_notices()) == 1                              # again, once it is passed again
