"""The viewport's display options under a real X server (pytest-xvfb): a bare Viewport in a window.

The field's band around the tool, the target's edges, the tool's visibility,
the camera presets and atomic PNG screenshots.
"""
import os
import time

import numpy as np
import pytest
from PIL import Image
from PySide6 import QtWidgets

from curlsculpt.app.viewport import VIEW_PRESETS, Viewport, pose_matrix, sample_grid_distance
from curlsculpt.core.flow.motion import Pose
from curlsculpt.core.geometry.shapes import earth_slab
from curlsculpt.core.tool.spec import make_tool


class _Host(QtWidgets.QMainWindow):
    def __init__(self):
        super().__init__()
        self.viewport = Viewport(self)
        self.setCentralWidget(self.viewport.widget)

    def closeEvent(self, event):
        self.viewport.close()
        super().closeEvent(event)


@pytest.fixture
def vp(qtbot):
    host = _Host()
    qtbot.addWidget(host)
    host.resize(640, 480)
    host.show()
    qtbot.waitExposed(host)
    v, f = earth_slab(20)
    host.viewport.set_target(v, f)
    yield host.viewport        # the generator's frame keeps the window alive (qtbot holds it weakly)


@pytest.fixture(scope="module")
def sphere():
    return make_tool("sphere")


@pytest.fixture(scope="module")
def bunny():
    # The band the engine's scenes build the bunny's grid for (fig. 5's press, Table 1): the run's
    # shared grid cache then builds it once (6 s), not once more for a band of its own.
    from curlsculpt.core.constants import TOOL_GRID_BAND
    return make_tool("bunny", max_band=TOOL_GRID_BAND)


def _extent(mesh):
    b = np.array(mesh.bounds, dtype=float).reshape(3, 2)
    return b[:, 1] - b[:, 0]


def _matrix(actor):
    return np.asarray(actor.user_matrix, dtype=float)


# ---------------------------------------------------------------------- band
def test_sphere_band_is_the_offset_sphere_and_grows_with_R(vp, sphere):
    vp.set_tool(sphere, Pose([0.0, 0.0, 0.6]))
    assert vp.band_visible and vp.band_actor is None       # shown by default, built on the first set_band
    vp.set_band(sphere, 0.05)
    e1 = _extent(vp.band_mesh)
    assert np.allclose(e1, 2 * (sphere.sdf.radius + 0.05), atol=1e-6)
    vp.set_band(sphere, 0.12)
    e2 = _extent(vp.band_mesh)
    assert np.allclose(e2 - e1, 2 * (0.12 - 0.05), atol=1e-6)
    assert vp.band_actor.GetVisibility() and not vp.band_actor.GetPickable()
    prop = vp.band_actor.prop
    assert 0.1 <= prop.opacity <= 0.3 and prop.specular == 0.0
    assert not vp.plotter.renderer.GetUseDepthPeeling()


def test_grid_band_grows_by_R_within_a_cell_and_follows_the_pose(vp, bunny):
    vp.set_tool(bunny, Pose([0.0, 0.0, 0.5]))
    lo, hi = bunny.vertices.min(axis=0), bunny.vertices.max(axis=0)
    t = time.perf_counter()
    vp.set_band(bunny, 0.08)
    first = time.perf_counter() - t
    m1 = vp.band_mesh
    assert first < 1.5, f"building the band took {first:.2f} s"
    assert m1.n_cells > 1000
    b1 = np.array(m1.bounds).reshape(3, 2)
    cell = 2 * bunny.sdf.spacing
    # The offset surface's box is the tool's box grown by R on every side.
    assert np.allclose(b1[:, 0], lo - 0.08, atol=cell) and np.allclose(b1[:, 1], hi + 0.08, atol=cell)
    vp.set_band(bunny, 0.2)
    e2 = _extent(vp.band_mesh)
    assert np.allclose(e2 - _extent(m1), 2 * (0.2 - 0.08), atol=2 * cell)
    # Every band vertex is where the tool's distance is R (to the contour's linear interpolation).
    d, _ = bunny.sdf.evaluate(np.asarray(vp.band_mesh.points))
    assert np.isfinite(d).all() and np.abs(d - 0.2).max() < 0.5 * bunny.sdf.spacing
    assert np.median(np.abs(d - 0.2)) < 0.02 * bunny.sdf.spacing
    # Cached per (tool, R): the same mesh again, at no cost.
    t = time.perf_counter()
    vp.set_band(bunny, 0.08)
    assert time.perf_counter() - t < 0.02 and vp.band_mesh is m1
    # The band follows the tool.
    pose = Pose([0.3, -0.2, 0.7], np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]))
    vp.set_tool_pose(pose, engaged=True)
    assert np.array_equal(_matrix(vp.band_actor), _matrix(vp.tool_actor))
    assert np.allclose(_matrix(vp.band_actor), pose_matrix(pose))
    centre = np.array(vp.band_actor.bounds).reshape(3, 2).mean(axis=1)
    assert np.allclose(centre, pose.position + pose.rotation @ b1.mean(axis=1), atol=0.2)


