"""A benchmark that drives the real window (``curlsculpt bench --window``; needs a display or Xvfb).

Two measurements, both on the window's own timer and render path:

* **Pointer lag.** A scripted drag moves the pointer goal in a straight
  line, 0.6 units in 1.45 s of wall time, with the tool engaged a little
  way into the slab; at each tick the goal is where the pointer is then.
  The lag is the wall time from the pointer reaching its end to the tool
  being there (``SculptController.set_goal_position``: the tool follows at
  the next tick, so the lag is about one frame, whatever the frame rate).
* **CPU per frame in the footprint demo.** Per window tick of the demo's
  press (the ticks that changed the mesh): the whole tick, and within it
  the engine (``SculptController.tick``), the render-mesh preparation and
  upload of the changed points and normals to VTK's arrays
  (``Viewport.update_target``), and the GL draw (``Viewport.render``, which
  under software OpenGL is the draw itself; VTK's copy of the arrays to
  the GPU also happens inside it).  The CPU time outside the draw is the
  whole tick less the draw: the engine, the preparation and the rest of
  the tick (the contact tint, the tool's pose, the labels); at its peak
  frame, also the parts.  The machine's load average is reported with them.
"""
from __future__ import annotations

import os
import time

import numpy as np

DRAG_LENGTH = 0.6
#: Times the footprint's press is measured (the table gives each and their median).
FOOTPRINT_RUNS = 3
DRAG_SECONDS = 1.45


def _spin(app, seconds: float) -> None:
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        app.processEvents()
        time.sleep(0.001)


def pointer_lag(app, window) -> dict:
    c = window.controller
    top = float(c.session.vertices[:, 2].max())
    c.set_goal_z(top + 0.02 - c.tool.lowest)           # its lowest point 0.02 above the top: the band reaches in
    _spin(app, 0.5)
    if not c.set_engaged(True):
        raise RuntimeError(f"could not engage for the drag: {c.notice}")
    start = c.pose.position.copy()
    end = start + [DRAG_LENGTH, 0.0, 0.0]
    frames0 = window.frames_drawn
    t0 = time.perf_counter()
    while True:
        now = time.perf_counter()
        s = min(1.0, (now - t0) / DRAG_SECONDS)
        p = start + s * (end - start)
        c.set_goal_xy(p[0], p[1])
        if s >= 1.0:
            t_end = now                    # the pointer is at its end from here on
            break
        app.processEvents()
        time.sleep(0.002)
    while np.linalg.norm(c.pose.position - end) > 1e-9 and time.perf_counter() - t_end < 30.0:
        app.processEvents()
        time.sleep(0.001)
    lag = time.perf_counter() - t_end
    fps = (window.frames_drawn - frames0) / (time.perf_counter() - t0)
    c.set_engaged(False)
    return {"case": "pointer drag 0.6 in 1.45 s (engaged)", "lag_s": lag, "fps": fps,
            "tris": int(c.tris)}


def footprint_frames(app, window, tool: str = "foot_left") -> dict:
    c, vp = window.controller, window.viewport
    ticks = []                     # per window tick: [total, engine, prepare, draw, mesh changed]
    current = {}

    def part(obj, name, key):
        original = getattr(obj, name)

        def wrapper(*args, **kwargs):
            t0 = time.perf_counter()
            out = original(*args, **kwargs)
            current[key] = current.get(key, 0.0) + 1e3 * (time.perf_counter() - t0)
            if key == "engine":
                current["changed"] = bool(out.mesh_changed)
            return out
        setattr(obj, name, wrapper)
    part(c, "tick", "engine")
    part(vp, "update_target", "prepare")
    part(vp, "render", "draw")
    tick = window.tick

    def timed_tick():
        current.clear()
        t0 = time.perf_counter()
        tick()
        total = 1e3 * (time.perf_counter() - t0)
        ticks.append([total, current.get("engine", 0.0), current.get("prepare", 0.0), current.get("draw", 0.0),
                      current.get("changed", False)])
    window.timer.timeout.disconnect()
    window.timer.timeout.connect(timed_tick)
    try:
        window.print_demo("footprint", tool=tool)
        t0 = time.perf_counter()
        while (c.playing or window.busy) and time.perf_counter() - t0 < 600:
            app.processEvents()
            time.sleep(0.001)
    finally:
        window.timer.timeout.disconnect()
        window.timer.timeout.connect(window.tick)
    rows = np.array([t[:4] for t in ticks if t[4]])
    if len(rows) == 0:
        raise RuntimeError("the footprint demo changed no frame")
    total, e, p, d = rows.T
    outside = total - d            # the whole tick but the GL draw
    peak = int(np.argmax(outside))
    return {"case": "footprint demo, press frames", "frames": int(len(rows)), "tris_after": int(c.tris),
            "engine_ms_median": float(np.median(e)), "prepare_ms_median": float(np.median(p)),
            "cpu_outside_draw_ms_median": float(np.median(outside)),
            "cpu_outside_draw_ms_peak": float(outside[peak]),
            "engine_ms_at_peak": float(e[peak]), "prepare_ms_at_peak": float(p[peak]),
            "rest_ms_at_peak": float(outside[peak] - e[peak] - p[peak]),
            "draw_ms_median": float(np.median(d)),
            # The machine's 1-minute load average when the press ended: other
            # processes' share of the two cores shows in every figure here.
            "load_1min": float(os.getloadavg()[0])}


