"""curlsculpt.core.tool.library and the shipped resources: every tool and target is a usable closed solid."""
from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from curlsculpt.core.geometry import shapes
from curlsculpt.core.geometry.mesh import closed_manifold_problems, median_edge_length, signed_volume
from curlsculpt.core.tool import library

RES = library.RESOURCES


def _check_solid(v, f):
    assert v.dtype == np.float64 and v.shape[1] == 3 and v.flags.c_contiguous
    assert f.dtype == np.int64 and f.shape[1] == 3
    assert closed_manifold_problems(v, f) == []
    m = trimesh.Trimesh(v, f, process=False)
    assert m.is_watertight and m.is_winding_consistent
    assert signed_volume(v, f) > 0


@pytest.fixture(scope="module")
def tools():
    return {name: library.load_tool(name) for name in library.tool_names()}


@pytest.mark.parametrize("name", library.tool_names())
def test_tool_is_closed_and_normalised(tools, name):
    t = tools[name]
    _check_solid(t.vertices, t.faces)
    lo, hi = t.vertices.min(axis=0), t.vertices.max(axis=0)
    assert float((hi - lo).max()) == pytest.approx(t.size, rel=1e-12)
    assert t.size == t.default_size
    np.testing.assert_allclose((lo + hi) / 2, 0.0, atol=1e-12)       # centred on the pivot
    np.testing.assert_array_equal(t.pivot, np.zeros(3))
    assert t.name == name


def test_default_sizes(tools):
    assert {n: t.default_size for n, t in tools.items()} == {
        "sphere": 0.6, "bunny": 0.6, "bunny_low": 0.6, "foot_left": 0.8, "foot_right": 0.8,
        "fist": 0.6, "hand": 0.6, "pawn": 0.6}


def test_size_argument_rescales():
    t = library.load_tool("fist", size=1.5)
    assert float(np.ptp(t.vertices, axis=0).max()) == pytest.approx(1.5)
    ref = library.load_tool("fist")
    assert signed_volume(t.vertices, t.faces) == pytest.approx(
        signed_volume(ref.vertices, ref.faces) * (1.5 / 0.6) ** 3, rel=1e-9)
    with pytest.raises(ValueError, match="size must be a positive number or None, got -1"):
        library.load_tool("fist", size=-1)


def test_orientations(tools):
    # Feet: long along y (toes +y), the ankle cap is the top (flat at max z).
    for name in ("foot_left", "foot_right"):
        v = tools[name].vertices
        ext = np.ptp(v, axis=0)
        assert ext[1] == pytest.approx(0.8) and ext[0] < 0.5 and ext[2] < 0.5
        top = v[v[:, 2] > v[:, 2].max() - 0.002]   # Loop subdivision rounds the planar cap a little
        assert len(top) > 20 and np.ptp(top[:, :2], axis=0).min() > 0.1   # a flat cap on top: the sole faces -z
        assert top[:, 1].mean() < 0                # ankle over the heel, toes towards +y
    # Bunny stands on its flat base at -z.
    v = tools["bunny"].vertices
    assert (v[:, 2] < v[:, 2].min() + 0.01 * 0.6).sum() > 1000
    # Open hand: flat (thin in z), fingers along +y.
    ext = np.ptp(tools["hand"].vertices, axis=0)
    assert ext[1] == pytest.approx(0.6) and ext[2] < 0.2 * ext[1]


def test_feet_are_their_files_loop_subdivided_twice(tools):
    # The field follows the tool's facets: the files' heel facets printed a sawtooth (issue 13).
    for name, filename in (("foot_left", "foot_left.obj"), ("foot_right", "foot_right.obj")):
        v, f = library._read_resource(filename)
        t = tools[name]
        assert len(t.faces) == 16 * len(f) and len(t.vertices) == len(v) + 15 * len(f) // 2
        scale = 0.8 / float(np.ptp(v, axis=0).max())
        assert median_edge_length(t.vertices, t.faces) < 0.3 * scale * median_edge_length(v, f)


def test_sphere_tool_is_analytic(tools):
    t = tools["sphere"]
    assert t.analytic == "sphere" and t.radius == pytest.approx(0.3)
    np.testing.assert_allclose(np.linalg.norm(t.vertices, axis=1), 0.3)
    assert t.implicit(np.array([[0.0, 0.0, 1.0]]))[0] == pytest.approx(0.7)


def _hand_frame():
    """(centre, scale) that load_tool applies to the shipped hand: scene = (build - centre) * scale."""
    from curlsculpt.core.geometry.io import load_mesh
    v, _ = load_mesh(RES / "hand_open.ply")
    lo, hi = v.min(axis=0), v.max(axis=0)
    return (lo + hi) / 2, library.TOOLS["hand"].default_size / float((hi - lo).max())


