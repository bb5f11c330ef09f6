"""``curlsculpt bench --soak``: random strokes through the app's controller, headless.

Each stroke is one of the things a user does with the window: press a
built-in tool into the target and lift it, drag it sideways while turning
it and lift it, hold an effect key, undo, redo or reset.  Tools, R (over the
slider's range), depths (up to the tool's height, and no deeper than the
window's floor lets a user go: the tool's lowest point R above the target's
bottom as loaded), drags (up to three tool sizes) and turns (up to 360 degrees) are drawn at random.  After every
stroke that changed the target, the target is checked: crossing triangle
pairs (exact predicates), closed and manifold, the volume change of the
stroke.  Nothing here imports Qt: the controller is the window's own.
"""
from __future__ import annotations

import gc
import os
import resource
import sys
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

#: The kinds whose volume change is a stroke's drift (``worst_stroke_drift_pct``).  Undo, redo and reset put
#: back a shape the history kept (bit for bit): the change they show is that of the strokes they take back or
#: bring again, or, for reset, the cumulative drift they return to the target as loaded (soak seed 1, stroke
#: 146: a reset counted as a stroke's -0.039 %, the worst of the run).
STROKE_KINDS = ("press", "drag", "effect")
#: A stroke that runs past this many ticks is stopped (a guard; none should).
MAX_TICKS = 2000
#: The depths a stroke is drawn from, in tool heights.
DEPTH_RANGE = (0.05, 1.0)
#: How often the soak ticks while a stroke's backstop runs in the worker (the window's timer: 60 Hz).
BACKSTOP_POLL_S = 1.0 / 60.0


