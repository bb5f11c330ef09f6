"""The built-in tools (deforming objects) and targets (deformed objects).

Tools
-----
Every tool is returned in its own frame, normalised to scene units: the
longest side of its bounding box equals ``size``, the box is centred on the
origin, and the pivot (the point the tool's pose refers to) is that centre,
``(0, 0, 0)``.  z is up.

======== ============ ==================================================
name     default size what, and how it is oriented
======== ============ ==================================================
sphere   0.6          analytic sphere, ``size`` is the diameter (radius 0.3);
                      the mesh (a UV sphere) is only for display
bunny    0.6          Stanford bunny (75,408 triangles), standing on +z
bunny_low 0.6         the same bunny, 3,674 triangles (fast)
foot_left  0.8        left foot, sole facing -z, toes along +y, ankle cap on top;
                      the file's 2,684 triangles Loop-subdivided twice (42,944)
foot_right 0.8        right foot, same orientation, subdivided the same way
fist     0.6          closed fist, knuckles facing -z, wrist cut on top;
                      the file's 2,390 triangles Loop-subdivided twice (38,240)
hand     0.6          open right hand (fingers spread), palm facing -z,
                      fingers along +y; has an implicit signed distance
pawn     0.6          chess pawn (tall, base facing -z)
======== ============ ==================================================

Targets
-------
====== =====================================================================
slab   :func:`curlsculpt.core.geometry.shapes.earth_slab` defaults: 2 x 2 top at z = 0, 0.5 deep
sphere :func:`curlsculpt.core.geometry.shapes.icosphere_target`: radius 0.8, 11,200 triangles
cube   :func:`curlsculpt.core.geometry.shapes.cube_target`: 2 x 2 x 2, 33,600 triangles, volume 8
rod    :func:`curlsculpt.core.geometry.shapes.rod_target`: 2 long (x), 0.4 x 0.4, volume 0.32
pawn   :func:`curlsculpt.core.geometry.shapes.pawn`: 1 tall, base at z = 0 (the paper's chess scene)
====== =====================================================================

Any other string or path is read as a file with
:func:`curlsculpt.core.geometry.validate.load_checked`.
"""
from __future__ import annotations

import importlib.resources
import os
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Callable

import numpy as np

from curlsculpt.core.geometry import shapes
from curlsculpt.core.geometry.subdivide import loop_subdivide
from curlsculpt.core.geometry.validate import load_checked

#: The shipped meshes: package data of ``curlsculpt.resources`` (the
#: repository's ``resources/`` folder), found wherever the package is installed.
RESOURCES = Path(str(importlib.resources.files("curlsculpt.resources")))


@dataclass(frozen=True, eq=False)
class ToolMesh:
    """A tool in its own frame, in scene units.

    Attributes
    ----------
    vertices : (n, 3) float64
        Closed, manifold, outward-oriented surface.
    faces : (m, 3) int64
    name : str
        Library name, or the file's stem.
    pivot : (3,) float64
        Pose centre in the tool's frame: the bounding-box centre, which is
        the origin for every tool from :func:`load_tool`.
    size : float
        Longest bounding-box side (for ``sphere``: the diameter).
    default_size : float
        The library's default ``size`` for this tool.
    analytic : str or None
        ``"sphere"`` if the tool's signed distance is analytic
        (``|x - pivot| - radius``), else None.
    radius : float or None
        Sphere radius for ``analytic == "sphere"``.
    implicit : callable or None
        ``(k, 3) -> (k,)`` signed distance in this frame (positive outside),
        where the tool is procedural (``hand``, ``sphere``); None otherwise.
    source : str
        File or function the mesh came from.
    revolution_axis : tuple of 3 float or None
        The axis through the pivot of a tool built as a solid of revolution
        (the pawn: z), else None.
    """
    vertices: np.ndarray
    faces: np.ndarray
    name: str
    pivot: np.ndarray
    size: float
    default_size: float
    analytic: str | None = None
    radius: float | None = None
    implicit: Callable | None = field(default=None, compare=False)
    source: str = ""
    #: (3,) unit axis through the pivot of a solid of revolution (the pawn's z), else None.
    revolution_axis: tuple | None = None


