"""The stroke-end backstop in a worker process (app/backstop_worker.py): the same result as in the session."""
import sys

import numpy as np
import pytest
from backstop_passes import first_pass_misses, two_spikes

from curlsculpt.app.backstop_worker import BackstopRunner
from curlsculpt.core.flow.motion import Pose
from curlsculpt.core.geometry.crossings import find_crossings
from curlsculpt.core.geometry.shapes import earth_slab
from curlsculpt.core.sculpt.backstop import BackstopJob
from curlsculpt.core.sculpt.session import SculptSession
from curlsculpt.core.tool.sdf import SphereSDF


def _pressed_session(frames=4, depth=0.1, R=0.1):
    """A 0.3 sphere pressed ``depth`` into a small slab (24 x 24), still engaged at the bottom."""
    V, F = earth_slab(n=24, size=2.0, thickness=0.5)
    start = 0.3 + 1.05 * R
    s = SculptSession(V, F, SphereSDF(0.3), Pose([0.0, 0.0, start]), R=R)
    for z in np.linspace(start, 0.3 - depth, frames + 1)[1:]:
        s.step(Pose([0.0, 0.0, z]), engaged=True)
    return s


def _print_bottom(s):
    """The print's lowest vertex: of the slab's top as it rests, the one pressed deepest."""
    top = np.flatnonzero(s.rest[:, 2] == s.rest[:, 2].max())
    return int(top[np.argmin(s.vertices[top, 2])])


def _crossing_session(defer=True):
    """The press, its print's lowest vertex pushed down through the slab's bottom, the stroke ended lifted."""
    s = _pressed_session()
    s.defer_backstop = defer
    i = _print_bottom(s)
    s.mesh.vertices[i, 2] = s.rest[:, 2].min() - 0.08
    s.mesh.refresh_volume(np.array([i]))
    s.step(Pose([0.0, 0.0, 1.0]), engaged=False)       # the stroke's end: deferred, only noted
    return s


def test_a_deferred_stroke_end_is_due_and_refuses_engaged_frames_until_applied():
    s = _crossing_session()
    assert s.backstop_due and len(find_crossings(s.vertices, s.faces)) > 0
    with pytest.raises(RuntimeError, match="deferred backstop"):
        s.step(Pose([0.0, 0.0, 0.9]), engaged=True)
    job = s.backstop_job()
    assert job is not None and s.backstop_due and len(job.pairs) > 0
    runner = BackstopRunner(inline=True)
    runner.submit(job, s)
    taken = runner.take()
    assert taken is not None and not runner.busy
    assert s.apply_backstop(*taken) > 0
    assert len(find_crossings(s.vertices, s.faces)) == 0
    assert s.backstop_due                              # what it changed is checked once more ...
    assert s.backstop_job() is None and not s.backstop_due     # ... and is clean
    with pytest.raises(ValueError, match="not the one open"):
        s.apply_backstop(*taken)                       # taken once only


def test_a_deferred_backstop_that_leaves_pairs_is_due_again_until_its_region_is_clean(monkeypatch):
    """Soak seed 11, stroke 44 (11 pairs left by a stroke-end backstop in the worker): the session checks
    again what a job changed, and a pair left there makes a new job.  The first job here resolves one of two
    spikes and leaves the other as it was."""
    from curlsculpt.core.sculpt import backstop as backstop_module
    s = _pressed_session()
    s.defer_backstop = True
    _, b, b_before = two_spikes(s)
    s.step(Pose([0.0, 0.0, 1.0]), engaged=False)
    calls = []
    monkeypatch.setattr(backstop_module, "resolve_crossings",
                        first_pass_misses(backstop_module.resolve_crossings, b, b_before, calls))
    runner = BackstopRunner(inline=True)
    for n in (1, 2):
        job = s.backstop_job()
        assert job is not None
        runner.submit(job, s)
        s.apply_backstop(*runner.take())
        assert len(calls) == n and s.backstop_due
    assert len(find_crossings(s.vertices, s.faces)) == 0
    assert s.backstop_job() is None and not s.backstop_due