def window_table(size=(1300, 850), tool: str = "foot_left", runs: int = FOOTPRINT_RUNS) -> list[dict]:
    """Open a window of ``size`` and run both measurements; rows for the table.

    The footprint's press is played ``runs`` times (Reset between); a row
    per run and one with the median of each figure over the runs: on
    shared cores one run's peak frame scatters widely.
    """
    from PySide6 import QtWidgets

    from curlsculpt.app.window import MainWindow, freeze_startup_objects
    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication([])
    window = MainWindow()
    window.confirm_close = False
    window.resize(*size)
    window.show()
    freeze_startup_objects()          # as curlsculpt gui does
    _spin(app, 1.0)
    try:
        rows = [pointer_lag(app, window)]
        presses = []
        for k in range(runs):
            window.reset()
            _spin(app, 0.3)
            presses.append(footprint_frames(app, window, tool))
            presses[-1]["case"] = f"footprint demo, press frames, run {k + 1}"
    finally:
        window.close()
    median = {"case": f"footprint demo, median of the {runs} runs"}
    for key, value in presses[0].items():
        if key != "case":
            median[key] = type(value)(np.median([p[key] for p in presses]))
    return rows + presses + [median]


# ---------------------------------------------------------------------------- a 1.3M-triangle target
#: The large target's geodesic frequency: 20 * 256^2 = 1,310,720 triangles (an icosahedron whose
#: faces are cut into 256^2, as eight midpoint subdivisions do), on a sphere of radius 0.8.
LARGE_FREQUENCY = 256
LARGE_CASE = "1.3M-triangle sphere (procedural), press and drag (engaged)"
#: Frames of the large target's stroke: down into the surface, then along it, engaged.
LARGE_PRESS_FRAMES, LARGE_DRAG_FRAMES = 12, 36
LARGE_DEPTH, LARGE_DRAG = 0.06, 0.3


def large_target() -> tuple[np.ndarray, np.ndarray]:
    """The bench's closed 1,310,720-triangle target, made procedurally (nothing large is shipped)."""
    from curlsculpt.core.geometry.shapes import icosphere_target
    return icosphere_target(0.8, frequency=LARGE_FREQUENCY)


def large_target_frames(app, window, vertices=None, faces=None) -> dict:
    """Load the large target into ``window`` as a user's file load is shown, press the sphere tool
    into its top and drag it along engaged, lift, and undo the stroke.

    Per engaged window tick that changed the mesh: the whole tick and the
    GL draw (``cpu_outside_draw_ms_median`` is their difference's median);
    ``slowest_tick_ms``, the longest tick from the first after the load on
    (the first draw, the first stroke, the lift and its checks, the undo's
    redraw); ``undo_s``, the undo and the redraw of what it changed.
    """
    from curlsculpt.core.flow.motion import Pose
    if vertices is None:
        vertices, faces = large_target()
    c, vp = window.controller, window.viewport
    t0 = time.perf_counter()
    c.set_target((vertices, faces), name="sphere-1.3M")
    window._scene_replaced(reset_camera=True)
    load_s = time.perf_counter() - t0
    ticks = []                     # per window tick: [start, total, draw, mesh changed, engaged]
    current = {}
    render, tick = vp.render, window.tick

    def timed_render():
        t = time.perf_counter()
        render()
        current["draw"] = current.get("draw", 0.0) + 1e3 * (time.perf_counter() - t)

    def timed_tick():
        current.clear()
        frame = c.session.frame
        t = time.perf_counter()
        tick()
        total = 1e3 * (time.perf_counter() - t)
        stats = c.last_stats
        changed = c.session.frame != frame and stats is not None and stats.engaged and stats.vertices_moved > 0
        ticks.append([t, total, current.get("draw", 0.0), changed])
    vp.render = timed_render
    window.timer.timeout.disconnect()
    window.timer.timeout.connect(timed_tick)
    try:
        _spin(app, 1.0)                                   # the first draw
        top = float(c.session.vertices[:, 2].max())
        start = c.pose.position.copy()
        start[2] = top + 1.05 * c.R - c.tool.lowest
        down = start - [0.0, 0.0, 1.05 * c.R + LARGE_DEPTH]
        stroke = [(Pose(start), False)]
        stroke += [(Pose(start + (down - start) * (k + 1) / LARGE_PRESS_FRAMES), True)
                   for k in range(LARGE_PRESS_FRAMES)]
        stroke += [(Pose(down + [LARGE_DRAG * (k + 1) / LARGE_DRAG_FRAMES, 0.0, 0.0]), True)
                   for k in range(LARGE_DRAG_FRAMES)]
        stroke.append((Pose(down + [LARGE_DRAG, 0.0, 2.0 * c.R + 0.1]), False))
        c.play_stroke(stroke)
        t1 = time.perf_counter()
        while c.playing and time.perf_counter() - t1 < 600:
            app.processEvents()
            time.sleep(0.001)
        _spin(app, 1.0)                                   # the lift's checks
        tris_after = int(c.tris)
        t2 = time.perf_counter()
        window.undo()
        window.tick()                                     # the undo drawn
        undo_s = time.perf_counter() - t2
        _spin(app, 0.5)
    finally:
        vp.render = render
        window.timer.timeout.disconnect()
        window.timer.timeout.connect(window.tick)
    rows = np.array([[t[1], t[2]] for t in ticks if t[3]])
    if len(rows) == 0:
        raise RuntimeError("the large target's stroke changed no frame")
    total, draw = rows.T
    outside = total - draw
    return {"case": LARGE_CASE, "tris": int(len(faces)), "tris_after": tris_after, "frames": int(len(rows)),
            "load_s": load_s, "cpu_outside_draw_ms_median": float(np.median(outside)),
            "cpu_outside_draw_ms_peak": float(outside.max()), "draw_ms_median": float(np.median(draw)),
            "slowest_tick_ms": float(max(t[1] for t in ticks)), "undo_s": undo_s,
            "load_1min": float(os.getloadavg()[0])}