def _rot_x(deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _rot_z(rad: float) -> np.ndarray:
    c, s = np.cos(rad), np.sin(rad)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _bunny_up(v: np.ndarray) -> np.ndarray:
    """The scanned bunny is y-up: turn +y to +z (rotation +90 degrees about x)."""
    return v @ _rot_x(90).T


def _fist_down(v: np.ndarray) -> np.ndarray:
    """The fist file has its wrist cut at -z: turn it over so the knuckles face -z."""
    return v @ _rot_x(180).T


def _foot_forward(v: np.ndarray) -> np.ndarray:
    """Turn a foot about z so its toes point along +y.

    The toe direction is taken from the centroid of the ankle cap (the top
    10% of the foot's height) to the centroid of the whole foot, in xy.
    """
    z = v[:, 2]
    top = v[z >= z.max() - 0.1 * (z.max() - z.min())]
    d = v.mean(axis=0)[:2] - top.mean(axis=0)[:2]
    angle = np.pi / 2 - np.arctan2(d[1], d[0])
    return v @ _rot_z(angle).T


@dataclass(frozen=True)
class _LibraryEntry:
    source: str                      # file in RESOURCES, or "" for procedural
    default_size: float
    orient: Callable | None = None
    #: Loop steps applied after ``orient``: the field follows the tool's facets, and the feet's
    #: heel facets (edges 0.04 long, a median) printed a sawtooth along the heel wall (issue 13).
    loop_levels: int = 0


TOOLS = {
    "sphere": _LibraryEntry("", 0.6),
    "bunny": _LibraryEntry("bunny.off", 0.6, _bunny_up),
    "bunny_low": _LibraryEntry("bunny_low.ply", 0.6, _bunny_up),
    "foot_left": _LibraryEntry("foot_left.obj", 0.8, _foot_forward, loop_levels=2),
    "foot_right": _LibraryEntry("foot_right.obj", 0.8, _foot_forward, loop_levels=2),
    "fist": _LibraryEntry("hand_fist.off", 0.6, _fist_down, loop_levels=2),
    "hand": _LibraryEntry("hand_open.ply", 0.6),
    "pawn": _LibraryEntry("", 0.6),
}

#: Short names accepted wherever a tool name is (the command line, the app).
TOOL_ALIASES = {"foot": "foot_left"}

TARGETS = {
    "slab": lambda: shapes.earth_slab(),
    "sphere": lambda: shapes.icosphere_target(0.8),
    "cube": lambda: shapes.cube_target(2.0),
    "rod": lambda: shapes.rod_target(2.0, 0.4),
    "pawn": lambda: shapes.pawn(height=1.0),
}


def tool_names() -> list[str]:
    """Names :func:`load_tool` knows."""
    return list(TOOLS)


def target_names() -> list[str]:
    """Names :func:`load_target` knows."""
    return list(TARGETS)


def _check_size(size, default: float) -> float:
    if size is None:
        return float(default)
    if isinstance(size, bool) or not isinstance(size, (int, float, np.integer, np.floating)):
        raise TypeError(f"size must be a positive number or None, got {type(size).__name__}")
    if not (np.isfinite(size) and size > 0):
        raise ValueError(f"size must be a positive number or None, got {size!r}")
    return float(size)


@lru_cache(maxsize=16)
def _read_resource(filename: str) -> tuple[np.ndarray, np.ndarray]:
    v, f, _ = load_checked(RESOURCES / filename, role="tool")
    v.setflags(write=False)
    f.setflags(write=False)
    return v, f


def _normalise(v: np.ndarray, size: float | None) -> tuple[np.ndarray, float, np.ndarray]:
    """Centre the bounding box on the origin, scale the longest side to ``size``.

    Returns (vertices, scale factor applied, original bbox centre).
    """
    lo, hi = v.min(axis=0), v.max(axis=0)
    centre = (lo + hi) / 2
    scale = 1.0 if size is None else size / float((hi - lo).max())
    return np.ascontiguousarray((v - centre) * scale), scale, centre


def _scaled_implicit(sdf: Callable, scale: float, centre: np.ndarray) -> Callable:
    """Signed distance of the shape after ``x -> (x - centre) * scale``."""
    def implicit(points):
        p = np.asarray(points, dtype=np.float64)
        return scale * sdf(p / scale + centre)
    return implicit


def load_tool(name_or_path, size: float | None = None) -> ToolMesh:
    """A tool from the library or a mesh file, normalised to scene units.

    Parameters
    ----------
    name_or_path : str or os.PathLike
        A name from :data:`TOOLS` (see the module docstring for each one's
        orientation) or a path to an OBJ, PLY, STL or OFF file.
    size : float, optional
        Longest bounding-box side in scene units (the diameter for
        ``sphere``).  Library tools default to their ``default_size`` (0.6,
        or 0.8 for the feet).  A file keeps its own scale when ``size`` is
        None (``default_size`` is then its longest side).

    Returns
    -------
    ToolMesh
        Centred: bounding-box centre = pivot = origin.

    Raises
    ------
    ValueError
        For an unknown name (the message lists the known ones) or a bad size.
    MeshError
        If the file cannot be used (see :func:`curlsculpt.core.geometry.validate.load_checked`).
    """
    if not isinstance(name_or_path, (str, os.PathLike)):
        raise TypeError(f"name_or_path must be a tool name or a path, got {type(name_or_path).__name__}")
    key = os.fspath(name_or_path)
    key = TOOL_ALIASES.get(key, key)
    spec = TOOLS.get(key)
    if spec is None:
        path = Path(key)
        if path.suffix == "" and not path.exists():
            raise ValueError(f"unknown tool {key!r}: known tools are {', '.join(TOOLS)} "
                             "(or give the path of a mesh file)")
        v, f, _ = load_checked(path, role="tool")
        size = None if size is None else _check_size(size, 1.0)
        v, _, _ = _normalise(v, size)
        longest = float((v.max(axis=0) - v.min(axis=0)).max())
        return ToolMesh(v, f, path.stem, np.zeros(3), longest, longest, source=str(path))

    size = _check_size(size, spec.default_size)
    if key == "sphere":
        radius = size / 2
        v, f = shapes.uv_sphere(radius, 48, 24)
        implicit = lambda p, r=radius: np.linalg.norm(np.asarray(p, np.float64), axis=1) - r  # noqa: E731
        return ToolMesh(v, f, key, np.zeros(3), size, spec.default_size, analytic="sphere", radius=radius,
                        implicit=implicit, source="curlsculpt.core.geometry.shapes.uv_sphere")
    if key == "pawn":
        v, f = shapes.pawn()
        source = "curlsculpt.core.geometry.shapes.pawn"
    else:
        v, f = _read_resource(spec.source)
        source = str(RESOURCES / spec.source)
    v = np.array(v, dtype=np.float64)
    f = np.array(f, dtype=np.int64)
    if spec.orient is not None:
        v = spec.orient(v)
    if spec.loop_levels:
        v, f = loop_subdivide(v, f, spec.loop_levels)
    v, scale, centre = _normalise(v, size)
    implicit = _scaled_implicit(shapes.open_hand_sdf, scale, centre) if key == "hand" else None
    axis = (0.0, 0.0, 1.0) if key == "pawn" else None      # shapes.pawn revolves its outline about z
    return ToolMesh(v, f, key, np.zeros(3), size, spec.default_size, implicit=implicit, source=source,
                    revolution_axis=axis)


def load_target(name_or_path, repair: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """A target from the library or a mesh file.

    Parameters
    ----------
    name_or_path : str or os.PathLike
        A name from :data:`TARGETS` (sizes in the module docstring) or a
        path to an OBJ, PLY, STL or OFF file (kept at its own scale and
        position).
    repair : bool
        For files: apply the safe repairs of :func:`curlsculpt.core.geometry.validate.load_checked`.

    Returns
    -------
    vertices : (n, 3) float64
    faces : (m, 3) int64, closed, manifold, outward oriented

    Raises
    ------
    ValueError
        For an unknown name (the message lists the known ones).
    MeshError
        If the file cannot be used as a target (its volume is undefined...).
    """
    if not isinstance(name_or_path, (str, os.PathLike)):
        raise TypeError(f"name_or_path must be a target name or a path, got {type(name_or_path).__name__}")
    key = os.fspath(name_or_path)
    build = TARGETS.get(key)
    if build is not None:
        return build()
    path = Path(key)
    if path.suffix == "" and not path.exists():
        raise ValueError(f"unknown target {key!r}: known targets are {', '.join(TARGETS)} "
                         "(or give the path of a mesh file)")
    v, f, _ = load_checked(path, repair=repair, role="target")
    return v, f