def test_hand_implicit_matches_mesh(tools):
    t = tools["hand"]
    v = t.vertices
    assert np.abs(t.implicit(v)).max() < 1e-9 * t.size      # vertices lie on the implicit surface
    centre, scale = _hand_frame()
    apex = np.array([[0.0, shapes.HAND_PALM.apex_y, 0.0]])  # the palm plate's highest point, mid-plate
    assert t.implicit((apex - centre) * scale)[0] < 0 and t.implicit(np.array([[0.0, 0.0, 0.5]]))[0] > 0.4
    # Exact distance away from the blends: above the plate's apex it is the height over the back of the hand.
    above = (apex + [0.0, 0.0, 0.29] - centre) * scale
    assert t.implicit(above)[0] == pytest.approx((0.29 - shapes.HAND_PALM.radius) * scale, rel=1e-9)


def _surface_z(x, y, from_below=True):
    """z of the hand's surface met first along the vertical line (x, y), coming from below or above."""
    z = np.linspace(-0.4, 0.35, 7501)
    d = shapes.open_hand_sdf(np.column_stack([np.full_like(z, x), np.full_like(z, y), z]))
    inside = np.flatnonzero(d <= 0)
    assert inside.size, f"the line ({x}, {y}) misses the hand"
    return z[inside[0]] if from_below else z[inside[-1]]


def test_open_hand_palm_is_domed_cupped_and_thick_at_the_heel():
    y0 = shapes.HAND_PALM.apex_y
    # The back is domed both ways: highest over the apex.
    top = _surface_z(0.0, y0, from_below=False)
    assert top == pytest.approx(shapes.HAND_PALM.radius, abs=2e-4)
    assert top > _surface_z(0.2, y0, from_below=False) + 0.005 and top > _surface_z(0.0, 0.25, from_below=False)
    # The palm side is cupped: the hollow of the palm is higher than the thenar, hypothenar and heel pads.
    hollow = _surface_z(0.0, y0)
    for x, y in [(-0.22, -0.25), (0.22, -0.15), (0.0, -0.40)]:
        assert _surface_z(x, y) < hollow - 0.03
    # Thicker at the heel and at the ball of the thumb than in the middle of the palm.
    mid = top - hollow
    for x, y in [(0.0, -0.40), (-0.22, -0.25)]:
        assert _surface_z(x, y, from_below=False) - _surface_z(x, y) > mid + 0.03


def test_open_hand_fingers_knuckles_and_thumb():
    fingers = shapes.HAND_FINGERS
    lengths = [sum(f.lengths) for f in fingers]                # index, middle, ring, little
    assert max(lengths) == lengths[1] and min(lengths) == lengths[3]
    up = np.array([0.0, 0.0, 1.0])
    mcp_bulge, bulge, lift = shapes.HAND_KNUCKLES
    for f in fingers:
        j = shapes.hand_finger_joints(f)
        steps = np.diff(j, axis=0)
        np.testing.assert_allclose(np.linalg.norm(steps, axis=1), f.lengths, rtol=1e-12)
        assert np.all(np.diff(steps[:, 2] / np.linalg.norm(steps, axis=1)) < 0)  # each joint bends palmwards
        assert np.all(np.diff(f.radii) < 0)                                        # tapered phalanges
        assert np.all(shapes.open_hand_sdf(j) < 0)
        # The tip is a round cap: just beyond it along the last phalanx the distance is exact.
        tip = j[3] + (f.radii[3] + 0.01) * steps[2] / np.linalg.norm(steps[2])
        assert shapes.open_hand_sdf(tip[None])[0] == pytest.approx(0.01, rel=1e-9)
        # Knuckles bulge at the PIP and DIP joints: sideways and on the back, past the phalanges' radius.
        across = np.cross(steps[1], up)
        across /= np.linalg.norm(across)
        for i in (1, 2):
            side, back = j[i] + f.radii[i] * across, j[i] + (1 + lift) * f.radii[i] * up
            assert shapes.open_hand_sdf(np.array([side, back])).max() < -0.001
    # Spread: the fingers fan out from index to little.
    assert np.all(np.diff([f.spread_deg for f in fingers]) > 0)
    # The thumb: rooted at the heel, pointing about 45 degrees away from the fingers, below the palm plane.
    joints, radii = shapes.HAND_THUMB
    assert np.all(shapes.open_hand_sdf(joints) < 0)
    direction = joints[3] - joints[0]
    assert 30 < np.degrees(np.arctan2(-direction[0], direction[1])) < 60
    assert joints[1:, 2].max() < -0.05 and joints[3, 2] + radii[3] < shapes.HAND_PALM.radius


def test_hand_mesh_has_no_self_intersections(tools):
    import igl
    import igl.predicates  # noqa: F401
    t = tools["hand"]
    found, _, _ = igl.predicates.find_self_intersections(t.vertices, t.faces, True)
    assert not found
    assert t.faces.shape[0] == 16000


