"""The crossing backstop (core/sculpt/backstop.py) and its hooks in the session."""
import time

import igl.predicates
import numpy as np
import pytest
from backstop_passes import first_pass_misses, two_spikes

from curlsculpt.core import constants
from curlsculpt.core.flow.motion import Pose
from curlsculpt.core.geometry.crossings import find_crossings
from curlsculpt.core.geometry.mesh import closed_manifold_problems, signed_volume
from curlsculpt.core.geometry.shapes import box_grid, earth_slab, icosphere_target
from curlsculpt.core.geometry.validate import diagnose
from curlsculpt.core.sculpt import backstop
from curlsculpt.core.sculpt.backstop import resolve_crossings
from curlsculpt.core.sculpt.session import SculptSession
from curlsculpt.core.tool.sdf import SphereSDF


def _pushed_slab(depth=0.2, at=(0.05, 0.03)):
    """A box 2 x 2 x 0.5 (top at z = 0, bottom at z = -0.5), every side an even grid of squares 0.125
    wide, with the top vertex nearest ``at`` pushed down to z = -depth - 0.5, through the bottom."""
    V, F = box_grid((2.0, 2.0, 0.5), (16, 16, 4))
    V = V - [0.0, 0.0, 0.25]
    i = int(np.argmin(np.linalg.norm(V - [at[0], at[1], 0.0], axis=1)))
    V[i, 2] = -0.5 - depth
    return V, F, i


def _igl_pairs(V, F):
    return len(igl.predicates.find_self_intersections(V, F)[1])


def _canonical(T):
    """Face rows rotated so that the smallest id comes first (the orientation kept)."""
    r = np.argmin(T, axis=1)
    return np.take_along_axis(T, (r[:, None] + np.arange(3)) % 3, axis=1)


def _assert_clean(V, F):
    assert len(find_crossings(V, F)) == 0
    assert _igl_pairs(V, F) == 0
    assert closed_manifold_problems(V, F) == []
    assert [p.kind for p in diagnose(V, F) if p.fatal] == []
    assert backstop._pinches(F, len(V), np.ones(len(V), bool)).size == 0


def test_a_vertex_pushed_through_the_opposite_sheet_is_resolved_exactly():
    V, F, i = _pushed_slab()
    pairs = find_crossings(V, F)
    assert len(pairs) > 0 and _igl_pairs(V, F) == len(pairs)
    r = resolve_crossings(V, F, pairs)
    assert r.ok and r.manifold and r.message == ""
    assert r.resolved == r.pairs_before == len(pairs) and r.pairs_after == 0
    assert not r.whole_mesh and r.region_faces < len(F) // 4          # local
    _assert_clean(r.vertices, r.faces)
    before, after = signed_volume(V, F), signed_volume(r.vertices, r.faces)
    assert abs(after - before) <= 1e-9 * abs(before)
    assert abs(r.volume_after - r.volume_before) <= 1e-12 * abs(r.volume_before)
    # The pushed vertex's tip, inside out below the bottom, is gone: no vertex below it any more.
    assert r.vertices[:, 2].min() >= -0.5
    assert r.offset != 0.0                                            # the volume was put back


def test_only_the_region_changes():
    V, F, i = _pushed_slab()
    r = resolve_crossings(V, F, find_crossings(V, F))
    kept = r.source >= 0
    assert np.array_equal(r.vertices[kept], V[r.source[kept]])         # kept vertices: the input's, to the bit
    # The faces away from the pushed vertex's column are still there, and only faces near it changed.
    P = V[F]
    far = np.linalg.norm(P[:, :, :2] - V[i, :2], axis=2).min(axis=1) > 0.5
    assert far.sum() > len(F) // 2
    mapped = np.where((r.source[r.faces] >= 0).all(axis=1)[:, None], r.source[r.faces], -1)
    out = {tuple(t) for t in _canonical(mapped)}
    assert all(tuple(t) in out for t in _canonical(F[far]))
    changed = r.faces[r.changed_faces]
    assert len(changed) and np.linalg.norm(r.vertices[changed][:, :, :2] - V[i, :2], axis=2).min(axis=1).max() <= 0.5
    # The faces outside the region are the input's, in their order, first.
    n_same = len(F) - r.region_faces
    assert np.array_equal(r.source[r.faces[:n_same]], F[~backstop._grow(F, _seed(F, find_crossings(V, F)),
                                                                         backstop.BACKSTOP_RINGS, len(V))])