def _stroke(c: SculptController, spec, rng, kind: str, r_range, depth_range):
    """A random press or drag at a random spot of the target, shifted to start above what is under it."""
    R = float(rng.uniform(*r_range))
    R = min(R, spec.sdf.max_band)
    c.set_R(R)
    c.set_tool(spec)
    v = c.session.vertices
    lo, hi = v[:, :2].min(axis=0), v[:, :2].max(axis=0)
    x, y = lo + (hi - lo) * rng.uniform(0.25, 0.75, 2)
    depth = float(rng.uniform(*depth_range) * spec.height)
    near = (np.abs(v[:, 0] - x) < spec.sdf.bounding_radius) & (np.abs(v[:, 1] - y) < spec.sdf.bounding_radius)
    top = float(v[near, 2].max()) if near.any() else float(v[:, 2].max())
    # The window's floor (LoadedTarget.clamp): keys and the pointer stop an engaged tool's lowest point
    # R above the target's bottom as loaded, so no user stroke goes deeper; the drag and its turn about
    # the vertical keep the lowest point's height.
    # Where earlier strokes dug the top below the floor, the tool stops at the floor, above the surface:
    # the stroke starts over the floor and only grazes it (press_stroke wants a depth > 0).
    top = max(top, c.target.floor)
    room = top - c.target.floor
    floored = depth > room
    depth = max(min(depth, room), 1e-9 * spec.height)
    if kind == "press":
        distance, spin = 0.0, 0.0
    else:
        distance = float(rng.uniform(0.0, 3.0) * spec.height)
        spin = float(rng.uniform(-360.0, 360.0))
    frames = int(rng.integers(16, 64))
    angle = rng.uniform(0, 2 * np.pi)
    stroke = drag_stroke(spec, R, depth, distance, frames, direction=(np.cos(angle), np.sin(angle)),
                         spin_deg=spin, lift_frames=max(2, frames // 4))
    return [(p.moved((x, y, top)), e) for p, e in stroke], dict(R=R, depth=depth, distance=distance, spin=spin,
                                                                floored=floored)


#: A tick slower than this (ms, the soak's target) is logged with what it spent (:attr:`SlowestTick.slow`).
SLOW_TICK_MS = 250.0


class _GcClock:
    """Milliseconds the garbage collector has run while installed in ``gc.callbacks``."""

    def __init__(self):
        self.ms = 0.0
        self._start = None

    def __call__(self, phase, info):
        if phase == "start":
            self._start = time.perf_counter()
        elif self._start is not None:
            self.ms += 1e3 * (time.perf_counter() - self._start)
            self._start = None


class _Compilations:
    """The numba kernels of the loaded ``curlsculpt`` modules and how many signatures each has compiled:
    a tick that compiles one (a new argument type the warm-up did not reach) names it."""

    def __init__(self):
        self._modules = -1
        self._kernels: dict = {}

    def counts(self) -> dict:
        """{kernel name: signatures compiled}."""
        if len(sys.modules) != self._modules:
            from numba.core.dispatcher import Dispatcher
            self._modules = len(sys.modules)
            for name, module in list(sys.modules.items()):
                if name.startswith("curlsculpt.") and module is not None:
                    for obj in list(vars(module).values()):
                        if isinstance(obj, Dispatcher):
                            self._kernels[f"{obj.py_func.__module__}.{obj.py_func.__name__}"] = obj
        return {name: len(k.signatures) for name, k in self._kernels.items()}


def _steal_jiffies() -> int:
    """The machine's CPU time stolen by its host (``/proc/stat``'s steal column, in clock ticks; 0 where
    there is no such file): a virtual machine's vCPU descheduled stalls a tick however cheap its work."""
    try:
        with open("/proc/stat") as fh:
            return int(fh.readline().split()[8])
    except (OSError, IndexError, ValueError):
        return 0


_GC_CLOCK = _GcClock()
_COMPILATIONS = _Compilations()


class SlowestTick:
    """The slowest of the ticks timed through it: ``ms``, ``parts``, what the engine's frame in it
    spent (``StepStats.ms``, rounded; empty for a tick that stepped no engine frame), and ``work``, what
    that frame did (splits, collapses, point-substeps advected and replayed).

    ``slow`` lists every tick over :data:`SLOW_TICK_MS` with its ``ms``, ``parts``, ``work``, the
    remesher's own stages in it (``remesher_ms``: split, collapse, flip, coarsen), the garbage
    collector's time in it (``gc_ms``, while :func:`soak` runs), the kernels it compiled (``compiled``),
    the triangles after it (``tris``), the CPU time of the ticking thread and of the whole process
    (``thread_cpu_ms``, ``process_cpu_ms``: a tick whose thread computed for much less than its wall
    time waited, on the other threads of a parallel kernel or for the core) and the CPU time the host
    stole from the machine meanwhile (``steal_ms``, from ``/proc/stat``).
    """

    def __init__(self):
        self.ms = 0.0
        self.parts: dict = {}
        self.work: dict = {}
        self.slow: list[dict] = []

    def tick(self, c: SculptController):
        """``c.tick()``, timed, with the live check held as the window holds it; its TickResult.  What it
        reads of the session is ``c.session_now``: ``c.session`` would wait for a stroke-end check or
        backstop, which a tick does not."""
        stages = getattr(c.session_now.remesher, "stage_ms", None)
        stages0 = dict(stages) if stages is not None else {}
        gc0 = _GC_CLOCK.ms
        compiled0 = _COMPILATIONS.counts()
        steal0 = _steal_jiffies()
        cpu0, process0 = time.thread_time(), time.process_time()
        live = c.live_check
        t0 = time.perf_counter()
        # As the window's tick (MainWindow.tick): the live crossing check, and the stroke-end check that
        # shares its gate, wait while the engine computes; they run between ticks.  Unheld, the live check
        # of the region a stroke swept ran on the second core beside the engine's two threads, and a tick
        # whose own thread computed 107 ms took 640 ms (soak seed 11, stroke 80).
        live.hold()
        try:
            result = c.tick()
        finally:
            live.release()
        ms = 1e3 * (time.perf_counter() - t0)
        cpu, process = 1e3 * (time.thread_time() - cpu0), 1e3 * (time.process_time() - process0)
        stats = getattr(result, "stats", None)
        parts = {} if stats is None else {k: round(v, 1) for k, v in stats.ms.items()}
        work = {} if stats is None else {k: int(getattr(stats, k)) for k in
                                         ("splits", "collapses", "advect_substeps", "replay_substeps")}
        if ms > self.ms:
            self.ms, self.parts, self.work = ms, parts, work
        if ms > SLOW_TICK_MS:
            stages = getattr(c.session_now.remesher, "stage_ms", None) or {}
            compiled = _COMPILATIONS.counts()
            self.slow.append(dict(ms=round(ms, 1), parts=parts, work=work, tris=int(len(c.session_now.faces)),
                                  remesher_ms={k: round(v - stages0.get(k, 0.0), 1) for k, v in stages.items()},
                                  gc_ms=round(_GC_CLOCK.ms - gc0, 1), thread_cpu_ms=round(cpu, 1),
                                  process_cpu_ms=round(process, 1),
                                  steal_ms=round(1e3 * (_steal_jiffies() - steal0) / os.sysconf("SC_CLK_TCK"), 1),
                                  compiled=sorted(k for k, n in compiled.items() if n > compiled0.get(k, 0))))
        return result


def tick_until_landed(c: SculptController, slowest: SlowestTick | None = None) -> float:
    """Tick, as the window's timer does (every ``BACKSTOP_POLL_S``), until the stroke's backstop has landed;
    the slowest tick (ms)."""
    slowest = SlowestTick() if slowest is None else slowest
    while c.backstop_busy:
        time.sleep(BACKSTOP_POLL_S)
        slowest.tick(c)
    return slowest.ms


def warm_up() -> None:
    """Compile (or load) the engine's and the backstop's kernels and start the backstop's worker, as the
    window does in the background at start: a soak's ticks then time the work, not the compiler."""
    c = SculptController()
    spec = make_tool("sphere", max_band=TOOL_BAND)
    top = float(c.session.vertices[:, 2].max())
    stroke = drag_stroke(spec, 0.1, 0.12, 0.2, 12, spin_deg=30.0, lift_frames=3)
    c.play_stroke([(p.moved((0.0, 0.0, top)), e) for p, e in stroke])
    while c.playing:
        c.tick()
    c.stop_stroke()
    tick_until_landed(c)
    s = c.session
    find_crossings(s.vertices, s.faces)
    from curlsculpt.core.sculpt.backstop import BackstopJob
    from curlsculpt.core.geometry.shapes import icosphere_target
    v, f = icosphere_target(0.5, 2)
    v2, f2 = np.vstack([v, v + (0.6, 0.1, 0.05)]), np.vstack([f, f + len(v)])   # two spheres crossing
    t = v2[f2]
    volume = float(np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])).sum() / 6.0)
    c.backstop_runner.submit(BackstopJob(v2, f2, find_crossings(v2, f2), volume, np.zeros(3), 0), c.session)
    c.backstop_runner.take(wait=True)


