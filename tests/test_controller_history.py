"""The controller's undo and redo (app/controller/history.py); the region undo's bit-for-bit tests
are in test_controller_region_undo.py."""
import numpy as np

from curlsculpt.app.controller import SculptController
from curlsculpt.core.scenes import press_stroke

from controller_ticks import play_to_end as _play


def test_undo_clears_a_stopped_stroke():
    c = SculptController()
    top = float(c.session.vertices[:, 2].max())
    _play(c, [(p.moved((0.0, 0.0, top)), e) for p, e in press_stroke(c.tool, c.R, 0.05, 10)])
    remesher = c.session.remesher
    remesher.stop_reason = c.session.stroke_stopped = "stroke stopped: the surface folds around the tool"
    assert c.undo()
    assert c.session.remesher is remesher and remesher.stop_reason is None and c.session.stroke_stopped is None


def test_redo_puts_back_what_undo_took_and_a_new_edit_drops_it():
    c = SculptController(target="rod")
    v0 = c.session.vertices.copy()
    c.effect_key(+1)
    for _ in range(20):
        c.tick()
    c.effect_release()
    v1, f1 = c.session.vertices.copy(), c.session.faces.copy()
    assert not c.redo() and c.undo()
    np.testing.assert_array_equal(c.session.vertices, v0)
    assert c.redo()
    np.testing.assert_array_equal(c.session.vertices, v1)
    np.testing.assert_array_equal(c.session.faces, f1)
    s = c.session
    np.testing.assert_array_equal(s.rest, s.vertices)            # a fresh session on the redone shape
    assert c.undo()                                                # and undo takes it away again
    np.testing.assert_array_equal(c.session.vertices, v0)
    c.effect_key(-1)
    c.tick()                                                       # a new edit
    c.effect_release()
    assert not c.redo_stack and not c.redo()


def test_moving_engaged_in_the_air_is_no_edit_and_keeps_redo():
    """Regression (review): the undo step, and the end of the redo history,
    came with the first engaged frame even when it touched nothing."""
    c = SculptController(target="rod")
    c.effect_key(+1)
    for _ in range(5):
        c.tick()
    c.effect_release()
    twisted = c.session.vertices.copy()
    assert c.undo() and len(c.redo_stack) == 1
    c.set_goal_position(c.pose.position + [0.0, 0.0, 0.3])          # up, clear of the rod
    for _ in range(40):
        c.tick()
    assert c.set_engaged(True)
    c.set_goal_position(c.pose.position + [0.2, 0.0, 0.0])
    moved = [c.tick() for _ in range(25)]
    assert any(r.stats is not None and r.stats.engaged for r in moved)
    assert not any(r.mesh_changed for r in moved)
    assert not c.undo_stack and len(c.redo_stack) == 1
    c.set_engaged(False)
    assert c.redo()
    np.testing.assert_array_equal(c.session.vertices, twisted)