def test_grid_sampling_matches_evaluate(bunny):
    rng = np.random.default_rng(3)
    sdf = bunny.sdf
    lo = sdf.origin - 2 * sdf.spacing
    hi = sdf.origin + sdf.spacing * (np.array(sdf.coeffs.shape) + 1)
    axes = [np.sort(rng.uniform(lo[a], hi[a], 17)) for a in range(3)]
    d = sample_grid_distance(sdf, axes)
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    ref, _ = sdf.evaluate(pts)
    ref = ref.reshape(d.shape)
    assert np.array_equal(np.isinf(d), np.isinf(ref)) and np.isinf(d).any() and np.isfinite(d).any()
    ok = np.isfinite(ref)
    assert np.abs(d[ok] - ref[ok]).max() < 1e-12


def test_band_arguments_are_checked(vp, sphere, bunny):
    with pytest.raises(ValueError, match="-0.1"):
        vp.set_band(sphere, -0.1)
    with pytest.raises(ValueError, match="inf"):
        vp.set_band(sphere, float("inf"))
    with pytest.raises(TypeError, match="'0.1'"):
        vp.set_band(sphere, "0.1")
    with pytest.raises(ValueError, match="max_band"):
        vp.set_band(bunny, 0.5)
    with pytest.raises(TypeError, match="SphereSDF"):
        vp.set_band(object(), 0.1)
    with pytest.raises(TypeError, match="'yes'"):
        vp.show_band("yes")
    assert vp.band_actor is None


def test_show_band_and_tool_visibility(vp, sphere, bunny):
    vp.set_tool(sphere, Pose([0.0, 0.0, 0.6]))
    vp.set_band(sphere, 0.1)
    band = vp.band_actor
    assert band.GetVisibility()
    vp.show_band(False)
    assert not vp.band_visible and not band.GetVisibility()
    vp.show_band(True)
    assert vp.band_visible and band.GetVisibility()

    vp.set_tool_visible(False)
    assert not vp.tool_visible and not vp.tool_actor.GetVisibility() and not band.GetVisibility()
    # set_tool re-creates the tool actor: it stays hidden, and so does the band.
    vp.set_tool(bunny, Pose([0.1, 0.0, 0.6]))
    assert not vp.tool_visible and not vp.tool_actor.GetVisibility() and not vp.band_actor.GetVisibility()
    vp.set_tool_visible(True)
    assert vp.tool_actor.GetVisibility() and vp.band_actor.GetVisibility()
    # The band was rebuilt for the new tool with the last R, and placed with it.
    assert np.allclose(_extent(vp.band_mesh), np.ptp(bunny.vertices, axis=0) + 0.2, atol=2 * bunny.sdf.spacing)
    assert np.array_equal(_matrix(vp.band_actor), _matrix(vp.tool_actor))
    # A hidden band is rebuilt for a new tool when shown again.
    vp.show_band(False)
    vp.set_tool(sphere, Pose([0.0, 0.0, 0.6]))
    assert not vp.band_actor.GetVisibility()
    vp.show_band(True)
    assert vp.band_actor.GetVisibility()
    assert np.allclose(_extent(vp.band_mesh), 2 * (sphere.sdf.radius + 0.1), atol=1e-6)
    with pytest.raises(TypeError, match="1"):
        vp.set_tool_visible(1)


