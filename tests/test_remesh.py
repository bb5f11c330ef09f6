"""Tests of curlsculpt.core.geometry.remesh: longest-edge splitting and short-edge collapse."""
from __future__ import annotations

import numpy as np
import pytest
import trimesh

from curlsculpt.core.geometry.mesh import MeshError, closed_manifold_problems, face_areas, min_angles_deg, signed_volume
from curlsculpt.core.geometry.remesh import collapse_short_edges, split_long_edges
from curlsculpt.core.geometry.shapes import earth_slab

N = 30                      # top grid squares per side: ~2,400 triangles, fast
SIZE = 2.0
H = SIZE / N                # top grid spacing


# --------------------------------------------------------------------------
# Helpers
# --------------------------------------------------------------------------

def _edges(faces):
    """(k, 2) sorted unique undirected edges."""
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    return np.unique(np.sort(e, axis=1), axis=0)


def _assert_closed_oriented(vertices, faces):
    """Every edge in exactly two faces, each directed edge once, watertight, outward."""
    assert closed_manifold_problems(vertices, faces) == []
    directed = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    assert np.unique(directed, axis=0).shape[0] == directed.shape[0]
    _, counts = np.unique(np.sort(directed, axis=1), axis=0, return_counts=True)
    assert (counts == 2).all()
    tm = trimesh.Trimesh(vertices, faces, process=False)
    assert tm.is_watertight and tm.is_winding_consistent
    assert signed_volume(vertices, faces) > 0


def _top(rest):
    return np.abs(rest[:, 2]) < 1e-12


def _bump(rest, height=0.3, sigma=0.15):
    """Current positions: the top pushed up by a smooth Gaussian bump."""
    cur = rest.copy()
    r2 = rest[:, 0] ** 2 + rest[:, 1] ** 2
    cur[:, 2] += height * np.exp(-r2 / (2 * sigma ** 2)) * _top(rest)
    return cur


def _stretch(rest, factor=2.5, width=0.4):
    """Current positions: x stretched by up to ``factor`` around x = 0 (smooth map)."""
    cur = rest.copy()
    x = rest[:, 0]
    # x -> x + (factor - 1) * width * erf-like ramp: derivative 1 + (f-1) exp(-(x/w)^2)
    from scipy.special import erf
    cur[:, 0] = x + (factor - 1) * width * np.sqrt(np.pi) / 2 * erf(x / width)
    return cur


def _stretch_limit(ratio=1.3, size=1.2 * H):
    """Engine-like limit: a stretch ratio of the rest length, floored by a detail size."""
    def limit(p0, p1, r0, r1):
        return np.maximum(ratio * np.linalg.norm(r1 - r0, axis=1), size)
    return limit


@pytest.fixture(scope="module")
def slab():
    v, f = earth_slab(n=N, size=SIZE, thickness=0.5)
    return v, f


# --------------------------------------------------------------------------
# Splitting
# --------------------------------------------------------------------------

DEFORMS = {"flat": lambda r: r.copy(), "bump": _bump, "stretch": _stretch}