def _seed(F, pairs):
    seed = np.zeros(len(F), bool)
    seed[pairs.ravel()] = True
    return seed


def test_two_overlapping_spheres_become_one_closed_surface():
    a, fa = icosphere_target(radius=0.5, frequency=6)
    b = a + [0.6, 0.1, 0.05]
    V = np.concatenate([a, b])
    F = np.concatenate([fa, fa + len(a)])
    pairs = find_crossings(V, F)
    assert len(pairs) > 0
    r = resolve_crossings(V, F, pairs)
    assert r.ok, r.message
    _assert_clean(r.vertices, r.faces)
    assert abs(signed_volume(r.vertices, r.faces) - signed_volume(V, F)) <= 1e-9 * signed_volume(V, F)
    assert not [p for p in diagnose(r.vertices, r.faces) if p.kind == "components"]     # one part now


def test_the_whole_mesh_self_union_is_the_last_resort(monkeypatch):
    V, F, _ = _pushed_slab()
    monkeypatch.setattr(backstop, "_local_union", lambda V, F, region: (None, "forced"))
    r = resolve_crossings(V, F, find_crossings(V, F), tries=1)
    assert r.whole_mesh and r.ok, r.message
    _assert_clean(r.vertices, r.faces)
    assert abs(signed_volume(r.vertices, r.faces) - signed_volume(V, F)) <= 1e-9 * signed_volume(V, F)


def test_no_pairs_return_the_mesh_unchanged():
    V, F = earth_slab(n=8)
    for empty in (np.empty((0, 2), np.int64), [], np.empty(0, np.int64)):
        r = resolve_crossings(V, F, empty)
        assert np.array_equal(r.vertices, V) and np.array_equal(r.faces, F)
        assert np.array_equal(r.source, np.arange(len(V))) and len(r.changed_faces) == 0
        assert r.resolved == r.pairs_before == 0 and r.ok and not r.changed


@pytest.mark.parametrize("args, match", [
    ((np.zeros((4, 2)), [[0, 1, 2]], []), r"vertices must be an \(n, 3\).*got shape \(4, 2\)"),
    ((np.full((3, 3), np.nan), [[0, 1, 2]], []), "vertices must be finite, got 3 of 3"),
    ((np.eye(3), [[0, 1, 3]], []), "faces must index the 3 vertices, got ids from 0 to 3"),
    ((np.eye(3), np.zeros((0, 3), int), []), r"faces must be a non-empty \(m, 3\).*got shape \(0, 3\)"),
    ((np.eye(3), [[0.0, 1.0, 2.0]], []), "faces must be .* dtype float64"),
    ((np.eye(3), [[0, 1, 2]], [[0, 1, 2]]), r"pairs must be a \(p, 2\).*got shape \(1, 3\)"),
    ((np.eye(3), [[0, 1, 2]], [[0, 5]]), r"pairs must hold face ids in \[0, 1\), got ids from 0 to 5"),
])
def test_bad_input_raises_value_error_saying_what_it_got(args, match):
    with pytest.raises(ValueError, match=match):
        resolve_crossings(*args)


def test_bad_parameters_raise_value_error():
    V, F, _ = _pushed_slab()
    pairs = find_crossings(V, F)
    for kw, match in (({"rings": 0}, "rings must be an integer >= 1, got 0"),
                      ({"tries": 1.5}, "tries must be an integer >= 1, got 1.5"),
                      ({"sliver_ratio": 0.7}, r"sliver_ratio must be a number in \[0, 0.5\), got 0.7"),
                      ({"volume": np.inf}, "volume must be a finite number or None, got inf"),
                      ({"origin": [0, 0]}, r"origin must be a finite \(3,\) point")):
        with pytest.raises(ValueError, match=match):
            resolve_crossings(V, F, pairs, **kw)


# ----------------------------------------------------------------------------- the session
R = 0.1
THICKNESS = 0.25


def _pressed_session(frames=8, depth=0.1, **kw):
    """A 0.3 sphere pressed ``depth`` into a small slab, still engaged at the bottom."""
    V, F = earth_slab(n=24, size=2.0, thickness=THICKNESS)
    start = 0.3 + 1.05 * R
    s = SculptSession(V, F, SphereSDF(0.3), Pose([0.0, 0.0, start]), R=R, **kw)
    for z in np.linspace(start, 0.3 - depth, frames + 1)[1:]:
        s.step(Pose([0.0, 0.0, z]), engaged=True)
    return s