def test_scene_tools_follow_their_poses_and_the_tool_visibility(vp, sphere, bunny):
    """The third and later tools of a several-tool scene: placed, coloured, hidden with the tool, removed."""
    vp.set_tool(sphere, Pose([0.0, 0.0, 0.6]))
    tools = [(sphere, Pose([0.5, 0.0, 0.6]), True), (bunny, Pose([-0.5, 0.0, 0.6]), False)]
    assert vp.set_scene_tools(tools)
    actors = [a for _, a in vp.scene_tool_actors]
    assert len(actors) == 2 and all(a.GetVisibility() for a in actors)
    assert np.array_equal(_matrix(actors[1]), pose_matrix(tools[1][1]))
    assert actors[0].GetProperty().GetOpacity() < actors[1].GetProperty().GetOpacity()   # engaged: see-through
    moved = [(sphere, Pose([0.4, 0.1, 0.5]), False), tools[1]]
    assert not vp.set_scene_tools(moved)                         # the same tools: moved, not made again
    assert [a for _, a in vp.scene_tool_actors] == actors
    assert np.array_equal(_matrix(actors[0]), pose_matrix(moved[0][1]))
    vp.set_tool_visible(False)
    assert not any(a.GetVisibility() for a in actors)
    vp.set_tool_visible(True)
    assert all(a.GetVisibility() for a in actors)
    assert vp.set_scene_tools([]) and vp.scene_tool_actors == []
    assert not any(a in vp.plotter.renderer.actors.values() for a in actors)


def test_band_is_drawn_translucent_over_the_tool(vp, sphere, qtbot):
    vp.set_tool(sphere, Pose([0.0, 0.0, 0.7]))
    vp.set_band(sphere, 0.2)
    vp.view_preset("front")
    vp.show_band(False)
    vp.render()
    without = np.asarray(vp.screenshot()).astype(int)
    vp.show_band(True)
    vp.render()
    with_band = np.asarray(vp.screenshot()).astype(int)
    diff = np.abs(with_band - without).max(axis=2)
    changed = diff > 4
    assert changed.mean() > 0.01, "the band is not drawn"
    # Translucent: a light veil, not an opaque cover (no pixel jumps to the band's own colour).
    assert diff.max() < 70


# ---------------------------------------------------------------------- wireframe
def test_wireframe_toggles_edges(vp, qtbot):
    prop = vp.target_actor.GetProperty()
    assert not vp.wireframe and not prop.GetEdgeVisibility()
    vp.view_preset("top")
    vp.render()
    plain = np.asarray(vp.screenshot()).astype(int)
    vp.set_wireframe(True)
    assert vp.wireframe and prop.GetEdgeVisibility()
    assert max(prop.GetEdgeColor()) < 0.3
    vp.render()
    edged = np.asarray(vp.screenshot()).astype(int)
    darker = (plain - edged).sum(axis=2) > 60
    assert darker.mean() > 0.02, "no edges drawn"
    vp.set_wireframe(False)
    assert not vp.wireframe and not prop.GetEdgeVisibility()
    with pytest.raises(TypeError, match="'on'"):
        vp.set_wireframe("on")