def test_a_region_check_found_elsewhere_gives_the_job_the_session_would_make():
    """``region_check``'s faces, checked on a copy (as the window's thread does), give ``backstop_job`` the
    pairs its own check finds; for a region no longer due (dropped, then a stroke ended again) they are
    not taken, and the session checks itself."""
    s = _crossing_session()
    check = s.region_check()
    assert check is not None and len(check.query) > 0
    found = find_crossings(s.vertices.copy(), s.faces.copy(), check.query)
    assert np.array_equal(found, s.crossings_in_ball(s._backstop_due)) and len(found) > 0
    job = s.backstop_job(check, found)
    assert np.array_equal(job.pairs, found) and s.region_check() is None     # a job is out: nothing to check
    s.drop_backstop()
    s2 = _crossing_session()
    stale = s2.region_check()
    s2.drop_backstop()
    s2._backstop_due = s2.stroke_region()               # the region due again, as after a later stroke's end
    s2._due_version += 1
    job2 = s2.backstop_job(stale, np.empty((0, 2), np.int64))    # stale: its (empty) pairs are not taken
    assert job2 is not None and np.array_equal(job2.pairs, found)


def _canonical(faces):
    """Each face's corners rolled to start at its smallest id (the same oriented triangle): a worker that has run
    jobs before can start a remade face at another corner."""
    k = np.argmin(faces, axis=1)
    return np.stack([faces[np.arange(len(faces)), (k + j) % 3] for j in range(3)], axis=1)


def test_the_worker_process_gives_the_session_s_own_backstop_bit_for_bit():
    """Run in the worker (a pickled copy of the session: the recording and tools unreplay runs back through)
    the result and the rest positions are those of the session's own backstop at its stroke's end."""
    own = _crossing_session(defer=False)               # resolved at the lifted frame, in the session
    s = _crossing_session()
    runner = BackstopRunner()
    runner.submit(s.backstop_job(), s)
    taken = runner.take(wait=True)
    assert not runner.inline                           # it ran in the worker
    assert s.apply_backstop(*taken) == own.crossings_resolved > 0
    assert np.array_equal(s.vertices, own.vertices)
    assert np.array_equal(_canonical(s.faces), _canonical(own.faces))
    assert np.array_equal(s.rest, own.rest)
    assert s.volume == own.volume


def test_a_job_dropped_by_a_new_shape_is_refused():
    s = _crossing_session()
    job = s.backstop_job()
    runner = BackstopRunner(inline=True)
    runner.submit(job, s)
    s.replace_mesh(s.vertices.copy(), s.faces.copy(), s.rest.copy())   # an undo, say
    with pytest.raises(ValueError, match="mesh changed"):
        s.apply_backstop(*runner.take())


def test_no_pair_no_job():
    s = _pressed_session()
    s.defer_backstop = True
    s.step(Pose([0.0, 0.0, 1.0]), engaged=False)
    assert s.backstop_due
    assert s.backstop_job() is None and not s.backstop_due


def test_bad_input_is_refused_with_what_was_given():
    runner = BackstopRunner(inline=True)
    with pytest.raises(TypeError, match="BackstopJob, got list"):
        runner.submit([1, 2], None)
    s = _crossing_session()
    with pytest.raises(TypeError, match="SculptSession that made the job, got NoneType"):
        runner.submit(s.backstop_job(), None)
    assert runner.take() is None and not runner.busy
    with pytest.raises(TypeError, match="BackstopJob and a BackstopResult"):
        s.apply_backstop(None, None)
    assert isinstance(BackstopJob, type)