def _push_through(s):
    """Push the print's lowest vertex down through the slab's bottom (its rest left as it was)."""
    top = np.flatnonzero(s.rest[:, 2] == s.rest[:, 2].max())
    i = int(top[np.argmin(s.vertices[top, 2])])
    s.mesh.vertices[i, 2] = s.rest[:, 2].min() - 0.08
    s.mesh.refresh_volume(np.array([i]))
    pairs = find_crossings(s.vertices, s.faces)
    assert len(pairs) > 0
    return i, pairs


def _assert_exact_rest(s, tolerance=1e-12):
    """Every vertex the backstop made or moved replays to where it is; the others keep their rest."""
    made = np.flatnonzero(s.last_backstop.source < 0)
    assert len(made) > 0
    miss = np.linalg.norm(s.replay(s.rest[made]) - s.vertices[made], axis=1)
    assert miss.max() <= tolerance * max(1.0, float(np.abs(s.vertices).max()))


def test_session_resolve_keeps_the_volume_and_gives_exact_rest_positions():
    s = _pressed_session()
    size = float(np.ptp(s.vertices, axis=0).max())
    off_before = len(s.off_surface())
    _, pairs = _push_through(s)
    rest_before = {tuple(v): tuple(r) for v, r in zip(s.vertices, s.rest)}
    frames, volume = s.recorded_frames, s.volume
    assert s.resolve(pairs) == len(pairs) and s.crossings_resolved == len(pairs)
    _assert_clean(s.vertices, s.faces)
    assert abs(s.volume - volume) <= 1e-9 * abs(volume)
    assert s.recorded_frames == frames                             # the recording is not touched
    _assert_exact_rest(s)
    kept = np.flatnonzero(s.last_backstop.source >= 0)
    assert all(rest_before[tuple(s.vertices[k])] == tuple(s.rest[k]) for k in kept)
    # The pushed vertex (its rest did not replay to it) is gone; nothing new is off the surface.
    assert len(s.off_surface(constants.OFF_SURFACE_TOLERANCE * size)) <= off_before


def test_unreplay_inverts_replay():
    s = _pressed_session()
    moved = np.flatnonzero(np.linalg.norm(s.vertices - s.rest, axis=1) > 1e-4)
    assert len(moved) > 50
    rest = s.unreplay(s.vertices[moved])
    assert np.abs(s.replay(rest) - s.vertices[moved]).max() <= 1e-13
    assert np.abs(rest - s.rest[moved]).max() <= 1e-9


def test_unreplay_inverts_replay_with_two_tools():
    """Several tools: the runs of the recording are walked backwards, last first."""
    V, F = earth_slab(n=24, size=2.0, thickness=THICKNESS)
    start = 0.3 + 1.05 * R
    s = SculptSession(V, F, SphereSDF(0.3), Pose([-0.45, 0.0, start]), R=R)
    s.add_tool(SphereSDF(0.3), Pose([0.45, 0.0, start]))
    for z in np.linspace(start, 0.22, 5)[1:]:
        s.step_tools([Pose([-0.45, 0.0, z]), Pose([0.45, 0.0, z + 0.02])], [True, True])
    moved = np.flatnonzero(np.linalg.norm(s.vertices - s.rest, axis=1) > 1e-4)
    assert (s.vertices[moved, 0] < 0).any() and (s.vertices[moved, 0] > 0).any()
    rest = s.unreplay(s.vertices[moved])
    assert np.abs(s.replay(rest) - s.vertices[moved]).max() <= 1e-13


def test_a_stroke_ends_with_its_crossings_resolved():
    s = _pressed_session()
    _push_through(s)
    st = s.step(Pose([0.0, 0.0, 1.0]), engaged=False)             # the first lifted frame ends the stroke
    assert st.crossings_resolved > 0 and "backstop" in st.ms
    _assert_clean(s.vertices, s.faces)
    _assert_exact_rest(s)
    assert s.step(Pose([0.0, 0.0, 1.1]), engaged=False).crossings_resolved == 0   # once only


