"""The controller's undo and redo (app/controller/history.py); the region undo's bit-for-bit tests
are in test_controller_region_undo.py."""
import time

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


def _press_ticks(c, frames=20, depth=0.05):
    """Play a press of ``frames`` frames on ``c`` and tick on until its backstop is done; the sessions seen
    after each tick, with whether a stroke was open in each."""
    top = float(c.session.vertices[:, 2].max())
    c.play_stroke([(p.moved((0.0, 0.0, top)), e) for p, e in press_stroke(c.tool, c.R, depth, frames)])
    seen = []
    for _ in range(3000):
        c.tick()
        seen.append((c.session_now, c.session_now.stroke_open))
        if not c.playing and not c.backstop_busy:
            break
        if not c.playing:
            time.sleep(0.01)                  # the stroke's region is checked on a thread
    return seen


def test_a_long_recording_is_rebased_on_the_shape_once_its_stroke_ended():
    """Soak seed 1, stroke 42: a tick of 615 ms, 511 of them the replay of new vertices through the
    session's recording (every frame whose band reaches them grows it).  Past ``replay_history_frames``
    the controller starts a fresh session on the shape once the stroke is over: the same shape to the
    bit, rest positions where the vertices are, no frame recorded, and undo and redo as before."""
    plain, folding = SculptController(), SculptController()
    plain.replay_history_frames = None
    folding.replay_history_frames = 8
    v0, f0 = folding.session.vertices.copy(), folding.session.faces.copy()
    _press_ticks(plain)
    seen = _press_ticks(folding)
    assert plain.history_rebases == 0 and plain.session.recorded_frames > 8
    assert folding.history_rebases == 1
    changes = [k for k in range(1, len(seen)) if seen[k][0] is not seen[k - 1][0]]
    assert len(changes) == 1 and not seen[changes[0] - 1][1]       # only once the stroke had ended
    s = folding.session
    assert s.recorded_frames == 0 and not s.backstop_due
    np.testing.assert_array_equal(s.rest, s.vertices)
    np.testing.assert_array_equal(s.vertices, plain.session.vertices)
    np.testing.assert_array_equal(s.faces, plain.session.faces)
    assert s.R == plain.session.R and s.field == plain.session.field and s.mode == plain.session.mode
    assert folding.undo()
    np.testing.assert_array_equal(folding.session.vertices, v0)
    np.testing.assert_array_equal(folding.session.faces, f0)
    assert folding.redo()
    np.testing.assert_array_equal(folding.session.vertices, plain.session.vertices)
    # Another stroke on the rebased shape goes on as on any fresh session; a short one is not rebased.
    _press_ticks(folding, frames=6, depth=0.02)
    assert folding.history_rebases == 1 and 0 < folding.session.recorded_frames < 8
