"""Compile the numba kernels into their on-disk cache before a first stroke waits for them.

numba compiles a kernel at its first call and keeps the machine code in a
cache beside its module (``__pycache__``, keyed by the source file and the
CPU).  A fresh install has none: measured on a fresh clone of this 2-core
machine, the first ``curlsculpt run press`` took 179 s against 4.4 s once
compiled, and the first carve drag 69 s more.  In the window the warm-up
thread (app/warmup.py) then compiles for minutes instead of loading for a
second or two, and a first stroke meanwhile waits for numba's compiler
lock: the window froze on a new user's first press.

:func:`precompile` plays one small stroke of each kind the window and the
headless scenes reach (the window's warm-up of its render and undo
kernels, the default press, a carve drag, the footprint's band detail, a
twist, a bend, a brush stroke, the handprint, a tool's distance grid built
from a mesh, a large target's indexed cull and two-thread ray cast, and
the controller's own strokes), so that every kernel they call is compiled
once.  ``.ci/bootstrap`` runs it after installing (``curlsculpt
precompile``); run it again by hand after changing a kernel's source, or
leave it to the first stroke.
"""
from __future__ import annotations

import contextlib
import io
import os
import tempfile
import time

#: The headless scenes played, each with the arguments that keep it small.  Their kernels between
#: them: the lever band and the paper's field, carve and paper modes, serial and two-thread advection
#: and replay (the footprint's batches are large enough for the second), remeshing, the checks and
#: the crossing backstop, the effects.
SCENES = (
    ("press", ()),
    ("drag", ("--frames", "16", "--distance", "0.2")),
    ("footprint", ()),
    ("twist", ()),
    ("bend", ()),
    ("brush", ("--path", "-0.2", "0", "0.2", "0", "--frames", "12")),
    ("handprint", ()),
)


def _tool_grid() -> None:
    """Build a coarse signed distance grid of an icosphere, as loading a tool file does (the SDF build
    kernels), without the on-disk grid cache, which would skip the build on a second run."""
    import trimesh

    from curlsculpt.core.tool.sdf import SignedDistanceGrid

    mesh = trimesh.creation.icosphere(subdivisions=2, radius=0.25)
    SignedDistanceGrid.from_mesh(mesh.vertices, mesh.faces, max_band=0.2, resolution=24)


def _large_mesh_paths() -> None:
    """The kernels only a large target reaches, on arrays just large enough to take those paths: the
    cell-indexed cull (``CULL_INDEX_MIN_VERTICES`` vertices steady for ``CULL_INDEX_AFTER_FRAMES``
    frames), the ray cast on both threads, and the crease split of the off-screen render."""
    import numpy as np

    from curlsculpt.core import constants
    from curlsculpt.core.geometry.mesh import crease_split_normals
    from curlsculpt.core.geometry.raycast import first_hit
    from curlsculpt.core.geometry.shapes import earth_slab
    from curlsculpt.core.sculpt.culling import BandCuller

    points = np.random.default_rng(0).uniform(-1.0, 1.0, (constants.CULL_INDEX_MIN_VERTICES, 3))
    culler = BandCuller(0.2)
    for _ in range(constants.CULL_INDEX_AFTER_FRAMES + 2):
        culler.cull(points, (0.0, 0.0, 0.0, 0.3), 0)
    culler.note_moved(points, np.arange(8, dtype=np.int64))
    v, f = earth_slab(8)
    first_hit(v, f, [0.0, 0.0, 3.0], [0.0, 0.0, -1.0], parallel=True)
    crease_split_normals(v, f, 30.0)


def _controller_strokes() -> None:
    """The window's own paths, without Qt: the soak's warm-up (a drag through the controller, the
    stroke-end check and the backstop's worker), then a surface-brush stroke by pointer rays, its undo
    and redo, and a twist held for a few ticks."""
    import numpy as np

    from curlsculpt.app.controller import SculptController
    from curlsculpt.app.studies.soak import tick_until_landed
    from curlsculpt.app.studies.soak import warm_up as soak_warm_up
    from curlsculpt.core.geometry.raycast import first_hit

    soak_warm_up()
    c = SculptController()

    def down(x):
        return first_hit(c.session.vertices, c.session.faces, [x, 0.0, 3.0], [0.0, 0.0, -1.0])

    c.brush_hover(down(-0.2))
    c.tick()
    c.brush_press(down(-0.2), [-0.2, -3.0, 3.0])
    for k in range(12):
        x = -0.2 + 0.03 * k
        eye = np.array([x, -3.0, 3.0])
        c.brush_aim(eye, np.array([x, 0.0, 0.0]) - eye)
        c.tick()
    c.brush_release()
    for _ in range(4):
        c.tick()
    tick_until_landed(c)
    c.undo()
    c.redo()
    c.effect_key(1)
    for _ in range(3):
        c.tick()
    c.effect_release()
    tick_until_landed(c)


def precompile(report=print) -> dict[str, float]:
    """Play the window's warm-up and the strokes of :data:`SCENES`, and build a tool's distance grid.

    Parameters
    ----------
    report : callable or None
        Called with one line per part as it ends (``"press 2.1 s"``); None for silence.

    Returns
    -------
    dict
        Seconds per part, by name, and ``"total"``.
    """
    from curlsculpt.app.cli import main as cli_main
    from curlsculpt.app.warmup import warm_up

    seconds: dict[str, float] = {}
    start = time.perf_counter()

    def timed(name, fn) -> None:
        t0 = time.perf_counter()
        fn()
        seconds[name] = time.perf_counter() - t0
        if report is not None:
            report(f"{name} {seconds[name]:.1f} s")

    with tempfile.TemporaryDirectory(prefix="curlsculpt-precompile-") as tmp:
        def play(scene, extra):
            out = os.path.join(tmp, f"{scene}.ply")
            with contextlib.redirect_stdout(io.StringIO()):
                status = cli_main(["run", scene, "--json", "--out", out, *extra])
            if status != 0:
                raise RuntimeError(f"precompile: `curlsculpt run {scene}` ended with status {status}")

        timed("warm-up", warm_up)
        for scene, extra in SCENES:
            timed(scene, lambda s=scene, e=extra: play(s, e))
        timed("tool grid", _tool_grid)
        timed("large meshes", _large_mesh_paths)
        timed("controller", _controller_strokes)
    seconds["total"] = time.perf_counter() - start
    return seconds
