"""The paper's evidence, made by the product: Table 1 and Figs. 5-14 as named scenes.

Table 1 (``curlsculpt bench --table1``)
---------------------------------------
:data:`TABLE1_ROWS` holds the paper's six rows (Zeng et al. 2012, Table 1:
triangles, volume before and after, frame rate); :func:`table1` plays one
scene per row and returns our figures beside the paper's, and
:func:`table1_markdown` makes ``docs/table1.md`` from them.  The targets
(:func:`table1_target`):

=========== ===================================================================
sphere      the library's sphere target (radius 0.8, 11,200 triangles)
bunny       ``resources/bunny.off`` decimated to 23,380 triangles (libigl's
            edge-collapse ``igl.decimate``: deterministic, closed and manifold)
pawn        :func:`curlsculpt.core.geometry.shapes.pawn` at 148 x 79 rings:
            23,384 triangles
fandisk     stand-in for the rocker arm: ``resources/fandisk.off`` (a CAD part)
            refined by longest-edge bisection to about 43,468 triangles
cube        the library's 2 x 2 x 2 cube target (33,600 triangles)
man         stand-in for the Venus: ``resources/man_union.ply``, the surface
            of the solid ``resources/man.off`` encloses (:func:`union_surface`:
            its arms pass into its sides and its hands into its thighs, 850
            crossing pairs as shipped), refined to 36,396 triangles
=========== ===================================================================

Decision: the bunny, pawn, fandisk and man are scaled (about their box
centre) so that their volume before is the paper's; the library's sphere
and cube have the paper's volume already (2.13 and 8).  The colliding rows
press the analytic sphere tool into the target's top and lift it (the
paper's collisions); the rotating rows play the global effects of
:mod:`curlsculpt.core.flow.effects` (the paper's section 3.3, its "rotating
deformation"): the cube bent, the statue's upper body twisted.

The figures, per row: triangles and volume before and after, drift;
``crossings`` the crossing triangle pairs of the result (exact predicates,
:func:`curlsculpt.core.geometry.crossings.find_crossings`), with
``crossings_input`` those of the target as loaded and ``crossings_made``
the pairs that cross in the result but not in the rest mesh (the result's
faces at their rest positions: the same surface as the input, subdivided);
``engine_fps`` is 1000 over the mean engine time of the frames that moved
vertices (the median over ``repeats`` runs of each run's mean, after one
warm-up run: a mean counts the frames that do periodic work, such as an
effect stroke's coarsening every 4th splitting step);
``end_to_end_fps`` is the frames over the wall time of the whole scene:
the session (or effect stroke) built from the loaded target, every frame,
engaged and lifted, remeshing included; rendering, loading the target and
the crossing checks are not counted.

The figure scenes (``curlsculpt run NAME``)
-------------------------------------------
:data:`FIGURES` holds one scene per figure (named by
:mod:`curlsculpt.core.scene_registry`); :func:`play_figure` plays one
headless and returns the figures every scene reports (``scene``, ``tool``,
``target``, ``frames``, triangles and volume before and after,
``drift_pct``, ``crossings``) plus ``closed_manifold``, ``crossings_made``
and the result's ``vertices`` and ``faces``.
"""
from __future__ import annotations

import os
import platform
import time
from dataclasses import dataclass
from functools import lru_cache
from typing import Callable

import numpy as np

from curlsculpt.core.studies.bench import markdown_table
from curlsculpt.core.flow.effects import Effect
from curlsculpt.core.geometry.crossings import find_crossings
from curlsculpt.core.geometry.io import write_atomically
from curlsculpt.core.geometry.mesh import (
    as_faces,
    as_vertices,
    closed_manifold_problems,
    median_edge_length,
    signed_volume,
)
from curlsculpt.core.geometry.shapes import capsule, disc_target, pawn
from curlsculpt.core.scenes import aim_site, press_stroke, run_drag, run_press, run_print
from curlsculpt.core.sculpt.effect_stroke import EffectStroke
from curlsculpt.core.sculpt.remesher import Remesher, split_longer_than
from curlsculpt.core.sculpt.session import SculptSession
from curlsculpt.core.tool.library import RESOURCES, load_target
from curlsculpt.core.tool.sdf import cached_grid
from curlsculpt.core.tool.spec import ToolSpec, make_tool

# ---------------------------------------------------------------------------
# The paper's rows
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class PaperRow:
    """One row of the paper's Table 1 and the scene that stands for it here.

    ``kind`` is ``"colliding"`` (a tool pressed into the target) or
    ``"rotating"`` (a global effect); ``settings`` are the scene's
    (see :func:`run_table1_row`); ``stand_in`` says what replaces the
    paper's object when we do not have it (None: the same object).
    """

    key: str
    paper: str
    kind: str
    tris: int
    volume_before: float
    volume_after: float
    fps: float
    target: str
    ours: str
    settings: dict
    stand_in: str | None = None


