"""curlsculpt.app.checker: the self-intersection count comes from a worker process."""
import time

import numpy as np

from curlsculpt.app.checker import IntersectionCheck
from curlsculpt.core.geometry.mesh import self_intersections
from curlsculpt.core.geometry.shapes import earth_slab


def _wait(check, timeout=60.0):
    t = time.time()
    while time.time() - t < timeout:
        done = check.poll()
        if done is not None:
            return done
        time.sleep(0.02)
    raise TimeoutError("the check did not finish")


def test_check_counts_what_self_intersections_finds():
    v, f = earth_slab(8, size=2.0, thickness=0.5)
    v = v.copy()
    v[int(np.argmin(np.linalg.norm(v, axis=1))), 2] = -1.0
    check = IntersectionCheck()
    check.submit(7, v, f)
    assert check.busy
    check.submit(8, v, f)                             # ignored while busy
    assert _wait(check) == (7, len(self_intersections(v, f)))
    assert not check.busy and check.poll() is None


def test_check_of_a_bad_mesh_reports_failure_and_leaves_no_file(tmp_path, monkeypatch):
    import tempfile
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    v, f = earth_slab(4)
    check = IntersectionCheck()
    check.submit(1, v, f + len(v))                    # indices out of range
    assert _wait(check) == (1, None)
    assert list(tmp_path.iterdir()) == []


def test_cancel_stops_the_worker_and_removes_its_file(tmp_path, monkeypatch):
    import tempfile
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    v, f = earth_slab(60)
    check = IntersectionCheck()
    check.submit(1, v, f)
    assert len(list(tmp_path.iterdir())) == 1
    check.cancel()
    assert not check.busy and check.poll() is None
    assert list(tmp_path.iterdir()) == []


def _fold_back(v, f, near, depth):
    """Move the far corner of the neighbour across an edge of the top face nearest ``near`` back over
    that face, ``depth`` below the top (0: flat onto it).  Returns the vertex moved."""
    top = np.flatnonzero(np.all(v[f][:, :, 2] == 0.0, axis=1))
    k = top[np.argmin(np.linalg.norm(v[f[top]].mean(axis=1) - near, axis=1))]
    a, b, c = f[k]
    g = [i for i in np.flatnonzero((f == a).any(axis=1) & (f == b).any(axis=1)) if i != k][0]
    d = [x for x in f[g] if x not in (a, b)][0]
    v[d] = v[a] + 0.3 * (v[b] - v[a]) + 0.3 * (v[c] - v[a])
    v[d, 2] = -depth
    return d


def test_live_count_and_the_check_after_the_stroke_agree_on_neighbours_folded_onto_each_other():
    """Issue 22: the live check ("N+ crossings": find_crossings over the swept region, in paused
    steps on its thread) and the check after the stroke (libigl, in the worker process) count the
    same pairs of the same mesh.  On a slab of short edges (0.025) one neighbour is folded flat back
    onto its face (it crosses) and another 1e-7 below flat (4e-6 rad: it does not; the live check
    counted three pairs around it)."""
    from curlsculpt.app.live_check import LiveCrossingCheck, crossings_in_region
    v, f = earth_slab(40, size=1.0, thickness=0.25)
    v = v.copy()
    _fold_back(v, f, (-0.2, -0.2, 0.0), 0.0)
    d = _fold_back(v, f, (0.1, 0.1, 0.0), 1e-7)
    pairs = np.sort(self_intersections(v, f), axis=1)
    assert len(pairs) > 0
    check = IntersectionCheck()
    check.submit(1, v, f)
    assert _wait(check) == (1, len(pairs))
    everything = np.array([0.0, 0.0, 0.0, 10.0])
    live = LiveCrossingCheck()
    live.hold()                                       # started held, as from a tick
    assert live.submit("g", v, f, everything)
    live.wait()
    assert live.poll() == ("g", len(pairs))
    around = np.array([*v[d], 0.1])                  # the near-fold's region: faces with a vertex there
    inside = np.linalg.norm(v - v[d], axis=1) <= 0.1
    query = np.flatnonzero(inside[f].any(axis=1))
    want = np.isin(pairs, query).any(axis=1).sum()
    assert crossings_in_region(v, f, around, pause=lambda: None) == want