@pytest.mark.parametrize("rechecks", [constants.BACKSTOP_RECHECKS, 0])
def test_a_stroke_end_backstop_that_leaves_pairs_is_checked_again_and_run_again(monkeypatch, rechecks):
    """Soak seed 11, stroke 44: a stroke-end backstop left 11 pairs it did not count, there until a later
    stroke's region covered them.  The session checks again what a backstop changed and resolves what is
    left.  The first pass here resolves one spike and leaves the other where it was (as if out of its
    reach); with no recheck (the control) that spike's pairs stay."""
    import curlsculpt.core.sculpt.session as session_module
    monkeypatch.setattr(constants, "BACKSTOP_RECHECKS", rechecks)
    s = _pressed_session()
    _, b, b_before = two_spikes(s)
    pushed_b = s.vertices[b].copy()
    calls = []
    monkeypatch.setattr(session_module, "resolve_crossings",
                        first_pass_misses(session_module.resolve_crossings, b, b_before, calls))
    s.step(Pose([0.0, 0.0, 1.0]), engaged=False)          # the stroke's end
    left = find_crossings(s.vertices, s.faces)
    if rechecks:
        assert len(calls) == 2 and len(left) == 0
        _assert_clean(s.vertices, s.faces)
        _assert_exact_rest(s)
    else:
        assert len(calls) == 1 and len(left) > 0
        (k,) = np.flatnonzero((s.vertices == pushed_b).all(axis=1))
        assert (s.faces[left] == k).any(axis=(1, 2)).all()           # every pair left is b's spike's


def test_a_session_with_the_backstop_off_leaves_them():
    s = _pressed_session()
    s.backstop = False
    _, pairs = _push_through(s)
    assert s.step(Pose([0.0, 0.0, 1.0]), engaged=False).crossings_resolved == 0
    assert len(find_crossings(s.vertices, s.faces)) == len(pairs)


def test_a_checked_frame_resolves_what_it_finds():
    """With check_crossings, the frame that made the crossings (here a remesher that pushes a vertex) resolves them."""
    def pushing_remesher(session, moved):
        if session.frame == 4:
            _push_through(session)
        return 0, 0, 0.0, 0.0
    s = _pressed_session(frames=4, check_crossings=True, remesher=pushing_remesher)
    st = s.step(Pose([0.0, 0.0, 0.3 - 0.11]), engaged=True)
    assert st.crossings > 0 and st.crossings_resolved == st.crossings
    _assert_clean(s.vertices, s.faces)
    _assert_exact_rest(s)


def test_undo_after_a_resolved_stroke_restores_the_snapshot():
    """Undo cuts the recording back and puts the snapshot's arrays back (app/controller.py): the backstop
    never touches the recording, so replaying the snapshot's rest positions gives its vertices again."""
    s = _pressed_session(frames=4)
    snap = (s.vertices.copy(), s.faces.copy(), s.rest.copy(), s.recorded_frames)
    for z in (0.17, 0.16):
        s.step(Pose([0.0, 0.0, z]), engaged=True)
    _push_through(s)
    assert s.step(Pose([0.0, 0.0, 1.0]), engaged=False).crossings_resolved > 0
    s.truncate_recording(snap[3])
    s.replace_mesh(snap[0].copy(), snap[1].copy(), snap[2].copy())
    moved = np.flatnonzero(np.linalg.norm(snap[0] - snap[2], axis=1) > 1e-4)
    assert np.abs(s.replay(s.rest[moved]) - s.vertices[moved]).max() <= 1e-13


# ----------------------------------------------------------------------------- the app
def _controller_pressed(depth, frames):
    """A controller on the default slab, its tool pressed ``depth`` in ``frames`` frames, still engaged at the
    bottom; and the stroke it played."""
    from curlsculpt.app.controller import SculptController
    from curlsculpt.core.scenes import press_stroke
    c = SculptController()
    top = float(c.session.vertices[:, 2].max())
    stroke = [(p.moved((0, 0, top)), e) for p, e in press_stroke(c.tool, c.R, depth, frames, lift=False)]
    c.play_stroke(stroke)
    while c.playing:
        c.tick()
    return c, stroke


