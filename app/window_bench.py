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
