"""Shared fixtures: small tools and targets, and a private SDF cache."""
import atexit
import os
import shutil
import tempfile

import numpy as np
import pytest
import trimesh

if os.environ.get("PYTEST_XDIST_WORKER"):
    # Under pytest-xdist each worker gets a home of its own, so that Qt's test-mode settings, recent
    # files and autosave (~/.qttest) of one worker are never read or written by another.
    os.environ["HOME"] = tempfile.mkdtemp(prefix=f"curlsculpt-test-home-{os.environ['PYTEST_XDIST_WORKER']}-")
    atexit.register(shutil.rmtree, os.environ["HOME"], ignore_errors=True)


@pytest.fixture(autouse=True, scope="session")
def _private_cache(tmp_path_factory):
    """Keep the SDF cache of the test run out of the user's cache directory.

    Under pytest-xdist the workers share one cache, in the run's own temporary folder (the parent of
    each worker's ``popen-gwN``): a tool grid one worker built is read, not built again, by the
    other.  Grids are written atomically (temporary file, then rename), so a grid two workers build at
    once is one of the two, whole.
    """
    if os.environ.get("PYTEST_XDIST_WORKER"):
        path = tmp_path_factory.getbasetemp().parent / "sdf-cache"
        path.mkdir(exist_ok=True)
    else:
        path = tmp_path_factory.mktemp("sdf-cache")
    old = os.environ.get("CURLSCULPT_CACHE")
    os.environ["CURLSCULPT_CACHE"] = str(path)
    yield path
    if old is None:
        os.environ.pop("CURLSCULPT_CACHE", None)
    else:
        os.environ["CURLSCULPT_CACHE"] = old


@pytest.fixture(autouse=True, scope="session")
def _qt_test_paths():
    """Qt's settings and data folders in test mode: the window's recent files,
    last folder and autosave never touch the user's own."""
    from PySide6 import QtCore
    QtCore.QStandardPaths.setTestModeEnabled(True)
    yield


@pytest.fixture(scope="module")
def slab40():
    """(vertices, faces) of ``earth_slab(40, size=1.6, thickness=0.4)``: a closed slab of 9,600 triangles, top at z = 0."""
    from curlsculpt.core.geometry.shapes import earth_slab
    return earth_slab(40, size=1.6, thickness=0.4)


@pytest.fixture(scope="module")
def sphere_tool():
    """The 0.3 sphere as a :class:`~curlsculpt.core.tool.spec.ToolSpec` (its bottom 0.3 below its centre)."""
    from curlsculpt.core.tool.sdf import SphereSDF
    from curlsculpt.core.tool.spec import ToolSpec
    return ToolSpec("sphere", SphereSDF(0.3), -0.3)


@pytest.fixture(scope="session")
def ico_tool_mesh():
    """A closed icosphere of radius 0.3 centred on the origin (1,280 triangles)."""
    m = trimesh.creation.icosphere(subdivisions=3, radius=0.3)
    return np.asarray(m.vertices, dtype=np.float64), np.asarray(m.faces, dtype=np.int64)


@pytest.fixture(scope="session")
def ico_grid(ico_tool_mesh):
    from curlsculpt.core.tool.sdf import SignedDistanceGrid
    v, f = ico_tool_mesh
    return SignedDistanceGrid.from_mesh(v, f, max_band=0.12, resolution=32)


@pytest.fixture
def window(qtbot):
    """The main window, shown under the test run's X server, the viewport focused.

    It does not ask about unsaved changes when the test ends (a test of that
    prompt turns ``confirm_close`` back on).
    """
    from curlsculpt.app.window import MainWindow
    w = MainWindow()
    w.confirm_close = False
    w.controller.clock = w.controller.tick_clock      # held keys: a fixed step a tick, on any machine
    qtbot.addWidget(w)
    w.resize(760, 520)
    w.show()
    qtbot.waitExposed(w)
    w.viewport.widget.setFocus()
    return w