@pytest.mark.parametrize("deform", sorted(DEFORMS))
def test_split_keeps_closed_manifold_volume_angles(slab, deform):
    rest, faces = slab
    cur = DEFORMS[deform](rest)
    limit = _stretch_limit() if deform != "flat" else (lambda p0, p1, r0, r1: np.full(len(p0), 0.8 * H))
    res = split_long_edges(cur, faces, rest, limit, max_passes=20)
    n = rest.shape[0]
    assert res.n_splits > 0 and res.converged
    _assert_closed_oriented(res.vertices, res.faces)
    # Midpoint splits keep every face's plane: the polyhedron, so its volume.
    v0 = signed_volume(cur, faces)
    assert abs(signed_volume(res.vertices, res.faces) - v0) <= 1e-12 * abs(v0)
    # Every edge (all are active here) is within its limit.
    e = _edges(res.faces)
    p, r = res.vertices, res.rest
    lengths = np.linalg.norm(p[e[:, 1]] - p[e[:, 0]], axis=1)
    assert (lengths <= limit(p[e[:, 0]], p[e[:, 1]], r[e[:, 0]], r[e[:, 1]])).all()
    # Longest-edge bisection (Rosenberg-Stenger 1975): every angle stays at
    # least half the smallest angle of the input.
    assert min_angles_deg(res.vertices, res.faces).min() >= 0.5 * min_angles_deg(cur, faces).min()
    # Old vertices keep their index and positions; new ones are appended.
    np.testing.assert_array_equal(res.vertices[:n], cur)
    np.testing.assert_array_equal(res.rest[:n], rest)
    np.testing.assert_array_equal(res.new_vertices, np.arange(n, res.vertices.shape[0]))
    assert res.parents.shape == (res.n_splits, 2) and res.n_splits == res.new_vertices.size
    # A parent is created before its child.
    assert (res.parents < res.new_vertices[:, None]).all()
    pa, pb = res.parents[:, 0], res.parents[:, 1]
    np.testing.assert_allclose(res.rest[res.new_vertices], 0.5 * (res.rest[pa] + res.rest[pb]), rtol=0, atol=0)
    np.testing.assert_allclose(res.vertices[res.new_vertices], 0.5 * (res.vertices[pa] + res.vertices[pb]),
                               rtol=0, atol=0)


def test_split_inputs_untouched_and_noop(slab):
    rest, faces = slab
    cur = _bump(rest)
    copies = cur.copy(), faces.copy(), rest.copy()
    res = split_long_edges(cur, faces, rest, _stretch_limit())
    assert res.n_splits > 0
    for a, b in zip((cur, faces, rest), copies):
        np.testing.assert_array_equal(a, b)
    none = split_long_edges(cur, faces, rest, np.inf)
    assert none.n_splits == 0 and none.converged and none.n_passes == 0
    assert none.parents.shape == (0, 2) and none.new_vertices.size == 0
    np.testing.assert_array_equal(none.faces, faces)


def test_split_respects_active_region(slab):
    rest, faces = slab
    cur = rest.copy()
    active = (np.linalg.norm(rest[:, :2], axis=1) < 0.3) & _top(rest)

    def limit(p0, p1, r0, r1):
        # Finer size inside the "tool band" (r < 0.3), loose outside it.
        inside = np.linalg.norm(0.5 * (r0 + r1)[:, :2], axis=1) < 0.3
        return np.where(inside, 0.8 * H, 2.0 * H)

    res = split_long_edges(cur, faces, rest, limit, active=active, max_passes=20)
    assert res.converged and res.n_splits > 0
    _assert_closed_oriented(res.vertices, res.faces)
    act = np.concatenate([active, np.ones(res.new_vertices.size, dtype=bool)])
    e = _edges(res.faces)
    p, r = res.vertices, res.rest
    lengths = np.linalg.norm(p[e[:, 1]] - p[e[:, 0]], axis=1)
    touched = act[e[:, 0]] | act[e[:, 1]]
    assert (lengths[touched] <= limit(p[e[:, 0]], p[e[:, 1]], r[e[:, 0]], r[e[:, 1]])[touched]).all()
    # Far from the region nothing changes: the conforming closure stays local.
    far = np.linalg.norm(rest[:, :2], axis=1) > 0.6
    far_faces = faces[far[faces].all(axis=1)]
    kept = {tuple(f) for f in res.faces.tolist()}
    assert all(tuple(f) in kept for f in far_faces.tolist())


def test_split_max_passes_reports_unconverged(slab):
    rest, faces = slab
    cur = _stretch(rest, factor=4.0)
    res = split_long_edges(cur, faces, rest, _stretch_limit(size=0.3 * H), max_passes=1)
    assert res.n_passes == 1 and not res.converged
    _assert_closed_oriented(res.vertices, res.faces)


def test_split_repeated_calls_converge(slab):
    """The engine calls once a frame: later calls finish what max_passes left."""
    rest, faces = slab
    cur = _bump(rest, height=0.5)
    limit = _stretch_limit()
    v, f, r = cur, faces, rest
    for _ in range(10):
        res = split_long_edges(v, f, r, limit, max_passes=2)
        v, f, r = res.vertices, res.faces, res.rest
        if res.converged:
            break
    assert res.converged
    _assert_closed_oriented(v, f)
    assert abs(signed_volume(v, f) - signed_volume(cur, faces)) <= 1e-12 * signed_volume(cur, faces)


