"""``curlsculpt bench --soak``: random strokes through the app's controller, headless.

Each stroke is one of the things a user does with the window: press a
built-in tool into the target and lift it, drag it sideways while turning
it and lift it, hold an effect key, undo, redo or reset.  Tools, R (over the
slider's range), depths (up to the tool's height), drags (up to three tool
sizes) and turns (up to 360 degrees) are drawn at random.  After every
stroke that changed the target, the target is checked: crossing triangle
pairs (exact predicates), closed and manifold, the volume change of the
stroke.  Nothing here imports Qt: the controller is the window's own.
"""
from __future__ import annotations

import resource
import time

import numpy as np

from curlsculpt.app.controller import R_MAX, R_MIN, TOOL_BAND, SculptController
from curlsculpt.core.flow.effects import EFFECTS
from curlsculpt.core.geometry.crossings import find_crossings
from curlsculpt.core.geometry.mesh import closed_manifold_problems
from curlsculpt.core.scenes import drag_stroke
from curlsculpt.core.tool.library import tool_names
from curlsculpt.core.tool.spec import make_tool

#: What a soak stroke is, and how often each comes.
KINDS = {"press": 0.3, "drag": 0.35, "effect": 0.1, "undo": 0.12, "redo": 0.08, "reset": 0.05}

#: A stroke that runs past this many ticks is stopped (a guard; none should).
MAX_TICKS = 2000


def _stroke(c: SculptController, spec, rng, kind: str):
    """A random press or drag at a random spot of the target, shifted to start above what is under it."""
    R = float(rng.uniform(R_MIN, R_MAX))
    R = min(R, spec.sdf.max_band)
    c.set_R(R)
    c.set_tool(spec)
    v = c.session.vertices
    lo, hi = v[:, :2].min(axis=0), v[:, :2].max(axis=0)
    x, y = lo + (hi - lo) * rng.uniform(0.25, 0.75, 2)
    depth = float(rng.uniform(0.05, 1.0) * spec.height)
    if kind == "press":
        distance, spin = 0.0, 0.0
    else:
        distance = float(rng.uniform(0.0, 3.0) * spec.height)
        spin = float(rng.uniform(-360.0, 360.0))
    frames = int(rng.integers(16, 64))
    angle = rng.uniform(0, 2 * np.pi)
    stroke = drag_stroke(spec, R, depth, distance, frames, direction=(np.cos(angle), np.sin(angle)),
                         spin_deg=spin, lift_frames=max(2, frames // 4))
    near = (np.abs(v[:, 0] - x) < spec.sdf.bounding_radius) & (np.abs(v[:, 1] - y) < spec.sdf.bounding_radius)
    top = float(v[near, 2].max()) if near.any() else float(v[:, 2].max())
    return [(p.moved((x, y, top)), e) for p, e in stroke], dict(R=R, depth=depth, distance=distance, spin=spin)


def soak(strokes: int = 1000, seed: int = 0, tools=None, progress=None) -> dict:
    """Play ``strokes`` random strokes; returns the figures of the soak.

    Parameters
    ----------
    strokes : int, how many
    seed : int, of the random choices (the same seed plays the same soak)
    tools : list of str, the tool names to draw from (default: every built-in tool)
    progress : callable(i, row), optional, called after each stroke

    Returns
    -------
    dict: ``strokes``, ``exceptions`` (count) and ``exception_samples``,
    ``crossed`` (strokes that began on a surface without crossings and
    ended with some), ``worst_stroke_drift_pct``, ``cumulative_drift_pct``
    (the worst, against the target as loaded), ``most_triangles``,
    ``peak_memory_mb``, ``slowest_tick_ms``, ``not_closed`` (strokes that
    left a mesh that is not closed and manifold) and ``rows`` (one per stroke).
    """
    if int(strokes) != strokes or strokes < 1:
        raise ValueError(f"strokes must be a positive integer, got {strokes!r}")
    rng = np.random.default_rng(seed)
    names = list(tools) if tools else [n for n in tool_names() if n != "bunny_low"]
    specs = {}
    c = SculptController()
    kinds, weights = list(KINDS), np.array(list(KINDS.values()))
    out = {"strokes": int(strokes), "exceptions": 0, "exception_samples": [], "crossed": 0,
           "worst_stroke_drift_pct": 0.0, "cumulative_drift_pct": 0.0, "most_triangles": c.tris,
           "slowest_tick_ms": 0.0, "not_closed": 0, "rows": []}
    crossings = 0
    for i in range(int(strokes)):
        kind = str(rng.choice(kinds, p=weights / weights.sum()))
        before_volume, clean_before = c.volume, crossings == 0
        row = {"stroke": i, "kind": kind}
        slowest = 0.0
        try:
            if kind in ("press", "drag"):
                name = str(rng.choice(names))
                if name not in specs:
                    specs[name] = make_tool(name, max_band=TOOL_BAND)
                spec = specs[name]
                stroke, params = _stroke(c, spec, rng, kind)
                row.update(tool=name, **params)
                c.play_stroke(stroke)
                for _ in range(MAX_TICKS):
                    if not c.playing:
                        break
                    t0 = time.perf_counter()
                    c.tick()
                    slowest = max(slowest, 1e3 * (time.perf_counter() - t0))
                c.stop_stroke()
            elif kind == "effect":
                effect = str(rng.choice(EFFECTS))
                row["effect"] = effect
                c.set_effect(effect)
                c.effect_key(int(rng.choice([1, -1])))
                for _ in range(int(rng.integers(5, 40))):
                    t0 = time.perf_counter()
                    c.tick()
                    slowest = max(slowest, 1e3 * (time.perf_counter() - t0))
                c.effect_release()
            elif kind == "undo":
                c.undo()
            elif kind == "redo":
                c.redo()
            else:
                c.reset()
        except Exception as exc:  # noqa: BLE001 - the soak counts every failure
            out["exceptions"] += 1
            if len(out["exception_samples"]) < 10:
                out["exception_samples"].append(f"stroke {i} ({kind}): {type(exc).__name__}: {exc}")
            c.release_all()
            c.stop_stroke()
        s = c.session
        crossings = int(len(find_crossings(s.vertices, s.faces)))
        drift = 100.0 * (c.volume - before_volume) / before_volume
        closed = not closed_manifold_problems(s.vertices, s.faces)
        row.update(crossings=crossings, stroke_drift_pct=drift, cumulative_drift_pct=c.drift_pct,
                   tris=c.tris, slowest_tick_ms=slowest, closed=closed)
        if clean_before and crossings:
            out["crossed"] += 1
        out["not_closed"] += int(not closed)
        out["worst_stroke_drift_pct"] = max(out["worst_stroke_drift_pct"], abs(drift))
        out["cumulative_drift_pct"] = max(out["cumulative_drift_pct"], abs(c.drift_pct))
        out["most_triangles"] = max(out["most_triangles"], c.tris)
        out["slowest_tick_ms"] = max(out["slowest_tick_ms"], slowest)
        out["rows"].append(row)
        if progress is not None:
            progress(i, row)
    out["peak_memory_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return out