def test_the_controller_counts_what_a_lift_resolved_and_redraws_it():
    """The first lifted frame after a stroke starts the check of its region on a thread, and the lifted
    frames go on beside it; the pairs it finds go to the backstop's worker, the tool held still until
    its result lands; the tick it lands in reports a changed mesh (the window redraws and checks it),
    and the controller counts them for the status bar."""
    import time

    from curlsculpt.core.constants import BACKSTOP_THREAD_CHECK_MIN_FACES
    c, stroke = _controller_pressed(0.08, 8)
    s = c.session
    _push_through(s)
    up = stroke[-1][0].moved((0, 0, 0.2))
    c.play_stroke([(up, False), (up.moved((0, 0, 0.1)), False), (up.moved((0, 0, 0.2)), False),
                   (up.moved((0, 0, 0.3)), False)])
    c.live_check.hold()                                # the check waits (as while the window computes a frame)
    first = c.tick()                                   # the lifted frame: the stroke ends, its check starts
    assert first.stats is not None and not first.stats.engaged and c.backstop_busy
    assert c.backstop.checking and len(c.backstop._checking[1].query) >= BACKSTOP_THREAD_CHECK_MIN_FACES
    assert c.backstop_status == "checking for crossings..." and not c.backstop_runner.busy
    second = c.tick()                                  # a lifted frame goes on beside the check
    assert second.stats is not None and not second.mesh_changed and c.pose is not first
    c.live_check.release()
    while c.backstop.checking:
        c.tick()
        time.sleep(0.01)
    assert c.backstop_runner.busy                      # it found the pairs: the job is out
    assert c.backstop_status == f"resolving {c.backstop_runner.pairs:,} crossings..."
    held = c.pose
    results = []
    while c.backstop_runner.busy:
        results.append(c.tick())
        if c.backstop_runner.busy:
            assert c.pose is held and results[-1].stats is None    # the tool holds still while it runs
        time.sleep(0.01)
    landed = [r for r in results if r.mesh_changed]
    assert landed == [results[-1]]                     # the tick it lands in (which plays on: the next frame)
    assert c.stroke_resolved > 0
    assert len(find_crossings(s.vertices, s.faces)) == 0
    while c.backstop_busy:                             # what it changed is checked once more, and is clean
        assert c.backstop.checking and not c.backstop_runner.busy
        c.tick()
        time.sleep(0.01)
    assert c.backstop_status is None and not c.session.backstop_due
    while c.playing:                                   # the rest of the stroke plays on
        c.tick()
    assert c.pose is not held
    assert c.undo() and c.stroke_resolved == 0


def test_an_engaged_frame_waits_for_the_stroke_end_check_on_the_thread():
    """While a stroke's region is checked on the thread, the tick of an engaged frame holds the tool (the
    frame would change what the check reads); the frame plays once the check is in, and the check's
    pairs (none here) are the region's."""
    c, stroke = _controller_pressed(0.06, 6)
    up = stroke[-1][0].moved((0, 0, 0.2))
    c.play_stroke([(up, False), (up.moved((0.0, 0, -0.15)), True)])
    c.live_check.hold()
    assert c.tick().stats is not None and c.backstop.checking
    for _ in range(200):                               # the lifted travel plays, then the engaged pose waits
        pose = c.pose
        held = c.tick()
        assert c.backstop.checking and (held.stats is None or not held.stats.engaged)
        if held.stats is None:
            break
    assert held.stats is None and c.pose is pose and c.tick().stats is None
    c.live_check.release()
    c.backstop.check.wait()
    played = c.tick()                                  # the check is in (no pair: no job), the frame plays
    assert not c.backstop.checking and not c.backstop_runner.busy
    assert played.stats is not None and played.stats.engaged and c.pose is not pose
    assert not c.session_now.backstop_due or c.session_now._open_job is None


def test_an_action_on_the_target_waits_for_the_backstop_out():
    """While the worker runs, ``session`` (what undo, a save or a new tool act on) waits for its result."""
    c, stroke = _controller_pressed(0.08, 8)
    _push_through(c.session)
    up = stroke[-1][0].moved((0, 0, 0.2))
    c.play_stroke([(up, False), (up.moved((0, 0, 0.1)), False)])
    c.tick()
    assert c.backstop_busy
    s = c.session                                      # waits, and takes the result in
    assert not c.backstop_busy and c.stroke_resolved > 0
    assert len(find_crossings(s.vertices, s.faces)) == 0


