"""Region undo (SculptController.undo / redo): a stroke's rows, not the whole mesh, put back bit for bit.

Part of the tests of the controller's history (app/controller/history.py; test_controller_history.py
has the rest).
"""
import numpy as np

from curlsculpt.app.controller import FieldSettings, SculptController
from curlsculpt.core.scenes import press_stroke

from controller_ticks import tick_until_done as _finish


def _state(c):
    s = c.session
    recs = [tuple(a.copy() for a in rec.arrays()) for rec in s.recordings]
    return s.vertices.copy(), s.faces.copy(), s.rest.copy(), recs, list(s._timeline), s.volume


def _same(a, b):
    for x, y in zip(a[:3], b[:3]):
        if x.shape != y.shape or not np.array_equal(x, y):
            return False
    if a[4] != b[4] or len(a[3]) != len(b[3]):
        return False
    for ra, rb in zip(a[3], b[3]):
        if not all(np.array_equal(p, q) for p, q in zip(ra, rb)):
            return False
    return abs(a[5] - b[5]) <= 1e-12 * abs(b[5])


def test_undo_then_redo_of_remeshed_strokes_gives_the_arrays_back_exactly():
    """Two presses with remeshing (splits, flips, collapses renumber rows): undo puts back the
    arrays before each, bit for bit, and redo those after, with the recording as it was; each
    undo step keeps only the stroke's region."""
    c = SculptController(target="slab", settings=FieldSettings(R=0.1))
    s = c.session
    top = float(s.vertices[:, 2].max())
    states = [_state(c)]
    for x in (0.0, 0.45):
        stroke = press_stroke(c.tool, c.R, 0.08, 16, xy=(x, 0.0))
        c.play_stroke([(p.moved((0.0, 0.0, top)), e) for p, e in stroke])
        _finish(c)
        states.append(_state(c))
    assert c.session is s and len(c.undo_stack) == 2
    assert len(states[1][1]) > len(states[0][1]) and len(states[2][1]) > len(states[1][1])   # remeshed
    full = sum(a.nbytes for a in states[0][:3])
    assert c.undo() and _same(_state(c), states[1])
    assert all(snap.vertices is None and snap.edit.nbytes < 0.5 * full for snap in c.redo_stack)
    assert c.undo() and _same(_state(c), states[0])
    assert c.redo() and _same(_state(c), states[1])
    assert c.redo() and _same(_state(c), states[2])
    assert c.session is s                                        # one session throughout
    assert c.undo() and c.undo() and _same(_state(c), states[0])
    # and a stroke after the undo replays from the shape as it was
    stroke = press_stroke(c.tool, c.R, 0.08, 16, xy=(0.0, 0.0))
    c.play_stroke([(p.moved((0.0, 0.0, top)), e) for p, e in stroke])
    _finish(c)
    assert _same(_state(c), states[1]) and not c.redo_stack


def test_undo_after_a_field_change_starts_a_session_on_the_shape_before():
    c = SculptController(target="slab")
    v0, f0 = c.session.vertices.copy(), c.session.faces.copy()
    top = float(v0[:, 2].max())
    stroke = press_stroke(c.tool, c.R, 0.06, 12)
    c.play_stroke([(p.moved((0.0, 0.0, top)), e) for p, e in stroke])
    _finish(c)
    after = c.session.vertices.copy(), c.session.faces.copy()
    c.set_R(0.12)                                                # a fresh session on the printed shape
    assert c.undo()
    assert np.array_equal(c.session.vertices, v0) and np.array_equal(c.session.faces, f0)
    np.testing.assert_array_equal(c.session.rest, c.session.vertices)
    assert c.redo()
    assert np.array_equal(c.session.vertices, after[0]) and np.array_equal(c.session.faces, after[1])
    assert c.undo() and np.array_equal(c.session.vertices, v0)
