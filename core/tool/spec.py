"""Tools (deforming objects) ready for a session: a signed distance plus its mesh."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from curlsculpt.core import constants
from curlsculpt.core.tool.library import TOOL_ALIASES, TOOLS, load_tool
from curlsculpt.core.tool.sdf import SphereSDF, cached_grid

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
    return ToolSpec(mesh.name, grid, float(vertices[:, 2].min()), vertices, mesh.faces)