def test_the_status_bar_says_how_many_crossings_were_resolved():
    pytest.importorskip("PySide6")
    from types import SimpleNamespace

    from curlsculpt.app.window import MainWindow

    def text(n, resolved):
        fake = SimpleNamespace(crossings=n, _checked_version=1, _shape_version=1,
                               controller=SimpleNamespace(stroke_crossings=0, stroke_resolved=resolved,
                                                   backstop_status=None))
        return MainWindow._crossings_text(fake)
    assert text(0, 3) == "3 crossings resolved"
    assert text(0, 0) == "no crossings"
    assert text(2, 3) == "2 crossings (3 resolved)"
    assert text(2, 0) == "2 crossings"


def test_a_stroke_that_ends_engaged_still_gets_the_backstop_at_end_stroke():
    """Regression (issue 22's soak): when the engine stopped a stroke the app lifted the tool without
    a lifted frame through the session, so the stroke's end (and its backstop) never came and its
    crossing pairs stayed for the user (12,092 after a deep fist drag).  ``end_stroke`` ends it."""
    from curlsculpt.core.geometry.crossings import find_crossings
    from curlsculpt.core.scenes import _scene_remesher, _tool_field_depth, aim_site, make_target, press_stroke
    from curlsculpt.core.sculpt.session import SculptSession
    v, f, _ = make_target("slab")
    spec, R, depth = _tool_field_depth("foot", None, None, None)
    stroke = press_stroke(spec, R, depth, 60)
    x, y, top = aim_site(v, spec.sdf.bounding_radius)
    stroke = [(p.moved((x, y, top)), e) for p, e in stroke if e]          # the engaged frames only
    s = SculptSession(v, f, spec.sdf, stroke[0][0], R=R, remesher=_scene_remesher(spec.sdf.spacing, False, None, None),
                      field="paper")                                     # the paper's field: its foot press crosses
    for pose, _ in stroke[1:]:
        s.step(pose, True)
    assert len(find_crossings(s.vertices, s.faces)) > 0                 # still engaged: nothing resolved yet
    volume = s.volume
    resolved = s.end_stroke()
    assert resolved > 0 and len(find_crossings(s.vertices, s.faces)) == 0
    assert s.volume == pytest.approx(volume, rel=1e-9)
    assert s.end_stroke() == 0                                          # no stroke open any more


class _StuckRunner:
    """A backstop worker whose job never finishes (soak seed 1, stroke 42: still running after 26 min)."""

    def __init__(self):
        self.job, self.cancelled = None, 0

    busy = property(lambda self: self.job is not None)
    pairs = property(lambda self: 0 if self.job is None else len(self.job.pairs))

    def submit(self, job, session):
        self.job = job

    def done(self):
        return False

    def take(self, wait=False, timeout=None):
        if wait and timeout is None:
            raise AssertionError("something waited without end for a backstop that never ends")
        if wait:
            time.sleep(timeout)
        return None

    def cancel(self):
        self.job = None
        self.cancelled += 1


def _stuck_stroke(give_up_s):
    """A controller whose stroke left crossings, its stroke-end job out in a worker that never finishes."""
    import time

    from curlsculpt.app.controller import SculptController
    from curlsculpt.core.scenes import press_stroke
    c = SculptController()
    c.backstop.give_up_s = give_up_s
    v0, f0 = c.session.vertices.copy(), c.session.faces.copy()
    runner = c.backstop.runner = _StuckRunner()
    top = float(v0[:, 2].max())
    stroke = [(p.moved((0, 0, top)), e) for p, e in press_stroke(c.tool, c.R, 0.08, 8, lift=False)]
    c.play_stroke(stroke)
    while c.playing:
        c.tick()
    _push_through(c.session)
    up = stroke[-1][0].moved((0, 0, 0.3))
    c.play_stroke([(up, False), (up.moved((0, 0, 0.1)), False)])
    deadline = time.perf_counter() + 30
    while not runner.busy and time.perf_counter() < deadline:     # the region's check, then the job
        c.tick()
        time.sleep(0.01)
    assert runner.busy
    return c, runner, v0, f0