#: The scenes' settings.  Colliding: the analytic sphere tool of radius
#: ``tool_radius`` pressed ``depth`` into the target's top in half the
#: ``frames`` and lifted disengaged in the other half, field radius ``R``.
#: Rotating: the effect turns its fastest point by ``angle_deg`` in
#: ``frames`` equal steps, stretched edges longer than 1.5 times the
#: target's median edge split after every step (:func:`_effect_run`);
#: ``waist``: the effect acts from that fraction of the height up.
TABLE1_ROWS = (
    PaperRow("sphere", "Sphere (C)", "colliding", 11_200, 2.132, 2.127, 78, "sphere",
             "a sphere tool (radius 0.3) pressed into the sphere target",
             dict(tool_radius=0.3, R=0.1, depth=0.12, frames=40)),
    PaperRow("bunny", "Bunny (C)", "colliding", 23_380, 1.997, 1.988, 36, "bunny",
             "a sphere tool pressed into the bunny's back (the bunny as the target, decimated)",
             dict(tool_radius=0.3, R=0.1, depth=0.12, frames=40)),
    PaperRow("chess", "Chess (C)", "colliding", 23_384, 0.576, 0.572, 36, "pawn",
             "a sphere tool pressed into the pawn's head (the pawn as the target)",
             dict(tool_radius=0.3, R=0.1, depth=0.1, frames=40)),
    PaperRow("rocker-arm", "Rocker-arm (C)", "colliding", 43_468, 0.143, 0.142, 30, "fandisk",
             "a sphere tool (radius 0.2) pressed into the top of the fandisk",
             dict(tool_radius=0.2, R=0.06, depth=0.08, frames=40),
             stand_in="fandisk (a CAD part with sharp creases) for the rocker arm"),
    PaperRow("cube", "Cube (R)", "rotating", 33_600, 8.000, 8.033, 39, "cube",
             "the cube bent about x (bend effect, 90 degrees)",
             dict(effect="bend", axis="x", angle_deg=90.0, frames=60)),
    PaperRow("venus", "Venus (R)", "rotating", 36_396, 74.811, 74.324, 37, "man",
             "the statue's upper body twisted about the vertical above the waist (twist effect, 90 degrees)",
             dict(effect="twist", axis="z", angle_deg=90.0, frames=60, waist=0.55),
             stand_in="man.off (a standing human figure, its self-crossings resolved into one surface) for the Venus"),
)

#: Engine fps asked of every row: this many times the paper's frame rate.
FPS_FACTOR = 20.0
#: Drift asked of every row (percent, absolute).
DRIFT_BAR_PCT = 0.05

# ---------------------------------------------------------------------------
# Targets
# ---------------------------------------------------------------------------


def _scaled_to_volume(v: np.ndarray, f: np.ndarray, volume: float) -> np.ndarray:
    """``v`` centred on its box centre and scaled so that the mesh encloses ``volume``."""
    centre = 0.5 * (v.min(axis=0) + v.max(axis=0))
    return (v - centre) * (volume / signed_volume(v, f)) ** (1.0 / 3.0)


def refine_to(vertices: np.ndarray, faces: np.ndarray, triangles: int) -> tuple[np.ndarray, np.ndarray]:
    """Split long edges (longest-edge bisection) until the mesh has about ``triangles`` triangles.

    The edge-length limit is found by bisection (30 halvings; deterministic),
    keeping the limit whose count is nearest ``triangles``.  Every new vertex
    is an edge midpoint, so the surface is unchanged.

    Parameters
    ----------
    vertices : (n, 3) float64, faces : (m, 3) int64, closed and manifold
    triangles : int, at least ``m``
    """
    if int(triangles) != triangles or triangles < len(faces):
        raise ValueError(f"triangles must be an integer >= the mesh's {len(faces)}, got {triangles!r}")
    e = vertices[faces] - vertices[np.roll(faces, -1, axis=1)]
    lo, hi = 0.0, float(np.linalg.norm(e, axis=2).max()) * 1.01
    best = (len(faces), vertices, faces)
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        split_v, split_f = split_longer_than(vertices, faces, mid)
        m = len(split_f)
        if abs(m - triangles) < abs(best[0] - triangles):
            best = (m, split_v, split_f)
        if m == triangles:
            break
        lo, hi = (mid, hi) if m > triangles else (lo, mid)
    return best[1], best[2]


#: Grid spacing (man.off's units: it is 1 tall) of ``resources/man_union.ply``.
MAN_UNION_SPACING = 0.007