def test_the_window_goes_on_while_the_backstop_runs_and_says_so(window, qtbot, monkeypatch):
    """Regression (issue 22's soak: a 22.7 s tick resolving 7,905 pairs): the window's ticks do not wait for
    the worker (no check, no label, no recording reads the session then) and the crossings label says
    'resolving N crossings...' until the result lands and is drawn."""
    import threading
    import time

    import curlsculpt.app.backstop_worker as worker
    from curlsculpt.core.scenes import press_stroke
    gate = threading.Event()
    run = worker.run_session_backstop

    def slow(job, session):                            # inline, on a thread, held until the test lets it go
        out = {}
        t = threading.Thread(target=lambda: (gate.wait(30), out.setdefault("r", run(job, session))))
        t.start()
        return t, out

    class Held(BackstopRunner):
        def submit(self, job, session):
            self._forget()
            self.job, self._session = job, session
            self._thread, self._out = slow(job, session)

        def done(self):
            return self.job is not None and "r" in self._out

        def take(self, wait=False, timeout=None):
            if self.job is None or not (wait or self.done()):
                return None
            self._thread.join(timeout)
            if self._thread.is_alive():
                return None
            job, (result, rest) = self.job, self._out["r"]
            self._forget()
            return job, result, rest

    c = window.controller
    c.backstop_runner = Held()
    top = float(c.session.vertices[:, 2].max())
    stroke = [(p.moved((0, 0, top)), e) for p, e in press_stroke(c.tool, c.R, 0.08, 8, lift=False)]
    c.play_stroke(stroke)
    while c.playing:
        window.tick()
    s = c.session
    i = _print_bottom(s)
    s.mesh.vertices[i, 2] = s.rest[:, 2].min() - 0.08
    s.mesh.refresh_volume(np.array([i]))
    up = stroke[-1][0].moved((0, 0, 0.2))
    c.play_stroke([(up, False), (up.moved((0, 0, 0.1)), False)])
    for _ in range(5):
        t0 = time.perf_counter()
        window.tick()
        assert time.perf_counter() - t0 < 5.0          # (the job is held: a tick that waited would hang here)
    assert c.backstop_busy and window.labels["crossings"].text().startswith("resolving ")
    from curlsculpt.app.controller import TickResult
    t0 = time.perf_counter()
    window._show(TickResult(None, True, True, True))   # a stroke the engine stopped: its last frame is drawn
    window._sync_widgets()
    window._update_labels()
    assert time.perf_counter() - t0 < 5.0 and c.backstop_busy
    gate.set()
    qtbot.waitUntil(lambda: (window.tick(), not c.backstop_busy)[1], timeout=30000)
    window.tick()
    assert c.stroke_resolved > 0 and "resolving" not in window.labels["crossings"].text()
    assert len(find_crossings(c.session.vertices, c.session.faces)) == 0


def test_a_cancelled_job_stops_its_worker_and_the_next_job_gets_a_new_one():
    """``BackstopRunner.cancel`` (the window giving up a backstop that runs too long, or an undo while it
    runs): the runner is free at once, the worker running the job is stopped, and the next job runs in a
    new worker to the same result as the session's own backstop."""
    import curlsculpt.app.backstop_worker as worker
    s = _crossing_session()
    runner = BackstopRunner()
    runner.submit(s.backstop_job(), s)
    running = worker._RUNNING
    runner.cancel()
    assert not runner.busy and runner.take() is None
    assert worker._RUNNING is None and worker._POOL is None and running is not None
    s.drop_backstop()
    s2 = _crossing_session()
    runner.submit(s2.backstop_job(), s2)
    taken = runner.take(wait=True)
    assert not runner.inline and s2.apply_backstop(*taken) > 0
    assert len(find_crossings(s2.vertices, s2.faces)) == 0


def test_a_forgotten_job_does_not_hold_the_next_one_back():
    """Regression (CI: a test's job left running in the one worker held every later test's job for minutes):
    a job given while the worker still runs one nobody waits for kills that worker and starts another."""
    import curlsculpt.app.backstop_worker as worker
    s = _crossing_session()
    first = BackstopRunner()
    first.submit(s.backstop_job(), s)
    first._forget()                                     # its controller is gone; the job still runs
    s2 = _crossing_session()
    second = BackstopRunner()
    second.submit(s2.backstop_job(), s2)
    assert worker._RUNNING is second._future
    taken = second.take(wait=True)
    assert not second.inline and s2.apply_backstop(*taken) > 0
    assert len(find_crossings(s2.vertices, s2.faces)) == 0


