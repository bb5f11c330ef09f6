"""curlsculpt.core.geometry.validate: one real broken file per problem kind, and the safe repairs."""
from __future__ import annotations

import numpy as np
import pytest

from curlsculpt.core.geometry.io import load_mesh, save_mesh
from curlsculpt.core.geometry.mesh import MeshError, closed_manifold_problems, signed_volume
from curlsculpt.core.geometry.shapes import icosphere_target
from curlsculpt.core.geometry.validate import diagnose, load_checked


@pytest.fixture(scope="module")
def ball():
    return icosphere_target(1.0, frequency=4)          # 320 triangles, closed


def _write(tmp_path, name, v, f):
    p = tmp_path / name
    save_mesh(p, v, f)
    return p


def _refused(path, match, **kw):
    """Load must fail with ``match`` in a one-line message naming the file; the file is untouched."""
    before = path.read_bytes() if path.exists() else None
    listing = sorted(path.parent.iterdir())
    with pytest.raises(MeshError) as info:
        load_checked(path, **kw)
    msg = str(info.value)
    assert "\n" not in msg and str(path) in msg, msg
    assert match in msg, msg
    if before is not None:
        assert path.read_bytes() == before
    assert sorted(path.parent.iterdir()) == listing          # nothing written
    return msg


def _kinds(v, f):
    return [p.kind for p in diagnose(v, f)]


def test_clean_mesh_passes(tmp_path, ball):
    p = _write(tmp_path, "ball.ply", *ball)
    v, f, report = load_checked(p)
    assert report.ok and report.repairs == [] and report.warnings == []
    assert report.volume == pytest.approx(signed_volume(*ball))
    assert diagnose(*ball) == []


def test_missing_file(tmp_path):
    msg = _refused(tmp_path / "nothing_here.obj", "no such file")
    assert "check the name" in msg


def test_empty_file(tmp_path):
    p = tmp_path / "empty.ply"
    p.write_bytes(b"")
    _refused(p, "the file is empty")


def test_unknown_extension(tmp_path):
    p = tmp_path / "model.fbx"
    p.write_text("whatever")
    msg = _refused(p, "cannot read a mesh with '.fbx'")
    assert ".obj, .ply, .stl, .off" in msg