# --------------------------------------------------------------------------
# Collapsing
# --------------------------------------------------------------------------

def _squeeze(rest, amount=0.6, sigma=0.15, height=0.1):
    """Current positions: top compressed towards the axis (edges get short) and bumped."""
    cur = rest.copy()
    r2 = rest[:, 0] ** 2 + rest[:, 1] ** 2
    g = np.exp(-r2 / (2 * sigma ** 2)) * _top(rest)
    cur[:, :2] *= (1 - amount * g)[:, None]
    cur[:, 2] += height * g
    return cur


def _top_normals_up(vertices, faces, rest):
    """Top-face normals all point up: the deformed top is a height field."""
    top = _top(rest)[faces].all(axis=1)
    p = vertices[faces[top]]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    return bool((n[:, 2] > 0).all())


def test_collapse_keeps_closed_manifold_and_normals(slab):
    rest, faces = slab
    cur = _squeeze(rest)
    assert _top_normals_up(cur, faces, rest)
    res = collapse_short_edges(cur, faces, rest, 0.8 * H)
    n, m = rest.shape[0], faces.shape[0]
    assert res.n_collapses >= 10
    assert res.vertices.shape[0] == n - res.n_collapses
    assert res.faces.shape[0] == m - 2 * res.n_collapses
    _assert_closed_oriented(res.vertices, res.faces)
    assert _top_normals_up(res.vertices, res.faces, res.rest)
    # No degenerate triangle.
    assert face_areas(res.vertices, res.faces).min() > 1e-6 * H * H
    assert min_angles_deg(res.vertices, res.faces).min() > 1.0
    # old_to_new: survivors not merged keep their positions.
    alive = res.old_to_new >= 0
    assert alive.sum() == res.vertices.shape[0]
    np.testing.assert_array_equal(np.sort(res.old_to_new[alive]), np.arange(res.vertices.shape[0]))
    plain = np.ones(res.vertices.shape[0], dtype=bool)
    plain[res.merged_vertices] = False
    old_plain = np.flatnonzero(alive)[plain[res.old_to_new[alive]]]
    np.testing.assert_array_equal(res.vertices[res.old_to_new[old_plain]], cur[old_plain])
    np.testing.assert_array_equal(res.rest[res.old_to_new[old_plain]], rest[old_plain])
    assert res.merged_vertices.size <= res.n_collapses
    # Volume: each collapse on the curved bump cuts or adds a sliver (the
    # midpoint of a convex arc lies inside).  Measured here: 14 collapses,
    # -7.5e-5 relative (about -5e-6 each); bound it at 2e-4.
    v0 = signed_volume(cur, faces)
    assert abs(signed_volume(res.vertices, res.faces) - v0) <= 2e-4 * v0


def test_collapse_flat_region_keeps_volume_exactly_and_respects_active(slab):
    rest, faces = slab
    cur = _squeeze(rest, height=0.0)      # compressed inside the plane z = 0
    active = np.linalg.norm(rest[:, :2], axis=1) < 0.25
    res = collapse_short_edges(cur, faces, rest, 0.6 * H, active=active)
    assert res.n_collapses > 0
    _assert_closed_oriented(res.vertices, res.faces)
    # Merging coplanar neighbours in the plane keeps the polyhedron's volume.
    v0 = signed_volume(cur, faces)
    assert abs(signed_volume(res.vertices, res.faces) - v0) <= 1e-12 * v0
    # Inactive vertices survive, unmoved.
    idx = np.flatnonzero(~active)
    assert (res.old_to_new[idx] >= 0).all()
    np.testing.assert_array_equal(res.vertices[res.old_to_new[idx]], cur[idx])


