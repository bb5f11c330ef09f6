"""``curlsculpt render NAME --out FILE.png``: a scene's result, drawn off screen.

A scene, a name or a scene file (``render resources/scenes/press.toml``), is
played headless to its end (as ``curlsculpt run NAME`` plays it)
and its target is drawn as the window draws it: the earth colour, the
crease-split normals, the raking key light and the dim headlight, on the
window's background.  Needs an X display (``xvfb-run`` without one), as the
window does; the PNG is written to a temporary file and renamed, so a
failed render leaves no half-written image.

Decision: the tools are not drawn.  The figures show what the scene left in
the target (a print, a twist), and most scenes lift their tools clear.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

from curlsculpt.core.geometry.io import write_atomically
from curlsculpt.core.geometry.mesh import crease_split_normals
from curlsculpt.core.scene_file import is_scene_file, load_scene, play_scene
from curlsculpt.core.scene_registry import SCENES, play, result_mesh

#: Frames of the PNG, pixels (width, height).
DEFAULT_SIZE = (960, 640)

#: Directions the camera looks from (toward the target's centre), by the target's shape.
_FLAT_VIEW = np.array([0.55, -1.0, 1.05])     # a slab: from the front right, well above
_TALL_VIEW = np.array([0.75, -1.0, 0.45])     # a ball, a cube, a statue: from the front right, a little above


def scene_names() -> list[str]:
    """Every scene ``render`` (and ``run``) knows by name (the scene registry's)."""
    return list(SCENES)


def scene_mesh(scene) -> tuple[np.ndarray, np.ndarray]:
    """Play a scene headless with its defaults: a name (:func:`scene_names`) or a scene file (``.toml``,
    docs/scene_files.md) as ``curlsculpt run`` plays it; returns the target's (vertices (n, 3), faces (m, 3))."""
    if isinstance(scene, str) and scene in SCENES:
        return result_mesh(play(scene))
    if not is_scene_file(str(scene)):
        raise ValueError(f"unknown scene {scene!r}: known are {', '.join(scene_names())}, or a scene file "
                         "(NAME.toml)")
    result = play_scene(load_scene(scene))
    return result["vertices"], result["faces"]


def check_out(out) -> Path:
    """``out`` as a Path, if it names a PNG in an existing folder; ValueError naming it otherwise."""
    out = Path(out)
    if out.suffix.lower() != ".png":
        raise ValueError(f"{out}: a render is written as PNG; give a file ending in .png")
    if not out.parent.is_dir():
        raise ValueError(f"{out}: the folder {out.parent} does not exist")
    return out


def _check_size(size) -> tuple[int, int]:
    try:
        w, h = (int(x) for x in size)
    except (TypeError, ValueError):
        raise ValueError(f"size must be (width, height) in pixels, got {size!r}") from None
    if not (16 <= w <= 8192 and 16 <= h <= 8192):
        raise ValueError(f"size must be 16 to 8192 pixels each way, got {w} x {h}")
    return w, h


def render_mesh(vertices: np.ndarray, faces: np.ndarray, out, size=DEFAULT_SIZE) -> Path:
    """Draw a target off screen and write it to the PNG ``out``; returns the path.

    Parameters
    ----------
    vertices : (n, 3) float64
    faces : (m, 3) int64
    out : path ending in ``.png`` (its folder must exist)
    size : (width, height) pixels
    """
    import pyvista as pv

    from .viewport import EARTH, FEATURE_DEG, _polydata

    out = check_out(out)
    width, height = _check_size(size)
    vertices = np.ascontiguousarray(vertices, dtype=np.float64)
    src, render_faces, normals = crease_split_normals(vertices, faces, FEATURE_DEG)
    mesh = _polydata(vertices[src], render_faces)
    mesh.point_data["Normals"] = normals
    mesh.point_data.active_normals_name = "Normals"
    plotter = pv.Plotter(off_screen=True, window_size=(width, height))
    try:
        plotter.set_background((0.16, 0.18, 0.22), top=(0.52, 0.60, 0.70))
        plotter.remove_all_lights()
        plotter.add_light(pv.Light(position=(2.0, -1.0, 2.2), focal_point=(0.0, 0.0, 0.0), intensity=0.9,
                                   light_type="scene light"))
        plotter.add_light(pv.Light(light_type="headlight", intensity=0.35))
        plotter.add_mesh(mesh, color=EARTH, smooth_shading=True, ambient=0.12, diffuse=0.85, specular=0.12,
                         specular_power=18.0)
        lo, hi = vertices.min(axis=0), vertices.max(axis=0)
        centre, extent = 0.5 * (lo + hi), hi - lo
        view = _FLAT_VIEW if extent[2] < 0.5 * max(extent[0], extent[1]) else _TALL_VIEW
        cam = plotter.camera
        cam.focal_point = tuple(centre)
        cam.position = tuple(centre + view / np.linalg.norm(view) * 3.0 * float(np.linalg.norm(extent)))
        cam.up = (0.0, 0.0, 1.0)
        plotter.reset_camera()
        cam.zoom(1.25 if view is _FLAT_VIEW else 1.0)
        image = Image.fromarray(plotter.screenshot(return_img=True))
        write_atomically(out, lambda fh: image.save(fh, format="PNG"))
    finally:
        plotter.close()
    return out


def render_scene(scene, out, size=DEFAULT_SIZE) -> Path:
    """Play ``scene`` (a name or a scene file, :func:`scene_mesh`) and draw its result to the PNG ``out``
    (:func:`render_mesh`)."""
    out = check_out(out)                 # before the scene runs, not after
    _check_size(size)
    return render_mesh(*scene_mesh(scene), out, size)
