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