def test_open_hand_sdf_is_a_distance():
    rng = np.random.default_rng(3)
    p = rng.uniform([-1.0, -0.7, -0.35], [0.7, 1.4, 0.3], size=(2000, 3))
    d = shapes.open_hand_sdf(p)
    assert d.shape == (2000,) and d.dtype == np.float64
    # 1-Lipschitz: a distance never changes faster than the points move.
    q = p + rng.normal(size=p.shape) * 0.01
    assert np.all(np.abs(shapes.open_hand_sdf(q) - d) <= np.linalg.norm(q - p, axis=1) + 1e-12)
    with pytest.raises(ValueError, match=r"points must have shape \(n, 3\), got \(4,\)"):
        shapes.open_hand_sdf(np.zeros(4))


@pytest.mark.parametrize("name", library.target_names())
def test_target_is_closed(name):
    v, f = library.load_target(name)
    _check_solid(v, f)


def test_target_volumes_and_counts():
    v, f = library.load_target("cube")
    assert f.shape[0] == 33600
    assert signed_volume(v, f) == pytest.approx(8.0, rel=1e-12)
    v, f = library.load_target("rod")
    assert signed_volume(v, f) == pytest.approx(2.0 * 0.4 * 0.4, rel=1e-12)
    v, f = shapes.rod_target(3.0, 0.5, 30, height=0.25)
    assert signed_volume(v, f) == pytest.approx(3.0 * 0.5 * 0.25, rel=1e-12)
    assert np.ptp(v, axis=0).tolist() == pytest.approx([3.0, 0.5, 0.25])
    v, f = library.load_target("slab")
    assert signed_volume(v, f) == pytest.approx(2.0 * 2.0 * 0.5, rel=1e-12)


@pytest.mark.parametrize("frequency", [None, 8, 24])
def test_sphere_volume_within_derived_bound(frequency):
    """All vertices on the sphere, so (star-shaped, outward faces)
    4/3 pi h^3 <= V <= 4/3 pi r^3, h = min distance from the centre to a face plane."""
    r = 0.8
    v, f = shapes.icosphere_target(r, frequency=frequency)
    assert f.shape[0] == (11200 if frequency is None else 20 * frequency ** 2)
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), r, rtol=1e-14)
    p0, p1, p2 = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    n = np.cross(p1 - p0, p2 - p0)
    h = np.einsum("ij,ij->i", n / np.linalg.norm(n, axis=1, keepdims=True), p0)
    assert h.min() > 0
    vol = signed_volume(v, f)
    assert 4 / 3 * math.pi * h.min() ** 3 <= vol <= 4 / 3 * math.pi * r ** 3
    if frequency is None:
        assert vol == pytest.approx(2.132, abs=0.015)      # the paper's Table 1 sphere


def test_pawn_shape():
    v, f = shapes.pawn(n_theta=32, n_profile=40, height=2.0)
    _check_solid(v, f)
    assert f.shape[0] == 2 * 32 * 40
    assert v[:, 2].min() == 0.0 and v[:, 2].max() == pytest.approx(2.0)
    with pytest.raises(ValueError, match="n_theta must be an integer >= 3, got 2"):
        shapes.pawn(n_theta=2)


def test_box_grid_conforms():
    v, f = shapes.box_grid((1.0, 2.0, 3.0), (3, 4, 5))
    _check_solid(v, f)
    assert f.shape[0] == 4 * (3 * 4 + 4 * 5 + 5 * 3)
    assert signed_volume(v, f) == pytest.approx(6.0, rel=1e-12)


def test_unknown_names_list_the_known_ones():
    with pytest.raises(ValueError, match="unknown tool 'teapot': known tools are sphere, bunny"):
        library.load_tool("teapot")
    with pytest.raises(ValueError, match="unknown target 'donut': known targets are slab, sphere, cube, rod"):
        library.load_target("donut")
    with pytest.raises(TypeError, match="got int"):
        library.load_tool(5)


def test_tool_and_target_from_file(tmp_path):
    from curlsculpt.core.geometry.io import save_mesh
    v, f = shapes.icosphere_target(2.0, frequency=3)
    p = save_mesh(tmp_path / "ball.stl", v + 5.0, f)
    t = library.load_tool(p)
    assert t.name == "ball" and t.size == pytest.approx(np.ptp(v, axis=0).max(), rel=1e-6)  # own scale
    np.testing.assert_allclose((t.vertices.min(0) + t.vertices.max(0)) / 2, 0, atol=1e-5)
    t = library.load_tool(str(p), size=0.5)
    assert float(np.ptp(t.vertices, axis=0).max()) == pytest.approx(0.5)
    v2, f2 = library.load_target(p)                                        # kept where it is
    np.testing.assert_allclose(v2.mean(0), 5.0, atol=1e-5)


def test_resources_have_provenance():
    notice = (RES / "NOTICE.md").read_text()
    shipped = sorted(p.name for p in RES.iterdir() if p.suffix in (".off", ".obj", ".ply", ".stl"))
    assert shipped == ["bunny.off", "bunny_low.ply", "fandisk.off", "foot_left.obj", "foot_right.obj",
                       "hand_fist.off", "hand_open.ply", "man.off", "man_union.ply"]
    for name in shipped:
        assert name in notice
    assert "licence" in notice.lower() and "Stanford" in notice
