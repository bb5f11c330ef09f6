"""The 3D viewport: a pyvistaqt QtInteractor showing the target and the tool.

Draws only.  The target is drawn from a render mesh whose vertices are split
along creases (faces meeting at more than ``FEATURE_DEG``), so box edges
shade sharp and smooth regions smooth: the render vertices, faces and
normals of :func:`curlsculpt.core.geometry.mesh.crease_split_normals`, kept
up frame by frame (:class:`_RenderSplit`) in buffers that VTK draws from
without copying: each frame writes the points and normals in place, and the
faces too when remeshing or a crease changed them.  The normals do not
come from ``vtkPolyDataNormals`` in the pipeline: with feature splitting it
rebuilds its cell links every frame, over the whole mesh (docs/app.md,
"Speed of the window").  The tool is drawn in its own frame and placed
with the actor's user matrix.

Display options: the field's band around the tool (the translucent surface
where the tool's signed distance equals R, drawn in the tool frame and placed
with the tool's matrix), the target's triangle edges, the tool's visibility,
Blender-like camera presets (:data:`VIEW_PRESETS`) and PNG screenshots
written atomically.
"""
from __future__ import annotations

import io
import numbers
import os
from collections import OrderedDict
from pathlib import Path

import numpy as np
import pyvista as pv
from PIL import Image  # a dependency of pyvista's (its screenshots)
from pyvistaqt import QtInteractor
from vtkmodules.vtkCommonCore import vtkDoubleArray, vtkPoints, vtkTypeInt32Array, vtkUnsignedCharArray
from vtkmodules.vtkCommonDataModel import vtkCellArray
from vtkmodules.vtkRenderingCore import vtkActor, vtkPolyDataMapper

from curlsculpt.app import _viewport_kernels
from curlsculpt.app.render_arrays import FaceFrames, FanGroups, RenderBuffers, SeenMesh, VertexFans
from curlsculpt.app.render_chunks import CHUNK_FACES, ChunkedRenderMesh
from curlsculpt.core.geometry.io import write_atomically
from curlsculpt.core.geometry.mesh import as_faces, as_vertices
from curlsculpt.core.tool.sdf import SignedDistanceGrid, SphereSDF

#: Faces meeting at more than this angle (degrees) shade as a sharp crease.
FEATURE_DEG = 60.0

EARTH = (0.60, 0.44, 0.29)
TOOL_LIFTED = (0.55, 0.72, 0.95)
TOOL_ENGAGED = (1.00, 0.55, 0.18)
TOOL_PARKED = (0.62, 0.64, 0.68)   # a parked tool: grey, it does not act
#: The target where the field acts (its vertices with d < R): a lighter, warmer earth.
CONTACT = (0.86, 0.62, 0.36)
_EARTH_RGB = np.round(255 * np.asarray(EARTH)).astype(np.uint8)
_CONTACT_RGB = np.round(255 * np.asarray(CONTACT)).astype(np.uint8)
BAND_COLOUR = (0.62, 0.93, 1.00)
BAND_OPACITY = 0.18
EDGE_COLOUR = (0.10, 0.08, 0.06)

