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
* **A 1.3M-triangle target** (:func:`large_target_frames`): a procedural
  closed sphere of 1,310,720 triangles loaded as a file is, then a press
  and drag of the sphere tool engaged, a lift and an undo: the CPU time
  outside the draw per engaged tick, the slowest tick after the load and
  the undo's time (issue 24).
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
        rows += brush_rows(app, window)
        window.choose_target("slab")
        presses = []
        for k in range(runs):
            window.reset()
            _spin(app, 0.3)
            presses.append(footprint_frames(app, window, tool))
            presses[-1]["case"] = f"footprint demo, press frames, run {k + 1}"
        large = large_target_frames(app, window)
    finally:
        window.close()
    median = {"case": f"footprint demo, median of the {runs} runs"}
    for key, value in presses[0].items():
        if key != "case":
            median[key] = type(value)(np.median([p[key] for p in presses]))
    return rows + presses + [median, large]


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
    redraw); ``undo_s``, the undo and the redraw of what it changed, and
    ``undo_outside_draw_s`` that less the GL draw.
    """
    from curlsculpt.core.flow.motion import Pose
    if vertices is None:
        vertices, faces = large_target()
    c, vp = window.controller, window.viewport
    window.choose_tool("sphere")                          # the 0.3 sphere (built at once)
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
        current.clear()
        window.tick()                                     # the undo drawn
        undo_s = time.perf_counter() - t2
        undo_draw_s = 1e-3 * current.get("draw", 0.0)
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
            "undo_outside_draw_s": undo_s - undo_draw_s,
            # the longest tick's CPU time outside the GL draw (software OpenGL draws 1.3M triangles in
            # about a quarter of a second a frame whatever the CPU does)
            "slowest_tick_outside_draw_ms": float(max(t[1] - t[2] for t in ticks)),
            "load_1min": float(os.getloadavg()[0])}


# ---------------------------------------------------------------------------- the surface brush
#: The brush strokes: (case, target, start and end of the stroke as fractions of the target's box in x
#: and y, cast down onto its top, the session's mode).  Both run carve mode, the window's default; the
#: bunny's ran the paper's until carve's curved floor and 3 R ramp (eighth session): before them carve
#: folded the bunny's back (docs/limits.md, "Carve mode on curved targets").
BRUSH_STROKES = (
    ("surface brush, slab: pointer stroke 0.8 at 0.05 deep (carve)", "slab", (0.3, 0.4), (0.7, 0.6), "carve"),
    ("surface brush, bunny: pointer stroke 0.75 along its back at 0.05 deep (carve)", "bunny", (0.4, 0.3),
     (0.75, 0.3), "carve"),
)
BRUSH_DEPTH = 0.05
BRUSH_SECONDS = 1.5
#: The pointer's moves: one every this many seconds (a mouse reports at 100-1000 Hz; Qt keeps the latest).
BRUSH_MOVE_S = 0.01


def _bench_target(name: str):
    if name == "bunny":
        from curlsculpt.core.studies.paper import table1_target    # the closed, decimated bunny of Table 1
        return table1_target("bunny")
    from curlsculpt.core.scenes import make_target
    return make_target(name)[:2]


def _world_to_widget(window, point):
    """Widget pixel (x, y) where world ``point`` is drawn (the camera's projection at the widget's aspect)."""
    from curlsculpt.app.input import camera_matrix
    plotter = window.viewport.plotter
    w, h = plotter.width(), plotter.height()
    p = camera_matrix(plotter.camera, w / h) @ [*np.asarray(point, float), 1.0]
    x, y = p[:2] / p[3]
    return (x + 1.0) * w / 2.0, h - 1 - (y + 1.0) * h / 2.0


def brush_stroke(app, window, case: str, target: str, start, end, mode: str = "carve") -> dict:
    """A stroke of the surface brush made of pointer events on the viewport, as a user's hand makes it.

    Sculpt mode on, the camera as a new scene shows the target; the pointer presses over a point
    of the target's top, moves in a straight line on the screen to another in ``BRUSH_SECONDS``
    (a move every ``BRUSH_MOVE_S``), and is released after the tool has come to rest.

    * ``depth_error_pct``: over the engaged ticks once the press is in, the largest of
      ``|d - D| / D``, with ``D`` the set depth and ``d`` how deep the tool's lowest point (along
      the push) lies in the target *as it was at the press*: minus its signed distance from that
      surface (``igl.signed_distance``, apart from the brush's own arithmetic; on a curved surface
      the nearest point is not always straight along the push); ``depth_error_pct_median`` their
      median.
    * ``lag_s``: from the pointer's last move to the tool coming to rest there;
      ``tick_ms_median`` the window's tick period meanwhile.
    * ``trail_depth`` (the slab): how far the surface at the middle of the stroke lies below the
      slab's top after the release (positive: below).
    """
    from PySide6 import QtCore
    from PySide6.QtCore import Qt
    from PySide6.QtTest import QTest

    c, w = window.controller, window.viewport.widget
    vertices, faces = _bench_target(target)
    c.set_target((vertices, faces), name=target)
    window._scene_replaced(reset_camera=True)
    mode_before = c.mode
    c.set_mode(mode)
    if not window.panel.sculpt_mode:
        window.toggle_sculpt_mode()
    c.set_brush(depth=BRUSH_DEPTH * c.unit)
    _spin(app, 0.5)
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)

    def on_top(f):
        from curlsculpt.core.geometry.raycast import first_hit
        x, y = lo[:2] + np.asarray(f) * (hi - lo)[:2]
        return first_hit(vertices, faces, [x, y, hi[2] + 1.0], [0.0, 0.0, -1.0]).point
    a, b = _world_to_widget(window, on_top(start)), _world_to_widget(window, on_top(end))
    samples = []                   # per tick: time, pivot, engaged, settled, push
    tick = c.tick

    def recorded_tick():
        out = tick()
        stroke = c.brush_stroke
        samples.append((time.perf_counter(), c.pose.position.copy(), bool(c.engaged),
                        stroke is not None and stroke.settled, None if stroke is None else stroke.push))
        return out
    c.tick = recorded_tick
    before = c.session.vertices.copy(), c.session.faces.copy()
    try:
        QTest.mouseMove(w, QtCore.QPoint(round(a[0]), round(a[1])))
        _spin(app, 0.3)
        QTest.mousePress(w, Qt.LeftButton, Qt.NoModifier, QtCore.QPoint(round(a[0]), round(a[1])))
        if not c.brushing:
            raise RuntimeError(f"the brush did not start: {c.notice}")
        surface = c.brush_stroke.vertices, c.brush_stroke.faces
        t0 = time.perf_counter()
        while True:
            s = min(1.0, (time.perf_counter() - t0) / BRUSH_SECONDS)
            QTest.mouseMove(w, QtCore.QPoint(round(a[0] + s * (b[0] - a[0])), round(a[1] + s * (b[1] - a[1]))))
            if s >= 1.0:
                t_end = time.perf_counter()
                break
            _spin(app, BRUSH_MOVE_S)
        ticks = [t for t, *_ in samples if t >= t0]
        rest = None
        while time.perf_counter() - t_end < 10.0:          # until the tool has stood still a while
            _spin(app, 0.05)
            moved = [t for t, p, *_ in samples if t > t_end]
            if len(samples) > 2 and moved and np.array_equal(samples[-1][1], samples[-2][1]):
                still = [k for k in range(1, len(samples)) if not np.array_equal(samples[k][1], samples[k - 1][1])]
                rest = samples[still[-1]][0] if still else t_end
                if time.perf_counter() - rest > 0.5:
                    break
        QTest.mouseRelease(w, Qt.LeftButton, Qt.NoModifier, QtCore.QPoint(round(b[0]), round(b[1])))
        _spin(app, 1.0)
    finally:
        c.tick = tick
        c.set_mode(mode_before)
    import igl

    from curlsculpt.app.brush import lowest_along
    lowest = [p + lowest_along(c.tool, c.pose.rotation, push) * push
              for _, p, engaged, settled, push in samples if engaged and settled]
    if not lowest:
        raise RuntimeError("the brush never reached its depth")
    depths = -igl.signed_distance(np.array(lowest), *surface)[0]
    error = 100.0 * np.abs(depths - c.brush_settings.depth) / c.brush_settings.depth
    row = {"case": case, "tris": int(len(before[1])), "tris_after": int(c.tris), "frames": len(depths),
           "depth_error_pct": float(np.max(error)), "depth_error_pct_median": float(np.median(error)),
           "lag_s": float(rest - t_end) if rest is not None else float("nan"),     # nan: never at rest in 10 s
           "tick_ms_median": float(1e3 * np.median(np.diff(ticks))) if len(ticks) > 1 else float("nan"),
           "drift_pct": float(c.drift_pct), "mode": mode,
           "load_1min": float(os.getloadavg()[0])}
    if target == "slab":
        mid = 0.5 * (on_top(start) + on_top(end))
        v = c.session.vertices
        near = (np.linalg.norm(v[:, :2] - mid[:2], axis=1) < 0.02 * c.unit) & (v[:, 2] > mid[2] - 0.5 * c.unit)
        row["trail_depth"] = float(mid[2] - v[near, 2].min()) if near.any() else float("nan")
    return row


def brush_rows(app, window) -> list[dict]:
    """The rows of :data:`BRUSH_STROKES`, each on a fresh load of its target."""
    return [brush_stroke(app, window, *spec) for spec in BRUSH_STROKES]