def test_a_stroke_end_backstop_that_runs_too_long_is_given_up_and_its_stroke_undone():
    """Soak seed 1, stroke 42: a stroke-end backstop ran for more than 26 minutes, the tool held all the
    while.  Past ``give_up_s`` (``constants.BACKSTOP_GIVE_UP_S``) the controller stops the worker and undoes the stroke: the shape
    before it comes back, clean, and the notice says why; the stroke is not offered for redo."""
    import time
    c, runner, v0, f0 = _stuck_stroke(0.2)
    deadline = time.perf_counter() + 10
    while c.backstop_busy and time.perf_counter() < deadline:
        c.tick()
        time.sleep(0.02)
    assert runner.cancelled == 1 and c.backstops_given_up == 1 and not c.backstop_busy
    np.testing.assert_array_equal(c.session.vertices, v0)
    np.testing.assert_array_equal(c.session.faces, f0)
    assert len(find_crossings(c.session.vertices, c.session.faces)) == 0 and not c.session.backstop_due
    assert "too many to resolve in 0 s: it was undone" in c.notice
    assert not c.redo()


def test_the_tick_that_gives_a_backstop_up_says_the_mesh_changed():
    """The give-up's undo puts the shape before the stroke back, but its tick said nothing of it, so the
    window went on drawing the stroke's shape (the status bar read the slab's 16,654 triangles beside a
    sculpted viewport)."""
    import time
    c, runner, v0, f0 = _stuck_stroke(0.2)
    time.sleep(0.25)
    result = c.tick()
    assert c.backstops_given_up == 1 and result.mesh_changed
    np.testing.assert_array_equal(c.session.faces, f0)


def test_undo_stops_a_running_stroke_end_backstop_instead_of_waiting_for_it():
    c, runner, v0, f0 = _stuck_stroke(3600.0)
    assert c.backstop_busy and not c.backstop.overdue
    assert c.undo()                                  # at once: the stuck runner fails any wait
    assert runner.cancelled == 1 and not c.backstop_busy and c.backstops_given_up == 0
    np.testing.assert_array_equal(c.session.vertices, v0)
    np.testing.assert_array_equal(c.session.faces, f0)
    assert "Undo stopped the stroke's backstop" in c.notice and not c.redo()


def test_an_action_that_waits_for_a_backstop_waits_only_until_it_is_given_up():
    """Soak seed 1, stroke 42: the soak (as a save, a new tool or R in the window would) asked for the
    controller's session while the backstop ran, and waited on it for over 26 minutes, so the give-up
    in ``tick`` never came.  ``session`` waits at most until the give-up time, then gives it up."""
    import time
    c, runner, v0, f0 = _stuck_stroke(0.5)
    t0 = time.perf_counter()
    s = c.session
    assert time.perf_counter() - t0 < 5.0
    assert runner.cancelled == 1 and c.backstops_given_up == 1 and not c.backstop_busy
    np.testing.assert_array_equal(s.vertices, v0)
    np.testing.assert_array_equal(s.faces, f0)


def _endless_check(monkeypatch):
    """The thread's stroke-end check made endless (soak seed 11, stroke 186: a check of a pleated region
    ran for over 9 minutes): it calls ``pause()`` between steps, as ``find_crossings`` does, forever."""
    import time

    import curlsculpt.app.live_check as live_check
    steps = []

    def endless(v, f, q, pause, max_pairs=None):
        while True:
            pause()
            steps.append(time.perf_counter())
            time.sleep(0.001)

    monkeypatch.setattr(live_check, "find_crossings", endless)
    return steps


def _checking_stroke(monkeypatch, give_up_s):
    """A controller whose stroke's region is being checked on the thread, endlessly; the check's steps."""
    steps = _endless_check(monkeypatch)
    c, stroke = _controller_pressed(0.08, 8)
    c.backstop.give_up_s = give_up_s
    up = stroke[-1][0].moved((0, 0, 0.2))
    c.play_stroke([(up, False), (up.moved((0, 0, 0.1)), False)])
    c.tick()                                           # the lifted frame: the stroke ends, its check starts
    assert c.backstop.checking
    return c, steps


