"""Scenes as data: a target, a tool and a stroke, usable headless and in the GUI.

A stroke is a list of ``(Pose, engaged)`` pairs, one per frame; the first
entry is the starting pose (its flag is ignored).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from curlsculpt.core import constants
from curlsculpt.core.flow.effects import effect_for
from curlsculpt.core.flow.motion import Pose, rotation_matrix
from curlsculpt.core.geometry.mesh import (as_vertices, highest_vertex_below, median_edge_length, self_intersections,
                                           signed_volume)
from curlsculpt.core.geometry.raycast import first_hit
from curlsculpt.core.geometry.shapes import earth_slab
from curlsculpt.core.sculpt.effect_stroke import EffectStroke
from curlsculpt.core.sculpt.remesher import Remesher
from curlsculpt.core.sculpt.session import SculptSession
from curlsculpt.core.sculpt.stats import remesh_share_pct, replay_per_advect
from curlsculpt.core.tool.library import load_target
from curlsculpt.core.tool.spec import ToolSpec, library_tool_size, make_tool


def press_stroke(tool: ToolSpec, R: float, depth: float, frames: int,
                 xy=(0.0, 0.0), lift: bool = True, rim: float = 0.0) -> list[tuple[Pose, bool]]:
    """Press straight down into a target whose top is at z = 0, then lift.

    The tool starts with its lowest point ``1.05 R`` above z = ``rim`` (no
    contact), goes down engaged until its lowest point is at ``z = -depth``
    in ``frames // 2`` frames (``frames`` if ``lift`` is False), then goes
    back up disengaged in the remaining frames, leaving a print.  ``rim``
    (>= 0) is how far the target rises above z = 0 under the tool (see
    :func:`highest_under`), e.g. the raised edge of an earlier print.

    Returns
    -------
    list of (Pose, bool)
    """
    if int(frames) != frames or frames < 2:
        raise ValueError(f"frames must be an integer >= 2, got {frames!r}")
    if not (np.isfinite(depth) and depth > 0):
        raise ValueError(f"depth must be a positive number, got {depth!r}")
    if not (isinstance(rim, (int, float, np.integer, np.floating)) and np.isfinite(rim) and rim >= 0):
        raise ValueError(f"rim must be a height >= 0, got {rim!r}")
    down = frames // 2 if lift else frames
    up = frames - down
    z_start = rim + 1.05 * R - tool.lowest
    z_end = -depth - tool.lowest
    zs = np.linspace(z_start, z_end, down + 1)
    stroke = [(Pose([xy[0], xy[1], z]), True) for z in zs]
    if lift and up:
        for z in np.linspace(z_end, z_start, up + 1)[1:]:
            stroke.append((Pose([xy[0], xy[1], z]), False))
    return stroke


def highest_under(vertices: np.ndarray, x: float, y: float, radius: float) -> float:
    """Highest z of the ``vertices`` (n, 3) within horizontal distance ``radius`` of (x, y).

    Returns ``-inf`` if there is none.  With the tool's bounding radius it
    tells how high a press must start to begin clear of the target.
    :func:`~curlsculpt.core.geometry.mesh.highest_vertex_below` checks ``x``, ``y`` and ``radius``.
    """
    v = as_vertices(vertices)
    k = highest_vertex_below(v, x, y, radius)
    return float(v[k, 2]) if k >= 0 else -np.inf


def aim_site(vertices: np.ndarray, reach: float, at=None) -> tuple[float, float, float]:
    """(x, y, top): where a headless press or drag goes down on a target.

    Above ``at`` = (x, y) when given (``run --at X Y``), else above the
    middle of the target's box (in x and y, wherever the target lies),
    starting from the highest vertex within ``reach`` (the tool's bounding
    radius) of that vertical line.  Raises ValueError, naming the place,
    when nothing of the target is within reach there (a ring seen from
    above, say, or a place beside the target): the stroke would miss it.
    """
    v = as_vertices(vertices)
    if at is None:
        x, y = (0.5 * (v.min(axis=0)[:2] + v.max(axis=0)[:2])).tolist()
        where = "the middle of its box"
    else:
        try:
            x, y = (float(a) for a in at)
        except (TypeError, ValueError):
            raise ValueError(f"at must be two numbers (x, y), got {at!r}") from None
        if not (np.isfinite(x) and np.isfinite(y)):
            raise ValueError(f"at must be two finite numbers (x, y), got {at!r}")
        where = "the place asked for"
    top = highest_under(v, x, y, reach)
    if not np.isfinite(top):
        hint = " (is it a ring?)" if at is None else ""
        lo, hi = v.min(axis=0), v.max(axis=0)
        raise ValueError(f"nothing of the target lies within the tool's reach ({reach:.4g}) of the "
                         f"vertical through {where} (x={x:.4g}, y={y:.4g}): a press there would miss it"
                         f"{hint}; the target spans x {lo[0]:.4g} to {hi[0]:.4g}, y {lo[1]:.4g} to {hi[1]:.4g}")
    return x, y, top


def surface_height(vertices: np.ndarray, faces: np.ndarray, x: float, y: float) -> float:
    """Highest z where the vertical line through (x, y) meets the mesh.

    Returns ``nan`` if the line misses the mesh.
    """
    p = vertices[faces]
    a, b, c = p[:, 0, :2], p[:, 1, :2], p[:, 2, :2]
    q = np.array([x, y])

    def cross(u, v):
        return u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
    area = cross(b - a, c - a)
    ok = np.abs(area) > 1e-300
    l1 = cross(c - b, q - b) / np.where(ok, area, 1.0)
    l2 = cross(a - c, q - c) / np.where(ok, area, 1.0)
    l3 = 1.0 - l1 - l2
    hit = ok & (l1 >= -1e-12) & (l2 >= -1e-12) & (l3 >= -1e-12)
    if not hit.any():
        return float("nan")
    z = l1[hit] * p[hit, 0, 2] + l2[hit] * p[hit, 1, 2] + l3[hit] * p[hit, 2, 2]
    return float(z.max())


def drag_stroke(tool: ToolSpec, R: float, depth: float, length: float, frames: int,
                direction=(1.0, 0.0), spin_deg: float = 0.0, lift_frames: int = 0) -> list[tuple[Pose, bool]]:
    """Press to ``depth`` in a quarter of the frames, then drag ``length`` along ``direction``.

    The press and the drag are engaged; during the drag the tool turns by
    ``spin_deg`` degrees about the vertical axis through its centre
    (right-hand rule).  With ``lift_frames`` > 0 the tool then goes back up
    to its start height disengaged in that many frames, leaving the mark.
    The tool starts centred over the origin, its lowest point ``1.05 R``
    above z = 0.

    Returns
    -------
    list of (Pose, bool)
    """
    if not (np.isfinite(spin_deg) and np.isfinite(length) and length >= 0):
        raise ValueError(f"length must be a finite length >= 0 and spin_deg finite, got {length!r}, {spin_deg!r}")
    if int(lift_frames) != lift_frames or lift_frames < 0:
        raise ValueError(f"lift_frames must be an integer >= 0, got {lift_frames!r}")
    press = max(2, frames // 4)
    stroke = press_stroke(tool, R, depth, press, lift=False)
    start, end = stroke[0][0], stroke[-1][0]
    d = np.array([direction[0], direction[1], 0.0])
    d /= np.linalg.norm(d)
    drag = frames - press
    for k in range(1, drag + 1):
        turn = rotation_matrix((0.0, 0.0, 1.0), np.radians(spin_deg) * k / drag)
        stroke.append((Pose(end.position + d * length * k / drag, turn @ end.rotation), True))
    last = stroke[-1][0]
    for k in range(1, int(lift_frames) + 1):
        z = last.position[2] + (start.position[2] - last.position[2]) * k / lift_frames
        stroke.append((Pose([last.position[0], last.position[1], z], last.rotation), False))
    return stroke


@dataclass(frozen=True)
class StrokeSettings:
    """How a headless scene plays its stroke: the field, the remeshing and the checks (the session's settings).

    The keywords ``run_press``, ``run_drag``, ``run_brush``, ``run_print``
    and the several-tool scenes take for them; :func:`play_stroke` and
    :func:`play_tool_frames` take the bundle.

    ``R`` None: the scene's default (0.1 times its unit, :func:`scene_unit`;
    :func:`play_stroke` needs it given).  ``field`` None: the product's
    (``constants.DEFAULT_FIELD``).  ``mode``: ``SculptSession``'s (the named
    drag and brush default to ``constants.DEFAULT_MODE``).  ``remesher``:
    the session's remesher; None: the scenes' default remesher of the tool's
    grid spacing with ``band_detail`` and the triangle budgets
    ``max_triangles`` and ``stroke_triangles`` (None: the remesher's
    defaults).  ``remesh`` False: none at all.  ``check_crossings``: every
    engaged frame checked for crossing triangles (``SculptSession``'s).
    """

    R: float | None = None
    falloff: str = "paper"
    field: str | None = None
    mode: str = "paper"
    remesh: bool = True
    band_detail: bool = False
    remesher: Remesher | None = None
    check_crossings: bool = False
    max_triangles: int | None = None
    stroke_triangles: int | None = None

    def session(self, vertices: np.ndarray, faces: np.ndarray, sdf, start: Pose, feature_size: float):
        """A :class:`SculptSession` on the target (vertices (n, 3), faces (m, 3)) with the tool's ``sdf`` at
        pose ``start``, with these settings; ``feature_size``: the remesher's (the finest tool's grid spacing)."""
        if self.R is None:
            raise ValueError("StrokeSettings.R must be given to build a session (None: the scene's default, "
                             "which the scene resolves first)")
        remesher = None
        if self.remesh:
            remesher = self.remesher or _scene_remesher(feature_size, self.band_detail, self.max_triangles,
                                                        self.stroke_triangles)
        return SculptSession(vertices, faces, sdf, start, R=self.R, falloff=self.falloff, remesher=remesher,
                             check_crossings=self.check_crossings,
                             field=constants.DEFAULT_FIELD if self.field is None else self.field, mode=self.mode)


def stroke_settings(fields: dict, **defaults) -> StrokeSettings:
    """:class:`StrokeSettings` of the keywords ``fields`` given a runner, over the runner's ``defaults``;
    TypeError naming a keyword that is none of its fields."""
    unknown = sorted(set(fields) - set(StrokeSettings.__dataclass_fields__))
    if unknown:
        raise TypeError(f"unexpected keyword argument(s) {', '.join(map(repr, unknown))}: a scene's stroke "
                        f"settings are {', '.join(StrokeSettings.__dataclass_fields__)}")
    return StrokeSettings(**{**defaults, **fields})


def _play(session, stroke) -> tuple[list, str | None]:
    """Play ``stroke[1:]`` (``(Pose, engaged)`` pairs) on ``session``; returns (its StepStats, the first stop reason
    or None)."""
    stats, stopped = [], None
    for pose, on in stroke[1:]:
        stats.append(session.step(pose, on))
        stopped = stopped or session.stroke_stopped
    return stats, stopped


def run_stroke(session, stroke) -> list:
    """Play ``stroke[1:]`` on a session; returns the list of StepStats."""
    return [session.step(pose, engaged) for pose, engaged in stroke[1:]]


def run_press(tool="sphere", target="slab", frames: int = 60, depth: float | None = None,
              tool_size: float | None = None, slab_n: int | None = None, at=None, unit_R: float = 0.1,
              unit_depth: float | None = None, **settings) -> dict:
    """The ``curlsculpt run press`` scene: press into a target, lift disengaged.

    Defaults: R = ``unit_R`` (0.1), press depth ``unit_depth`` or else a
    third of the tool's height (at most 0.15), both for the unit scene and
    scaled to the target's (:func:`scene_unit`); the tool centred over the
    target's top, or over ``at`` = (x, y) (:func:`aim_site`).  ``settings``:
    the keywords of :class:`StrokeSettings` (``R``, ``falloff``, ``field``,
    ``mode``, ``remesh``, ``band_detail``, ``remesher``, ``check_crossings``,
    ``max_triangles``, ``stroke_triangles``); ``band_detail`` refines
    the target inside the tool's band down to the tool's SDF spacing (see
    :class:`curlsculpt.core.sculpt.remesher.Remesher`); ignored when
    ``remesher`` is given.

    Returns
    -------
    dict with the summary figures and the ``session`` itself.
    """
    settings = stroke_settings(settings)
    loaded = make_target(target, slab_n=slab_n)[:2]
    unit = scene_unit(loaded[0])
    spec, R, depth = _tool_field_depth(tool, tool_size, settings.R, depth, unit, unit_R, unit_depth)
    stroke = press_stroke(spec, R, depth, frames, xy=(0.0, 0.0))
    result = play_stroke(spec, target, stroke, replace(settings, R=R), loaded=loaded, at=at)
    result["unit"] = unit
    session = result["session"]
    height = surface_height(session.vertices, session.faces, *result["aim"])
    result.update(scene="press", press_depth=depth, print_depth=float(result.pop("top") - height))
    return result


def run_drag(tool="sphere", target="slab", frames: int = 160, depth: float | None = None,
             distance: float | None = None, spin_deg: float = 0.0, tool_size: float | None = None, at=None,
             **settings) -> dict:
    """The ``curlsculpt run drag`` scene: press, drag sideways while turning, lift disengaged.

    Defaults: R = 0.1, depth a third of the tool's height (at most 0.15),
    a drag of twice the tool's height along +x, no turn, starting over the
    middle of the target's box or over ``at`` = (x, y).  The press takes a
    quarter of ``frames``; the lift a further eighth.  ``settings``: the
    keywords of :class:`StrokeSettings`, as :func:`run_press`'s; its
    ``mode`` is ``"carve"`` (default: the drag leaves a groove) or
    ``"paper"`` (``SculptSession``'s ``mode``).

    Returns
    -------
    dict with the summary figures (``trail_depth``: :func:`trail_depth` at the
    middle of the drag) and the ``session`` itself.
    """
    settings = stroke_settings(settings, mode=constants.DEFAULT_MODE)
    loaded = make_target(target)[:2]
    unit = scene_unit(loaded[0])
    spec, R, depth = _tool_field_depth(tool, tool_size, settings.R, depth, unit)
    distance = 2.0 * spec.height if distance is None else float(distance)
    stroke = drag_stroke(spec, R, depth, distance, frames, spin_deg=float(spin_deg),
                         lift_frames=max(2, frames // 8))
    result = play_stroke(spec, target, stroke, replace(settings, R=R), loaded=loaded, at=at)
    result["unit"] = unit
    result.pop("top")
    x, y = result["aim"]
    session = result["session"]
    result.update(scene="drag", depth=depth, distance=distance, spin_deg=float(spin_deg),
                  trail_depth=trail_depth(loaded, (session.vertices, session.faces), x + 0.5 * distance, y))
    return result


def trail_depth(before, after, x: float, y: float) -> float:
    """How far the surface at (x, y) lies below where it was: positive = below (a groove), negative = raised.

    The highest surface point on the vertical through (x, y) (a ray cast down,
    :func:`curlsculpt.core.geometry.raycast.first_hit`) on the untouched target
    ``before`` minus the same on the sculpted ``after``, each a ``(vertices, faces)``
    pair.  NaN where either misses.
    """
    heights = []
    for vertices, faces in (before, after):
        v = as_vertices(vertices)
        hit = first_hit(v, faces, [x, y, float(v[:, 2].max()) + 1.0], [0.0, 0.0, -1.0])
        heights.append(np.nan if hit is None else float(hit.point[2]))
    return float(heights[0] - heights[1])


def surface_under(vertices: np.ndarray, faces: np.ndarray, x: float, y: float) -> np.ndarray:
    """The highest surface point (3,) of a mesh on the vertical through (x, y): a ray cast straight down
    (:func:`curlsculpt.core.geometry.raycast.first_hit`).  Raises ValueError, naming (x, y), on a miss."""
    v = as_vertices(vertices)
    hit = first_hit(v, faces, [x, y, float(v[:, 2].max()) + 1.0], [0.0, 0.0, -1.0])
    if hit is None:
        lo, hi = v.min(axis=0), v.max(axis=0)
        raise ValueError(f"the brush's path leaves the target at x={x:.4g}, y={y:.4g} (nothing below it); the "
                         f"target spans x {lo[0]:.4g} to {hi[0]:.4g}, y {lo[1]:.4g} to {hi[1]:.4g}")
    return hit.point


def brush_stroke(tool: ToolSpec, R: float, depth: float, path, heights, frames: int,
                 lift_frames: int = 0) -> list[tuple[Pose, bool]]:
    """A brush stroke along a line on a surface, at constant depth below it.

    The tool (upright) starts over ``path[0]`` with its lowest point ``1.05 R``
    above the surface there, goes down engaged to ``depth`` below it in a
    quarter of the frames, then moves engaged along the line with its lowest
    point ``depth`` below the surface as it was when the stroke began
    (``heights``), and with ``lift_frames`` > 0 goes back up disengaged.

    Parameters
    ----------
    path : (k + 1, 2) float64, the stroke's (x, y) from its start to its end, one per moving frame
    heights : (k + 1,) float64, the untouched surface's z under each of them
    """
    path = np.asarray(path, dtype=np.float64)
    heights = np.asarray(heights, dtype=np.float64)
    if path.ndim != 2 or path.shape[1] != 2 or heights.shape != (len(path),) or len(path) < 2:
        raise ValueError(f"path must be (k + 1, 2) with k >= 1 and heights (k + 1,); got {path.shape}, {heights.shape}")
    if int(lift_frames) != lift_frames or lift_frames < 0:
        raise ValueError(f"lift_frames must be an integer >= 0, got {lift_frames!r}")
    press = max(2, frames // 4)
    x0, y0 = path[0]
    z_start = heights[0] + 1.05 * R - tool.lowest
    stroke = [(Pose([x0, y0, z]), True) for z in np.linspace(z_start, heights[0] - depth - tool.lowest, press + 1)]
    for (x, y), h in zip(path[1:], heights[1:]):
        stroke.append((Pose([x, y, h - depth - tool.lowest]), True))
    last = stroke[-1][0].position
    for k in range(1, int(lift_frames) + 1):
        z = last[2] + (max(z_start, last[2]) - last[2]) * k / lift_frames
        stroke.append((Pose([last[0], last[1], z]), False))
    return stroke


def run_brush(tool="sphere", target="slab", path=(-0.4, 0.0, 0.4, 0.0), frames: int = 160,
              depth: float | None = None, tool_size: float | None = None, **settings) -> dict:
    """The ``curlsculpt run brush`` scene: a stroke along the line ``path`` = (x0, y0, x1, y1) on the surface.

    Each point of the line is put on the target's surface by a ray cast
    straight down (:func:`surface_under`); the tool, upright, goes down
    engaged at the start, strokes engaged with its lowest point ``depth``
    (default: a third of its height, at most 0.15) below the surface as it
    was when the stroke began, and is lifted disengaged at the end.  The
    press takes a quarter of ``frames``, the line the rest, the lift a
    further eighth.  ``settings``: the keywords of :class:`StrokeSettings`,
    as :func:`run_drag`'s.

    Returns
    -------
    dict with the summary figures (``trail_depth`` at the middle of the line,
    ``path``, ``depth``) and the ``session`` itself.
    """
    try:
        x0, y0, x1, y1 = (float(a) for a in path)
    except (TypeError, ValueError):
        raise ValueError(f"path must be four numbers x0 y0 x1 y1, got {path!r}") from None
    if not all(np.isfinite([x0, y0, x1, y1])):
        raise ValueError(f"path must be four finite numbers, got {path!r}")
    if int(frames) != frames or frames < 8:
        raise ValueError(f"frames must be an integer >= 8, got {frames!r}")
    settings = stroke_settings(settings, mode=constants.DEFAULT_MODE)
    vertices, faces = make_target(target)[:2]
    unit = scene_unit(vertices)
    spec, R, depth = _tool_field_depth(tool, tool_size, settings.R, depth, unit)
    if not (np.isfinite(depth) and depth > 0):
        raise ValueError(f"depth must be a positive number, got {depth!r}")
    moving = int(frames) - max(2, int(frames) // 4)
    t = np.linspace(0.0, 1.0, moving + 1)
    xy = np.column_stack([x0 + t * (x1 - x0), y0 + t * (y1 - y0)])
    heights = np.array([surface_under(vertices, faces, x, y)[2] for x, y in xy])
    stroke = brush_stroke(spec, R, depth, xy, heights, int(frames), lift_frames=max(2, int(frames) // 8))
    # play_stroke shifts a stroke to the target's top at its aim; this one is placed already.
    settings = replace(settings, R=R)
    session = settings.session(vertices, faces, spec.sdf, stroke[0][0], spec.sdf.spacing)
    stats, stopped = _play(session, stroke)
    mid = 0.5 * (xy[0] + xy[-1])
    return {"tool": spec.name, "target": target if isinstance(target, str) else "mesh",
            **session_figures(session, stats, vertices, faces, stopped, settings.check_crossings),
            "scene": "brush", "unit": unit, "path": [x0, y0, x1, y1], "depth": float(depth),
            "distance": float(np.hypot(x1 - x0, y1 - y0)),
            "trail_depth": trail_depth((vertices, faces), (session.vertices, session.faces), *mid),
            "session": session}


#: The size (box diagonal) of the scene the defaults are stated for: the default earth slab's.
UNIT_SCENE_DIAGONAL = float(np.sqrt(2.0 ** 2 + 2.0 ** 2 + 0.5 ** 2))


def scene_unit(vertices: np.ndarray) -> float:
    """The power of ten that brings a target to the size the defaults are stated for.

    The headless scenes' defaults (R 0.1, a library tool's size, depths,
    the grid's band) are stated for a target of about the default slab's
    size (box diagonal ``UNIT_SCENE_DIAGONAL``, 2.87).  A target within a
    factor of about 3 of that takes them as they are (unit 1); one in other
    units (millimetres, kilometres) takes them scaled by the power of ten
    nearest its size ratio, so that the same shape in millimetres and in
    metres is sculpted alike.  Values given explicitly are used as given.
    """
    v = as_vertices(vertices)
    diagonal = float(np.linalg.norm(np.ptp(v, axis=0)))
    if not (np.isfinite(diagonal) and diagonal > 0):
        raise ValueError(f"the target has no size (box diagonal {diagonal!r})")
    return float(10.0 ** round(np.log10(diagonal / UNIT_SCENE_DIAGONAL)))


def _tool_field_depth(tool, tool_size, R, depth, unit: float = 1.0, unit_R: float = 0.1,
                      unit_depth: float | None = None):
    """The scenes' defaults, stated for the unit scene and times the scene's ``unit``
    (:func:`scene_unit`): R = ``unit_R``, a library tool at its library size, a depth of
    ``unit_depth`` or else a third of the tool's height, at most 0.15."""
    R = unit_R * unit if R is None else float(R)
    if isinstance(tool, ToolSpec):
        spec = tool
    else:
        size = tool_size if tool_size is not None or unit == 1.0 else library_tool_size(tool, unit)
        spec = make_tool(tool, size=size, max_band=max(R, constants.TOOL_GRID_BAND * unit))
    if depth is None:
        depth = min(spec.height / 3.0, 0.15 * unit) if unit_depth is None else unit_depth * unit
    return spec, R, float(depth)


def play_stroke(spec: ToolSpec, target, stroke, settings: StrokeSettings, loaded=None, slab_n: int | None = None,
                at=None) -> dict:
    """Play a stroke made for a target whose top is at z = 0 on ``target``; returns its figures.

    The stroke is shifted up to the target's top (at its aim site,
    :func:`aim_site`, over ``at`` if given); ``settings`` (its ``R`` given)
    are the session's.  ``loaded``: the target's ``(vertices, faces)`` when
    already made (else :func:`make_target` of ``target`` and ``slab_n``).
    The figures: triangles and volume before and after, drift, the median
    engaged frame's engine time, splits, collapses, the remeshing share
    and ``replay_per_advect``, plus ``top`` (the target's top z), ``aim``
    and the ``session``.  With ``settings.check_crossings`` every engaged
    frame is checked for crossing triangles (:class:`SculptSession`'s
    ``check_crossings``): then also ``crossing_frames`` (frames that left
    crossings), ``first_crossing_frame`` (None if none) and
    ``check_ms_per_frame`` (median).
    """
    if not isinstance(settings, StrokeSettings):
        raise TypeError(f"settings must be StrokeSettings, got {type(settings).__name__}")
    vertices, faces = loaded if loaded is not None else make_target(target, slab_n=slab_n)[:2]
    x, y, top = aim_site(vertices, spec.sdf.bounding_radius, at)
    stroke = [(p.moved((x, y, top)), e) for p, e in stroke]
    session = settings.session(vertices, faces, spec.sdf, stroke[0][0], spec.sdf.spacing)
    stats, stopped = _play(session, stroke)
    return {"tool": spec.name, "target": target if isinstance(target, str) else "mesh",
            **session_figures(session, stats, vertices, faces, stopped, settings.check_crossings),
            "top": top, "aim": [float(x), float(y)], "session": session}


def _scene_remesher(feature_size: float, band_detail: bool, max_triangles: int | None,
                    stroke_triangles: int | None) -> Remesher:
    """The headless scenes' remesher: the defaults, with the triangle budgets given (None: the default)."""
    budgets = {k: v for k, v in (("max_triangles", max_triangles), ("stroke_triangles", stroke_triangles))
               if v is not None}
    return Remesher(feature_size, band_detail=band_detail, **budgets)


def session_figures(session, stats, vertices, faces, stopped, check_crossings: bool) -> dict:
    """The figures a played stroke reports (:func:`play_stroke`, :func:`play_tool_frames`).

    ``stats`` are the frames' StepStats, ``vertices, faces`` the target as
    the stroke began, ``stopped`` the first stop reason (or None).
    """
    engaged = [s.engine_ms for s in stats if s.engaged]
    checked = {}
    if check_crossings:
        crossed = [s.frame for s in stats if s.crossings]
        checked = {"crossing_frames": len(crossed), "first_crossing_frame": crossed[0] if crossed else None,
                   # frames the backstop did not clear at once (it resolves each checked frame's pairs)
                   "unresolved_frames": sum(1 for s in stats if s.crossings > s.crossings_resolved),
                   "check_ms_per_frame": float(np.median([s.ms.get("check", 0.0) for s in stats if s.engaged]))}
    return {**checked,
            "frames": len(stats), "tris_before": int(len(faces)), "tris_after": int(len(session.faces)),
            "volume_before": float(signed_volume(vertices, faces)), "volume_after": float(session.volume),
            "drift_pct": float(session.drift_pct), "R": session.R, "falloff": session.falloff,
            "field": session.field, "band_max": session.band_max, "mode": session.mode,
            "remesh": session.remesher is not None,
            "engine_ms_per_frame": float(np.median(engaged)) if engaged else 0.0,
            "max_frame_ms": float(max(engaged)) if engaged else 0.0,
            "splits": int(sum(s.splits for s in stats)), "collapses": int(sum(s.collapses for s in stats)),
            "remesh_share_pct": remesh_share_pct(stats), "replay_per_advect": replay_per_advect(stats),
            "stopped": stopped, "off_surface": int(len(session.off_surface())),
            "crossings_resolved": int(sum(s.crossings_resolved for s in stats))}


#: The footprint demo: a left foot pressed 0.08 into the default earth slab
#: and lifted disengaged.  R = 0.15 with the smooth falloff: with the paper
#: falloff and R = 0.1 the shear at the toe tips folds triangles between
#: remeshing passes (docs/remeshing.md, "The footprint's field").  Band
#: detail refines under the foot to its SDF spacing (0.0125), so the toes
#: print.  The paper's mode, which the window's demo plays too: a straight
#: press has no leading side for carve mode's window, and carve printed the
#: same depth to four digits at 16-19 % more engine time a frame (docs/app.md,
#: "The footprint demo").
FOOTPRINT = {"tool": "foot", "R": 0.15, "falloff": "smooth", "depth": 0.08, "frames": 60,
             "band_detail": True, "mode": "paper"}


#: The handprint demo: the open right hand, palm down, pressed 0.06 into the
#: default slab with the footprint's field: with R = 0.1 (depth 0.05) the
#: finger tips fold the slab (docs/app.md, "The handprint demo").
HANDPRINT = {"tool": "hand", "R": 0.15, "falloff": "smooth", "depth": 0.06, "frames": 60,
             "band_detail": True, "mode": "paper"}


def run_print(scene: str = "footprint", **overrides) -> dict:
    """:func:`run_press` with the settings of print scene ``scene`` (``"footprint"``: :data:`FOOTPRINT`,
    ``"handprint"``: :data:`HANDPRINT`), overridable.  The scenes are named for ``run``, ``render`` and the
    window by :mod:`curlsculpt.core.scene_registry`."""
    prints = {"footprint": FOOTPRINT, "handprint": HANDPRINT}
    if scene not in prints:
        raise ValueError(f"scene must be one of {sorted(prints)}, got {scene!r}")
    kwargs = dict(prints[scene])
    # The scene's lengths are stated for the unit scene: run_press scales them to the target's.
    kwargs["unit_R"], kwargs["unit_depth"] = kwargs.pop("R"), kwargs.pop("depth")
    kwargs.update({k: v for k, v in overrides.items() if v is not None})
    result = run_press(**kwargs)
    result["scene"] = scene
    return result


def run_footprint(**overrides) -> dict:
    """:func:`run_press` with the :data:`FOOTPRINT` settings (overridable)."""
    return run_print("footprint", **overrides)


def run_effect(kind: str = "twist", target="rod", axis: str = "auto", region: str = "whole",
               angle_deg: float = 180.0, frames: int = 60, remesh: bool = True, stretch_ratio: float = 1.5,
               max_triangles: int | None = None) -> dict:
    """Apply a global effect (``curlsculpt.core.flow.effects``) to a target in ``frames`` steps.

    The fastest point of the target turns by ``angle_deg`` in all; with
    ``remesh``, edges longer than ``stretch_ratio`` times the target's
    median edge length (the split length), and stretched past 1.02 times
    their rest length (:class:`EffectStroke`'s default), are split after
    every step, and the short edges the stroke made coarsened
    (:class:`EffectStroke`; new and merged vertices on the exact flow);
    ``max_triangles`` is the stroke's triangle budget (default 2,000,000).
    Returns the figures of ``curlsculpt run twist``.
    """
    import time

    if int(frames) != frames or frames < 1:
        raise ValueError(f"frames must be a positive integer, got {frames!r}")
    vertices, faces, _ = make_target(target)
    effect = effect_for(vertices, kind, axis, region, np.radians(float(angle_deg)) / int(frames))
    split = stretch_ratio * median_edge_length(vertices, faces) if remesh else None
    stroke = EffectStroke(vertices, faces, effect, split_length=split,
                          **({} if max_triangles is None else {"max_triangles": max_triangles}))
    ms = []
    for _ in range(int(frames)):
        t0 = time.perf_counter()
        stroke.advance(1.0)
        ms.append(1e3 * (time.perf_counter() - t0))
    v0, v1 = signed_volume(vertices, faces), signed_volume(stroke.vertices, stroke.faces)
    return {"scene": kind, "target": target if isinstance(target, str) else "mesh",
            "axis": "xyz"[int(np.argmax(np.abs(effect.axis)))], "region": region, "angle_deg": float(angle_deg),
            "frames": int(frames), "tris_before": int(len(faces)), "tris_after": int(len(stroke.faces)),
            "volume_before": float(v0), "volume_after": float(v1), "drift_pct": float(100 * (v1 - v0) / v0),
            "splits": int(stroke.splits), "collapses": int(stroke.collapses), "self_intersections": int(len(self_intersections(stroke.vertices, stroke.faces))),
            "ms_per_frame": float(np.median(ms)), "vertices": stroke.vertices, "faces": stroke.faces}


def make_target(target="slab", slab_n: int | None = None):
    """Target mesh by library name, file or ``(vertices, faces)``; returns (vertices, faces, top_z).

    ``slab_n`` (with ``target="slab"``) sets the squares along each side of
    the slab's top instead of the default slab's.
    """
    if isinstance(target, tuple):
        v, f = target
    elif target == "slab" and slab_n is not None:
        v, f = earth_slab(slab_n)
    else:
        v, f = load_target(target)
    return v, f, float(v[:, 2].max())


# ----------------------------------------------------------------------
# Several tools at once (SculptSession.add_tool / step_tools).
#
# A several-tool stroke is a list of frames; a frame is a list with one
# ``(Pose, engaged)`` pair per tool.  The first frame holds the starting
# poses (its flags are ignored).

def _rot_y(deg: float) -> np.ndarray:
    return rotation_matrix((0.0, 1.0, 0.0), np.radians(deg))


def play_tool_frames(specs, vertices, faces, frames, settings: StrokeSettings) -> dict:
    """Play a several-tool stroke on a target; returns its figures (those of :func:`play_stroke`).

    Parameters
    ----------
    specs : sequence of ToolSpec, one per tool
    vertices : (n, 3) float64, faces : (m, 3) int64, the closed target
    frames : list of lists of (Pose, bool), ``frames[k][t]`` tool t's pose
        and engaged flag in frame k (frame 0: the starting poses)
    settings : StrokeSettings, its ``R`` given; the remesher's feature size is the finest tool's grid spacing
    """
    specs = list(specs)
    if not specs or not all(isinstance(s, ToolSpec) for s in specs):
        raise TypeError(f"specs must be a non-empty sequence of ToolSpec, got {specs!r}")
    if not isinstance(settings, StrokeSettings):
        raise TypeError(f"settings must be StrokeSettings, got {type(settings).__name__}")
    if len(frames) < 2 or any(len(f) != len(specs) for f in frames):
        raise ValueError(f"frames must be at least 2 frames of one (Pose, engaged) pair per tool ({len(specs)})")
    session = settings.session(vertices, faces, specs[0].sdf, frames[0][0][0], min(s.sdf.spacing for s in specs))
    for spec, (pose, _) in zip(specs[1:], frames[0][1:]):
        session.add_tool(spec.sdf, pose)
    stats, stopped = [], None
    for frame in frames[1:]:
        stats.append(session.step_tools([p for p, _ in frame], [e for _, e in frame]))
        stopped = stopped or session.stroke_stopped
    return {"tools": [s.name for s in specs],
            **session_figures(session, stats, vertices, faces, stopped, settings.check_crossings),
            "session": session}


#: The walk: left and right foot stepping alternately along +y across a
#: long slab (2 x 4.4), each pressing 0.06 and lifting, leaving a trail of
#: prints; the footprint's field (R 0.15, smooth falloff, band detail).
WALK = {"steps": 4, "stride": 0.95, "gauge": 0.36, "depth": 0.06, "R": 0.15, "falloff": "smooth",
        "press_frames": 40, "swing_frames": 12, "band_detail": True}


def walk_spots(n: int, stride: float, gauge: float, centre_steps: int | None = None) -> list[tuple[float, float]]:
    """(x, y) of the first ``n`` steps of a walk along +y: left foot (x < 0) on even steps.

    The steps are ``stride`` apart along y, ``gauge`` apart across it, and
    the walk's first ``centre_steps`` (default ``n``) are centred on y = 0.
    """
    centre = n if centre_steps is None else centre_steps
    return [((-0.5 if i % 2 == 0 else 0.5) * gauge, (i - (centre - 1) / 2.0) * stride) for i in range(n)]


def walk_frames(left: ToolSpec, right: ToolSpec, steps: int = 4, stride: float = 0.95, gauge: float = 0.36,
                depth: float = 0.06, R: float = 0.15, press_frames: int = 40, swing_frames: int = 12):
    """The several-tool stroke of a walk on a slab whose top is z = 0 (see :data:`WALK`).

    Step ``i`` (left foot on even steps) goes down engaged at
    ``(+-gauge / 2, (i - (steps - 1) / 2) * stride)`` until its sole is
    ``depth`` deep in ``press_frames // 2`` frames, lifts disengaged in the
    rest, then swings (lifted) over the spot two steps ahead in
    ``swing_frames`` while the other foot steps.  Lifted feet hover with
    their soles ``1.05 R + depth`` above z = 0, clear of the raised rims.

    Returns
    -------
    list of [ (Pose, bool), (Pose, bool) ] frames (frame 0: the start)
    """
    if int(steps) != steps or steps < 1:
        raise ValueError(f"steps must be a positive integer, got {steps!r}")
    if int(press_frames) != press_frames or press_frames < 4 or int(swing_frames) != swing_frames or swing_frames < 1:
        raise ValueError(f"press_frames must be an integer >= 4 and swing_frames >= 1, got "
                         f"{press_frames!r}, {swing_frames!r}")
    feet = (left, right)
    spots = [np.array(xy) for xy in walk_spots(steps + 2, stride, gauge, centre_steps=steps)]
    hover = [1.05 * R + depth - f.lowest for f in feet]
    low = [-depth - f.lowest for f in feet]
    pose = [Pose([*spots[0], hover[0]]), Pose([*spots[1], hover[1]])]
    frames = [[(pose[0], False), (pose[1], False)]]
    down = press_frames // 2
    for i in range(steps):
        f, other = i % 2, 1 - i % 2
        # the other foot swings forward over its next spot while this one presses
        swing_from, swing_to = pose[other].position, np.array([*spots[i + 1], hover[other]])
        heights = np.concatenate([np.linspace(hover[f], low[f], down + 1)[1:],
                                  np.linspace(low[f], hover[f], press_frames - down + 1)[1:]])
        for k, z in enumerate(heights):
            a = min(1.0, (k + 1) / swing_frames) if i > 0 else 1.0
            pose[other] = Pose(swing_from + a * (swing_to - swing_from))
            pose[f] = Pose([*spots[i], z])
            on = k < down
            frames.append([(pose[0], on and f == 0), (pose[1], on and f == 1)])
    return frames


def run_walk(steps: int | None = None, check_crossings: bool = False, band_detail: bool | None = None,
             slab_n: int = 60, **overrides) -> dict:
    """The ``curlsculpt run walk`` scene: :func:`walk_frames` with :data:`WALK` on a 2 x 4.4 slab."""
    cfg = dict(WALK)
    cfg.update({k: v for k, v in overrides.items() if v is not None})
    if steps is not None:
        cfg["steps"] = steps
    if band_detail is not None:
        cfg["band_detail"] = band_detail
    R = float(cfg["R"])
    left, right = (make_tool(name, max_band=max(R, constants.TOOL_GRID_BAND)) for name in ("foot_left", "foot_right"))
    length = cfg["steps"] * cfg["stride"] + 0.6
    vertices, faces = earth_slab(int(slab_n), size=2.0, size_y=length)
    frames = walk_frames(left, right, cfg["steps"], cfg["stride"], cfg["gauge"], cfg["depth"], R,
                         cfg["press_frames"], cfg["swing_frames"])
    settings = StrokeSettings(R=R, falloff=cfg["falloff"], field=cfg.get("field"), band_detail=cfg["band_detail"],
                              check_crossings=check_crossings)
    result = play_tool_frames([left, right], vertices, faces, frames, settings)
    session = result["session"]
    spots = walk_spots(cfg["steps"], cfg["stride"], cfg["gauge"])
    result.update(scene="walk", target="slab", steps=cfg["steps"],
                  print_depths=[float(-surface_height(session.vertices, session.faces, x, y)) for x, y in spots])
    return result


#: The clap: two fists pressing a ball of clay (the sphere target, radius
#: 0.8) 0.15 deep from both sides at once, then lifting; the prints' field
#: (R 0.15, smooth falloff) with band detail, so the knuckles print (with
#: R 0.1 and the paper falloff the knuckles fold the ball's coarse
#: triangles: 3 frames leave crossings).
CLAP = {"depth": 0.15, "R": 0.15, "falloff": "smooth", "frames": 40, "band_detail": True}


def clap_frames(fist: ToolSpec, radius: float = 0.8, depth: float = 0.15, R: float = 0.1, frames: int = 40):
    """Two fists, knuckles first, from -x and +x into a ball of ``radius`` centred on the origin.

    Tool 0 is the left fist (turned so its knuckles, -z in its own frame,
    face +x), tool 1 the right (knuckles facing -x).  They start ``1.05 R``
    clear of the ball, go in together engaged until their knuckles are
    ``depth`` inside its original surface in ``frames // 2`` frames, then
    go back out lifted.
    """
    if int(frames) != frames or frames < 4:
        raise ValueError(f"frames must be an integer >= 4, got {frames!r}")
    rot = (_rot_y(-90.0), _rot_y(90.0))
    side = (-1.0, 1.0)
    start = [side[t] * (radius + 1.05 * R - fist.lowest) for t in range(2)]
    end = [side[t] * (radius - depth - fist.lowest) for t in range(2)]
    down = frames // 2
    out = [[(Pose([start[t], 0.0, 0.0], rot[t]), False) for t in range(2)]]
    for k in range(1, frames + 1):
        a = k / down if k <= down else 1.0 - (k - down) / (frames - down)
        out.append([(Pose([start[t] + a * (end[t] - start[t]), 0.0, 0.0], rot[t]), k <= down) for t in range(2)])
    return out


def run_clap(check_crossings: bool = False, **overrides) -> dict:
    """The ``curlsculpt run clap`` scene: :func:`clap_frames` with :data:`CLAP` on the sphere target."""
    cfg = dict(CLAP)
    cfg.update({k: v for k, v in overrides.items() if v is not None})
    R = float(cfg["R"])
    fist = make_tool("fist", max_band=max(R, constants.TOOL_GRID_BAND))
    vertices, faces = load_target("sphere")
    radius = float(np.linalg.norm(vertices, axis=1).max())
    frames = clap_frames(fist, radius, cfg["depth"], R, cfg["frames"])
    settings = StrokeSettings(R=R, falloff=cfg["falloff"], field=cfg.get("field"), band_detail=cfg["band_detail"],
                              check_crossings=check_crossings)
    result = play_tool_frames([fist, fist], vertices, faces, frames, settings)
    v = result["session"].vertices
    on_axis = np.abs(v[:, 1]) + np.abs(v[:, 2]) < 0.05
    result.update(scene="clap", target="sphere",
                  dents=[float(radius + v[on_axis, 0].min()), float(radius - v[on_axis, 0].max())])
    return result
