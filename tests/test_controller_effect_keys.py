"""The controller's effect keys (app/controller/effect_keys.py): twist and bend held, undone, refused."""
import numpy as np
import pytest

from curlsculpt.app.controller import SculptController
from curlsculpt.core.scenes import press_stroke


def test_held_twist_turns_the_rod_ends_and_undo_puts_it_back():
    """T held for 60 ticks twists the rod about its long axis: the fastest
    points (the ends) turn 1.5 degrees a tick, so 90 degrees, opposite ways."""
    from curlsculpt.app.controller import EFFECT_TURN_PER_TICK
    from curlsculpt.core.geometry.mesh import closed_manifold_problems
    c = SculptController(target="rod")
    before_v, before_f = c.session.vertices.copy(), c.session.faces.copy()
    c.set_effect("twist", axis="auto", region="whole")
    c.effect_key(+1)
    for _ in range(60):
        r = c.tick()
        assert r.mesh_changed and r.stats.ms["effect"] >= 0
    c.effect_release()
    assert not c.tick().mesh_changed                   # released: nothing more happens
    v, f = c.session.vertices, c.session.faces
    assert len(f) > len(before_f)                      # stretched edges were split
    assert closed_manifold_problems(v, f) == []
    assert abs(c.drift_pct) < 0.05
    for end in (1.0, -1.0):
        tip = np.flatnonzero(np.isclose(before_v[:, 0], end) & (np.abs(before_v[:, 1]) > 1e-6))
        a0 = np.arctan2(before_v[tip, 2], before_v[tip, 1])
        a1 = np.arctan2(v[tip, 2], v[tip, 1])
        turn = np.angle(np.exp(1j * (a1 - a0)))
        np.testing.assert_allclose(np.abs(turn), 60 * EFFECT_TURN_PER_TICK, atol=1e-9)
        assert np.all(np.sign(turn) == np.sign(end))
    assert c.undo()
    np.testing.assert_array_equal(c.session.vertices, before_v)
    np.testing.assert_array_equal(c.session.faces, before_f)


def test_upper_half_bend_leaves_the_lower_half_and_a_later_press_replays_exactly():
    c = SculptController(target="rod")
    before = c.session.vertices.copy()
    c.set_effect("bend", axis="x", region="upper half")
    c.effect_key(-1)
    for _ in range(20):
        c.tick()
    c.effect_release()
    v = c.session.vertices[:len(before)]
    low = before[:, 0] < -0.2 - 1e-9                   # beyond the fade (a tenth of the length 2)
    np.testing.assert_array_equal(v[low], before[low])
    assert np.abs(v[before[:, 0] > 0.5] - before[before[:, 0] > 0.5]).max() > 0.01
    # the session goes on from the bent shape: a press replays exactly
    stroke = press_stroke(c.tool, c.R, 0.05, 16, xy=(0.6, 0.0))
    top = c.session.vertices[:, 2].max()
    for pose, engaged in stroke[1:]:
        c.session.step(pose.moved((0, 0, top)), engaged)
    s = c.session
    assert np.abs(s.vertices[: len(before)] - s.rest[: len(before)]).max() > 0.01   # the press moved it
    np.testing.assert_allclose(s.replay(s.rest[: len(before)]), s.vertices[: len(before)], atol=1e-12)


def test_bad_effect_choices_are_refused():
    import pytest
    c = SculptController(target="rod")
    for kw in ({"kind": "shear"}, {"axis": "w"}, {"region": "left"}):
        with pytest.raises(ValueError):
            c.set_effect(**kw)
    with pytest.raises(ValueError, match="direction"):
        c.effect_key(0)


def test_effect_presses_do_not_keep_old_sessions_alive_and_a_tap_adds_no_undo_step():
    """Regression (review): every T press starts a session, and the undo
    stack held each old one (3x the memory of the snapshots themselves)."""
    import gc
    import weakref
    c = SculptController(target="rod")
    first = weakref.ref(c.session)
    for _ in range(3):
        c.effect_key(+1)
        c.tick()
        c.effect_release()
    gc.collect()
    assert first() is None and len(c.undo_stack) == 3
    c.effect_key(+1)                                   # a tap: released before any tick
    c.effect_release()
    assert len(c.undo_stack) == 3
    shapes = []
    while c.undo():
        shapes.append(c.session.vertices.copy())
    assert len(shapes) == 3
    np.testing.assert_array_equal(shapes[-1], c.base[0])   # back to the rod as loaded


def test_effect_axis_of_the_applied_effect():
    c = SculptController(target="rod")
    assert c.effect_axis_name is None and c.effect_axis_line() is None
    c.set_effect("bend", axis="auto")
    c.effect_key(+1)
    pivot, axis, half = c.effect_axis_line()
    v = c.session.vertices
    assert c.effect_axis_name == "x"                                  # the rod lies along x
    np.testing.assert_array_equal(axis, [1.0, 0.0, 0.0])
    np.testing.assert_allclose(pivot, 0.5 * (v.min(axis=0) + v.max(axis=0)))
    assert half == pytest.approx(0.6 * np.linalg.norm(v.max(axis=0) - v.min(axis=0)))
    c.effect_release()
    assert c.effect_axis_name is None


def test_bend_crossings_are_resolved_when_the_effect_key_is_let_go():
    """A bend of a pressed slab left crossing pairs that nothing resolved (soak seed 11: 15, 43 and 80).
    Letting the key go hands the whole mesh to the backstop, whose job finds them; the status bar
    says it checks meanwhile.  Here the crossing is put in by hand before a short bend."""
    import time

    from curlsculpt.core.geometry.crossings import find_crossings
    c = SculptController()
    s = c.session
    top = np.flatnonzero(s.vertices[:, 2] == s.vertices[:, 2].max())
    i = int(top[len(top) // 2])
    v = s.vertices.copy()
    v[i, 2] = s.vertices[:, 2].min() - 0.08               # through the slab's bottom
    s.replace_mesh(v, s.faces.copy(), v)
    volume = c.volume
    c.set_effect("bend")
    c.effect_key(+1)
    for _ in range(3):
        c.tick()
    assert len(find_crossings(c.session_now.vertices, c.session_now.faces)) > 0
    c.effect_release()
    assert c.backstop_busy and c.backstop_status == "checking for crossings..."
    while c.backstop_busy:
        c.tick()
        time.sleep(0.01)
    s = c.session
    assert c.stroke_resolved > 0 and c.backstop_status is None
    assert len(find_crossings(s.vertices, s.faces)) == 0
    assert abs(c.volume - volume) <= 1e-3 * volume          # the bend's own drift, not the backstop's
    assert c.undo()                                        # the bend and its backstop are one step
    np.testing.assert_array_equal(c.session.vertices, v)