# ---------------------------------------------------------------------- camera
@pytest.mark.parametrize("name, dop, up", [
    ("front", (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)),
    ("right", (-1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
    ("top", (0.0, 0.0, -1.0), (0.0, 1.0, 0.0)),
])
def test_view_presets(vp, sphere, name, dop, up):
    vp.set_tool(sphere, Pose([0.0, 0.0, 0.5]))
    vp.view_preset(name)
    cam = vp.plotter.camera
    assert np.allclose(cam.GetDirectionOfProjection(), dop, atol=1e-6)
    assert np.allclose(cam.GetViewUp(), up, atol=1e-6)
    centre = np.array(vp.target_mesh.bounds).reshape(3, 2).mean(axis=1)
    assert np.allclose(cam.focal_point, centre, atol=1e-9)
    # The target is framed: its box is in front of the camera and inside the view.
    corners = np.array(np.meshgrid(*np.array(vp.target_mesh.bounds).reshape(3, 2), indexing="ij")).reshape(3, -1).T
    ren = vp.plotter.renderer
    w, h = ren.GetSize()
    for p in corners:
        ren.SetWorldPoint(*p, 1.0)
        ren.WorldToDisplay()
        x, y, z = ren.GetDisplayPoint()
        assert 0 <= x <= w and 0 <= y <= h and 0 < z < 1
    assert name in VIEW_PRESETS


def test_view_preset_rejects_unknown_names(vp):
    assert VIEW_PRESETS == ("front", "right", "top")
    with pytest.raises(ValueError, match="'back'.*front, right, top"):
        vp.view_preset("back")
    with pytest.raises(TypeError, match="1"):
        vp.view_preset(1)


# ---------------------------------------------------------------------- screenshot
def test_save_screenshot_writes_a_png_atomically(vp, bunny, tmp_path):
    vp.set_tool(bunny, Pose([0.0, 0.0, 0.4 - bunny.lowest]))
    vp.set_band(bunny, 0.15)
    vp.reset_camera()
    path = tmp_path / "shot.png"
    assert vp.save_screenshot(str(path)) == path
    assert sorted(os.listdir(tmp_path)) == ["shot.png"]            # no temporary file left
    with Image.open(path) as im:
        assert im.format == "PNG"
        img = np.asarray(im.convert("RGB")).astype(int)
    assert img.shape[0] > 100 and img.shape[1] > 100
    assert img.max() > 60 and img.reshape(-1, 3).std(axis=0).max() > 10, "blank screenshot"
    # Overwrites in place, still leaving nothing else behind.
    vp.save_screenshot(path)
    assert sorted(os.listdir(tmp_path)) == ["shot.png"]


def test_save_screenshot_rejects_other_formats(vp, tmp_path):
    for name in ("shot.jpg", "shot", "shot.png.txt"):
        with pytest.raises(ValueError, match="png"):
            vp.save_screenshot(tmp_path / name)
    with pytest.raises(TypeError, match="42"):
        vp.save_screenshot(42)
    with pytest.raises(FileNotFoundError):
        vp.save_screenshot(tmp_path / "missing" / "shot.png")
    assert os.listdir(tmp_path) == []


def test_render_split_kept_up_frame_by_frame_equals_the_full_crease_split():
    """The viewport's crease split redoes only the faces that changed or whose vertices moved:
    after moves, face edits, new rows and a shorter mesh its render vertices and faces are
    those of crease_split_normals exactly, its normals to rounding."""
    from curlsculpt.app.viewport import FEATURE_DEG, _RenderSplit
    from curlsculpt.core.geometry.mesh import crease_split_normals
    from curlsculpt.core.geometry.shapes import uv_sphere
    v, f = earth_slab(12)
    split = _RenderSplit(FEATURE_DEG)
    rng = np.random.default_rng(4)

    def same(vertices, faces):
        got = split.split(vertices, faces)
        want = crease_split_normals(vertices, faces, FEATURE_DEG)
        return (np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])
                and np.allclose(got[2], want[2], rtol=0, atol=1e-14))

    assert same(v, f)
    moved = v.copy()
    top = np.flatnonzero((v[:, 2] == 0.0) & (np.abs(v[:, :2]).max(axis=1) < 0.8))   # inside the top face
    assert len(top) > 60
    moved[top[:40], 2] -= 0.3                              # a dent: creases appear
    assert same(moved, f)
    assert len(crease_split_normals(moved, f, FEATURE_DEG)[0]) > len(crease_split_normals(v, f, FEATURE_DEG)[0])
    flipped = f.copy()
    flipped[[3, 7]] = flipped[[7, 3]]                      # rows rewritten
    assert same(moved, flipped)
    grown_v = np.vstack([moved, moved[:5] + rng.normal(0, 1e-3, (5, 3))])
    assert same(grown_v, flipped)                          # new vertices, unused: no render vertex
    assert same(v, f)                                      # back to the start: fewer vertices, old rows
    flat = moved.copy()
    flat[f[10, 0]] = flat[f[10, 1]]                        # faces without area: no normal, joined to a neighbour
    flat[top[50]] = 0.5 * (flat[top[51]] + flat[top[52]])
    assert same(flat, f)
    split.forget()
    assert same(*uv_sphere(0.5))                           # another target


