"""Benchmark scenarios for ``curlsculpt bench``.

Each scenario presses a tool into an earth slab and lifts it disengaged.  All
slabs share one top spacing ``h = 2/70`` (the 11k slab is 2 x 2 units; each
larger slab doubles the side), so the band holds the same vertices whatever
the slab's size: work should follow the band, not the mesh.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from curlsculpt.core.flow.motion import Pose
from curlsculpt.core.geometry.io import write_atomically
from curlsculpt.core.geometry.mesh import closed_manifold_problems, min_angles_deg, self_intersections, signed_volume
from curlsculpt.core.geometry.shapes import box_grid, earth_slab
from curlsculpt.core.scenes import (
    session_figures,
    aim_site,
    drag_stroke,
    highest_under,
    make_target,
    press_stroke,
    run_drag,
    run_footprint,
    run_press,
    run_print,
    surface_height,
)
from curlsculpt.core.sculpt.remesher import Remesher
from curlsculpt.core.sculpt.session import SculptSession
from curlsculpt.core.sculpt.stats import remesh_share_pct, replay_per_advect
from curlsculpt.core.tool.library import RESOURCES
from curlsculpt.core.tool.spec import make_tool

#: Top-grid squares per side for ~11k, ~45k, ~180k, ~720k triangles.
SLAB_SIZES = {"11k": 70, "45k": 140, "180k": 280, "720k": 560}
SLAB_SPACING = 2.0 / 70


def bench_scenarios(quick: bool = False, tools=None, target=None) -> list[dict]:
    """The scenario list: each tool (default sphere and bunny) on each slab size.

    With ``target`` (a library name or a file) each tool presses that target
    once instead of the slab series.
    """
    tools = tools or ["sphere", "bunny"]
    if target is not None:
        return [{"scenario": f"{tool}-press-{target}", "tool": tool, "target": target} for tool in tools]
    sizes = ["11k", "45k"] if quick else list(SLAB_SIZES)
    return [{"scenario": f"{tool}-press-{size}", "tool": tool, "slab": size}
            for tool in tools for size in sizes]


def run_bench_scenario(scenario: dict, remesh: bool = True, frames: int = 40,
                       R: float = 0.1, depth: float = 0.12, repeats: int = 3, field: str = "paper") -> dict:
    """Run one scenario ``repeats`` times; returns the figures of one table row.

    ``field``: the session's field (``"paper"``, as the table in
    docs/benchmarks.md was measured, or ``"lever"``).

    A press has only 20 engaged frames, too few for one run's timings to
    be steady (docs/benchmarks.md, "Remeshing on"); the row pools the
    frames of all runs (median frame, share of the summed times).  The mesh
    figures are those of the last run (every run does the same work).
    """
    if int(repeats) != repeats or repeats < 1:
        raise ValueError(f"repeats must be a positive integer, got {repeats!r}")

    if "slab" in scenario:
        n = SLAB_SIZES[scenario["slab"]]
        vertices, faces = earth_slab(n, size=n * SLAB_SPACING, thickness=0.5)
        top = 0.0
    else:
        vertices, faces, top = make_target(scenario["target"])
    spec = make_tool(scenario["tool"], max_band=0.2)
    stroke = [(p.moved((0, 0, top)), e) for p, e in press_stroke(spec, R, depth, frames)]
    # Warm up every kernel the stroke calls (compile or load from cache,
    # once a process) outside the timing.
    warm = SculptSession(vertices, faces, spec.sdf, stroke[0][0], R=R, field=field,
                         remesher=Remesher(spec.sdf.spacing) if remesh else None)
    for p, e in stroke[1:]:
        warm.step(p, e)
    live = []
    for _ in range(int(repeats)):
        session = SculptSession(vertices, faces, spec.sdf, stroke[0][0], R=R, field=field,
                                remesher=Remesher(spec.sdf.spacing) if remesh else None)
        stats = [session.step(p, e) for p, e in stroke[1:]]
        live += [s for s in stats if s.engaged and s.vertices_advected]
    engine_ms = np.array([s.engine_ms for s in live])
    advect_ms = np.array([s.ms.get("advect", 0.0) for s in live])
    work = np.array([s.vertices_advected * s.substeps for s in live], dtype=float)
    med = float(np.median(engine_ms))
    return {
        "scenario": scenario["scenario"], "tris": int(len(faces)), "frames": len(stats),
        "engine_ms_per_frame": med, "fps": 1e3 / med if med > 0 else float("inf"),
        "vertices_moved_per_frame": float(np.mean([s.vertices_moved for s in live])),
        "vertices_advected_per_frame": float(np.mean([s.vertices_advected for s in live])),
        "ns_per_vertex_substep": float(1e6 * advect_ms.sum() / work.sum()),
        "volume_before": float(signed_volume(vertices, faces)), "volume_after": float(session.volume),
        "drift_pct": float(session.drift_pct), "tris_after": int(len(session.faces)),
        "remesh": bool(remesh),
        "remesh_share_pct": remesh_share_pct(live),
        "replay_per_advect": replay_per_advect(live),
        "ms_by_stage": {k: float(np.median([s.ms.get(k, 0.0) for s in live]))
                        for k in ("plan", "cull", "advect", "remesh", "replay", "volume")},
    }


#: ``bench --scales``: the scale factors and the offset of the moved run.
SCALES = (1e-3, 1.0, 1e3)
MOVED_BY = 1e3


def scales_table(scenes=("press", "footprint"), scales=SCALES, moved_by: float = MOVED_BY) -> list[dict]:
    """The default press and the footprint on the default slab scaled by ``scales`` and moved by ``moved_by``.

    Tool, R and depths follow the target's scale (``scenes.scene_unit``).
    Columns: the scene, the scale and offset, triangles after, against the
    unit run (percent), drift, crossing pairs (exact), and the print depth
    divided by the scale.
    """
    v, f = earth_slab()
    rows = []
    for scene in scenes:
        unit_tris = None
        for scale, offset in [(sc, 0.0) for sc in scales] + [(1.0, moved_by)]:
            target = (v * scale + offset, f)
            r = run_press(target=target) if scene == "press" else run_print(scene, target=target)
            s = r.pop("session")
            if scale == 1.0 and offset == 0.0:
                unit_tris = r["tris_after"]
            rows.append({"scene": scene, "scale": scale, "moved_by": offset, "unit": r["unit"],
                         "tris_after": r["tris_after"], "drift_pct": r["drift_pct"],
                         "crossings": int(len(self_intersections(s.vertices, s.faces))),
                         "print_depth_over_scale": r["print_depth"] / scale})
        for row in rows:
            if row["scene"] == scene:
                row["tris_vs_unit_pct"] = 100.0 * (row["tris_after"] - unit_tris) / unit_tris
    return rows


def field_kernel_table(repeats: int = 9, replay_points: int = 4000) -> list[dict]:
    """Nanoseconds per point-substep of the path-line kernels (``integrate.advect_batch``) at the footprint's end.

    Two workloads from the played footprint (:func:`run_footprint`): a live
    frame (the vertices in the last engaged frame's bounding sphere, through
    that frame) and a replay (the rest positions of ``replay_points`` moved
    vertices, through the whole recording).  The serial kernel, and the
    parallel one on 1 and 2 threads, run ``repeats`` times each on a fresh
    copy; a row gives the least time per point-substep (thread CPU time on
    one thread, wall time on two: on shared cores the 2-thread figure is the
    noisiest).
    """
    import time

    import numba

    from curlsculpt.core.flow.field_arrays import PathBatch
    from curlsculpt.core.flow.integrate import advect_batch, field_params

    r = run_footprint()
    session = r["session"]
    rec, tool = session.recordings[0], session.tools[0]
    frames = rec.arrays()
    b = frames.bound
    field = field_params(tool, session.R, session.falloff, session.lever, session.carves[0])   # as the session's
    last = rec.n_frames - 1
    live = np.flatnonzero(((session.vertices - b[last, :3]) ** 2).sum(axis=1) < b[last, 3] ** 2)
    moved = np.flatnonzero((session.rest != session.vertices).any(axis=1))
    rest = np.array(session.rest[moved[np.linspace(0, len(moved) - 1, min(replay_points, len(moved))).astype(int)]],
                    order="C")
    workloads = {"live frame": (session.vertices, live, last, last + 1),
                 "replay": (rest, np.arange(len(rest), dtype=np.int64), 0, rec.n_frames)}
    threads = numba.get_num_threads()
    rows = []
    try:
        for name, (points, index, f0, f1) in workloads.items():
            row = {"workload": name, "points": int(len(index))}
            for label, parallel, n in (("serial_ns", False, 1), ("threads1_ns", True, 1), ("threads2_ns", True, 2)):
                numba.set_num_threads(min(n, threads))
                best = np.inf
                for _ in range(repeats + 1):        # the first call may compile or load the kernel
                    pts, done = points.copy(), np.zeros(len(index), np.int64)
                    t0, c0 = time.perf_counter(), time.thread_time()
                    advect_batch(PathBatch(pts, index, np.zeros(len(index), np.bool_), done), f0, f1, frames,
                                 tool.kernel_args(), field, parallel)
                    best = min(best, time.thread_time() - c0 if n == 1 else time.perf_counter() - t0)
                row["point_substeps"] = int(done.sum())
                row[label] = 1e9 * best / max(int(done.sum()), 1)
            rows.append(row)
    finally:
        numba.set_num_threads(threads)
    return rows


def footprint_table(ratios=(1.25, 1.5, 2.0, 3.0)) -> list[dict]:
    """Drift against split length, replay on and off, for the footprint scene."""

    spacing = make_tool("foot", max_band=0.2).sdf.spacing
    rows = []
    for ratio in ratios:
        for placement in ("replay", "midpoint"):
            remesher = Remesher(spacing, stretch_ratio=ratio, placement=placement, band_detail=True)
            r = run_footprint(remesher=remesher)
            s = r.pop("session")
            pairs = self_intersections(s.vertices, s.faces)
            rows.append({"scenario": f"footprint-split{ratio:g}-{placement}",
                         "split_length": ratio * remesher.base_length, "placement": placement,
                         "tris_before": r["tris_before"], "tris_after": r["tris_after"],
                         "drift_pct": r["drift_pct"], "self_intersections": int(len(pairs)),
                         "fallbacks": remesher.fallbacks, "splits": r["splits"],
                         "collapses": r["collapses"], "engine_ms_per_frame": r["engine_ms_per_frame"],
                         "remesh_share_pct": r["remesh_share_pct"],
                         "replay_per_advect": r["replay_per_advect"]})
    return rows


def drag_table(depths=(0.1, 0.12, 0.15, 0.3), R: float = 0.1, length: float = 0.6,
               frames: int = 160) -> list[dict]:
    """Sphere drags at several depths: mesh growth, cost and self-intersections.

    The sphere (radius 0.3) is pressed ``depth`` into the default slab in a
    quarter of the frames, then dragged ``length`` along x.  Drags deeper
    than R squeeze two sheets of the surface against the tool's front,
    where chords of the sheets can cross (see docs/limits.md).
    ``vertices_inside_tool`` counts the vertices deeper inside the tool
    than ``constants.INSIDE_TOLERANCE * R`` (the session's own test).
    """

    v, f, top = make_target("slab")
    spec = make_tool("sphere")
    rows = []
    for depth in depths:
        stroke = [(p.moved((0, 0, top)), e) for p, e in drag_stroke(spec, R, depth, length, frames)]
        remesher = Remesher(spec.sdf.spacing)
        s = SculptSession(v, f, spec.sdf, stroke[0][0], R=R, remesher=remesher, field="paper")
        ms = [s.step(p, e).engine_ms for p, e in stroke[1:]]
        pairs = self_intersections(s.vertices, s.faces)
        rows.append({"scenario": f"sphere-drag-{depth:g}", "depth": depth, "tris_before": int(len(f)),
                     "tris_after": int(len(s.faces)), "engine_ms_per_frame": float(np.median(ms)),
                     "max_frame_ms": float(max(ms)), "drift_pct": float(s.drift_pct),
                     "min_angle_deg": float(min_angles_deg(s.vertices, s.faces).min()),
                     "vertices_inside_tool": int(len(s.vertices_inside_tool())), "self_intersections": int(len(pairs)),
                     "closed_manifold": not closed_manifold_problems(s.vertices, s.faces),
                     "flips": remesher.n_flips, "pushed_out": remesher.pushed_out})
    return rows


def long_stroke(frames: int = 2100, R: float = 0.1, depth: float = 0.05, speed: float = 0.005,
                circle: bool = False) -> dict:
    """A long engaged stroke: the replay cost of new vertices against the frame number.

    Default: the sphere pressed ``depth`` into a long slab (h = 2/76) and
    dragged straight along x at ``speed`` units per frame, so no region is
    swept twice.  ``circle=True`` circles over the default slab instead, the
    worst case: every lap sweeps the same material again and an exact
    replay has to integrate through every earlier visit.
    """

    spec = make_tool("sphere")
    h = 2.0 / 76
    if circle:
        v, f = earth_slab()
        radius = 0.45
        start = np.array([radius, 0.0])
    else:
        length = frames * speed + 1.6
        v, f = earth_slab(int(round(length / h)), size=length, size_y=1.2)
        start = np.array([-length / 2 + 0.8, 0.0])
    z = -depth - spec.lowest
    lead = 10  # frames to press in

    def pose(k):
        s = speed * max(k - lead, 0)
        if circle:
            a = s / radius
            xy = radius * np.array([np.cos(a), np.sin(a)])
        else:
            xy = start + np.array([s, 0.0])
        return Pose([xy[0], xy[1], z + (1.05 * R + depth) * max(lead - k, 0) / lead])

    s = SculptSession(v, f, spec.sdf, pose(0), R=R, remesher=Remesher(spec.sdf.spacing), field="paper")
    stats = [s.step(pose(k)) for k in range(1, frames + 1)]

    def window(c):
        part = stats[c - 50:c + 50]
        return {"frame": c, "replay_ms": float(np.median([x.ms.get("replay", 0.0) for x in part])),
                "remesh_ms": float(np.median([x.ms.get("remesh", 0.0) for x in part])),
                "engine_ms": float(np.median([x.engine_ms for x in part])),
                "tris": int(np.median([x.tris for x in part])),
                "replay_per_advect": replay_per_advect(part),
                "remesh_share_pct": remesh_share_pct(part)}
    return {"stroke": "circle" if circle else "straight", "frames": frames,
            "tris_before": int(len(f)), "windows": [window(c) for c in (100, 1000, 2000)],
            "drift_pct": float(s.drift_pct)}


def format_cell(value) -> str:
    """A table cell: floats to 4 significant digits (integers past 1e5 in full), the rest as str."""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.4g}" if abs(value) < 1e5 else f"{value:.0f}"
    return str(value)


def markdown_table(rows: list[dict], columns: list[str]) -> str:
    """``rows`` as a GitHub markdown table of ``columns`` (missing cells empty)."""
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(format_cell(r.get(c, "")) for c in columns) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def write_docs_table(path, name: str, table: str) -> None:
    """Replace the text between ``<!-- bench:NAME -->`` and ``<!-- /bench:NAME -->`` in ``path``.

    The file is rewritten atomically (temporary file, then rename).

    Raises
    ------
    ValueError
        If the file lacks the pair of markers.
    """
    path = Path(path)
    text = path.read_text(encoding="utf-8")
    start, end = f"<!-- bench:{name} -->\n", f"<!-- /bench:{name} -->"
    i, j = text.find(start), text.find(end)
    if i < 0 or j < i:
        raise ValueError(f"{path} has no '{start.strip()}' ... '{end}' markers for the {name} table")
    new = text[:i + len(start)] + table + text[j:]
    write_atomically(path, lambda fh: fh.write(new), mode="w")


#: ``press-grid-3x3``: nine presses of the default sphere, 0.06 deep (below the untouched top), in a
#: 3 x 3 grid 0.36 apart centred on the target's middle; 60 frames each (30 down engaged, 30 up lifted).
GRID_PRESS = {"rows": 3, "spacing": 0.36, "depth": 0.06, "frames": 60}

#: ``spin-foot-270-thin``: the thin target, a closed 2 x 2 box 0.33 thick (``box_grid`` with 44 x 44
#: x 6 cells: 9,856 triangles), its top at z = 0.
THIN_TARGET = {"extent": (2.0, 2.0, 0.33), "counts": (44, 44, 6)}

#: ``press-deep-0.45``: the default slab's top (2 x 2, 76 squares a side) 1.0 thick instead of 0.5,
#: so a press 0.45 deep leaves 0.55 of slab under the sphere (the default slab would leave 0.05,
#: less than R).
DEEP_SLAB = {"n": 76, "size": 2.0, "thickness": 1.0}

#: ``pit_open``: a pit is open when the vertical line at its centre goes at least this share of the
#: press depth below the untouched top before it meets the surface.
PIT_OPEN_SHARE = 0.8


def grid_centres(rows: int = 3, spacing: float = 0.36, centre=(0.0, 0.0)) -> np.ndarray:
    """(rows * rows, 2) float64: the (x, y) of a square grid ``spacing`` apart centred on ``centre``.

    Row by row: x varies fastest, then y, both increasing.
    """
    if int(rows) != rows or rows < 1:
        raise ValueError(f"rows must be a positive integer, got {rows!r}")
    if not (np.isfinite(spacing) and spacing > 0):
        raise ValueError(f"spacing must be a positive length, got {spacing!r}")
    offsets = (np.arange(int(rows)) - (int(rows) - 1) / 2.0) * float(spacing)
    X, Y = np.meshgrid(offsets, offsets, indexing="xy")
    return np.column_stack([X.ravel(), Y.ravel()]) + np.asarray(centre, dtype=np.float64)[:2]


def thin_target(extent=THIN_TARGET["extent"], counts=THIN_TARGET["counts"]) -> tuple[np.ndarray, np.ndarray]:
    """The thin figure of ``spin-foot-270-thin``: a closed box (:func:`box_grid`), its top at z = 0.

    Centred on the z axis in x and y, so a headless scene aims at its middle; ``extent[2]`` thick
    (z from ``-extent[2]`` to 0).  Returns (vertices (n, 3) float64, faces (m, 3) int64, outward).
    """
    v, f = box_grid(extent, counts)
    v = v - np.array([0.0, 0.0, v[:, 2].max()])
    return np.ascontiguousarray(v), f


def deep_slab() -> tuple[np.ndarray, np.ndarray]:
    """The slab of ``press-deep-0.45``: :func:`earth_slab` with :data:`DEEP_SLAB` (top at z = 0)."""
    return earth_slab(DEEP_SLAB["n"], size=DEEP_SLAB["size"], thickness=DEEP_SLAB["thickness"])


def pit_measure(vertices: np.ndarray, faces: np.ndarray, x: float, y: float, top: float,
                depth: float, share: float = PIT_OPEN_SHARE) -> tuple[bool, float]:
    """Whether the pit a press ``depth`` deep left at (x, y) is open: ``(pit_open, pit_depth)``.

    The measure: a vertical ray cast down at (x, y) from above the mesh; its first hit is the
    highest point where the vertical line meets the surface
    (:func:`curlsculpt.core.scenes.surface_height`: every triangle whose projection on the xy plane
    holds (x, y), barycentric to 1e-12 so a line through an edge or a vertex still hits; triangles
    edge-on to the line are skipped, their neighbours hold the hit).  ``pit_depth`` is how far below
    the untouched ``top`` that first hit lies (``inf`` if the line misses the mesh: a hole through
    it).  The pit is open when ``pit_depth >= share * depth`` (default 0.8): the ray reaches the
    pit's floor (about ``top - depth``), not a mound or a lid of material closed over it.
    """
    if not (np.isfinite(depth) and depth > 0):
        raise ValueError(f"depth must be a positive number, got {depth!r}")
    hit = surface_height(np.asarray(vertices, dtype=np.float64), np.asarray(faces), float(x), float(y))
    pit_depth = float("inf") if not np.isfinite(hit) else float(top - hit)
    return bool(pit_depth >= share * depth), pit_depth


def press_grid(rows: int = GRID_PRESS["rows"], spacing: float = GRID_PRESS["spacing"],
               depth: float = GRID_PRESS["depth"], frames: int = GRID_PRESS["frames"], R: float = 0.1,
               target="slab", check_crossings: bool = False, **session_kw) -> dict:
    """The default sphere pressed ``rows x rows`` times in a grid, one session, each press lifted.

    The presses go row by row over :func:`grid_centres` around the target's middle
    (:func:`curlsculpt.core.scenes.aim_site`).  Each comes down engaged from ``1.05 R`` above the
    highest point under the tool (the rims the earlier presses raised), to ``depth`` below the
    untouched top, and lifts disengaged in the same session (:func:`press_stroke` with ``rim``);
    between presses the lifted tool moves to the next start in one disengaged frame.
    ``session_kw`` go to :class:`SculptSession` (``field=...``).

    Returns :func:`play_stroke`'s figures plus ``presses``, ``spike_height`` (the highest point of
    the result above the untouched top), ``spike_ratio`` (that over ``depth``),
    ``crossings_resolved`` (summed over the frames' StepStats, 0 where they have none) and the
    ``session``.
    """
    vertices, faces, _ = make_target(target)
    spec = make_tool("sphere", max_band=max(R, 0.2))
    x0, y0, top = aim_site(vertices, spec.sdf.bounding_radius)
    session, stats, stopped = None, [], None
    for x, y in grid_centres(rows, spacing, (x0, y0)):
        rim = 0.0 if session is None else max(0.0, highest_under(session.vertices, x, y,
                                                                 spec.sdf.bounding_radius) - top)
        stroke = [(p.moved((0.0, 0.0, top)), e) for p, e in press_stroke(spec, R, depth, frames, xy=(x, y), rim=rim)]
        if session is None:
            session = SculptSession(vertices, faces, spec.sdf, stroke[0][0], R=R, falloff="paper",
                                    remesher=Remesher(spec.sdf.spacing), check_crossings=check_crossings,
                                    **session_kw)
        else:
            stats.append(session.step(stroke[0][0], False))
        for pose, on in stroke[1:]:
            stats.append(session.step(pose, on))
            stopped = stopped or session.stroke_stopped
    spike = float(session.vertices[:, 2].max() - top)
    return {"tool": spec.name, "target": target if isinstance(target, str) else "mesh",
            **session_figures(session, stats, vertices, faces, stopped, check_crossings),
            "presses": int(rows) ** 2, "press_depth": float(depth), "spike_height": spike,
            "spike_ratio": spike / float(depth),
            "crossings_resolved": int(sum(getattr(s, "crossings_resolved", 0) for s in stats)),
            "session": session}


def press_deep(depth: float = 0.45, check_crossings: bool = False, **kw) -> dict:
    """The default sphere pressed ``depth`` into :func:`deep_slab` and lifted: it must leave an open pit.

    :func:`run_press`'s figures plus ``pit_open`` and ``pit_depth`` (:func:`pit_measure` at the
    press centre, against the slab's top before the press).  ``kw`` go to :func:`run_press`.
    """
    vertices, faces = deep_slab()
    r = run_press(target=(vertices, faces), depth=depth, check_crossings=check_crossings, **kw)
    s = r["session"]
    r["pit_open"], r["pit_depth"] = pit_measure(s.vertices, s.faces, *r["aim"], float(vertices[:, 2].max()), depth)
    return r


#: The strokes of ``curlsculpt bench --integrity``: (name, what it plays).
#: Each is a stroke a user can make with the defaults (R = 0.1, paper
#: falloff unless a print scene says otherwise).  A case takes the check flag
#: and keywords for the scene it plays (``field=...``, see :func:`integrity_table`).
INTEGRITY_CASES = (
    ("press-foot", lambda c, **kw: run_press(tool="foot", check_crossings=c, **kw)),
    ("press-bunny", lambda c, **kw: run_press(tool="bunny", check_crossings=c, **kw)),
    ("spin-sphere-0.03-180", lambda c, **kw: run_drag(mode="paper", depth=0.03, distance=0.0, spin_deg=180.0,
                                                      check_crossings=c, **kw)),
    ("spin-sphere-0.05-60", lambda c, **kw: run_drag(mode="paper", depth=0.05, distance=0.0, spin_deg=60.0,
                                                     check_crossings=c, **kw)),
    ("drag-bunny-0.085", lambda c, **kw: run_drag(mode="paper", tool="bunny", depth=0.085, distance=0.6,
                                                  check_crossings=c, **kw)),
    ("drag-sphere-R-deep", lambda c, **kw: run_drag(mode="paper", depth=0.1, distance=0.6, check_crossings=c, **kw)),
    ("drag-sphere-0.15", lambda c, **kw: run_drag(mode="paper", depth=0.15, distance=0.6, check_crossings=c, **kw)),
    ("footprint-on-handprint", lambda c, **kw: _print_on_print(("handprint", "footprint"), c, **kw)),
    ("three-footprints", lambda c, **kw: _print_on_print(("footprint",) * 3, c, **kw)),
    # The open hand dragged about R deep (0.092) and 0.365 along +x on the default slab.
    ("drag-hand-R-deep", lambda c, **kw: run_drag(mode="paper", tool="hand", depth=0.092, distance=0.365, R=0.1,
                                                  check_crossings=c, **kw)),
    # Nine sphere presses 0.06 deep, 0.36 apart (GRID_PRESS), in one session.
    ("press-grid-3x3", lambda c, **kw: press_grid(check_crossings=c, **kw)),
    # The left foot spun 270 degrees about the vertical, 0.08 deep, in the middle of the thin target.
    ("spin-foot-270-thin", lambda c, **kw: run_drag(mode="paper", tool="foot", target=thin_target(), depth=0.08,
                                                    distance=0.0, spin_deg=270.0, check_crossings=c, **kw)),
    # The sphere pressed 0.45 deep (past its radius, 0.3) into the 1.0-thick slab and lifted.
    ("press-deep-0.45", lambda c, **kw: press_deep(0.45, check_crossings=c, **kw)),
)

#: Columns a case adds to its integrity row when its scene reports them.
INTEGRITY_EXTRAS = ("spike_height", "spike_ratio", "pit_open", "pit_depth")


def _print_on_print(scenes, check_crossings: bool, **kw) -> dict:
    """Print scenes played one after the other at the same spot, each on the last one's result."""
    target, first, splits = "slab", None, 0
    for scene in scenes:
        result = run_print(scene, target=target, check_crossings=check_crossings, **kw)
        first = first or result
        splits += result["splits"]
        s = result["session"]
        target = (s.vertices.copy(), s.faces.copy())
    result.update(tris_before=first["tris_before"], volume_before=first["volume_before"], splits=splits,
                  drift_pct=100.0 * (result["volume_after"] - first["volume_before"]) / first["volume_before"])
    return result


def integrity_table(check_crossings: bool = True, names=None, field: str | None = None) -> list[dict]:
    """Every :data:`INTEGRITY_CASES` stroke: crossings after it (exact predicates), drift, growth, cost.

    Columns: triangles before and after, drift, crossing pairs after the
    stroke, closed and manifold, the vertices off the exact surface
    (``SculptSession.off_surface``), whether the engine stopped the stroke,
    ``crossings_resolved`` (the scene's count, 0 where it reports none),
    engine ms per engaged frame (median and
    max, the crossing check excluded), and with ``check_crossings`` the
    frames that left crossings, the first such frame and the check's
    median ms per frame; a case's own measures (:data:`INTEGRITY_EXTRAS`:
    ``spike_height`` and ``spike_ratio`` of the press grid, ``pit_open`` and
    ``pit_depth`` of the deep press) where it has them.  ``names`` picks
    cases by name.  ``field`` (``"paper"`` or ``"lever"``) goes to every
    case's scene; None leaves the scene's default (the keyword is not passed).
    """
    kw = {} if field is None else {"field": field}
    rows = []
    for name, play in INTEGRITY_CASES:
        if names and name not in names:
            continue
        r = play(check_crossings, **kw)
        s = r.pop("session")
        rows.append({"case": name, "tris_before": r["tris_before"], "tris_after": r["tris_after"],
                     "drift_pct": r["drift_pct"], "crossings": int(len(self_intersections(s.vertices, s.faces))),
                     "closed_manifold": not closed_manifold_problems(s.vertices, s.faces),
                     "off_surface": r["off_surface"], "stopped": bool(r["stopped"]),
                     "crossings_resolved": int(r.get("crossings_resolved", 0) or 0),
                     "engine_ms_per_frame": r["engine_ms_per_frame"], "max_frame_ms": r["max_frame_ms"],
                     **{k: r[k] for k in ("crossing_frames", "unresolved_frames", "first_crossing_frame",
                                          "check_ms_per_frame") if k in r},
                     **{k: r[k] for k in INTEGRITY_EXTRAS if k in r}})
    return rows


#: ``bench --field-cost``: the strokes whose engine cost the lever band may raise at most 1.5 times
#: (issue 22): the default press (``curlsculpt run press``) and the footprint.
FIELD_COST_CASES = (("press", lambda field: run_press(field=field)),
                    ("footprint", lambda field: run_print("footprint", field=field)))


def field_cost_table(repeats: int = 3) -> list[dict]:
    """Engine ms per engaged frame of each :data:`FIELD_COST_CASES` stroke with the paper's field and the lever band.

    Both fields play in the same run, interleaved (paper, lever, paper,
    lever, ...), after one warm-up of each (kernels compiled or loaded, the
    tools' grids cached); a row gives each field's median over the runs of
    the per-run median engaged frame, their ratio, each field's slowest
    frame, triangles after and crossing pairs after the stroke.
    """
    if int(repeats) != repeats or repeats < 1:
        raise ValueError(f"repeats must be a positive integer, got {repeats!r}")
    rows = []
    for name, play in FIELD_COST_CASES:
        for field in ("paper", "lever"):
            play(field)
        runs = {"paper": [], "lever": []}
        last = {}
        for _ in range(int(repeats)):
            for field in ("paper", "lever"):
                r = play(field)
                runs[field].append((r["engine_ms_per_frame"], r["max_frame_ms"]))
                last[field] = r
        row = {"case": name}
        for field in ("paper", "lever"):
            r = last[field]
            s = r.pop("session")
            row[f"{field}_ms"] = float(np.median([m for m, _ in runs[field]]))
            row[f"{field}_max_ms"] = float(np.median([x for _, x in runs[field]]))
            row[f"{field}_tris"] = int(r["tris_after"])
            row[f"{field}_crossings"] = int(len(self_intersections(s.vertices, s.faces)))
        row["ratio"] = row["lever_ms"] / row["paper_ms"]
        rows.append(row)
    return rows


#: ``bench --growth``: the strokes of issue 14's growth cases.  A bend of the
#: 75k-triangle bunny (the statue), the default sphere drag on a slab of
#: 327k triangles (``earth_slab(336)``) and on the default slab, shallow
#: drags (0.05 deep) on both, 8 shallow drags back and forth, and a sweep
#: of 12 shallow drags (0.04 to 0.08 deep, 0.8 long) on three slab sizes.
GROWTH_DRAGS = (("drag-slab-327k", 336, None), ("drag-slab-327k-0.05", 336, 0.05), ("drag-slab-16k", 76, None),
                ("drag-slab-16k-0.05", 76, 0.05))


def _deviation(vertices, faces, reference_vertices, reference_faces) -> tuple[float, float]:
    """(99th percentile, largest) distance of ``vertices`` from the reference mesh's surface (scene units)."""
    import igl
    d2, _, _ = igl.point_mesh_squared_distance(np.ascontiguousarray(vertices),
                                               np.ascontiguousarray(reference_vertices),
                                               np.ascontiguousarray(reference_faces, dtype=np.int64))
    d = np.sqrt(d2)
    return float(np.percentile(d, 99)), float(d.max())


def repeated_drags(remesher: Remesher, strokes: int = 8, n: int = 76, depth: float = 0.05,
                   length: float = 0.8, frames: int = 80):
    """Shallow sphere drags back and forth over one lane of a slab, each lifted before the next.

    Stroke k goes ``length`` along +x (k even) or -x (k odd), centred on
    the origin, ``depth`` below the highest point of the target under the
    tool's start (the ridge the last stroke left).  Returns the session,
    the triangles after each stroke and the slowest frame (ms).
    """
    v, f = earth_slab(n)
    spec = make_tool("sphere", max_band=0.2)
    R = 0.1
    session, counts, slowest = None, [], 0.0
    for k in range(int(strokes)):
        d = 1.0 if k % 2 == 0 else -1.0
        x0 = -0.5 * length * d
        rim = 0.0 if session is None else max(0.0, highest_under(session.vertices, x0, 0.0,
                                                                 spec.sdf.bounding_radius))
        stroke = [(p.moved((x0, 0.0, rim)), e)
                  for p, e in drag_stroke(spec, R, depth, length, frames, direction=(d, 0.0), lift_frames=10)]
        if session is None:
            session = SculptSession(v, f, spec.sdf, stroke[0][0], R=R, remesher=remesher, field="paper")
        else:
            session.step(stroke[0][0], False)
        for pose, on in stroke[1:]:
            slowest = max(slowest, session.step(pose, on).engine_ms)
        counts.append(int(len(session.faces)))
    return session, counts, slowest


def growth_table(drags=GROWTH_DRAGS, bend_target=RESOURCES / "bunny.off") -> list[dict]:
    """Triangle growth before (no coarsening, length splits) and after (the defaults), for each growth case.

    Columns: the case, ``remesher`` (``before``: ``Remesher(coarsen_ratio=None)``
    and ``EffectStroke(stretch_ratio=None, coarsen_ratio=None)``, the
    remeshing before issue 14; ``after``: the defaults), triangles before
    and after (``tris_most``: the most after any stroke of a repeated
    case), drift, crossing pairs (exact predicates), ``deviation`` and
    ``deviation_p99``: the largest and the 99th-percentile distance of the
    result's vertices from the *before* result's surface in base lengths
    (0 for the before row; small: the shape, the print, is kept), the print measure (``mark_height``: how far the
    drag's ridge rises above the target's top), the
    stroke's stop, and the slowest frame (ms; kernels compiled before).
    """
    import time

    from curlsculpt.core.flow.effects import effect_for
    from curlsculpt.core.geometry.mesh import median_edge_length
    from curlsculpt.core.sculpt.effect_stroke import EffectStroke

    rows = []
    v, f, _ = make_target(bend_target)
    base = median_edge_length(v, f)
    reference = None
    for label, kw in (("before", dict(stretch_ratio=None, coarsen_ratio=None)), ("after", {})):
        effect = effect_for(v, "bend", "auto", "whole", np.radians(180.0) / 60)
        stroke = EffectStroke(v, f, effect, split_length=1.5 * base, **kw)
        ms = []
        for _ in range(60):
            t0 = time.perf_counter()
            stroke.advance(1.0)
            ms.append(1e3 * (time.perf_counter() - t0))
        V, F = stroke.vertices, stroke.faces
        reference = reference or (V, F)
        rows.append({"case": "bend-bunny-75k", "remesher": label, "tris_before": int(len(f)),
                     "tris_after": int(len(F)),
                     "drift_pct": float(100 * (signed_volume(V, F) / signed_volume(v, f) - 1)),
                     "crossings": int(len(self_intersections(V, F))),
                     **_deviation_cells(V, F, reference, base), "stopped": stroke.capped,
                     "max_frame_ms": float(max(ms[1:]))})
    run_drag(mode="paper", target=earth_slab(20))                  # compile the drag's kernels outside the timings
    for case, n, depth in drags:
        v, f = earth_slab(n)
        base = median_edge_length(v, f)
        reference = None
        for label, kw in (("before", dict(coarsen_ratio=None)), ("after", {})):
            spec = make_tool("sphere", max_band=0.2)
            remesher = Remesher(spec.sdf.spacing, **kw)
            r = run_drag(mode="paper", tool=spec, target=(v, f), remesher=remesher, depth=depth)
            s = r.pop("session")
            reference = reference or (s.vertices.copy(), s.faces.copy())
            rows.append({"case": case, "remesher": label, "tris_before": r["tris_before"],
                         "tris_after": r["tris_after"], "drift_pct": r["drift_pct"],
                         "crossings": int(len(self_intersections(s.vertices, s.faces))),
                         **_deviation_cells(s.vertices, s.faces, reference, base),
                         "mark_height": float(s.vertices[:, 2].max() - v[:, 2].max()),
                         "stopped": bool(r["stopped"]),
                         "max_frame_ms": r["max_frame_ms"]})
    v, f = earth_slab(76)
    base = median_edge_length(v, f)
    reference = None
    for label, kw in (("before", dict(coarsen_ratio=None)), ("after", {})):
        spec = make_tool("sphere", max_band=0.2)
        s, counts, slowest = repeated_drags(Remesher(spec.sdf.spacing, **kw))
        reference = reference or (s.vertices.copy(), s.faces.copy())
        rows.append({"case": "8-drags-16k-0.05", "remesher": label, "tris_before": int(len(f)),
                     "tris_after": counts[-1], "tris_most": max(counts), "drift_pct": float(s.drift_pct),
                     "crossings": int(len(self_intersections(s.vertices, s.faces))),
                     **_deviation_cells(s.vertices, s.faces, reference, base),
                     "mark_height": float(s.vertices[:, 2].max() - v[:, 2].max()), "stopped": False,
                     "max_frame_ms": slowest})
    for label, kw in (("before", dict(coarsen_ratio=None)), ("after", {})):
        sweep = shallow_drag_sweep(kw)
        rows.append({"case": f"{sweep['strokes']}-shallow-drags", "remesher": label,
                     "tris_after": f"+{sweep['tris_added']}", "drift_pct": sweep["drift_pct"],
                     "crossings": f"{sweep['crossings']} ({sweep['strokes_crossing']} strokes)",
                     "max_frame_ms": sweep["max_frame_ms"]})
    return rows


def shallow_drag_sweep(remesher_kw: dict, sizes=(60, 76, 90), depths=(0.04, 0.05, 0.06, 0.08),
                       distance: float = 0.8) -> dict:
    """Sphere drags ``distance`` long at each depth on slabs of each size (``earth_slab(n)``), summed.

    Returns the strokes, the triangles they added, the crossing pairs
    after them (exact) and how many strokes left any, the worst drift and
    the slowest frame.
    """
    out = {"strokes": 0, "tris_added": 0, "crossings": 0, "strokes_crossing": 0, "drift_pct": 0.0,
           "max_frame_ms": 0.0}
    for n in sizes:
        v, f = earth_slab(n)
        for depth in depths:
            spec = make_tool("sphere", max_band=0.2)
            r = run_drag(mode="paper", tool=spec, target=(v, f), remesher=Remesher(spec.sdf.spacing, **remesher_kw),
                         depth=depth, distance=distance)
            s = r.pop("session")
            pairs = len(self_intersections(s.vertices, s.faces))
            out["strokes"] += 1
            out["tris_added"] += r["tris_after"] - r["tris_before"]
            out["crossings"] += pairs
            out["strokes_crossing"] += int(pairs > 0)
            out["drift_pct"] = max(out["drift_pct"], abs(r["drift_pct"]), key=abs)
            out["max_frame_ms"] = max(out["max_frame_ms"], r["max_frame_ms"])
    return out


def _deviation_cells(vertices, faces, reference, base) -> dict:
    p99, most = _deviation(vertices, faces, *reference)
    return {"deviation_p99": p99 / base, "deviation": most / base}
