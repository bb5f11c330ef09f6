"""The controller's print demos (app/controller/print_demos.py): the footprint and handprint presses at the tool."""
import numpy as np
import pytest

from curlsculpt.app.controller import FieldSettings, SculptController
from curlsculpt.core.tool.spec import make_tool

from controller_ticks import play_to_end as _play, tick_until_done as _finish


def test_print_tool_keeps_a_tool_of_the_scene_s_kind():
    import dataclasses
    c = SculptController()
    assert (c.print_tool("footprint"), c.print_tool("handprint")) == ("foot_left", "hand")
    c.tool = dataclasses.replace(c.tool, name="foot_right")         # only its name is read
    assert (c.print_tool("footprint"), c.print_tool("handprint")) == ("foot_right", "hand")


def test_start_print_plays_the_scene_s_press_and_a_second_starts_clear_of_the_first():
    from curlsculpt.core.scenes import FOOTPRINT, highest_under
    c = SculptController(settings=FieldSettings(R=0.12))      # not the demo's R: it must be put back
    assert not c.band_detail and FOOTPRINT["R"] != 0.12
    assert c.start_print("footprint") == FOOTPRINT["depth"]
    assert c.playing and c.band_detail and c.session.remesher.band_detail
    assert (c.R, c.falloff) == (FOOTPRINT["R"], FOOTPRINT["falloff"])
    assert c.field_choice.mode == c.session.mode == FOOTPRINT["mode"] == "paper"   # the scene's mode, not carve
    x, y, top = c.press_site()
    _finish(c)
    assert not c.playing and not c.engaged and len(c.undo_stack) == 1
    assert (c.R, c.falloff, c.band_detail) == (0.12, "paper", False)     # the demo's settings put back
    assert c.field_choice.mode == c.session.mode == "carve"               # and the window's mode
    assert c.session.vertices[:, 2].min() < -0.05                     # a print below the top
    assert c.pose.position[2] + c.tool.lowest > 0                     # lifted clear again
    # the print raised a rim: the lever band's is low and wide, beside the tool's reach
    assert highest_under(c.session.vertices, x, y, c.tool.sdf.bounding_radius + c.band_max) > top
    highest = highest_under(c.session.vertices, x, y, c.tool.sdf.bounding_radius)   # under the tool
    assert c.pose.position[2] + c.tool.lowest > top + 1.5 * c.tool.sdf.bounding_radius   # risen clear: the print shows
    c.start_print("footprint")
    assert c.goal.position[2] + c.tool.lowest == pytest.approx(highest + 1.05 * c.R)   # clear of the first
    c.stop_stroke()                                                   # Esc: settings back at once
    assert (c.R, c.falloff, c.band_detail) == (0.12, "paper", False) and not c.playing
    assert c.session.mode == "carve"


def test_second_footprint_at_the_same_spot_starts_clear_of_the_first():
    """Regression: the second press began with the first print's rim inside the tool (found in the
    window; the window's demo is the controller's ``start_print``, test_gui.py plays one there)."""
    c = SculptController(make_tool("sphere"))
    tris = []
    for _ in range(2):
        c.start_print("footprint")
        _finish(c)
        tris.append(c.tris)
    assert len(c.undo_stack) == 2
    assert tris[1] < 2 * tris[0]
    assert abs(c.drift_pct) < 0.05


def test_start_print_leaves_fine_detail_off_without_remeshing():
    c = SculptController(settings=FieldSettings(remesh=False))
    c.start_print("handprint")
    assert not c.band_detail and c.session.remesher is None and c.playing


def test_a_demo_keeps_the_tool_s_orientation():
    """Regression: the footprint demo turned a user's 60 degree yaw back to 0."""
    from curlsculpt.core.flow.motion import Pose, rotation_matrix
    c = SculptController()
    turned = rotation_matrix((0.0, 0.0, 1.0), np.radians(60.0))
    c.pose = c.goal = Pose(c.pose.position, turned)
    c.session.pose = c.pose
    c.start_print("footprint")
    rotations = [p.rotation for p, _ in c.playback.stroke]
    assert all(np.array_equal(r, turned) for r in rotations)
    _finish(c)
    np.testing.assert_array_equal(c.pose.rotation, turned)


def test_a_demo_on_a_coarse_target_plays_with_its_own_R_and_puts_the_users_back():
    """Regression: the R check refused the footprint's R 0.15 on a target whose edges are over 0.6."""
    from curlsculpt.core.geometry.shapes import earth_slab
    c = SculptController()
    c.set_target(earth_slab(3))                      # edges of about 0.67
    c.set_field(0.2, "paper")                        # a quarter of the edges or more: accepted
    c.start_print("footprint")
    assert c.playing and c.R == pytest.approx(0.15)
    c.stop_stroke()                                  # Esc: the demo's settings go back
    assert c.R == pytest.approx(0.2) and c.falloff == "paper"


def test_a_foot_tilted_back_prints_deeper_at_the_heel_than_at_the_toes():
    from curlsculpt.core.flow.motion import Pose, rotation_matrix
    tool = make_tool("foot_left", max_band=0.2)
    c = SculptController(tool)
    for _ in range(4):                                   # tilt back: the heel (-y) goes down
        c.key_down("tilt_back")
        c.tick()
        c.key_up("tilt_back")
    rot = c.pose.rotation
    tilt = np.degrees(np.arccos(rot[2, 2]))
    assert 3.0 < tilt < 30.0
    np.testing.assert_allclose(rot, rotation_matrix(c.view_right, np.radians(tilt)), atol=1e-9)
    top = float(c.session.vertices[:, 2].max())
    lowest = float((tool.vertices @ rot.T)[:, 2].min())
    zs = np.linspace(top + 1.05 * c.R - lowest, top - 0.06 - lowest, 25)
    stroke = [(Pose([0.0, 0.0, z], rot), True) for z in zs] + [(Pose([0.0, 0.0, zs[0]], rot), False)]
    _play(c, stroke)
    v = c.session.vertices
    near = (np.abs(v[:, 0]) < 0.1) & (v[:, 2] > top - 0.2)        # the print, not the slab's walls
    heel = v[near & (v[:, 1] < -0.25) & (v[:, 1] > -0.45), 2].min()
    toes = v[near & (v[:, 1] > 0.25) & (v[:, 1] < 0.45), 2].min()
    assert top - heel > 0.03 and heel < toes - 0.02