def _frames_of_a_dent(v, f):
    """(vertices, faces) frames: a dent (creases appear), rows rewritten (same count), a face more, back."""
    dent = v.copy()
    top = np.flatnonzero((v[:, 2] == 0.0) & (np.abs(v[:, :2]).max(axis=1) < 0.8))   # inside the top face
    dent[top[:60], 2] -= 0.25
    swapped = f.copy()
    swapped[[4, 9]] = swapped[[9, 4]]
    grown = np.vstack([swapped, swapped[:1]])
    return [(dent, f), (dent, swapped), (dent, grown), (v, f), (dent, swapped)]


def test_update_target_in_place_shows_the_crease_split_and_draws_what_a_new_target_draws(vp):
    """The polydata is written in place frame by frame (points, normals, faces when they changed):
    after each update it holds crease_split_normals' render mesh, and the picture is the one a
    freshly set target of the same mesh draws."""
    from curlsculpt.app.viewport import FEATURE_DEG
    from curlsculpt.core.geometry.mesh import crease_split_normals
    v, f = earth_slab(20)
    vp.view_preset("top")
    for vertices, faces in _frames_of_a_dent(v, f):
        vp.update_target(vertices, faces)
        src, render_faces, normals = crease_split_normals(vertices, faces, FEATURE_DEG)
        mesh = vp.target_mesh
        assert np.array_equal(vp.render_source, src)
        assert np.array_equal(mesh.points, vertices[src])
        assert np.array_equal(mesh.regular_faces, render_faces)
        np.testing.assert_allclose(mesh.point_data["Normals"], normals, rtol=0, atol=1e-14)
    vp.render()
    updated = np.asarray(vp.screenshot()).astype(int)
    vp.set_target(vertices, faces, reset_camera=False)
    vp.render()
    assert np.array_equal(np.asarray(vp.screenshot()).astype(int), updated)


def test_contact_tint_is_written_in_place_and_dropped_when_the_render_vertices_change(vp):
    from curlsculpt.app.viewport import CONTACT, EARTH
    v, f = earth_slab(20)

    def expected(index):
        return np.where(np.isin(vp.render_source, index)[:, None], np.round(255 * np.array(CONTACT)),
                        np.round(255 * np.array(EARTH)))

    first, second = np.arange(0, 40), np.array([3, 5, len(v) - 1])
    for index in (first, second):
        vp.set_contact(index)
        np.testing.assert_array_equal(vp.target_mesh.point_data["Contact"], expected(index))
        assert vp.contact_count == int(np.isin(vp.render_source, index).sum()) > 0
        assert vp._mapper.GetScalarVisibility()
    vp.set_contact(np.empty(0, np.int64))
    assert vp.contact_count == 0 and "Contact" not in vp.target_mesh.point_data
    assert not vp._mapper.GetScalarVisibility()
    vp.set_contact(first)
    dent, _ = _frames_of_a_dent(v, f)[0]
    r = len(vp.render_source)
    vp.update_target(dent, f)                              # creases: more render vertices, the tint no longer fits
    assert len(vp.render_source) > r
    assert vp.contact_count == 0 and "Contact" not in vp.target_mesh.point_data
    vp.set_contact(first)
    np.testing.assert_array_equal(vp.target_mesh.point_data["Contact"], expected(first))
    with pytest.raises(ValueError, match="-2"):
        vp.set_contact([1, -2])


@pytest.mark.parametrize("view", ["front", "right", "top"])
def test_culling_the_targets_back_faces_changes_no_pixel(vp, view):
    """The target is drawn with its back faces culled (software OpenGL then rasterises half the
    triangles); a closed target wound outward looks the same with or without it, from any side,
    dented too (a dent's inner walls face the camera or are hidden)."""
    from curlsculpt.core.geometry.shapes import icosphere_target
    v, f = icosphere_target(0.8, frequency=12)
    dent = v.copy()
    dent[v[:, 2] > 0.5] *= 0.8
    vp.set_target(dent, f)
    vp.view_preset(view)
    prop = vp.target_actor.GetProperty()
    assert prop.GetBackfaceCulling()
    images = []
    for cull in (True, False):
        prop.SetBackfaceCulling(cull)
        vp.render()
        images.append(np.asarray(vp.screenshot()).astype(int))
    prop.SetBackfaceCulling(True)
    assert (images[0] != images[0][0, 0]).any(axis=-1).mean() > 0.05      # the target is in the picture
    assert np.abs(images[0] - images[1]).max() <= 1