def save_crossed_stroke(directory, i: int, row: dict, before, session, pairs, stroke) -> str:
    """Write stroke ``i`` that crossed to ``directory``/``stroke{i}.npz`` (atomically); returns the path.

    Arrays: ``before_vertices`` (n, 3) and ``before_faces`` (m, 3), the mesh the stroke began on;
    ``after_vertices``, ``after_faces`` and ``pairs`` (p, 2; the soak's own check of them), what it left;
    the stroke's poses, ``positions`` (k, 3), ``rotations`` (k, 3, 3) and ``engaged`` (k,); and the row's scalars
    (``tool``, ``R``, ``depth``, ``distance``, ``spin``, ``kind``) as 0-d arrays.
    """
    import io
    import os

    from curlsculpt.core.geometry.io import write_atomically
    path = os.path.join(os.fspath(directory), f"stroke{i}.npz")
    arrays = dict(before_vertices=before[0], before_faces=before[1], after_vertices=session.vertices,
                  after_faces=session.faces, pairs=pairs,
                  positions=np.array([p.position for p, _ in stroke]),
                  rotations=np.array([p.rotation for p, _ in stroke]),
                  engaged=np.array([e for _, e in stroke], bool))
    arrays.update({k: np.array(row[k]) for k in ("tool", "R", "depth", "distance", "spin", "kind") if k in row})
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    write_atomically(path, lambda fh: fh.write(buf.getvalue()))
    return path