@pytest.mark.parametrize("kind", ["truncated_ply", "garbage_off", "binary_junk_stl"])
def test_corrupt_content(tmp_path, ball, kind):
    if kind == "truncated_ply":
        good = _write(tmp_path, "good.ply", *ball).read_bytes()
        p = tmp_path / "cut.ply"
        p.write_bytes(good[: len(good) // 2])
        _refused(p, "PLY content cannot be read")
    elif kind == "garbage_off":
        p = tmp_path / "bad.off"
        p.write_text("OFF\nthree vertices, I promise\n")
        _refused(p, "OFF content cannot be read")
    else:
        p = tmp_path / "junk.stl"
        p.write_bytes(bytes(np.random.default_rng(1).integers(0, 255, 500, dtype=np.uint8)))
        _refused(p, "neither ASCII STL")


def test_nan_coordinates(tmp_path):
    p = tmp_path / "nan.obj"
    p.write_text("v 0 0 0\nv 1 0 0\nv nan 1 0\nv 0 0 inf\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n")
    msg = _refused(p, "2 of its 4 vertices have NaN or infinite coordinates", repair=True)
    assert "re-export" in msg


def test_no_faces(tmp_path):
    p = tmp_path / "points.ply"
    p.write_text("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                 "property float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n")
    _refused(p, "it has 3 vertices but no triangles")


def test_degenerate_repeated_vertex_is_repaired(tmp_path, ball):
    v, f = ball
    f2 = np.concatenate([f, [[0, 0, 5]]])
    p = _write(tmp_path, "rep.obj", v, f2)
    _refused(p, "1 of its 321 triangles are degenerate")
    v3, f3, report = load_checked(p, repair=True)
    assert "dropped 1 triangles that repeat a vertex" in report.repairs
    np.testing.assert_array_equal(f3, f)


def test_degenerate_collinear_is_refused(tmp_path, ball):
    v, f = ball
    v = v.copy()
    a, b, c = f[0]
    v[c] = (v[a] + v[b]) / 2                  # a flat triangle with three distinct corners
    p = _write(tmp_path, "flat.ply", v, f)
    msg = _refused(p, "triangles are degenerate", repair=True)
    assert "mesh editor" in msg


def test_coincident_vertices_merge(tmp_path, ball):
    # An STL-like OBJ: every triangle has its own corners, so it looks like 320 loose triangles.
    v, f = ball
    soup_v, soup_f = v[f].reshape(-1, 3), np.arange(3 * len(f)).reshape(-1, 3)
    p = _write(tmp_path, "soup.obj", soup_v, soup_f)
    assert "holes" in _kinds(*load_mesh(p))
    _refused(p, "hole(s)")
    v2, f2, report = load_checked(p, repair=True)
    assert report.repairs[0] == f"merged {3 * len(f) - len(v)} duplicate vertices"
    assert f2.shape == f.shape and closed_manifold_problems(v2, f2) == []


def test_non_manifold_edge(tmp_path):
    # Two closed tetrahedra sharing the edge 0-1: four triangles on one edge.
    v = np.array([[0, 0, 0], [1, 0, 0], [0.5, 1, 0], [0.5, 0.5, 1],
                  [0.5, -1, 0], [0.5, -0.5, -1]], float)
    t1 = [[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]]
    t2 = [[0, 1, 4], [0, 4, 5], [1, 5, 4], [0, 5, 1]]
    p = _write(tmp_path, "bowtie.obj", v, np.array(t1 + t2))
    msg = _refused(p, "1 of its edges are shared by more than two triangles (non-manifold)", repair=True)
    assert "volume is undefined" in msg and "cannot be repaired automatically" in msg


def test_a_duplicated_triangle_is_called_repairable_and_repair_fixes_it(tmp_path, ball):
    """Regression: a repeated copy of a triangle was reported as a non-manifold edge that
    "cannot be repaired automatically", although the safe repairs drop it."""
    v, f = ball
    p = _write(tmp_path, "twice.ply", v, np.vstack([f, f[:1]]))
    msg = _refused(p, "1 of its triangles repeat another triangle's three vertices")
    assert "the safe repairs can drop the copies" in msg and "non-manifold" not in msg
    v2, f2, report = load_checked(p, repair=True)
    assert "dropped 1 repeated copies of triangles" in report.repairs and closed_manifold_problems(v2, f2) == []


def test_holes_small_filled_large_refused(tmp_path, ball):
    v, f = ball
    # Remove the fan of triangles around vertex 0: a hole of 5 edges, and one more triangle far away.
    around = np.any(f == 0, axis=1)
    far = int(np.argmax(~np.any(np.isin(f, np.unique(f[around])), axis=1)))
    keep = ~around
    keep[far] = False
    p = _write(tmp_path, "holey.stl", v, f[keep])
    msg = _refused(p, "it has 2 hole(s)", role="target")
    assert "volume is undefined" in msg and "the safe repairs can fill holes" in msg
    v2, f2, report = load_checked(p, repair=True)
    assert any(r.startswith("filled 2 hole(s) of 3-5 edges, adding ") for r in report.repairs), report.repairs
    assert closed_manifold_problems(v2, f2) == []
    assert signed_volume(v2, f2) == pytest.approx(signed_volume(v, f), rel=0.02)
    # A hole of more than max_hole_edges is not filled.
    cap = v[f][:, :, 2].mean(axis=1) > 0.2
    p = _write(tmp_path, "open_bowl.ply", v, f[~cap])
    msg = _refused(p, "it has 1 hole(s)", repair=True, max_hole_edges=8, role="tool")
    assert "signed distance" in msg and "left after the safe repairs" in msg


def test_several_components_is_a_warning(tmp_path, ball):
    v, f = ball
    two_v = np.concatenate([v, v + [3.0, 0, 0]])
    two_f = np.concatenate([f, f + len(v)])
    p = _write(tmp_path, "pair.ply", two_v, two_f)
    v2, f2, report = load_checked(p)
    assert report.warnings == ["pair.ply: it has 2 separate parts; every part is used; "
                               "delete stray parts in a mesh editor if they are unwanted"]
    assert report.volume == pytest.approx(2 * signed_volume(v, f))


def test_inconsistent_orientation(tmp_path, ball):
    v, f = ball
    f2 = f.copy()
    f2[[3, 40, 41]] = f2[[3, 40, 41]][:, ::-1]
    p = _write(tmp_path, "mixed.obj", v, f2)
    _refused(p, "its orientation is inconsistent")
    v3, f3, report = load_checked(p, repair=True)
    assert report.repairs == ["flipped 3 triangles to make the winding consistent"]
    np.testing.assert_array_equal(np.sort(f3, axis=1), np.sort(f, axis=1))
    assert closed_manifold_problems(v3, f3) == []


def test_inverted(tmp_path, ball):
    v, f = ball
    p = _write(tmp_path, "inside_out.ply", v, f[:, ::-1])
    msg = _refused(p, "it is inside out (signed volume -")
    assert "must face outwards" in msg
    v2, f2, report = load_checked(p, repair=True)
    assert report.repairs == ["reversed all 320 triangles (the mesh was inside out)"]
    assert report.volume == pytest.approx(signed_volume(v, f))


def test_cavity_kept_and_inverted_part_fixed(tmp_path, ball):
    v, f = ball
    # A hollow ball (inner shell reversed: a cavity) plus a separate inside-out ball.
    vv = np.concatenate([v, 0.5 * v, v + [4.0, 0, 0]])
    ff = np.concatenate([f, f[:, ::-1] + len(v), f[:, ::-1] + 2 * len(v)])
    p = _write(tmp_path, "hollow.obj", vv, ff)
    v2, f2, report = load_checked(p, repair=True)
    assert any("as a cavity" in r for r in report.repairs)
    assert any(r.startswith("reversed the 320 triangles of part 3") for r in report.repairs)
    vol = signed_volume(v, f)
    assert report.volume == pytest.approx(vol * (2 - 0.125))


def test_bad_arguments():
    with pytest.raises(ValueError, match="role must be one of"):
        load_checked("x.obj", role="brush")
    with pytest.raises(ValueError, match=r"shape \(m, 3\), got \(2, 4\)"):
        diagnose(np.zeros((3, 3)), np.zeros((2, 4), int))
    with pytest.raises(TypeError, match="integer vertex indices"):
        diagnose(np.zeros((3, 3)), np.zeros((1, 3)))


@pytest.mark.parametrize("scale", [1e-200, 1e200])
def test_a_clean_mesh_at_any_scale_has_no_problems(ball, scale):
    """Regression: at 1e200 a clean ball had 72 zero-area triangles and volume nan; at 1e-200
    the whole mesh was zero-area and inside out."""
    v, f = ball
    assert diagnose(v * scale, f) == []
    assert diagnose(v * scale + 1e3 * scale, f) == []