def test_collapse_max_new_length(slab):
    rest, faces = slab
    cur = _squeeze(rest)
    cap = 1.1 * H
    res = collapse_short_edges(cur, faces, rest, 0.6 * H, max_new_length=cap)
    assert res.n_collapses > 0
    _assert_closed_oriented(res.vertices, res.faces)
    e = _edges(res.faces)
    at_merged = np.isin(e, res.merged_vertices).any(axis=1)
    lengths = np.linalg.norm(res.vertices[e[:, 1]] - res.vertices[e[:, 0]], axis=1)
    assert (lengths[at_merged] <= cap).all()


def test_collapse_nothing_short(slab):
    rest, faces = slab
    res = collapse_short_edges(rest, faces, rest, 0.1 * H)
    assert res.n_collapses == 0 and res.merged_vertices.size == 0
    np.testing.assert_array_equal(res.faces, faces)
    np.testing.assert_array_equal(res.old_to_new, np.arange(rest.shape[0]))


def test_collapse_tetrahedron_is_refused():
    """Collapsing any edge of a tetrahedron would break the manifold: refused."""
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
    f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    res = collapse_short_edges(v, f, v, 10.0)
    assert res.n_collapses == 0


def test_split_then_collapse_round_trip(slab):
    rest, faces = slab
    cur = _stretch(rest, factor=3.0)
    s = split_long_edges(cur, faces, rest, _stretch_limit(), max_passes=20)
    # Relax back to rest: the new vertices' rest positions are exact there.
    c = collapse_short_edges(s.rest, s.faces, s.rest, 0.55 * H, max_new_length=1.5 * H)
    assert c.n_collapses > 0
    _assert_closed_oriented(c.vertices, c.faces)


# --------------------------------------------------------------------------
# Bad input
# --------------------------------------------------------------------------

@pytest.mark.parametrize("func,extra", [(split_long_edges, (1.0,)), (collapse_short_edges, (0.1,))])
def test_bad_input(slab, func, extra):
    rest, faces = slab
    with pytest.raises(ValueError, match=r"shape \(n, 3\)"):
        func(rest[:, :2], faces, rest, *extra)
    bad = rest.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        func(bad, faces, rest, *extra)
    with pytest.raises(ValueError, match="NaN"):
        func(rest, faces, bad, *extra)
    with pytest.raises(ValueError, match="rest must have the same shape"):
        func(rest, faces, rest[:-1], *extra)
    with pytest.raises(ValueError, match="faces must have shape"):
        func(rest, faces[:, :2], rest, *extra)
    with pytest.raises(ValueError, match="index vertices"):
        func(rest, faces + rest.shape[0], rest, *extra)
    with pytest.raises(ValueError, match="active must have shape"):
        func(rest, faces, rest, *extra, active=np.ones(3, dtype=bool))
    with pytest.raises(TypeError, match="boolean"):
        func(rest, faces, rest, *extra, active=np.ones(rest.shape[0]))
    with pytest.raises(ValueError, match="positive"):
        func(rest, faces, rest, -1.0)
    with pytest.raises(ValueError, match="positive"):
        func(rest, faces, rest, float("nan"))


def test_bad_limit_callables(slab):
    rest, faces = slab
    with pytest.raises(ValueError, match="returned shape"):
        split_long_edges(rest, faces, rest, lambda p0, p1, r0, r1: np.ones(3))
    with pytest.raises(ValueError, match="positive lengths"):
        split_long_edges(rest, faces, rest, lambda p0, p1, r0, r1: np.full(len(p0), np.nan))
    with pytest.raises(ValueError, match="positive lengths"):
        collapse_short_edges(rest, faces, rest, lambda p0, p1, r0, r1: np.zeros(len(p0)))
    with pytest.raises(ValueError, match="max_passes"):
        split_long_edges(rest, faces, rest, 1.0, max_passes=-1)
    with pytest.raises(ValueError, match="max_normal_turn_deg"):
        collapse_short_edges(rest, faces, rest, 0.1, max_normal_turn_deg=0)


def test_open_mesh_raises(slab):
    rest, faces = slab
    with pytest.raises(MeshError, match="holes"):
        split_long_edges(rest, faces[1:], rest, 0.5 * H)