def soak(strokes: int = 1000, seed: int = 0, tools=None, progress=None, warm: bool = True,
         r_range=(R_MIN, R_MAX), depth_range=DEPTH_RANGE, save_crossed=None) -> dict:
    """Play ``strokes`` random strokes; returns the figures of the soak.

    Parameters
    ----------
    strokes : int, how many
    seed : int, of the random choices (the same seed plays the same soak)
    tools : list of str, the tool names to draw from (default: every built-in tool)
    progress : callable(i, row), optional, called after each stroke
    warm : bool
        First :func:`warm_up` (as the window does at start), so that no tick
        times the compiler or the worker's start.
    r_range : (float, float)
        The range R is drawn from (default: the slider's, R_MIN to R_MAX).
    depth_range : (float, float)
        The range a stroke's depth is drawn from, in tool heights (default: :data:`DEPTH_RANGE`).
    save_crossed : str or os.PathLike, optional
        A directory: each stroke that crossed is written there (:func:`save_crossed_stroke`), so that
        it can be looked at after the run (two runs of one seed part where a backstop ends near its
        give-up time, which is on the wall clock: a crossed stroke is not always played again).

    Returns
    -------
    dict: ``strokes``, ``exceptions`` (count) and ``exception_samples``,
    ``crossed`` (strokes that began on a surface without crossings and
    ended with some), ``worst_stroke_drift_pct`` (of the presses, drags and effects: :data:`STROKE_KINDS`;
    each row's ``stroke_drift_pct`` is its volume change, whatever its kind), ``cumulative_drift_pct``
    (the worst, against the target as loaded), ``most_triangles``,
    ``peak_memory_mb``, ``slowest_tick_ms`` (the window's ticks: a stroke's
    backstop runs in the worker meanwhile, the soak ticking every
    ``BACKSTOP_POLL_S`` until it lands), ``longest_backstop_s`` (from a
    stroke's end to its backstop landing, or to its giving up),
    ``backstops_given_up`` (strokes whose backstop ran past
    ``StrokeBackstop.give_up_s`` and were undone), ``not_closed`` (strokes that
    left a mesh that is not closed and manifold), ``stopped`` (strokes the engine
    ended: the fold stop or a triangle budget; each row's ``stopped`` is the reason), ``floored`` (strokes whose
    drawn depth the window's floor held up, ``LoadedTarget.floor``) and ``rows``
    (one per stroke; ``slow_ticks`` lists a stroke's ticks over :data:`SLOW_TICK_MS` with what
    they spent, :class:`SlowestTick`).
    """
    if int(strokes) != strokes or strokes < 1:
        raise ValueError(f"strokes must be a positive integer, got {strokes!r}")
    if not (len(r_range) == 2 and R_MIN <= r_range[0] <= r_range[1] <= R_MAX):
        raise ValueError(f"r_range must be (low, high) within the slider's [{R_MIN}, {R_MAX}], got {r_range!r}")
    if not (len(depth_range) == 2 and 0.0 < depth_range[0] <= depth_range[1] <= 1.0):
        raise ValueError(f"depth_range must be (low, high) tool heights within (0, 1], got {depth_range!r}")
    if warm:
        warm_up()
    if _GC_CLOCK not in gc.callbacks:
        gc.callbacks.append(_GC_CLOCK)
    try:
        return _soak(strokes, seed, tools, progress, r_range, depth_range, save_crossed)
    finally:
        gc.callbacks.remove(_GC_CLOCK)


