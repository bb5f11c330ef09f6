"""The 3D viewport: a pyvistaqt QtInteractor showing the target and the tool.

Draws only.  The target is drawn from a render mesh whose vertices are split
along creases (faces meeting at more than ``FEATURE_DEG``), so box edges
shade sharp and smooth regions smooth: :func:`curlsculpt.core.geometry.mesh.crease_split_normals`,
one numba pass.  Its polydata is updated in place each frame (points and
normals), and its faces too when remeshing or a crease changed the render
mesh.  The normals do not come from ``vtkPolyDataNormals`` in the
pipeline: with feature splitting it rebuilds its cell links every frame,
over the whole mesh (docs/app.md, "Speed of the window").  The tool is
drawn in its own frame and placed with the actor's user matrix.
"""
from __future__ import annotations

import numpy as np
import pyvista as pv
from pyvistaqt import QtInteractor
from vtkmodules.util.numpy_support import numpy_to_vtk
from vtkmodules.vtkRenderingCore import vtkActor, vtkPolyDataMapper

from curlsculpt.core.geometry.mesh import crease_split_normals

#: Faces meeting at more than this angle (degrees) shade as a sharp crease.
FEATURE_DEG = 60.0

EARTH = (0.60, 0.44, 0.29)
TOOL_LIFTED = (0.55, 0.72, 0.95)
TOOL_ENGAGED = (1.00, 0.55, 0.18)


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
        self.target_mesh: pv.PolyData | None = None
        self._render_faces = None          # (m, 3) faces of the render mesh
        #: (r,) int64: the target vertex each render vertex is drawn at.
        self.render_source = None
        self._normals = None               # (r, 3) float64 shared with the polydata
        self._normals_vtk = None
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
        self.plotter.add_actor(self.target_actor, reset_camera=False, name="target")
        self.tool_actor = None
        self.axis_actor = None
        self.renders = 0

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
    def set_target(self, vertices, faces, reset_camera: bool = True) -> None:
        """Show a new target (any size/topology)."""
        vertices = np.ascontiguousarray(vertices, dtype=np.float64)
        src, render_faces, normals = crease_split_normals(vertices, faces, FEATURE_DEG)
        mesh = _polydata(vertices[src], render_faces)
        if self.target_mesh is None:
            self.target_mesh = mesh
            self._mapper.SetInputData(self.target_mesh)
        else:
            self.target_mesh.copy_from(mesh)
        self._render_faces = render_faces
        self.render_source = src
        self._attach_normals(normals)          # copy_from dropped the point data
        self.target_mesh.Modified()
        if reset_camera:
            self.reset_camera()

    def update_target(self, vertices, faces) -> None:
        """Follow the session's mesh: points and normals, and faces when the render mesh changed."""
        vertices = np.ascontiguousarray(vertices, dtype=np.float64)
        src, render_faces, normals = crease_split_normals(vertices, faces, FEATURE_DEG)
        mesh = self.target_mesh
        self.render_source = src
        mesh.points = vertices[src]
        if render_faces.shape == self._render_faces.shape and np.array_equal(render_faces, self._render_faces):
            self._normals[:] = normals
            self._normals_vtk.Modified()
        else:
            mesh.faces = _pv_faces(render_faces)
            self._render_faces = render_faces
            self._attach_normals(normals)
        mesh.Modified()

    def _attach_normals(self, normals: np.ndarray) -> None:
        self._normals = np.ascontiguousarray(normals)
        self._normals_vtk = numpy_to_vtk(self._normals, deep=False)
        self._normals_vtk.SetName("Normals")
        self.target_mesh.GetPointData().SetNormals(self._normals_vtk)

    # ------------------------------------------------------------------ tool
    def set_tool(self, tool, pose=None, engaged: bool = False) -> None:
        """Show a tool (:class:`curlsculpt.core.tool.spec.ToolSpec`) in its own frame."""
        if tool.vertices is None:   # analytic sphere
            mesh = pv.Sphere(radius=float(tool.sdf.radius), theta_resolution=48, phi_resolution=24)
        else:
            mesh = _polydata(tool.vertices, tool.faces).compute_normals(
                split_vertices=True, feature_angle=60.0, consistent_normals=False,
                auto_orient_normals=False, inplace=False)
        if self.tool_actor is not None:
            self.plotter.remove_actor(self.tool_actor, render=False)
        self.tool_actor = self.plotter.add_mesh(
            mesh, color=TOOL_LIFTED, opacity=1.0, smooth_shading=True, specular=0.4,
            specular_power=30, name="tool", reset_camera=False, render=False)
        if pose is not None:
            self.set_tool_pose(pose, engaged)

    def set_tool_pose(self, pose, engaged: bool) -> None:
        if self.tool_actor is None:
            return
        self.tool_actor.user_matrix = pose_matrix(pose)
        prop = self.tool_actor.prop
        prop.color = TOOL_ENGAGED if engaged else TOOL_LIFTED
        # Opaque when lifted (cheaper to draw); see-through when engaged so
        # the print forming under the tool stays visible.
        prop.opacity = 0.6 if engaged else 1.0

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
        if self.target_mesh is None:
            return
        b = np.array(self.target_mesh.bounds, dtype=float).reshape(3, 2)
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

    def close(self) -> None:
        self.plotter.close()
