"""Shared fixtures: small tools and targets, and a private SDF cache."""
import atexit
import os
import shutil
import tempfile

import numpy as np
import pytest
import trimesh
from numba.core import event as numba_event

if os.environ.get("PYTEST_XDIST_WORKER"):
    # Under pytest-xdist each worker gets a home of its own, so that Qt's test-mode settings, recent
    # files and autosave (~/.qttest) of one worker are never read or written by another.
    os.environ["HOME"] = tempfile.mkdtemp(prefix=f"curlsculpt-test-home-{os.environ['PYTEST_XDIST_WORKER']}-")
    atexit.register(shutil.rmtree, os.environ["HOME"], ignore_errors=True)


#: The order in which ``--dist loadfile`` (with ``--no-loadscope-reorder``, pyproject's addopts) hands
#: the test files to the two workers; files not named here come last, in collection order.  A cold
#: clone spends some 150 s of each worker compiling numba kernels, and a kernel that both workers
#: need at once is compiled twice (71 s of 325 s were, measured with a compile-event profiler; 30 s
#: of 251 s with the first form of this order).  So the first worker starts with the file that
#: compiles the engine (path lines, remeshing, flips, crossings, the distance grid), and meanwhile
#: the other runs the files that need none of it; then both run the engine's files, which find the
#: kernels in numba's cache, the longest first, so that the two finish together
#: (docs/benchmarks.md, "The test suite").
FILE_ORDER = (
    "test_scene_file.py",
    # no engine: crossings, meshes, files, packaging; then the distance grid (the scene file builds a
    # tool's grid in its first seconds, so these find its kernels cached), fields, the render kernels
    "test_crossings.py", "test_raycast.py", "test_mesh.py", "test_validate.py", "test_subdivide.py",
    "test_io.py", "test_matrix3.py", "test_import_contract.py", "test_packaging.py", "test_checker.py",
    "test_sdf_build.py", "test_library.py", "test_sdf.py", "test_fields.py", "test_tools.py",
    "test_tool_scale.py", "test_region.py", "test_viewport.py", "test_render_chunks.py",
    "test_window_parts.py", "test_background.py", "test_bench.py",
    # the engine's, longest first (a cold clone's seconds, 2026-12-24)
    "test_gui.py", "test_window.py", "test_recording.py", "test_paper.py",
    "test_several_tools.py", "test_cli.py", "test_soak.py", "test_input.py", "test_panel.py",
    "test_editable.py", "test_tool_actions.py", "test_remesher.py", "test_session.py", "test_backstop.py",
    "test_carve.py", "test_golden.py", "test_effects.py", "test_backstop_worker.py", "test_effect_stroke.py",
    "test_render.py", "test_growth.py", "test_controller_print_demos.py", "test_controller_live_crossings.py",
    "test_controller_input_goals.py", "test_controller_effect_keys.py", "test_controller_history.py",
    "test_controller_field_choice.py", "test_controller_surface_brush.py", "test_controller_loaded_target.py",
    "test_controller_limit_notices.py", "test_controller_region_undo.py", "test_controller.py",
)


class _CollectionCompiles(numba_event.Listener):
    """The kernels numba compiles (a compile, not a load from its cache) while the tests are collected."""

    def __init__(self):
        self.names = set()

    def on_start(self, ev):
        self.names.add(getattr(getattr(ev.data.get("dispatcher"), "py_func", None), "__qualname__", "?"))

    def on_end(self, ev):
        pass


_COLLECTION_COMPILES = _CollectionCompiles()
numba_event.register("numba:compile", _COLLECTION_COMPILES)


def pytest_collection_finish(session):
    """Regression guard (collection_builds_a_tool): a test module that built a scene's tools at import
    time compiled the distance grid's kernels in every worker before its first test (19 s a worker on
    a cold clone, the two at once).  Nothing is compiled while the tests are collected."""
    numba_event.unregister("numba:compile", _COLLECTION_COMPILES)
    if _COLLECTION_COMPILES.names:
        raise pytest.UsageError("numba kernels were compiled while the tests were collected (a test module "
                                "computes at import time; do it in a test or a fixture): "
                                + ", ".join(sorted(_COLLECTION_COMPILES.names)))


def pytest_collection_modifyitems(items):
    rank = {name: k for k, name in enumerate(FILE_ORDER)}
    # sort is stable: the tests of a file keep their order
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))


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