def test_a_stroke_end_check_that_runs_too_long_is_given_up_and_its_stroke_undone(monkeypatch):
    """Soak seed 11, stroke 186: the check of the stroke's region ran on the thread for over 9 minutes and
    nothing gave it up (the give-up clock ran only for the worker's job); the next stroke waited for it.
    Past ``give_up_s`` from the stroke's end the tick now gives the check up, stops its thread and
    undoes the stroke, as for a job; the notice says why."""
    import time

    from curlsculpt.app.controller import SculptController
    v0 = SculptController().session.vertices
    c, steps = _checking_stroke(monkeypatch, 0.3)
    deadline = time.perf_counter() + 10
    while c.backstop.active and time.perf_counter() < deadline:
        c.tick()
        time.sleep(0.02)
    assert not c.backstop.active and c.backstops_given_up == 1
    assert "checking it for crossings took over 0 s: it was undone" in c.notice
    np.testing.assert_array_equal(c.session.vertices, v0)         # the slab as loaded: the stroke undone
    assert not c.session.backstop_due and not c.redo()
    n = len(steps)
    time.sleep(0.1)
    assert len(steps) <= n + 1                          # the check's thread stopped at its next step


def test_an_action_that_waits_for_a_stroke_end_check_waits_only_until_it_is_given_up(monkeypatch):
    """``session`` (a save, a new tool, the soak's next stroke) waited for the thread's check without end."""
    import time
    c, steps = _checking_stroke(monkeypatch, 0.5)
    t0 = time.perf_counter()
    s = c.session
    assert time.perf_counter() - t0 < 5.0
    assert not c.backstop.active and c.backstops_given_up == 1 and not s.backstop_due


def test_undo_stops_a_long_stroke_end_check_instead_of_waiting_for_it(monkeypatch):
    import time
    c, steps = _checking_stroke(monkeypatch, 3600.0)
    assert not c.backstop.overdue
    t0 = time.perf_counter()
    assert c.undo()
    assert time.perf_counter() - t0 < 5.0               # the short wait (RESOLVE_WAIT_S), then the stop
    assert not c.backstop.active and c.backstops_given_up == 0
    assert "Undo stopped the stroke's check for crossings" in c.notice and not c.redo()


def test_a_cancelled_check_drops_its_result_and_a_new_check_starts_at_once():
    import threading

    from curlsculpt.app.live_check import LiveCrossingCheck
    gate = threading.Event()                           # held: the first check waits at its first step
    check = LiveCrossingCheck(gate=gate)
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], np.float64)
    f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]], np.int64)
    assert check.submit_pairs("first", v, f, np.arange(4))
    check.cancel()
    assert not check.busy and check.poll() is None
    assert check.submit_pairs("second", v, f, np.arange(4))
    check.wait(5.0)                                    # releases the gate: the first thread stops, the second runs
    generation, pairs = check.poll()
    assert generation == "second" and pairs.shape == (0, 2)
    assert check.poll() is None


@pytest.mark.parametrize("on_thread", [True, False])
def test_a_stroke_end_check_over_max_pairs_gives_the_backstop_up_at_once(monkeypatch, on_thread):
    """Soak seed 11, stroke 94: a pleated region's check found millions of pairs (8 GB) and its backstop
    could only be given up 60 s later.  A check over ``max_pairs`` (``constants.BACKSTOP_MAX_PAIRS``: more
    than a job resolves in the give-up time) now gives the backstop up at once, on the thread or in the
    tick: no job goes to the worker, the stroke is undone and the notice says why."""
    import time

    import curlsculpt.app.controller.stroke_backstop as stroke_backstop
    from curlsculpt.app.controller import SculptController
    v0 = SculptController().session.vertices
    monkeypatch.setattr(stroke_backstop, "BACKSTOP_THREAD_CHECK_MIN_FACES", 0 if on_thread else 10 ** 9)
    c, stroke = _controller_pressed(0.08, 8)
    _push_through(c.session)
    c.backstop.max_pairs = 0
    submitted = []
    monkeypatch.setattr(c.backstop.runner, "submit", lambda job, session: submitted.append(job))
    up = stroke[-1][0].moved((0, 0, 0.2))
    c.play_stroke([(up, False), (up.moved((0, 0, 0.1)), False)])
    t0 = time.perf_counter()
    c.tick()                                           # the lifted frame: the stroke ends, its check starts
    while c.backstop.active and time.perf_counter() - t0 < 10:
        c.tick()
        time.sleep(0.01)
    assert time.perf_counter() - t0 < 5.0 and not c.backstop.active and c.backstops_given_up == 1
    assert submitted == []
    assert "crossing pairs, too many to resolve" in c.notice and "or more" in c.notice
    np.testing.assert_array_equal(c.session.vertices, v0)
    assert not c.session.backstop_due and not c.redo()