def union_surface(vertices, faces, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """The boundary of the solid a closed mesh that crosses itself encloses, remeshed.

    A point is inside where the mesh's generalised winding number is above
    one half (libigl's fast winding number, the sign of
    ``igl.signed_distance``), which for a mesh whose parts pass into each
    other (a statue's arms into its sides) is the union of the parts.  The
    signed distance is sampled on a grid of ``spacing`` and its zero set
    meshed by marching cubes
    (:func:`curlsculpt.core.geometry.shapes.mesh_implicit`): closed,
    manifold, outward and free of crossings, with triangles of about the
    grid's size.  Detail finer than ``spacing`` (gaps between fingers) is
    lost.

    Parameters
    ----------
    vertices : (n, 3) float64, faces : (m, 3) int64
    spacing : float, scene units

    Returns
    -------
    vertices : (k, 3) float64, faces : (t, 3) int64
    """
    import igl

    from curlsculpt.core.geometry.shapes import mesh_implicit

    v = np.ascontiguousarray(as_vertices(vertices))
    f = np.ascontiguousarray(as_faces(faces, len(v)))
    if not (np.isfinite(spacing) and spacing > 0):
        raise ValueError(f"spacing must be a positive length, got {spacing!r}")

    def distance(p):
        d = igl.signed_distance(p, v, f, sign_type=igl.SIGNED_DISTANCE_TYPE_FAST_WINDING_NUMBER)[0]
        # A sample on the surface (or a hair from it) makes marching cubes put
        # a vertex on that grid point for every edge around it: coincident
        # vertices and degenerate triangles, which the exact predicates count
        # as crossings.  Keep every sample a thousandth of the spacing off.
        near = np.abs(d) < 1e-3 * spacing
        d[near] = np.where(d[near] < 0, -1e-3, 1e-3) * spacing
        return d

    return mesh_implicit(distance, v.min(axis=0) - 3 * spacing, v.max(axis=0) + 3 * spacing, float(spacing))


def write_man_union(path=None) -> None:
    """Write ``resources/man_union.ply``: :func:`union_surface` of ``resources/man.off`` (the Venus stand-in).

    ``python -c "from curlsculpt.core.studies.paper import write_man_union; write_man_union()"``
    remakes it (about 15 s).
    """
    from curlsculpt.core.geometry.io import save_mesh

    v, f = load_target(RESOURCES / "man.off")
    save_mesh(RESOURCES / "man_union.ply" if path is None else path, *union_surface(v, f, MAN_UNION_SPACING))


@lru_cache(maxsize=8)
def _table1_target(name: str) -> tuple[np.ndarray, np.ndarray]:
    volume = {r.target: r.volume_before for r in TABLE1_ROWS}
    if name in ("sphere", "cube"):
        v, f = load_target(name)
    elif name == "bunny":
        import igl

        v, f = load_target(RESOURCES / "bunny.off")
        v = np.ascontiguousarray(np.column_stack([v[:, 0], -v[:, 2], v[:, 1]]))   # y up -> z up
        v, f = igl.decimate(v, f, 23_380)[:2]
        v, f = _scaled_to_volume(v, f, volume[name]), f.astype(np.int64)
    elif name == "pawn":
        v, f = pawn(148, 79)                         # 2 x 148 x 79 = 23,384 triangles
        v = _scaled_to_volume(v, f, volume[name])
    elif name in ("fandisk", "man"):
        v, f = load_target(RESOURCES / ("fandisk.off" if name == "fandisk" else "man_union.ply"))
        tris = next(r.tris for r in TABLE1_ROWS if r.target == name)
        v, f = refine_to(v, f, tris)
        v = _scaled_to_volume(v, f, volume[name])
    else:
        raise ValueError(f"unknown Table 1 target {name!r}: known are {sorted(volume)}")
    v, f = np.ascontiguousarray(v, dtype=np.float64), np.ascontiguousarray(f, dtype=np.int64)
    problems = closed_manifold_problems(v, f)
    if problems:                                    # a library or decimation fault, not user input
        raise ValueError(f"the Table 1 target {name!r} is not closed and manifold: {'; '.join(problems)}")
    v.setflags(write=False)
    f.setflags(write=False)
    return v, f


def table1_target(name: str) -> tuple[np.ndarray, np.ndarray]:
    """A Table 1 target by name (see the module docstring): (vertices (n, 3), faces (m, 3)), fresh copies.

    Built once a process (cached) and deterministically.
    """
    if not isinstance(name, str):
        raise TypeError(f"name must be a Table 1 target name, got {type(name).__name__}")
    v, f = _table1_target(name)
    return v.copy(), f.copy()


# ---------------------------------------------------------------------------
# Figures common to every scene
# ---------------------------------------------------------------------------


def crossing_figures(vertices, faces, rest, crossings_input: int) -> dict:
    """The crossing figures of a result: ``crossings``, ``crossings_made``, ``made_near_input``.

    ``crossings`` are the result's crossing pairs (exact predicates) and
    ``crossings_input`` (given) the input's.  On an input without crossings
    every crossing was made by the scene.  On one with crossings, ``rest``
    (n, 3), the result's vertices at their rest positions, tells them
    apart: after an effect stroke (splits only) the faces at ``rest`` are
    the input surface subdivided, so a pair that crosses in the result and
    not at rest was made (``crossings_made``).  ``made_near_input`` counts
    the made pairs with a face within three median edge lengths (at rest)
    of a face that crosses at rest: where the input already passes through
    itself, moving the two sheets changes which of their triangles cross.
    """
    after = find_crossings(vertices, faces)
    figures = {"crossings": int(len(after)), "crossings_input": int(crossings_input),
               "crossings_made": int(len(after)), "made_near_input": 0}
    if len(after) and crossings_input:
        before = find_crossings(rest, faces)
        at_rest = {tuple(p) for p in before.tolist()}
        made = np.array([p for p in after.tolist() if tuple(p) not in at_rest], dtype=np.int64).reshape(-1, 2)
        figures["crossings_made"] = int(len(made))
        if len(made) and len(before):
            from scipy.spatial import cKDTree

            centroids = rest[faces].mean(axis=1)
            tree = cKDTree(centroids[np.unique(before)])
            reach = 3.0 * median_edge_length(rest, faces)
            d = np.minimum(*(tree.query(centroids[made[:, i]])[0] for i in (0, 1)))
            figures["made_near_input"] = int(np.count_nonzero(d <= reach))
    return figures


def _mesh_figures(vertices, faces, rest, v0, f0) -> dict:
    vol0, vol1 = float(signed_volume(v0, f0)), float(signed_volume(vertices, faces))
    return {"tris_before": int(len(f0)), "tris_after": int(len(faces)), "volume_before": vol0,
            "volume_after": vol1, "drift_pct": 100.0 * (vol1 - vol0) / vol0,
            "closed_manifold": not closed_manifold_problems(vertices, faces),
            **crossing_figures(vertices, faces, rest, len(find_crossings(v0, f0)))}


# ---------------------------------------------------------------------------
# Table 1
# ---------------------------------------------------------------------------


def _colliding_run(v, f, settings: dict, check_crossings: bool = False):
    """One press of the sphere tool into (v, f): (session, stats, wall seconds)."""
    spec = make_tool("sphere", size=settings["tool_radius"])
    R = settings["R"]
    x, y, top = aim_site(v, spec.sdf.bounding_radius)
    stroke = [(p.moved((x, y, top)), e) for p, e in press_stroke(spec, R, settings["depth"], settings["frames"])]
    t0 = time.perf_counter()
    session = SculptSession(v, f, spec.sdf, stroke[0][0], R=R, remesher=Remesher(spec.sdf.spacing),
                            check_crossings=check_crossings, field="paper")
    stats = [session.step(p, e) for p, e in stroke[1:]]
    return session, stats, time.perf_counter() - t0


def _effect_for_row(v, settings: dict, per_frame: float) -> Effect:
    """The row's effect, its rate turning the fastest vertex of ``v`` by ``per_frame`` radians a frame."""
    k = "xyz".index(settings["axis"])
    axis = np.eye(3)[k]
    lo, hi = v.min(axis=0), v.max(axis=0)
    pivot = 0.5 * (lo + hi)
    window = {}
    if "waist" in settings:                          # from the waist up, fading in over 5 % of the height
        pivot[k] = lo[k] + settings["waist"] * (hi[k] - lo[k])
        window = dict(lo=0.0, ramp=0.05 * float(hi[k] - lo[k]))
    unit = Effect(settings["effect"], axis, pivot, 1.0, **window)
    return Effect(settings["effect"], axis, pivot, per_frame / float(np.abs(unit.angular_speed(v)).max()), **window)


def _effect_stroke(v, f, effect: Effect, settings: dict) -> EffectStroke:
    stretch = {"stretch_ratio": settings["stretch"]} if "stretch" in settings else {}
    return EffectStroke(v, f, effect, split_length=1.5 * median_edge_length(v, f), **stretch)


def _effect_run(v, f, effect: Effect, frames: int, settings: dict):
    """An effect stroke over ``frames`` unit steps: (stroke, per-frame ms, wall seconds).

    The stroke is ``curlsculpt run twist``'s: edges longer than 1.5 times
    the input's median edge split after every step where the effect
    stretched them more than ``settings["stretch"]`` times their rest
    length (default :class:`EffectStroke`'s; None: wherever they are over
    the length, e.g. the rod, whose edges across it are long and which the
    twist shears without stretching).
    """
    t0 = time.perf_counter()
    stroke = _effect_stroke(v, f, effect, settings)
    ms = []
    for _ in range(int(frames)):
        t1 = time.perf_counter()
        stroke.advance(1.0)
        ms.append(1e3 * (time.perf_counter() - t1))
    return stroke, ms, time.perf_counter() - t0


def _effect_crossing_frames(v, f, effect: Effect, frames: int, settings: dict) -> int:
    """The frames of an effect stroke after which its mesh has a crossing it did not have at rest."""
    crossed = 0
    stroke = _effect_stroke(v, f, effect, settings)
    n_input = len(find_crossings(v, f))
    for _ in range(int(frames)):
        stroke.advance(1.0)
        crossed += crossing_figures(stroke.vertices, stroke.faces, stroke.rest, n_input)["crossings_made"] > 0
    return int(crossed)


def run_table1_row(row: PaperRow, quick: bool = False, repeats: int = 3) -> dict:
    """Play ``row``'s scene; returns the Table 1 figures (module docstring) beside the paper's.

    One warm-up run (kernels compiled or loaded), then ``repeats`` timed
    runs; the mesh figures are the last run's (every run does the same
    work).  The full run (``quick`` False) adds a run with the session's
    per-frame crossing check (colliding rows: ``crossing_frames``, the
    frames that left a crossing).  ``quick`` plays a quarter of the frames
    (at least 8), one timed run, no per-frame check: the same columns, for
    tests.
    """
    if not isinstance(row, PaperRow):
        raise TypeError(f"row must be a PaperRow from TABLE1_ROWS, got {type(row).__name__}")
    if int(repeats) != repeats or repeats < 1:
        raise ValueError(f"repeats must be a positive integer, got {repeats!r}")
    repeats = 1 if quick else int(repeats)
    settings = dict(row.settings)
    if quick:
        settings["frames"] = max(8, settings["frames"] // 4)
    v, f = table1_target(row.target)
    frames = int(settings["frames"])
    extra = {}
    if row.kind == "colliding":
        _colliding_run(v, f, settings)                                   # warm-up
        means, walls = [], []
        for _ in range(repeats):
            session, stats, wall = _colliding_run(v, f, settings)
            live = [s.engine_ms for s in stats if s.engaged and s.vertices_moved]
            means.append(float(np.mean(live)))
            walls.append(wall)
        result, rest = (session.vertices, session.faces), session.rest
        if not quick:
            _, checked, _ = _colliding_run(v, f, settings, check_crossings=True)
            extra["crossing_frames"] = int(sum(1 for s in checked if s.crossings))
        extra["contact_frames"] = int(len(live))
    else:
        per_frame = np.radians(settings["angle_deg"]) / frames
        effect = _effect_for_row(v, settings, per_frame)
        _effect_run(v, f, effect, min(frames, 3), settings)     # warm-up
        means, walls = [], []
        for _ in range(repeats):
            stroke, ms, wall = _effect_run(v, f, effect, frames, settings)
            live = ms
            means.append(float(np.mean(ms)))
            walls.append(wall)
        result, rest = (stroke.vertices, stroke.faces), stroke.rest
        if not quick:
            extra["crossing_frames"] = _effect_crossing_frames(v, f, effect, frames, settings)
        extra["contact_frames"] = frames
    engine_ms = float(np.median(means))
    figures = _mesh_figures(*result, rest, v, f)
    paper_drift = 100.0 * (row.volume_after - row.volume_before) / row.volume_before
    engine_fps = 1e3 / engine_ms if engine_ms > 0 else float("inf")
    return {"row": row.paper, "key": row.key, "kind": row.kind, "object": row.ours,
            "stand_in": row.stand_in or "", "frames": frames, **figures, **extra,
            "engine_ms_per_frame": engine_ms, "engine_fps": engine_fps,
            "end_to_end_fps": frames / float(np.median(walls)),
            "paper_tris": row.tris, "paper_volume_before": row.volume_before,
            "paper_volume_after": row.volume_after, "paper_drift_pct": paper_drift, "paper_fps": row.fps,
            "engine_vs_paper": engine_fps / row.fps,
            "meets_drift": abs(figures["drift_pct"]) <= DRIFT_BAR_PCT,
            "meets_crossings": figures["crossings_made"] == 0,
            "meets_fps": engine_fps >= FPS_FACTOR * row.fps,
            "settings": settings}


def table1(quick: bool = False, rows=None, progress: Callable | None = None) -> list[dict]:
    """:func:`run_table1_row` for every row of :data:`TABLE1_ROWS` (or those whose ``key`` is in ``rows``)."""
    keys = [r.key for r in TABLE1_ROWS]
    if rows is not None:
        unknown = [k for k in rows if k not in keys]
        if unknown:
            raise ValueError(f"unknown Table 1 rows {unknown}: known are {keys}")
    out = []
    for row in TABLE1_ROWS:
        if rows is None or row.key in rows:
            out.append(run_table1_row(row, quick=quick))
            if progress is not None:
                progress(out[-1])
    return out


#: The columns of ``docs/table1.md``'s main table (and of ``bench --table1``'s printout).
TABLE1_COLUMNS = ["row", "tris_before", "tris_after", "volume_before", "volume_after", "drift_pct",
                  "crossings", "crossings_made", "engine_fps", "end_to_end_fps", "paper_tris",
                  "paper_volume_before", "paper_volume_after", "paper_drift_pct", "paper_fps", "engine_vs_paper"]


def _settings_text(s: dict) -> str:
    return ", ".join(f"{k} {v:g}" if isinstance(v, float) else f"{k} {v}" for k, v in s.items())


def _display(row: dict) -> dict:
    """``row`` with the volumes to 6 significant digits, the fps whole (the table's cells)."""
    out = dict(row)
    for k in ("volume_before", "volume_after", "paper_volume_before", "paper_volume_after"):
        out[k] = f"{row[k]:.6g}"
    for k in ("engine_fps", "end_to_end_fps"):
        out[k] = f"{row[k]:.0f}"
    out["engine_vs_paper"] = f"{row['engine_vs_paper']:.1f}x"
    return out


def table1_markdown(rows: list[dict]) -> str:
    """The text of ``docs/table1.md`` for ``rows`` (from :func:`table1`)."""
    def bar(ok):
        return "yes" if ok else "**no**"
    shown = [_display(r) for r in rows]
    notes = []
    slow = [r["row"] for r in rows if not r["meets_fps"]]
    if slow:
        kinds = {r["kind"] for r in rows if not r["meets_fps"]}
        why = (" A rotating row's effect is global: every frame, `EffectStroke.advance` carries every vertex of"
               " the target and tests every edge it moved, so its work follows the whole mesh, where a colliding"
               " frame's follows the tool's band." if kinds == {"rotating"} else "")
        notes.append(f"- Engine fps below {FPS_FACTOR:g} times the paper's: {', '.join(slow)}.{why}")
    crossed = [r for r in rows if not r["meets_crossings"]]
    for r in crossed:
        notes.append(f"- {r['row']}: {r['crossings_made']} crossing pair(s) made, {r['made_near_input']} of them "
                     f"within three edge lengths of the {r['crossings_input']} pairs the target crosses itself in "
                     "as loaded.")
    drifted = [r["row"] for r in rows if not r["meets_drift"]]
    if drifted:
        notes.append(f"- Drift beyond {DRIFT_BAR_PCT:g} %: {', '.join(drifted)}.")
    lines = [
        "<!-- Generated by `curlsculpt bench --table1 --write-docs docs/table1.md` (curlsculpt.core.studies.paper). "
        "Do not edit by hand: run the command again. -->",
        "# Table 1, regenerated",
        "",
        "This file is written by `curlsculpt bench --table1 --write-docs docs/table1.md`; it is never edited by "
        "hand.",
        "Each row of the paper's Table 1 (Zeng et al. 2012: triangles, volume before and after, frame rate)",
        "is played as one scene here, and our figures stand beside the paper's. Stand-ins (objects we do",
        "not have): " + "; ".join(r["stand_in"] for r in rows if r["stand_in"]) + ".",
        "Frame rates exclude rendering (the scenes run headless).",
        "",
        markdown_table(shown, TABLE1_COLUMNS).rstrip("\n"),
        "",
        "## The bars",
        "",
        f"Every row: drift within {DRIFT_BAR_PCT:g} % (the paper's rows drift 0.2-0.7 %), no crossing made, "
        f"engine fps at least {FPS_FACTOR:g} times the paper's frame rate.",
        "",
        markdown_table([{"row": r["row"], "drift within 0.05 %": bar(r["meets_drift"]),
                         "no crossing made": bar(r["meets_crossings"]),
                         f"engine fps >= {FPS_FACTOR:g}x paper": bar(r["meets_fps"]),
                         "engine fps needed": f"{FPS_FACTOR * r['paper_fps']:.0f}",
                         "engine fps": f"{r['engine_fps']:.0f}",
                         "engine ms per frame": r["engine_ms_per_frame"]} for r in rows],
                       ["row", "drift within 0.05 %", "no crossing made", f"engine fps >= {FPS_FACTOR:g}x paper",
                        "engine fps needed", "engine fps", "engine ms per frame"]).rstrip("\n"),
        "",
        *notes,
        *([""] if notes else []),
        "## The scenes",
        "",
        markdown_table([{"row": r["row"], "what": r["object"], "stand-in": r["stand_in"] or "no (the same object)",
                         "settings": _settings_text(r["settings"]), "frames that moved vertices": r["contact_frames"],
                         "crossings in the target as loaded": r["crossings_input"],
                         "made, near the target's own": r["made_near_input"],
                         "frames that left a crossing made (per-frame check)": r.get("crossing_frames",
                                                                                      "not checked")}
                        for r in rows],
                       ["row", "what", "stand-in", "settings", "frames that moved vertices",
                        "crossings in the target as loaded", "made, near the target's own",
                        "frames that left a crossing made (per-frame check)"]).rstrip("\n"),
        "",
        "## The columns",
        "",
        "- `tris_before`, `volume_before`: the target as the scene starts. The bunny, pawn, fandisk and man are",
        "  scaled so that their volume before is the paper's (the sphere and the cube have it already); the",
        "  bunny is `resources/bunny.off` decimated to 23,380 triangles by edge collapse (`igl.decimate`), the",
        "  pawn the procedural one at 23,384, the fandisk and the man refined by longest-edge bisection. The",
        "  man is `resources/man_union.ply`: man.off crosses itself in 850 pairs (its arms pass into its sides,",
        "  its hands into its thighs), and its union surface (`union_surface`: the solid it encloses,",
        "  remeshed by marching cubes) in none.",
        "- `drift_pct`: 100 (volume after - volume before) / volume before.",
        "- `crossings`: crossing triangle pairs of the result, exact predicates",
        "  (`curlsculpt.core.geometry.crossings.find_crossings`). `crossings_made`: the pairs the scene made:",
        "  all of them on a target without crossings (every row's); on one with crossings, those that do not",
        "  cross when the result's faces are put at their rest positions (the input surface, subdivided).",
        "- `engine_fps`: 1000 / the mean engine milliseconds of the frames that moved vertices (colliding:",
        "  `SculptSession.step`'s engine time: field, advection, remeshing and replay; rotating: one",
        "  `EffectStroke.advance`: the exact flow, the splits and the coarsening); the median of 3 timed",
        "  runs' means, after a warm-up run. A mean, not a median, so that frames doing periodic work (the",
        "  effect stroke coarsens every 4th step that splits) count.",
        "- `end_to_end_fps`: the scene's frames / the median wall time of a whole run: the session (or",
        "  effect stroke) built from the loaded target, every frame (engaged and lifted), remeshing",
        "  included. Rendering is not counted (there is none headless), nor are loading the target and",
        "  the crossing checks.",
        "- The per-frame check: one more run, with the session's crossing check after every engaged frame",
        "  (colliding) or the whole mesh checked after every step (rotating).",
        "- `paper_*`: the paper's Table 1; `paper_drift_pct` computed from its two volumes.",
        "  `engine_vs_paper`: our engine fps over the paper's frame rate (its machine: a 2.66 GHz Xeon, 2010).",
        "",
        f"Machine: {platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}"
        f" (`{platform.processor() or platform.system()}`); load average {_load()} when the table was written"
        " (the timings are of a machine shared with that much other work).",
        "",
    ]
    return "\n".join(lines)


def _load() -> str:
    try:
        return ", ".join(f"{x:.2f}" for x in os.getloadavg())
    except (AttributeError, OSError):          # not on every platform
        return "unknown"


def write_table1(path, rows: list[dict]) -> None:
    """Write :func:`table1_markdown` of ``rows`` to ``path``, atomically."""
    text = table1_markdown(rows)
    write_atomically(path, lambda fh: fh.write(text), mode="w")


# ---------------------------------------------------------------------------
# The figure scenes
# ---------------------------------------------------------------------------


def rod_tool(length: float = 0.8, radius: float = 0.05, max_band: float = 0.2) -> ToolSpec:
    """A capsule tool along x (:func:`curlsculpt.core.geometry.shapes.capsule`), centred on its pivot.

    Decision: built here, not added to the library's tool list, so the
    library's names (and the soak's random draw of tools) stay as they are.
    """
    v, f = capsule(length, radius)
    grid, _ = cached_grid(v, f, max_band=max_band)
    return ToolSpec("rod", grid, float(v[:, 2].min()), v, f)


def _session_scene(result: dict, name: str) -> dict:
    session = result.pop("session")
    out = {k: result[k] for k in ("tool", "target", "frames", "tris_before", "tris_after", "volume_before",
                                  "volume_after", "drift_pct", "R", "falloff", "engine_ms_per_frame",
                                  "splits", "collapses", "stopped", "off_surface") if k in result}
    v0, f0 = load_target(result["target"])              # every session scene's target is a library one
    out.update(crossing_figures(session.vertices, session.faces, session.rest, len(find_crossings(v0, f0))))
    out.update(scene=name, closed_manifold=not closed_manifold_problems(session.vertices, session.faces),
               vertices=session.vertices.copy(), faces=session.faces.copy())
    return out


def _fig5(tool: str, quick: bool) -> dict:
    """A tool pressed 0.15 into the top of the sphere target and lifted (Fig. 5's collisions).

    R = 0.15 with the smooth falloff (the print scenes' field): with the
    paper falloff and R = 0.1 the bunny's ears leave a few crossing pairs.
    ``quick``: 24 frames.
    """
    return run_press(tool=tool, target="sphere", depth=0.15, R=0.15, falloff="smooth", frames=24 if quick else 60,
                     field="paper")


def _fig7(quick: bool) -> dict:
    """The rod (0.8 long, radius 0.1) pressed 0.03 into the slab, turned 90 degrees about the vertical
    through its middle, and lifted; R = 0.15, smooth falloff."""
    return run_drag(tool=rod_tool(radius=0.1), target="slab", depth=0.03, distance=0.0, spin_deg=90.0, R=0.15,
                    falloff="smooth", frames=120 if quick else 160, field="paper", mode="paper")


def _fig12(quick: bool, turn_deg: float = 90.0, frames: int = 60, R: float = 0.1) -> dict:
    """The Tai Chi made by the bend effect (Fig. 12: "Tai Chi generated by the curl vector field
    of bending effect").

    On a round disc of clay (:func:`curlsculpt.core.geometry.shapes.disc_target`,
    radius 0.9): a rod (1.3 long, radius 0.05) is pressed 0.03 into the top
    along x through the centre and lifted, leaving a straight groove, and a
    small sphere (radius 0.04) stamps the two eyes at (0, +-0.45).  Then the
    bend about the disc's axis (``w = k |r|^2``, the paper's eq. 8) turns
    the top's rim by ``turn_deg`` in ``frames`` steps and its centre not at
    all: the straight groove winds into the S of the Tai Chi and the eyes
    follow it.  The disc maps onto itself, so its outline stays round.
    R 0.1 with the smooth falloff for the presses; the bend's stroke splits
    edges stretched past 1.5 x the disc's median edge.  ``quick``: 20 bend
    steps instead of 60.
    """
    from curlsculpt.core.scenes import highest_under

    v0, f0 = disc_target()
    rod = rod_tool(length=1.3, radius=0.05)
    stroke = press_stroke(rod, R, 0.03, 24)
    session = SculptSession(v0, f0, rod.sdf, stroke[0][0], R=R, falloff="smooth", remesher=Remesher(rod.sdf.spacing),
                            field="paper")
    stats = [session.step(p, e) for p, e in stroke[1:]]
    v, f = session.vertices.copy(), session.faces.copy()
    ball = make_tool("sphere", size=0.04)
    for y in (0.45, -0.45):
        eye = press_stroke(ball, R, 0.03, 16, xy=(0.0, y), rim=max(0.0, highest_under(v, 0.0, y, 0.04)))
        s2 = SculptSession(v, f, ball.sdf, eye[0][0], R=R, falloff="smooth", remesher=Remesher(ball.sdf.spacing),
                           field="paper")
        stats += [s2.step(p, e) for p, e in eye[1:]]
        v, f = s2.vertices.copy(), s2.faces.copy()
    steps = 20 if quick else int(frames)
    rim = float(np.linalg.norm(v0[:, :2], axis=1).max())
    effect = Effect("bend", (0.0, 0.0, 1.0), (0.0, 0.0, 0.0), np.radians(turn_deg) / steps / rim ** 2)
    bend = EffectStroke(v, f, effect, split_length=1.5 * median_edge_length(v0, f0))
    ms = []
    for _ in range(steps):
        t0 = time.perf_counter()
        bend.advance(1.0)
        ms.append(1e3 * (time.perf_counter() - t0))
    out = {"scene": "fig12", "tool": "rod, sphere", "target": "disc", "effect": "bend", "axis": "z",
           "angle_deg": float(turn_deg), "frames": len(stats) + steps,
           **_mesh_figures(bend.vertices, bend.faces, bend.rest, v0, f0),
           "splits": int(sum(st.splits for st in stats) + bend.splits),
           "engine_ms_per_frame": float(np.median([st.engine_ms for st in stats if st.engaged] + ms)),
           "vertices": bend.vertices, "faces": bend.faces}
    return out


def _effect_scene(name: str, target, effect_settings: dict, quick: bool) -> dict:
    v, f = load_target(target) if isinstance(target, str) else target
    frames = 20 if quick else effect_settings["frames"]
    effect = _effect_for_row(v, effect_settings, np.radians(effect_settings["angle_deg"]) / frames)
    stroke, ms, _ = _effect_run(v, f, effect, frames, effect_settings)
    out = {"scene": name, "tool": None, "target": target if isinstance(target, str) else "mesh",
           "effect": effect.kind, "axis": effect_settings["axis"], "angle_deg": effect_settings["angle_deg"],
           "frames": int(frames), **_mesh_figures(stroke.vertices, stroke.faces, stroke.rest, v, f),
           "splits": int(stroke.splits), "ms_per_frame": float(np.median(ms)),
           "vertices": stroke.vertices, "faces": stroke.faces}
    return out


def _fig10(quick: bool) -> dict:
    venus = next(r for r in TABLE1_ROWS if r.key == "venus")
    out = _effect_scene("fig10", table1_target("man"), venus.settings, quick)
    out["target"] = "man"
    return out


@dataclass(frozen=True)
class PaperScene:
    """A figure of the paper as a headless scene, ``name``: ``run(quick)`` plays it (:func:`play_figure`).

    The figure scenes are named (``curlsculpt run NAME``, ``render NAME``, the
    window's Demos menu) by :mod:`curlsculpt.core.scene_registry`, which
    lists :data:`FIGURES`.
    """

    name: str
    figure: str
    what: str
    run: Callable[[bool], dict]
    kind: str = "session"


def _fig9(quick: bool) -> dict:
    return _effect_scene("fig9", "rod", dict(effect="twist", axis="x", angle_deg=180.0, frames=60, stretch=None), quick)


def _fig11(quick: bool) -> dict:
    return _effect_scene("fig11", "cube", dict(effect="bend", axis="x", angle_deg=90.0, frames=60), quick)


#: The paper's figures, one scene each.
FIGURES = (
    PaperScene("fig5_sphere", "Fig. 5", "a sphere tool colliding with the sphere target", lambda q: _fig5("sphere", q)),
    PaperScene("fig5_bunny", "Fig. 5", "the bunny tool colliding with the sphere target", lambda q: _fig5("bunny", q)),
    PaperScene("fig5_pawn", "Fig. 5", "the pawn tool colliding with the sphere target", lambda q: _fig5("pawn", q)),
    PaperScene("fig7", "Fig. 7", "a rod pressed into the slab and rotated about the vertical through its middle",
               _fig7),
    PaperScene("fig9", "Fig. 9", "the rod target twisted 180 degrees about its long axis", _fig9, "effect"),
    PaperScene("fig10", "Fig. 10", "a statue (man.off) twisted 90 degrees above the waist", _fig10, "effect"),
    PaperScene("fig11", "Fig. 11", "the cube target bent 90 degrees about x", _fig11, "effect"),
    PaperScene("fig12", "Fig. 12", "the Tai Chi: a groove and two eyes pressed into a disc, wound into an S by "
               "the bend effect", _fig12, "effect"),
    PaperScene("fig13", "Fig. 13", "the footprint scene", lambda q: run_print("footprint", field="paper")),
    PaperScene("fig14", "Fig. 14", "the handprint scene", lambda q: run_print("handprint", field="paper")),
)


def play_figure(scene: PaperScene, quick: bool = False) -> dict:
    """Play the figure scene ``scene`` (one of :data:`FIGURES`) headless; returns its figures (module docstring).

    ``quick`` plays fewer frames (same motion, coarser steps) where a scene
    has many, for tests.
    """
    if not isinstance(scene, PaperScene):
        raise TypeError(f"scene must be a PaperScene (one of paper.FIGURES), got {type(scene).__name__}")
    result = scene.run(bool(quick))
    if scene.kind == "effect":
        return result
    out = _session_scene(result, scene.name)
    out["figure"] = scene.figure
    return out
