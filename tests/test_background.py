"""Background checks give the CPU to the frame: the live check pauses while held, the worker process runs idle."""
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from curlsculpt.app.live_check import LiveCrossingCheck
from curlsculpt.core.geometry.crossings import find_crossings
from curlsculpt.core.geometry.shapes import icosphere_target


@pytest.mark.skipif(not hasattr(os, "SCHED_IDLE"), reason="the idle class is Linux's")
def test_the_worker_process_lowers_itself_to_the_idle_class_and_not_its_parent():
    code = "import os; from curlsculpt.app.background import lower_priority; print(lower_priority(), os.sched_getscheduler(0))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["idle", str(os.SCHED_IDLE)]
    assert os.sched_getscheduler(0) != os.SCHED_IDLE


def _two_spheres_through_each_other():
    v, f = icosphere_target(0.8, 12)
    return np.vstack([v, v + [0.5, 0.0, 0.0]]), np.vstack([f, f + len(v)])


def test_a_held_live_check_waits_and_once_released_counts_what_find_crossings_finds():
    v, f = _two_spheres_through_each_other()
    expected = len(find_crossings(v, f))
    assert expected > 0
    check = LiveCrossingCheck()
    check.hold()
    assert check.held and check.submit(7, v, f, np.array([0.0, 0.0, 0.0, 10.0]))
    time.sleep(0.3)
    assert check.busy and check.poll() is None          # held before its first step
    check.release()
    check.wait()
    assert check.poll() == (7, expected) and not check.held
