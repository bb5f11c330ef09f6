"""Tests of curlsculpt.core.sculpt.remesher: the per-frame remesher and its split."""
from __future__ import annotations

import numpy as np
import pytest
import trimesh

from curlsculpt.core.geometry.mesh import closed_manifold_problems, min_angles_deg, signed_volume
from curlsculpt.core.geometry.shapes import earth_slab
from curlsculpt.core.sculpt.remesher import split_longer_than

N = 30                      # top grid squares per side: ~2,400 triangles, fast
SIZE = 2.0
H = SIZE / N                # top grid spacing


def _edges(faces):
    """(k, 2) sorted unique undirected edges."""
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    return np.unique(np.sort(e, axis=1), axis=0)


def _assert_closed_oriented(vertices, faces):
    """Every edge in exactly two faces, each directed edge once, watertight, outward."""
    assert closed_manifold_problems(vertices, faces) == []
    directed = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    assert np.unique(directed, axis=0).shape[0] == directed.shape[0]
    tm = trimesh.Trimesh(vertices, faces, process=False)
    assert tm.is_watertight and tm.is_winding_consistent
    assert signed_volume(vertices, faces) > 0


def _bump(rest, height=0.3, sigma=0.15):
    """The slab's top pushed up by a smooth Gaussian bump."""
    cur = rest.copy()
    r2 = rest[:, 0] ** 2 + rest[:, 1] ** 2
    cur[:, 2] += height * np.exp(-r2 / (2 * sigma ** 2)) * (np.abs(rest[:, 2]) < 1e-12)
    return cur


@pytest.fixture(scope="module")
def slab():
    return earth_slab(n=N, size=SIZE, thickness=0.5)


@pytest.mark.parametrize("bumped", [False, True], ids=["flat", "bump"])
def test_split_longer_than_keeps_closed_manifold_volume_angles(slab, bumped):
    rest, faces = slab
    cur = _bump(rest) if bumped else rest.copy()
    copies = cur.copy(), faces.copy()
    length = 0.8 * H
    v, f = split_longer_than(cur, faces, length)
    n = len(cur)
    assert len(v) > n
    _assert_closed_oriented(v, f)
    # Midpoint splits keep every face's plane: the polyhedron, so its volume.
    v0 = signed_volume(cur, faces)
    assert abs(signed_volume(v, f) - v0) <= 1e-12 * abs(v0)
    e = _edges(f)
    assert (np.linalg.norm(v[e[:, 1]] - v[e[:, 0]], axis=1) <= length).all()
    # Longest-edge bisection (Rosenberg-Stenger 1975): every angle stays at
    # least half the smallest angle of the input.
    assert min_angles_deg(v, f).min() >= 0.5 * min_angles_deg(cur, faces).min()
    # Old vertices keep their index and positions; the inputs are untouched.
    np.testing.assert_array_equal(v[:n], cur)
    for a, b in zip((cur, faces), copies):
        np.testing.assert_array_equal(a, b)


def test_split_longer_than_a_long_length_changes_nothing(slab):
    rest, faces = slab
    v, f = split_longer_than(rest, faces, 10 * SIZE)
    np.testing.assert_array_equal(v, rest)
    np.testing.assert_array_equal(f, faces)


@pytest.mark.parametrize("length", [0.0, -1.0, np.inf, np.nan, "1"])
def test_split_longer_than_refuses_a_bad_length(slab, length):
    rest, faces = slab
    with pytest.raises(ValueError, match="length must be a positive number"):
        split_longer_than(rest, faces, length)
