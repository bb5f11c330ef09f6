"""Tools (deforming objects) ready for a session: a signed distance plus its mesh."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from curlsculpt.core import constants
from curlsculpt.core.tool.library import TOOL_ALIASES, TOOLS, load_tool
from curlsculpt.core.tool.sdf import SignedDistanceGrid, SphereSDF, cached_grid

#: Default sphere radius in scene units.
SPHERE_RADIUS = 0.3


@dataclass
class ToolSpec:
    """A tool ready for a session.

    Attributes
    ----------
    name : str
    sdf : SphereSDF or SignedDistanceGrid, in the tool frame (pivot at 0)
    lowest : float
        z of the tool's lowest point in its own frame (negative).
    vertices : (n, 3) float64 or None
        The tool's mesh in its own frame (None for the analytic sphere).
    faces : (m, 3) int64 or None
    """

    name: str
    sdf: object
    lowest: float
    vertices: np.ndarray | None = None
    faces: np.ndarray | None = None

    @property
    def height(self) -> float:
        """Vertical extent of the tool, scene units."""
        if self.vertices is None:
            return 2.0 * self.sdf.radius
        return float(np.ptp(self.vertices[:, 2]))


def library_tool_size(name, unit: float = 1.0) -> float | None:
    """The size :func:`make_tool` builds library tool ``name`` at in a scene of ``unit``.

    The sphere's radius, or a library mesh's ``default_size``, times
    ``unit`` (``curlsculpt.core.scenes.scene_unit``); None for a mesh file,
    which keeps its own size.
    """
    key = TOOL_ALIASES.get(name, name) if isinstance(name, str) else None
    if key == "sphere":
        return SPHERE_RADIUS * unit
    return TOOLS[key].default_size * unit if key in TOOLS else None


def make_tool(name: str = "sphere", size: float | None = None, max_band: float = 0.2,
              resolution: int = constants.SDF_DEFAULT_RESOLUTION) -> ToolSpec:
    """A tool by library name (``sphere``, ``bunny``, ``foot_left`` ...) or mesh file.

    Parameters
    ----------
    size : float, optional
        Sphere radius, or the mesh tool's normalised size (see
        :func:`curlsculpt.core.tool.library.load_tool`); library defaults when omitted.
    max_band : float
        Largest field radius R a mesh tool's distance grid supports.
    """
    name = TOOL_ALIASES.get(name, name)
    if name == "sphere":
        radius = SPHERE_RADIUS if size is None else float(size)
        sdf = SphereSDF(radius)
        return ToolSpec("sphere", sdf, -radius)
    mesh = load_tool(name, size=size)
    vertices = mesh.vertices - mesh.pivot
    grid, _ = cached_grid(vertices, mesh.faces, max_band=max_band, resolution=resolution)
    if mesh.revolution_axis is not None:
        grid.revolution_axis = np.array(mesh.revolution_axis, dtype=np.float64)
    return ToolSpec(mesh.name, grid, float(vertices[:, 2].min()), vertices, mesh.faces)


def mirrored_tool(spec: ToolSpec) -> ToolSpec:
    """The mirror image of a tool across its own x = 0 plane (a left foot becomes a right one).

    A reflection is not a rigid motion, so a mirrored stroke needs the
    mirrored shape.  The sphere is its own mirror image.  A distance grid
    reflects exactly: the cubic B-spline basis is symmetric, so reversing
    the coefficients along x and moving the origin to
    ``-(origin_x + (nx - 1) spacing)`` gives ``d'(x, y, z) = d(-x, y, z)``.
    The mesh's x is negated and its faces reversed, so it stays outward.
    """
    if not isinstance(spec, ToolSpec):
        raise TypeError(f"spec must be a ToolSpec, got {type(spec).__name__}")
    sdf = spec.sdf
    if isinstance(sdf, SignedDistanceGrid):
        nx = sdf.coeffs.shape[0]
        origin = sdf.origin.copy()
        origin[0] = -(origin[0] + (nx - 1) * sdf.spacing)
        axis = None if sdf.revolution_axis is None else sdf.revolution_axis * np.array([-1.0, 1.0, 1.0])
        sdf = SignedDistanceGrid(sdf.coeffs[::-1].copy(), origin, sdf.spacing, sdf.max_band, sdf.bounding_radius,
                                 revolution_axis=axis)
    vertices = faces = None
    if spec.vertices is not None:
        vertices = spec.vertices * np.array([-1.0, 1.0, 1.0])
        faces = np.ascontiguousarray(spec.faces[:, ::-1])
    return ToolSpec(f"{spec.name} (mirrored)", sdf, spec.lowest, vertices, faces)


def tool_size(spec: ToolSpec) -> float:
    """The size :func:`make_tool` takes for ``spec``'s shape: the sphere's radius, a mesh tool's longest side."""
    if not isinstance(spec, ToolSpec):
        raise TypeError(f"spec must be a ToolSpec, got {type(spec).__name__}")
    if spec.vertices is None:
        return float(spec.sdf.radius)
    return float(np.ptp(spec.vertices, axis=0).max())