#: Camera presets of :meth:`Viewport.view_preset`, as Blender's numpad 1, 3 and 7.
VIEW_PRESETS = ("front", "right", "top")
# name -> (direction of projection, view up)
_PRESET_AXES = {
    "front": ((0.0, 1.0, 0.0), (0.0, 0.0, 1.0)),    # camera on -y looking toward +y
    "right": ((-1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),   # camera on +x looking toward -x
    "top": ((0.0, 0.0, -1.0), (0.0, 1.0, 0.0)),     # camera above looking down
}

#: Most samples of the distance grid the band of a mesh tool is contoured from.
BAND_MAX_SAMPLES = 80 ** 3
#: Band meshes kept per (tool, R).
BAND_CACHE_SIZE = 8
#: Targets of at least this many faces are drawn as chunks, of which a frame updates those it touched
#: (:mod:`curlsculpt.app.render_chunks`); smaller ones as one polydata.
CHUNK_FROM_FACES = 200_000


class _RenderSplit:
    """The render mesh's crease split, kept up from one frame to the next in buffers it keeps.

    The same ``(src, render_faces, normals)`` as
    :func:`curlsculpt.core.geometry.mesh.crease_split_normals` (the normals
    to rounding), but each face's normal and corner angles are computed again only where
    the face's row changed or a vertex of it moved
    (:mod:`curlsculpt.app._viewport_kernels`), and only the fans that are
    not one group are sorted and paired.  The grouping's scratch and its results
    (the render faces flattened, the normals and the render vertices'
    positions) live in buffers that grow with capacity and are written in
    place, so that a frame allocates nothing and VTK can draw from the
    result buffers directly (:class:`_VtkView`).
    """

    def __init__(self, feature_deg: float):
        self.cos_feature = float(np.cos(np.radians(feature_deg)))
        self.cos_half = float(np.cos(np.radians(0.5 * feature_deg)))
        self._buffers = {}
        self.forget()

    def forget(self) -> None:
        """Compute every face again at the next :meth:`update` (a new target); the buffers are kept."""
        #: Vertices and faces of the last frame, and its number of render vertices.
        self.n = self.m = self.r = 0

    def buffer(self, name: str, rows: int, cols: int = 0, dtype=np.float64, keep: int = 0) -> np.ndarray:
        """The buffer ``name`` with at least ``rows`` rows (of ``cols`` columns, none when 0),
        grown by a quarter beyond the need; its first ``keep`` rows survive the growth."""
        buf = self._buffers.get(name)
        if buf is None or len(buf) < rows:
            cap = max(rows + rows // 4, 2 * (0 if buf is None else len(buf)), 16)
            bigger = np.empty((cap, cols) if cols else cap, dtype)
            if buf is not None and keep:
                bigger[:keep] = buf[:keep]
            self._buffers[name] = buf = bigger
        return buf

    def update(self, vertices: np.ndarray, faces: np.ndarray) -> bool:
        """Split ``vertices`` (n, 3) float64 C-contiguous and ``faces`` (m, 3) int64 C-contiguous into the
        buffers; returns whether the render faces changed (their number or any corner) since the last frame."""
        n, m, b = len(vertices), len(faces), self.buffer
        fn, ang = b("fn", m, 3, keep=self.m), [b(name, m) for name in ("ang0", "ang1", "ang2")]
        area2, dot0, dot1 = (b(name, m, keep=self.m) for name in ("area2", "dot0", "dot1"))
        frames = FaceFrames(fn, area2, dot0, dot1, *ang)
        seen = SeenMesh(b("seen_v", n, 3, keep=self.n), b("seen_f", m, 3, np.int32, self.m), self.n, self.m)
        _viewport_kernels.face_frames(vertices, faces, seen, frames, b("moved", n, dtype=np.uint8))
        rec = b("vertex_records", n, 8)
        fans = VertexFans(b("start", n, dtype=np.int64), b("fill", n, dtype=np.int64), b("pair", n, dtype=np.bool_),
                          b("order", 3 * m, dtype=np.int64))
        total = _viewport_kernels.vertex_fans(faces, n, frames, rec, self.cos_half, fans)
        most = n + total                       # render vertices at most
        groups = FanGroups(b("parent", total, dtype=np.int64), b("gid", total, dtype=np.int64),
                           b("vid", n, dtype=np.int64), b("crid", 3 * m, dtype=np.int64))
        out = RenderBuffers(b("src", most, dtype=np.int64), b("points", most, 3),
                            b("conn", 3 * m, dtype=np.int32, keep=3 * self.m), b("normals", most, 3))
        r, changed = _viewport_kernels.render_mesh(vertices, faces, frames, rec, fans, groups, self.cos_feature, out,
                                                   m == self.m)
        self.n, self.m, self.r = n, m, r
        return bool(changed)

    @property
    def src(self) -> np.ndarray:
        """(r,) int64 view: the source vertex of each render vertex, ascending."""
        return self._buffers["src"][:self.r]

    @property
    def render_faces(self) -> np.ndarray:
        """(m, 3) int32 view: the render faces."""
        return self._buffers["conn"][:3 * self.m].reshape(self.m, 3)

    @property
    def normals(self) -> np.ndarray:
        """(r, 3) float64 view: the render vertices' unit normals."""
        return self._buffers["normals"][:self.r]

    @property
    def points(self) -> np.ndarray:
        """(r, 3) float64 view: the render vertices' positions."""
        return self._buffers["points"][:self.r]

    def split(self, vertices: np.ndarray, faces: np.ndarray):
        """(src (r,), render_faces (m, 3), normals (r, 3)) of ``vertices`` (n, 3) float64, ``faces`` (m, 3): copies."""
        vertices = np.ascontiguousarray(as_vertices(vertices), dtype=np.float64)
        self.update(vertices, as_faces(faces, len(vertices)))
        return self.src.copy(), self.render_faces.astype(np.int64), self.normals.copy()


class _VtkView:
    """A VTK array (of ``vtk_class``, ``components`` wide) drawing from the first rows of a numpy buffer
    without copying (``SetVoidArray``).

    :meth:`wrap` makes a new VTK array only when the buffer is a new one;
    a new number of rows re-points the same array, and otherwise it is
    only marked modified, so that VTK uploads what was written in place.
    The buffer is kept alive here.
    """

    def __init__(self, vtk_class, components: int, name: str | None = None):
        self.vtk_class, self.components, self.name = vtk_class, components, name
        self.buffer, self.rows, self.vtk = None, -1, None

    def wrap(self, buffer: np.ndarray, rows: int) -> bool:
        """Draw from ``buffer[:rows]``; True when the VTK array is a new one (to be handed to its owner again)."""
        new = buffer is not self.buffer
        if new:
            self.vtk = self.vtk_class()
            self.vtk.SetNumberOfComponents(self.components)
            if self.name:
                self.vtk.SetName(self.name)
            self.buffer = buffer
        if new or rows != self.rows:
            view = buffer[:rows].reshape(-1)
            self.vtk.SetVoidArray(view, len(view), 1)
            self.rows = rows
        self.vtk.Modified()
        return new


def _pv_faces(faces: np.ndarray) -> np.ndarray:
    faces = np.asarray(faces, dtype=np.int64)
    return np.hstack([np.full((len(faces), 1), 3, np.int64), faces]).ravel()


def _polydata(vertices, faces) -> pv.PolyData:
    return pv.PolyData(np.ascontiguousarray(vertices, dtype=np.float64), _pv_faces(faces))


def pose_matrix(pose) -> np.ndarray:
    """4x4 homogeneous matrix of a :class:`curlsculpt.core.flow.motion.Pose`."""
    m = np.eye(4)
    m[:3, :3] = pose.rotation
    m[:3, 3] = pose.position
    return m


def _show_engaged(actor, engaged: bool) -> None:
    """Colour a moving tool's actor: orange and see-through engaged, so the print forming under it
    stays visible; opaque (cheaper to draw) and pale blue lifted."""
    prop = actor.prop
    prop.color = TOOL_ENGAGED if engaged else TOOL_LIFTED
    prop.opacity = 0.6 if engaged else 1.0


def _show_colours(polydata, mapper, view: _VtkView, colours: np.ndarray, r: int, shown: bool) -> bool:
    """Draw ``polydata`` in the first ``r`` rows of ``colours`` (>= r, 3) uint8 (written in place through
    ``view``, set as its point scalars when they were not shown yet or ``view`` wrapped new memory); marks
    ``polydata`` modified and returns True (they are shown)."""
    if view.wrap(colours, r) or not shown:
        polydata.GetPointData().SetScalars(view.vtk)
        mapper.SetColorModeToDirectScalars()
        mapper.SetScalarModeToUsePointData()
        mapper.ScalarVisibilityOn()
    polydata.Modified()
    return True


def _check_flag(value, what: str) -> bool:
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise TypeError(f"{what} must be True or False, got {value!r} ({type(value).__name__})")


def _bspline_weights(t: np.ndarray) -> np.ndarray:
    """(n, 4) cubic B-spline weights of the coefficients i-1 .. i+2 for fractions ``t`` in [0, 1).

    The same basis as :meth:`curlsculpt.core.tool.sdf.SignedDistanceGrid.evaluate`
    (tests/test_viewport.py checks the two agree).
    """
    t2, t3 = t * t, t * t * t
    s = 1.0 - t
    return np.stack([s * s * s / 6.0,
                     (3.0 * t3 - 6.0 * t2 + 4.0) / 6.0,
                     (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) / 6.0,
                     t3 / 6.0], axis=1)


def _axis_weights(x: np.ndarray, origin: float, h: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Dense (len(x), n) spline weight matrix of one axis, and which samples lie in the valid region."""
    u = (x - origin) / h
    i = np.floor(u).astype(np.int64)
    ok = (i >= 1) & (i <= n - 3)          # the 4-wide support is inside the grid (as in evaluate)
    B = np.zeros((len(x), n))
    rows = np.nonzero(ok)[0]
    w = _bspline_weights(u[rows] - i[rows])
    for k in range(4):
        B[rows, i[rows] - 1 + k] = w[:, k]
    return B, ok


def sample_grid_distance(sdf: SignedDistanceGrid, axes) -> np.ndarray:
    """The spline distance of ``sdf`` on the regular grid ``axes[0] x axes[1] x axes[2]``.

    Equal to ``sdf.evaluate`` at the grid points (``+inf`` outside the
    grid's valid region) but separable: three small matrix products instead
    of a 64-coefficient gather per point, about 50x faster for 80^3 samples.

    Returns
    -------
    (len(axes[0]), len(axes[1]), len(axes[2])) float64
    """
    mats = [_axis_weights(np.asarray(axes[a], dtype=np.float64), sdf.origin[a], sdf.spacing,
                          sdf.coeffs.shape[a]) for a in range(3)]
    d = np.tensordot(mats[0][0], sdf.coeffs, axes=(1, 0))            # (i, ny, nz)
    d = np.einsum("jb,ibc->ijc", mats[1][0], d, optimize=True)       # (i, j, nz)
    d = np.einsum("kc,ijc->ijk", mats[2][0], d, optimize=True)       # (i, j, k)
    ok = mats[0][1][:, None, None] & mats[1][1][None, :, None] & mats[2][1][None, None, :]
    d[~ok] = np.inf
    return d


def _orient_outward(mesh: pv.PolyData) -> pv.PolyData:
    """Make a closed contour's triangles wind outward (for back-face culling) and its normals agree."""
    tri = mesh.regular_faces
    if len(tri) == 0:
        return mesh
    v = np.asarray(mesh.points, dtype=np.float64)
    a, b, c = v[tri[:, 0]], v[tri[:, 1]], v[tri[:, 2]]
    if np.einsum("ij,ij->", a, np.cross(b, c)) < 0:      # negative signed volume: inward
        mesh.faces = _pv_faces(tri[:, ::-1])
        tri = tri[:, ::-1]
        a, b, c = v[tri[:, 0]], v[tri[:, 1]], v[tri[:, 2]]
    normals = mesh.point_data.get("Normals")
    if normals is not None:
        face_n = np.cross(b - a, c - a)
        vertex_n = np.asarray(normals)[tri].sum(axis=1)
        if np.einsum("ij,ij->", face_n, vertex_n) < 0:
            mesh.point_data["Normals"] = -np.asarray(normals)
        mesh.point_data.active_normals_name = "Normals"
    return mesh


def check_band_args(tool, R) -> float:
    """``R`` as a float, after checking (tool, R) can make a band; see :func:`make_band_mesh` for the errors."""
    sdf = getattr(tool, "sdf", None)
    if isinstance(R, (bool, np.bool_)) or not isinstance(R, numbers.Real):
        raise TypeError(f"R must be a real number, got {R!r} ({type(R).__name__})")
    R = float(R)
    if not (np.isfinite(R) and R > 0):
        raise ValueError(f"R must be a positive finite number, got {R!r}")
    if isinstance(sdf, SphereSDF):
        return R
    if not isinstance(sdf, SignedDistanceGrid):
        got = f"{tool!r} (no sdf)" if sdf is None else f"a tool whose sdf is a {type(sdf).__name__}"
        raise TypeError(f"tool must be a ToolSpec whose sdf is a SphereSDF or a SignedDistanceGrid, got {got}")
    if R > sdf.max_band * (1 + 1e-9):
        raise ValueError(f"R = {R:g} is beyond the band the tool's distance grid supports "
                         f"(max_band = {sdf.max_band:g}); build the tool with a larger max_band")
    vertices = getattr(tool, "vertices", None)
    if vertices is None:
        raise TypeError(f"a grid tool needs its vertices (for its bounding box), got {tool!r}")
    return R


def make_band_mesh(tool, R: float) -> pv.PolyData:
    """The surface where ``tool``'s signed distance equals ``R``, in the tool frame.

    Parameters
    ----------
    tool : ToolSpec
        Its ``sdf`` is a :class:`~curlsculpt.core.tool.sdf.SphereSDF` (the band
        is a sphere of radius ``radius + R``) or a
        :class:`~curlsculpt.core.tool.sdf.SignedDistanceGrid` (the band is the
        iso-surface at ``R`` of the distance sampled on a regular grid over
        the tool's bounding box grown by ``R`` and two cells, at about the
        grid's spacing but at most :data:`BAND_MAX_SAMPLES` samples).
    R : float
        Field band radius, ``0 < R`` (and ``R <= sdf.max_band`` for a grid).

    Raises
    ------
    TypeError
        If ``tool`` has no sphere or grid ``sdf`` (or a grid tool has no vertices).
    ValueError
        If ``R`` is not a positive finite number, or exceeds the grid's ``max_band``.
    """
    R = check_band_args(tool, R)
    sdf = tool.sdf
    if isinstance(sdf, SphereSDF):
        # 25 rings: one on the equator, so the bounds are exactly +-(radius + R).
        return pv.Sphere(radius=float(sdf.radius) + R, theta_resolution=48, phi_resolution=25)
    vertices = np.asarray(tool.vertices, dtype=np.float64)
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    h = float(sdf.spacing)
    while True:   # grow the spacing until the sample count fits
        n = np.ceil((hi - lo + 2 * R + 4 * h) / h).astype(np.int64) + 1
        if int(np.prod(n)) <= BAND_MAX_SAMPLES:
            break
        h *= 1.001 * (float(np.prod(n)) / BAND_MAX_SAMPLES) ** (1.0 / 3.0)
    start = lo - R - 2 * h
    axes = [start[a] + h * np.arange(n[a]) for a in range(3)]
    d = sample_grid_distance(sdf, axes)
    far = R + 10.0 * h + float(np.ptp(vertices, axis=0).max())
    d = np.where(np.isfinite(d), d, far)      # outside the grid's valid region: far outside the band
    image = pv.ImageData(dimensions=tuple(int(k) for k in n), spacing=(h, h, h), origin=tuple(start))
    image.point_data["d"] = d.ravel(order="F")          # VTK: x varies fastest
    mesh = image.contour([R], scalars="d", method="flying_edges", compute_normals=True,
                         compute_scalars=False)
    return _orient_outward(mesh)


class Viewport:
    """Owns the QtInteractor widget (``self.plotter``, a QWidget) and the scene actors."""

    def __init__(self, parent=None):
        # multi_samples=0: MSAA is expensive on software OpenGL (docs/app.md, "Speed of the window").
        # auto_update=False: the window renders when something changed.
        self.plotter = QtInteractor(parent, multi_samples=0, auto_update=False)
        self.widget = self.plotter
        self.plotter.set_background((0.16, 0.18, 0.22), top=(0.52, 0.60, 0.70))
        # No FXAA: it is expensive on software OpenGL too (the same section).
        self._setup_lights()
        self._mesh: pv.PolyData | None = None      # the target's polydata (one, below CHUNK_FROM_FACES faces)
        #: Targets of at least this many faces are drawn in chunks (:mod:`curlsculpt.app.render_chunks`).
        self.chunk_from_faces = CHUNK_FROM_FACES
        #: Faces a chunk is aimed at.
        self.chunk_faces = CHUNK_FACES
        self._chunked: ChunkedRenderMesh | None = None
        self._assembled = None                  # the chunks as one polydata, made on demand (target_mesh)
        # The render mesh: its split's buffers, drawn from in place (points, normals, cells, tint).
        self._split = _RenderSplit(FEATURE_DEG)
        self._vtk_points = vtkPoints()
        self._cells = vtkCellArray()
        self._points_view = _VtkView(vtkDoubleArray, 3)
        self._normals_view = _VtkView(vtkDoubleArray, 3, "Normals")
        # The cells in VTK's 32-bit storage (half the bytes to write and upload).
        self._conn_view = _VtkView(vtkTypeInt32Array, 1)
        self._offsets_view = _VtkView(vtkTypeInt32Array, 1)
        self._offsets = np.empty(0, np.int32)   # 0, 3, 6, ...: every cell a triangle
        self._colours_view = _VtkView(vtkUnsignedCharArray, 3, "Contact")
        self._colours = np.empty((0, 3), np.uint8)
        self._mark = np.zeros(0, np.uint8)      # scratch of set_contact, all zero between calls
        self._tinted = False                    # the Contact array is the polydata's scalars
        self._mapper = mapper = vtkPolyDataMapper()
        mapper.ScalarVisibilityOff()
        self.target_actor = vtkActor()
        self.target_actor.SetMapper(mapper)
        prop = self.target_actor.GetProperty()
        prop.SetColor(*EARTH)
        prop.SetInterpolationToPhong()
        prop.SetAmbient(0.12)
        prop.SetDiffuse(0.85)
        prop.SetSpecular(0.12)
        prop.SetSpecularPower(18.0)
        # Every target is closed and wound outward (the loader refuses or repairs what is not), so
        # its back faces are always hidden behind its front ones: culling them changes no pixel
        # and spares software OpenGL their rasterisation (the 1.3M-triangle sphere's draw in the
        # window 226-295 -> 142-176 ms; docs/benchmarks.md, "A 1.3M-triangle target").
        prop.BackfaceCullingOn()
        self.plotter.add_actor(self.target_actor, reset_camera=False, name="target")
        self.tool_actor = None
        self.axis_actor = None
        self.renders = 0
        self._fxaa = False
        self._contact_count = 0
        self._tool_matrix = np.eye(4)      # the tool actor's user matrix
        self._tool_visible = True
        #: (ToolSpec, actor) of the third and later tools of a several-tool scene (:meth:`set_scene_tools`).
        self.scene_tool_actors = []
        # The field's band: shown by default, drawn from the first set_band.
        self.band_actor = None
        self._band_on = True
        self._band_R = None                # last R given to set_band
        self._band_tool = None             # the tool the band is for (set_band, then set_tool)
        self._band_key = None              # (tool, R) the band actor shows, None when stale
        self._band_polydata = None         # the mesh the band actor shows
        self._band_cache: OrderedDict = OrderedDict()   # (id(tool), R) -> (tool, mesh)
        #: Actors of the parked tools (:meth:`set_parked_tools`), in order.
        self.parked_actors: list = []
        #: The touch cursor: a ring on the target below the tool (:meth:`set_cursor`).
        self.cursor_actor = None
        #: The tool's mirror image in mirror mode (:meth:`set_mirror_tool`), and the tool it shows.
        self.mirror_actor = None
        self.mirror_shown = None

    def _setup_lights(self) -> None:
        """A raking key light (relief reads well) plus a dim headlight.

        Two lights only: every light costs fragment-shader time on software
        OpenGL.
        """
        self.plotter.remove_all_lights()
        self.plotter.add_light(pv.Light(position=(2.0, -1.0, 2.2), focal_point=(0.0, 0.0, 0.0),
                                        intensity=0.9, light_type="scene light"))
        self.plotter.add_light(pv.Light(light_type="headlight", intensity=0.35))

    # ------------------------------------------------------------------ target
    @property
    def chunked(self) -> bool:
        """Whether the target is drawn in chunks (:data:`CHUNK_FROM_FACES` faces or more)."""
        return self._chunked is not None

    @property
    def chunks(self) -> ChunkedRenderMesh | None:
        """The chunked render mesh of a large target, else None."""
        return self._chunked

    @property
    def target_mesh(self) -> pv.PolyData | None:
        """The target's render mesh: the polydata drawn, or for a chunked target every chunk's faces
        assembled into one (a copy, made on demand and kept until the next update)."""
        if self._chunked is None:
            return self._mesh
        if self._assembled is None:
            self._assembled = self._chunked.assembled()
        return self._assembled

    @property
    def contact_count(self) -> int:
        """Render vertices tinted as the contact region (:meth:`set_contact`)."""
        return self._chunked.contact_count if self._chunked is not None else self._contact_count

    def target_bounds(self) -> tuple | None:
        """(xmin, xmax, ymin, ymax, zmin, zmax) of the target drawn, or None."""
        if self._chunked is not None:
            return self._chunked.bounds()
        return None if self._mesh is None else self._mesh.bounds

    @property
    def render_source(self) -> np.ndarray | None:
        """(r,) int64: the target vertex each render vertex is drawn at (a view, valid until the next update;
        for a chunked target, in :attr:`target_mesh`'s order)."""
        if self._chunked is not None:
            return self._chunked.render_source
        return None if self._mesh is None else self._split.src

    def set_target(self, vertices, faces, reset_camera: bool = True) -> None:
        """Show a new target (any size/topology)."""
        vertices = np.ascontiguousarray(as_vertices(vertices), dtype=np.float64)
        faces = np.ascontiguousarray(as_faces(faces, len(vertices)), dtype=np.int64)
        self._assembled = None
        if len(faces) >= self.chunk_from_faces:
            if self._chunked is None:
                self._chunked = ChunkedRenderMesh(self.plotter, self.target_actor.GetProperty(), FEATURE_DEG,
                                                  self.chunk_faces)
            self._chunked.chunk_faces = self.chunk_faces
            self._chunked.set(vertices, faces)
            self.target_actor.SetVisibility(False)
            if reset_camera:
                self.reset_camera()
            return
        if self._chunked is not None:
            self._chunked.clear()
            self._chunked = None
        self.target_actor.SetVisibility(True)
        self._split.forget()
        self._split.update(vertices, faces)
        if self._mesh is None:
            self._mesh = pv.PolyData()
            self._mesh.SetPoints(self._vtk_points)
            self._mesh.SetPolys(self._cells)
            self._mapper.SetInputData(self._mesh)
        self._show_render_mesh(True)
        if self._tinted:
            self._untint()
        self._mesh.Modified()
        if reset_camera:
            self.reset_camera()

    def update_target(self, vertices, faces) -> None:
        """Follow the session's mesh: points and normals, and faces when the render mesh changed.

        The render mesh is written into the buffers VTK draws from; the
        faces are handed over again only when their number or a corner
        changed.
        """
        vertices = np.ascontiguousarray(vertices, dtype=np.float64)
        faces = np.ascontiguousarray(faces, dtype=np.int64)
        if vertices.ndim != 2 or vertices.shape[1] != 3 or faces.ndim != 2 or faces.shape[1] != 3:
            raise ValueError(f"update_target needs vertices (n, 3) and faces (m, 3), got {vertices.shape} "
                             f"and {faces.shape}")
        self._assembled = None
        if self._chunked is not None:
            self._chunked.update(vertices, faces)
            return
        self._show_render_mesh(self._split.update(vertices, faces))
        if self._tinted and self._colours_view.rows != self._split.r:
            self._untint()                     # its colours no longer fit the render vertices
        self._mesh.Modified()

    def _show_render_mesh(self, faces_changed: bool) -> None:
        """Point the polydata at the split's points and normals, and its faces when they changed."""
        s = self._split
        if self._points_view.wrap(s.buffer("points", s.r, 3), s.r):
            self._vtk_points.SetData(self._points_view.vtk)
        self._vtk_points.Modified()
        if self._normals_view.wrap(s.buffer("normals", s.r, 3), s.r):
            self._mesh.GetPointData().SetNormals(self._normals_view.vtk)
        if faces_changed:
            if len(self._offsets) < s.m + 1:
                self._offsets = np.arange(0, 3 * (s.m + s.m // 4 + 1) + 1, 3, dtype=np.int32)
            new_conn = self._conn_view.wrap(s.buffer("conn", 3 * s.m, dtype=np.int32), 3 * s.m)
            if self._offsets_view.wrap(self._offsets, s.m + 1) or new_conn:
                self._cells.SetData(self._offsets_view.vtk, self._conn_view.vtk)
            self._cells.Modified()

    # ------------------------------------------------------------------ contact
    def set_contact(self, vertex_index) -> None:
        """Tint the target vertices ``vertex_index`` (k,) int64, target numbering: where the field acts.

        An empty index removes the tint.  The colours are one uint8 RGB
        array over the render vertices that VTK draws from, written in
        place per call (O(render vertices + k)).
        """
        if self._mesh is None and self._chunked is None:
            return
        index = np.ascontiguousarray(vertex_index, dtype=np.int64).ravel()
        if len(index) == 0:
            if self._chunked is not None:
                self._assembled = None
                self._chunked.tint(index)
                return
            if self._tinted:
                self._untint()
                self._mesh.Modified()
            return
        lo, hi = int(index.min()), int(index.max())
        if lo < 0:
            raise ValueError(f"set_contact needs vertex indices >= 0, got {lo}")
        if self._chunked is not None:
            if hi >= self._chunked.n:
                raise ValueError(f"set_contact needs vertex indices below {self._chunked.n}, got {hi}")
            self._assembled = None
            self._chunked.tint(index)
            return
        s = self._split
        if len(self._mark) <= max(hi, s.n):
            self._mark = np.zeros(max(hi, s.n) + max(hi, s.n) // 4 + 1, np.uint8)
        if len(self._colours) < s.r:
            self._colours = np.empty((s.r + s.r // 4, 3), np.uint8)
        self._contact_count = int(_viewport_kernels.tint(s.src, s.r, index, self._mark, self._colours,
                                                        _EARTH_RGB, _CONTACT_RGB))
        self._tinted = _show_colours(self._mesh, self._mapper, self._colours_view, self._colours, s.r, self._tinted)

    def _untint(self) -> None:
        self._mesh.GetPointData().RemoveArray("Contact")
        self._mapper.ScalarVisibilityOff()
        self._contact_count = 0
        self._tinted = False

    # ------------------------------------------------------------------ tool
    def set_tool(self, tool, pose=None, engaged: bool = False) -> None:
        """Show a tool (:class:`curlsculpt.core.tool.spec.ToolSpec`) in its own frame."""
        if self.tool_actor is not None:
            self.plotter.remove_actor(self.tool_actor, render=False)
        self.tool_actor = self._add_tool_actor(tool, "tool")
        self._tool_matrix = np.eye(4)
        self._band_tool = tool
        self._refresh_band()
        if pose is not None:
            self.set_tool_pose(pose, engaged)

    def set_cursor(self, point, radius: float = 1.0) -> None:
        """Show the touch cursor, a flat ring of ``radius`` lying at ``point`` (3,), or hide it (None).

        The window puts it on the target straight below the lifted tool:
        where the tool comes down, with the field's R as its radius (as a
        sculpt program's brush circle).  Drawn unlit, just above the surface.
        """
        if point is None:
            if self.cursor_actor is not None and self.cursor_actor.GetVisibility():
                self.cursor_actor.SetVisibility(False)
            return
        point = np.asarray(point, dtype=np.float64).reshape(3)
        if not (np.isfinite(point).all() and np.isfinite(radius) and radius > 0):
            raise ValueError(f"set_cursor needs a finite point and a positive radius, got {point}, {radius!r}")
        if self.cursor_actor is None:
            ring = pv.Disc(center=(0.0, 0.0, 0.0), inner=0.88, outer=1.0, normal=(0.0, 0.0, 1.0), r_res=1, c_res=96)
            self.cursor_actor = self.plotter.add_mesh(ring, color=BAND_COLOUR, lighting=False, opacity=0.9,
                                                      name="cursor", reset_camera=False, render=False,
                                                      pickable=False)
        m = np.diag([radius, radius, radius, 1.0])
        m[:3, 3] = point + np.array([0.0, 0.0, 2e-3 * radius])
        self.cursor_actor.user_matrix = m
        self.cursor_actor.SetVisibility(self._tool_visible)

    def _add_tool_actor(self, tool, name: str):
        """A moving tool's actor (the tool, its mirror image): lifted colour, shown as the tool is."""
        actor = self.plotter.add_mesh(self._tool_polydata(tool), color=TOOL_LIFTED, opacity=1.0,
                                      smooth_shading=True, specular=0.4, specular_power=30, name=name,
                                      reset_camera=False, render=False)
        actor.SetVisibility(self._tool_visible)
        return actor

    @staticmethod
    def _tool_polydata(tool) -> pv.PolyData:
        """The display mesh of a ToolSpec in its own frame (a UV sphere for the analytic sphere)."""
        if tool.vertices is None:
            return pv.Sphere(radius=float(tool.sdf.radius), theta_resolution=48, phi_resolution=24)
        return _polydata(tool.vertices, tool.faces).compute_normals(
            split_vertices=True, feature_angle=60.0, consistent_normals=False,
            auto_orient_normals=False, inplace=False)

    def set_parked_tools(self, parked) -> None:
        """Show the parked tools: ``parked`` is a list of (ToolSpec, Pose), drawn grey and lifted.

        A parked tool stands where it was left and does not act on the
        target (``SculptController.parked``); an empty list removes them.
        Follows :meth:`set_tool_visible`.
        """
        for actor in self.parked_actors:
            self.plotter.remove_actor(actor, render=False)
        self.parked_actors = []
        for k, (tool, pose) in enumerate(parked):
            actor = self.plotter.add_mesh(self._tool_polydata(tool), color=TOOL_PARKED, opacity=1.0,
                                          smooth_shading=True, specular=0.2, name=f"parked{k}",
                                          reset_camera=False, render=False)
            actor.user_matrix = pose_matrix(pose)
            actor.SetVisibility(self._tool_visible)
            self.parked_actors.append(actor)

    def set_mirror_tool(self, tool, pose=None, engaged: bool = False) -> None:
        """Show the mirror image ``tool`` (a ToolSpec) that moves with the tool, or remove it (None)."""
        if self.mirror_actor is not None:
            self.plotter.remove_actor(self.mirror_actor, render=False)
            self.mirror_actor = None
        self.mirror_shown = tool
        if tool is None:
            return
        self.mirror_actor = self._add_tool_actor(tool, "mirror")
        if pose is not None:
            self.set_mirror_pose(pose, engaged)

    def set_mirror_pose(self, pose, engaged: bool) -> None:
        """Place the mirror image at ``pose``, coloured as the tool is (orange and see-through engaged)."""
        if self.mirror_actor is None:
            return
        self.mirror_actor.user_matrix = pose_matrix(pose)
        _show_engaged(self.mirror_actor, engaged)

    def set_scene_tools(self, tools) -> bool:
        """Show the third and later tools of a several-tool scene playing, at their poses.

        ``tools`` is a list of (ToolSpec, Pose, engaged), coloured as the
        tool is; an empty list removes them.  Actors are made again only
        when the tools change.  Follows :meth:`set_tool_visible`.  Returns
        whether actors were made or removed.
        """
        shown = self.scene_tool_actors
        changed = len(shown) != len(tools) or any(a is not b for (a, _), (b, _, _) in zip(shown, tools))
        if changed:
            for _, actor in shown:
                self.plotter.remove_actor(actor, render=False)
            shown = [(tool, self._add_tool_actor(tool, f"scene_tool{k + 2}")) for k, (tool, _, _) in enumerate(tools)]
            self.scene_tool_actors = shown
        for (_, actor), (_, pose, engaged) in zip(shown, tools):
            actor.user_matrix = pose_matrix(pose)
            _show_engaged(actor, engaged)
        return changed

    def set_tool_pose(self, pose, engaged: bool) -> None:
        """Place the tool (and its band) at ``pose``; orange and see-through when ``engaged``."""
        if self.tool_actor is None:
            return
        self._tool_matrix = pose_matrix(pose)
        self.tool_actor.user_matrix = self._tool_matrix
        if self.band_actor is not None:
            self.band_actor.user_matrix = self._tool_matrix
        _show_engaged(self.tool_actor, engaged)

    @property
    def tool_visible(self) -> bool:
        """Whether the tool (and its band) is drawn; kept across :meth:`set_tool`."""
        return self._tool_visible

    def set_tool_visible(self, on: bool) -> None:
        """Show the tool actor, and its band with it, when ``on`` (a bool, else TypeError); hide them otherwise."""
        self._tool_visible = _check_flag(on, "set_tool_visible(on)")
        if self.tool_actor is not None:
            self.tool_actor.SetVisibility(self._tool_visible)
        for actor in self.parked_actors:
            actor.SetVisibility(self._tool_visible)
        if self.cursor_actor is not None and not self._tool_visible:
            self.cursor_actor.SetVisibility(False)
        if self.mirror_actor is not None:
            self.mirror_actor.SetVisibility(self._tool_visible)
        for _, actor in self.scene_tool_actors:
            actor.SetVisibility(self._tool_visible)
        self._refresh_band()

    # ------------------------------------------------------------------ band
    @property
    def band_visible(self) -> bool:
        """Whether the band is to be shown (drawn only while the tool is visible too)."""
        return self._band_on

    @property
    def band_mesh(self) -> pv.PolyData | None:
        """The band surface now drawn, in the tool frame, or None."""
        return None if self._band_key is None else self._band_polydata

    def set_band(self, tool, R: float) -> None:
        """Draw the field's band around ``tool``: the surface where its signed distance is ``R``.

        The band is the outer edge of the region ``|d| < R`` the field acts
        in, drawn translucent in the tool frame and placed with the tool's
        matrix (it follows :meth:`set_tool_pose`).  Band meshes are cached per
        (tool, R): calling again with the same values costs nothing.  If the
        band is hidden (:meth:`show_band`), it is built when shown.

        Parameters
        ----------
        tool : ToolSpec
            A sphere tool (band: a sphere of radius ``radius + R``) or a mesh
            tool with a :class:`~curlsculpt.core.tool.sdf.SignedDistanceGrid`
            (band: an iso-surface, see :func:`make_band_mesh`).
        R : float
            Field band radius, positive, at most the grid's ``max_band``.

        Raises
        ------
        TypeError
            If ``tool`` is not such a tool or ``R`` not a real number.
        ValueError
            If ``R`` is not positive and finite, or beyond the grid's ``max_band``.
        """
        R = check_band_args(tool, R)           # raises before anything changes
        self._band_tool = tool
        self._band_R = R
        self._refresh_band()

    def show_band(self, on: bool) -> None:
        """Show the band when ``on`` (a bool, else TypeError), hide it otherwise; it is shown by default."""
        self._band_on = _check_flag(on, "show_band(on)")
        self._refresh_band()

    def _band_mesh(self, tool, R) -> pv.PolyData:
        """The band of (tool, R), from the cache or built (and cached)."""
        k = (id(tool), float(R))
        hit = self._band_cache.get(k)
        if hit is not None and hit[0] is tool:
            self._band_cache.move_to_end(k)
            return hit[1]
        mesh = make_band_mesh(tool, R)
        self._band_cache[k] = (tool, mesh)
        while len(self._band_cache) > BAND_CACHE_SIZE:
            self._band_cache.popitem(last=False)
        return mesh

    def _show_band_mesh(self, tool, R: float, mesh: pv.PolyData) -> None:
        if self.band_actor is None:
            mapper = pv.DataSetMapper(mesh)
            mapper.scalar_visibility = False
            actor = pv.Actor(mapper=mapper)
            prop = actor.prop
            prop.color = BAND_COLOUR
            prop.opacity = BAND_OPACITY
            prop.ambient = 0.25
            prop.diffuse = 0.7
            prop.specular = 0.0
            prop.interpolation = "gouraud"
            # Only the near shell: one even layer of translucency, and half the
            # fragments.  No depth peeling (expensive on software OpenGL).
            prop.backface_culling = True
            actor.SetPickable(False)
            self.band_actor = actor
            self.plotter.add_actor(actor, reset_camera=False, name="band", pickable=False, render=False)
        else:
            self.band_actor.mapper.SetInputData(mesh)
        self.band_actor.user_matrix = self._tool_matrix
        self._band_polydata = mesh
        self._band_key = (tool, R)

    def _refresh_band(self) -> None:
        """Bring the band actor in line with the flags, the tool and R (building it if shown and stale)."""
        want = self._band_on and self._tool_visible
        key = (self._band_tool, self._band_R)
        current = self._band_key is not None and self._band_key[0] is key[0] and self._band_key[1] == key[1]
        if not current:
            self._band_key = None
            if want and key[0] is not None and key[1] is not None:
                try:
                    self._show_band_mesh(key[0], key[1], self._band_mesh(key[0], key[1]))
                except (TypeError, ValueError):
                    # A tool from set_tool whose grid does not reach the last R: no band
                    # until set_band gives an R it supports.
                    pass
        if self.band_actor is not None:
            self.band_actor.user_matrix = self._tool_matrix
            self.band_actor.SetVisibility(want and self._band_key is not None)

    # ------------------------------------------------------------------ wireframe
    @property
    def wireframe(self) -> bool:
        """Whether the target's triangle edges are drawn over its surface."""
        return bool(self.target_actor.GetProperty().GetEdgeVisibility())

    @property
    def antialiasing(self) -> bool:
        """Whether FXAA smooths the image (off by default; see :meth:`set_antialiasing`)."""
        return self._fxaa

    def set_antialiasing(self, on: bool) -> None:
        """FXAA on or off.

        Off by default: under software OpenGL it nearly doubles the draw
        (measured 85-89 ms to 163 ms a frame at 1300x850); with a GPU it
        is cheap.
        """
        if not isinstance(on, bool):
            raise TypeError(f"antialiasing must be True or False, got {on!r}")
        if on == self._fxaa:
            return
        if on:
            self.plotter.enable_anti_aliasing("fxaa")
        else:
            self.plotter.disable_anti_aliasing()
        self._fxaa = on

    def set_wireframe(self, on: bool) -> None:
        """Draw the target's triangle edges (dark, one pixel) on top of its shaded surface, or not.

        Parameters
        ----------
        on : bool

        Raises
        ------
        TypeError
            If ``on`` is not a bool.
        """
        on = _check_flag(on, "set_wireframe(on)")
        prop = self.target_actor.GetProperty()
        prop.SetEdgeColor(*EDGE_COLOUR)
        prop.SetLineWidth(1.0)
        prop.SetEdgeVisibility(on)

    # ------------------------------------------------------------------ effect axis
    def show_effect_axis(self, pivot, axis, half_length: float) -> None:
        """Draw the axis of a global effect (a line through ``pivot`` along ``axis``)."""
        pivot = np.asarray(pivot, dtype=float)
        axis = np.asarray(axis, dtype=float)
        line = pv.Line(pivot - half_length * axis, pivot + half_length * axis)
        if self.axis_actor is not None:
            self.plotter.remove_actor(self.axis_actor, render=False)
        self.axis_actor = self.plotter.add_mesh(line, color=(0.95, 0.85, 0.2), line_width=3,
                                                name="effect_axis", reset_camera=False, render=False)

    def hide_effect_axis(self) -> None:
        if self.axis_actor is not None:
            self.plotter.remove_actor(self.axis_actor, render=False)
            self.axis_actor = None

    # ------------------------------------------------------------------ camera
    def reset_camera(self) -> None:
        """A 3/4 view from above framing the target and the tool hovering over it."""
        if self.target_bounds() is None:
            return
        b = np.array(self.target_bounds(), dtype=float).reshape(3, 2)
        if self.tool_actor is not None and self.tool_actor.visibility:
            tb = np.array(self.tool_actor.bounds, dtype=float).reshape(3, 2)
            b = np.column_stack([np.minimum(b[:, 0], tb[:, 0]), np.maximum(b[:, 1], tb[:, 1])])
        centre = b.mean(axis=1)
        radius = 0.5 * float(np.linalg.norm(b[:, 1] - b[:, 0]))
        direction = np.array([0.9, -1.35, 1.15])
        direction /= np.linalg.norm(direction)
        cam = self.plotter.camera
        cam.view_angle = 30.0
        distance = 0.95 * radius / np.sin(np.radians(cam.view_angle / 2))
        cam.focal_point = tuple(centre)
        cam.position = tuple(centre + direction * distance)
        cam.up = (0.0, 0.0, 1.0)
        self.plotter.reset_camera_clipping_range()

    def view_preset(self, name: str) -> None:
        """Look along a world axis, as Blender's numpad 1, 3 and 7.

        The focal point is the centre of the target's bounds (of all visible
        props when there is no target) and the distance frames the target and
        the visible tool, with a 10% margin.

        Parameters
        ----------
        name : str
            ``"front"`` (camera on the -y side looking toward +y, z up),
            ``"right"`` (on the +x side looking toward -x, z up) or
            ``"top"`` (above, looking down -z, y up): :data:`VIEW_PRESETS`.

        Raises
        ------
        TypeError
            If ``name`` is not a string.
        ValueError
            If ``name`` is not one of :data:`VIEW_PRESETS`.
        """
        if not isinstance(name, str):
            raise TypeError(f"view preset name must be a string, got {name!r} ({type(name).__name__})")
        if name not in _PRESET_AXES:
            raise ValueError(f"unknown view preset {name!r}; valid presets: {', '.join(VIEW_PRESETS)}")
        dop, up = (np.array(v, dtype=float) for v in _PRESET_AXES[name])
        if self.target_bounds() is not None:
            b = np.array(self.target_bounds(), dtype=float).reshape(3, 2)
        else:
            b = np.array(self.plotter.renderer.ComputeVisiblePropBounds(), dtype=float).reshape(3, 2)
            if not np.isfinite(b).all() or (b[:, 1] < b[:, 0]).any():
                b = np.array([[-1.0, 1.0]] * 3)
        centre = b.mean(axis=1)
        if self.tool_actor is not None and self.tool_actor.visibility:   # keep the tool in view too
            tb = np.array(self.tool_actor.bounds, dtype=float).reshape(3, 2)
            if np.isfinite(tb).all() and (tb[:, 1] >= tb[:, 0]).all():
                b = np.column_stack([np.minimum(b[:, 0], tb[:, 0]), np.maximum(b[:, 1], tb[:, 1])])
        half = np.abs(b - centre[:, None]).max(axis=1)   # half extents about the target's centre
        right = np.cross(dop, up)
        cam = self.plotter.camera
        cam.view_angle = 30.0
        tan = np.tan(np.radians(cam.view_angle / 2))
        w, h = max(self.plotter.width(), 1), max(self.plotter.height(), 1)
        half_w, half_h, half_d = (float(np.abs(v) @ half) for v in (right, up, dop))
        # The near face of the bounds fills the view with a 10% margin.
        distance = 1.1 * max(half_h / tan, half_w / (tan * w / h), 1e-6) + half_d
        cam.focal_point = tuple(centre)
        cam.position = tuple(centre - dop * distance)
        cam.up = tuple(up)
        self.plotter.reset_camera_clipping_range()

    def horizontal_axes(self) -> tuple[np.ndarray, np.ndarray]:
        """Unit (forward, right) vectors of the camera projected on the xy plane."""
        cam = self.plotter.camera
        f = np.asarray(cam.focal_point) - np.asarray(cam.position)
        f[2] = 0.0
        n = np.linalg.norm(f)
        f = f / n if n > 1e-9 else np.array([0.0, 1.0, 0.0])
        right = np.array([f[1], -f[0], 0.0])
        return f, right

    def mouse_ray(self, x: float, y: float) -> tuple[np.ndarray, np.ndarray]:
        """World points (near, far) under widget pixel (x, y) (Qt coordinates)."""
        ren = self.plotter.renderer
        ratio = self.plotter.devicePixelRatioF()
        h = self.plotter.height() * ratio
        dx, dy = x * ratio, h - 1 - y * ratio
        out = []
        for depth in (0.0, 1.0):
            ren.SetDisplayPoint(dx, dy, depth)
            ren.DisplayToWorld()
            w = np.array(ren.GetWorldPoint(), dtype=float)
            out.append(w[:3] / w[3] if w[3] else w[:3])
        return out[0], out[1]

    def plane_point(self, x: float, y: float, z: float):
        """Where the mouse ray at (x, y) meets the horizontal plane at height z, or None."""
        near, far = self.mouse_ray(x, y)
        d = far - near
        if abs(d[2]) < 1e-12:
            return None
        t = (z - near[2]) / d[2]
        if t < 0:
            return None
        return near + t * d

    def pixels_per_unit(self, point) -> float:
        """Screen pixels spanned by one scene unit at ``point`` (for depth drags)."""
        ren = self.plotter.renderer
        pts = []
        for p in (np.asarray(point, float), np.asarray(point, float) + [0.0, 0.0, 1.0]):
            ren.SetWorldPoint(p[0], p[1], p[2], 1.0)
            ren.WorldToDisplay()
            pts.append(np.array(ren.GetDisplayPoint()[:2]))
        return max(float(np.linalg.norm(pts[1] - pts[0])), 1e-6) / self.plotter.devicePixelRatioF()

    # ------------------------------------------------------------------ misc
    def render(self) -> None:
        self.plotter.render()
        self.renders += 1

    def screenshot(self) -> np.ndarray:
        """(h, w, 3) uint8 image of the current view."""
        return self.plotter.screenshot(return_img=True)

    def save_screenshot(self, path) -> Path:
        """Render the viewport and write it to ``path`` as a PNG, atomically.

        The image goes to a temporary file beside ``path`` that is then
        renamed over it (:func:`curlsculpt.core.geometry.io.write_atomically`):
        an existing file is replaced whole or left as it was.

        Parameters
        ----------
        path : str or os.PathLike
            Ends in ``.png``; its folder must exist.

        Returns
        -------
        pathlib.Path
            ``path``.

        Raises
        ------
        TypeError
            If ``path`` is not a str or os.PathLike.
        ValueError
            If ``path`` does not end in ``.png``.
        FileNotFoundError
            If its folder does not exist.
        """
        if not isinstance(path, (str, os.PathLike)):
            raise TypeError(f"screenshot path must be a str or os.PathLike, got {path!r} ({type(path).__name__})")
        path = Path(path)
        if path.suffix.lower() != ".png":
            raise ValueError(f"screenshots are written as PNG: the path must end in .png, got {str(path)!r}")
        self.render()
        img = np.ascontiguousarray(self.screenshot())
        buf = io.BytesIO()
        Image.fromarray(img).save(buf, format="PNG")
        write_atomically(path, lambda fh: fh.write(buf.getvalue()))
        return path

    def close(self) -> None:
        self.plotter.close()