def _push_through_after_the_stroke(s):
    """The print's lowest vertex pushed down through the slab's bottom after the stroke ended (an edit outside it)."""
    v = s.vertices.copy()
    v[_print_bottom(s), 2] = s.rest[:, 2].min() - 0.08
    s.replace_mesh(v, s.faces.copy(), v)
    assert len(find_crossings(s.vertices, s.faces)) > 0


@pytest.mark.parametrize("defer", [False, True])
def test_an_edit_of_the_whole_mesh_gets_the_backstop_and_a_deferred_job_finds_its_pairs(defer):
    """``note_edit`` (an effect let go): every crossing of the mesh is resolved, at once or by a job that
    finds the pairs itself, with the volume kept."""
    s = _pressed_session()
    s.defer_backstop = defer
    s.step(Pose([0.0, 0.0, 1.0]), engaged=False)
    assert s.backstop_job() is None                    # the stroke itself left none
    _push_through_after_the_stroke(s)
    volume = s.volume
    resolved = s.note_edit()
    if defer:
        assert resolved == 0 and s.backstop_due
        with pytest.raises(RuntimeError, match="deferred backstop"):
            s.step(Pose([0.0, 0.0, 0.9]), engaged=True)
        job = s.backstop_job()
        assert job.find_pairs and job.pairs.shape == (0, 2)
        runner = BackstopRunner(inline=True)
        runner.submit(job, s)
        assert runner.pairs == 0 and runner.busy
        resolved = s.apply_backstop(*runner.take())
        assert s.backstop_due                          # the faces it changed are checked once more ...
        assert s.backstop_job() is None                # ... in a region, not the whole mesh again: clean
    assert resolved > 0 and not s.backstop_due
    assert len(find_crossings(s.vertices, s.faces)) == 0
    assert abs(s.volume - volume) <= 1e-9 * abs(volume)


def test_an_edit_without_crossings_lands_unchanged():
    s = _pressed_session()
    s.defer_backstop = True
    s.step(Pose([0.0, 0.0, 1.0]), engaged=False)
    s.backstop_job()
    v, f = s.vertices.copy(), s.faces.copy()
    s.note_edit()
    runner = BackstopRunner(inline=True)
    runner.submit(s.backstop_job(), s)
    assert s.apply_backstop(*runner.take()) == 0
    np.testing.assert_array_equal(s.vertices, v)
    np.testing.assert_array_equal(s.faces, f)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the parent-death signal is Linux's")
def test_the_worker_dies_with_an_app_killed_mid_job(tmp_path):
    """Regression: a soak (or the window) killed while its worker ran a long CGAL job left the worker
    running to the job's end, holding a core for 90 minutes."""
    import os
    import signal
    import subprocess
    import textwrap
    import time
    script = tmp_path / "app.py"
    started = tmp_path / "started"
    script.write_text(textwrap.dedent(f"""
        import os
        import time
        from curlsculpt.app import backstop_worker
        if __name__ == "__main__":
            backstop_worker._pool().submit(os.mkdir, {str(started)!r})    # run once the worker has started
            future = backstop_worker._pool().submit(time.sleep, 600)
            while not backstop_worker._pool()._processes:
                time.sleep(0.05)
            print(*backstop_worker._pool()._processes, flush=True)
            time.sleep(600)
    """))
    app = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
    try:
        worker = int(app.stdout.readline().split()[0])
        deadline = time.time() + 120                  # a loaded machine imports the worker's modules slowly
        while not started.exists() and time.time() < deadline:
            time.sleep(0.05)
        assert started.exists(), "the worker did not start"
        time.sleep(0.2)                               # it has started its long job
        os.kill(worker, 0)                            # it runs
        app.send_signal(signal.SIGKILL)
        app.wait(10)
        deadline = time.time() + 10
        while time.time() < deadline:
            try:
                os.kill(worker, 0)
            except ProcessLookupError:
                return
            with open(f"/proc/{worker}/stat") as fh:   # a zombie waiting for its reaper is gone too
                if fh.read().split()[2] == "Z":
                    return
            time.sleep(0.1)
        os.kill(worker, signal.SIGKILL)
        raise AssertionError("the worker outlived the app")
    finally:
        if app.poll() is None:
            app.kill()