def _soak(strokes, seed, tools, progress, r_range, depth_range, save_crossed) -> dict:
    """:func:`soak`'s strokes, its arguments checked."""
    rng = np.random.default_rng(seed)
    names = list(tools) if tools else [n for n in tool_names() if n != "bunny_low"]
    specs = {}
    c = SculptController()
    kinds, weights = list(KINDS), np.array(list(KINDS.values()))
    out = {"strokes": int(strokes), "exceptions": 0, "exception_samples": [], "crossed": 0,
           "worst_stroke_drift_pct": 0.0, "cumulative_drift_pct": 0.0, "most_triangles": c.tris,
           "slowest_tick_ms": 0.0, "longest_backstop_s": 0.0, "not_closed": 0, "backstops_given_up": 0, "floored": 0,
           "stopped": 0,
           "rows": []}
    given_up = 0
    crossings = 0
    for i in range(int(strokes)):
        kind = str(rng.choice(kinds, p=weights / weights.sum()))
        before_volume, clean_before = c.volume, crossings == 0
        row = {"stroke": i, "kind": kind}
        slowest = SlowestTick()
        stopped = None                          # the engine's reason, where it ended the stroke (a fold, a budget)
        try:
            if kind in ("press", "drag"):
                name = str(rng.choice(names))
                if name not in specs:
                    specs[name] = make_tool(name, max_band=TOOL_BAND)
                spec = specs[name]
                stroke, params = _stroke(c, spec, rng, kind, r_range, depth_range)
                if save_crossed is not None:
                    before = (c.session.vertices.copy(), c.session.faces.copy())
                row.update(tool=name, **params)
                out["floored"] += int(params["floored"])
                c.reports.stop_notice = None
                c.play_stroke(stroke, exact=False)      # as a user's stroke: within the frame budget
                for _ in range(MAX_TICKS):
                    if not c.playing:
                        break
                    slowest.tick(c)
                    # The engine's reason, as the window's status bar gets it: the controller's tick lifts a
                    # stopped stroke's tool, which clears the session's own stroke_stopped in the same tick.
                    stopped = stopped or c.reports.stop_notice
                c.stop_stroke()
                tick_until_landed(c, slowest)
            elif kind == "effect":
                effect = str(rng.choice(EFFECTS))
                row["effect"] = effect
                c.set_effect(effect)
                c.effect_key(int(rng.choice([1, -1])))
                for _ in range(int(rng.integers(5, 40))):
                    slowest.tick(c)
                c.effect_release()
                tick_until_landed(c, slowest)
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
        pairs = find_crossings(s.vertices, s.faces)
        crossings = int(len(pairs))
        drift = 100.0 * (c.volume - before_volume) / before_volume
        closed = not closed_manifold_problems(s.vertices, s.faces)
        row.update(crossings=crossings, stroke_drift_pct=drift, cumulative_drift_pct=c.drift_pct,
                   tris=c.tris, slowest_tick_ms=slowest.ms, slowest_tick_parts=slowest.parts,
                   slowest_tick_work=slowest.work, slow_ticks=slowest.slow, closed=closed,
                   backstop_s=c.longest_backstop_s,
                   given_up=c.backstops_given_up - given_up, stopped=stopped)
        out["stopped"] += int(stopped is not None)
        c.longest_backstop_s = 0.0
        given_up = c.backstops_given_up
        out["backstops_given_up"] = given_up
        if clean_before and crossings:
            out["crossed"] += 1
            if save_crossed is not None and kind in ("press", "drag"):
                save_crossed_stroke(save_crossed, i, row, before, s, pairs, stroke)
        out["not_closed"] += int(not closed)
        if kind in STROKE_KINDS:
            out["worst_stroke_drift_pct"] = max(out["worst_stroke_drift_pct"], abs(drift))
        out["cumulative_drift_pct"] = max(out["cumulative_drift_pct"], abs(c.drift_pct))
        out["most_triangles"] = max(out["most_triangles"], c.tris)
        out["slowest_tick_ms"] = max(out["slowest_tick_ms"], slowest.ms)
        out["longest_backstop_s"] = max(out["longest_backstop_s"], row["backstop_s"])
        out["rows"].append(row)
        if progress is not None:
            progress(i, row)
    out["peak_memory_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return out
