"""curlsculpt.core.geometry.crossings: find_crossings against igl.predicates.find_self_intersections."""

import threading
import time
import zlib

import igl.predicates
import numpy as np
import pytest
import trimesh

from curlsculpt.core.geometry import _crossing_kernels as _k
from curlsculpt.core.geometry import crossings as itg
from curlsculpt.core.geometry.mesh import self_intersections


def _reference(V, F):
    """libigl's pairs, sorted and unique (``mesh.self_intersections``)."""
    if len(F) == 0:
        return np.empty((0, 2), dtype=np.int64)
    pairs = np.sort(self_intersections(np.asarray(V, dtype=np.float64), np.asarray(F, dtype=np.int64)), axis=1)
    return np.unique(pairs, axis=0).reshape(-1, 2)


# --------------------------------------------------------------------------
# Meshes
# --------------------------------------------------------------------------


def icosphere(subdivisions):
    """Unit icosphere, outward oriented: V (n, 3) float64, F (m, 3) int64."""
    m = trimesh.creation.icosphere(subdivisions=subdivisions)
    return np.array(m.vertices, dtype=np.float64), np.array(m.faces,
                                                            dtype=np.int64)


def cube_mesh(n, sphere=False):
    """Box [-1, 1]^3 with each side split into n x n quads (12 n^2 faces).

    With ``sphere`` the vertices are pushed onto the unit sphere.  Outward
    oriented, closed.

    Returns
    -------
    V : (6 n^2 + 2, 3) float64
    F : (12 n^2, 3) int64
    """
    t = np.linspace(-1.0, 1.0, n + 1)
    u, v = np.meshgrid(t, t, indexing="ij")
    u, v = u.ravel(), v.ravel()
    one = np.ones_like(u)
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a = idx[:-1, :-1].ravel()
    b = idx[1:, :-1].ravel()
    c = idx[1:, 1:].ravel()
    d = idx[:-1, 1:].ravel()
    tri = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    verts = []
    faces = []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            p = np.empty((len(u), 3))
            p[:, axis] = sign * one
            p[:, (axis + 1) % 3] = u
            p[:, (axis + 2) % 3] = v
            f = tri if sign > 0 else tri[:, ::-1]
            faces.append(f + sum(len(x) for x in verts))
            verts.append(p)
    V = np.concatenate(verts)
    F = np.concatenate(faces)
    # merge the copies of the vertices on the cube's edges (bit-identical)
    V, inv = np.unique(V, axis=0, return_inverse=True)
    F = inv.reshape(-1)[F]
    if sphere:
        V = V / np.linalg.norm(V, axis=1, keepdims=True)
    return V.astype(np.float64), F.astype(np.int64)


def mean_edge(V, F):
    e = V[F] - V[np.roll(F, 1, axis=1)]
    return float(np.linalg.norm(e, axis=2).mean())


def jitter(V, F, frac, seed):
    rng = np.random.default_rng(seed)
    return V + rng.uniform(-1.0, 1.0, V.shape) * frac * mean_edge(V, F)


def push_through(V, depth=1.8, axis=0, cap=0.6):
    """Push the cap ``V[:, axis] > cap`` through the opposite side."""
    V = V.copy()
    sel = V[:, axis] > cap
    V[sel, axis] -= depth
    return V


def dent_fold(V, center, radius, depth, spread):
    """Push a disc around ``center`` inward and stretch it sideways past its
    rim, so the surface folds over itself."""
    V = V.copy()
    n = center / np.linalg.norm(center)
    w = np.clip(1.0 - np.linalg.norm(V - center, axis=1) / radius, 0.0, 1.0)
    rel = V - center
    tangential = rel - (rel @ n)[:, None] * n
    return V - (depth * w)[:, None] * n + (spread * w)[:, None] * tangential


def patch_faces(V, F, center_vertex, count):
    """The ``count`` faces whose centroids are nearest a vertex."""
    cen = V[F].mean(axis=1)
    d = np.linalg.norm(cen - V[center_vertex], axis=1)
    return np.argsort(d, kind="stable")[:count].astype(np.int64)


def igl_pairs(V, F):
    return _reference(V, F)


def involving(pairs, query):
    mask = np.isin(pairs[:, 0], query) | np.isin(pairs[:, 1], query)
    return pairs[mask]


def assert_same(ours, ref):
    ours = np.asarray(ours)
    assert ours.dtype == np.int64 and ours.ndim == 2 and ours.shape[1] == 2
    a = set(map(tuple, ours.tolist()))
    b = set(map(tuple, ref.tolist()))
    assert len(a) == len(ours), "repeated pairs"
    assert np.all(ours[:, 0] < ours[:, 1])
    assert np.array_equal(ours, np.unique(ours, axis=0)), "not sorted"
    assert a == b, (f"only ours: {sorted(a - b)[:10]}, "
                    f"only igl: {sorted(b - a)[:10]}")


# --------------------------------------------------------------------------
# Predicates
# --------------------------------------------------------------------------


def _near_degenerate_points(rng, n, scale=1.0, offset=0.0):
    """Quadruples with d (almost) in the plane of a, b, c: signs decided by
    rounding, so the filter fails and the exact path runs."""
    a, b, c = (rng.normal(size=(n, 3)) * scale + offset for _ in range(3))
    s, t = rng.uniform(size=(2, n, 1))
    d = a + s * (b - a) + t * (c - a)
    # some exactly coplanar quadruples on a coarse lattice
    k = n // 4
    lat = rng.integers(-8, 8, size=(4, k, 3)).astype(float) * 0.125
    lat[3] = lat[0] + (lat[1] - lat[0]) * 0.5 + (lat[2] - lat[0]) * 0.25
    a[:k], b[:k], c[:k], d[:k] = lat
    return a, b, c, d


@pytest.mark.parametrize("scale,offset", [(1.0, 0.0), (1e-3, 1.0),
                                          (10.0, 1e3)])
def test_orient3d_matches_igl(scale, offset):
    rng = np.random.default_rng(1)
    a, b, c, d = _near_degenerate_points(rng, 4000, scale, offset)
    ours = np.array([_k.orient3d(tuple(a[i]), tuple(b[i]), tuple(c[i]),
                                  tuple(d[i])) for i in range(len(a))])
    ref = np.array([int(igl.predicates.orient3d(a[i], b[i], c[i], d[i]).value)
                    for i in range(len(a))])
    assert np.array_equal(ours, ref)
    assert (ref == 0).sum() > 0 and (ref != 0).sum() > 0


def test_orient2d_matches_igl():
    rng = np.random.default_rng(2)
    n = 4000
    a, b = rng.normal(size=(2, n, 2))
    c = a + rng.uniform(size=(n, 1)) * (b - a)
    lat = rng.integers(-8, 8, size=(2, n // 4, 2)) * 0.25
    a[: n // 4], b[: n // 4] = lat
    c[: n // 4] = 0.5 * (lat[0] + lat[1])
    ours = np.array([_k.orient2d(tuple(a[i]), tuple(b[i]), tuple(c[i]))
                     for i in range(n)])
    ref = np.array([int(igl.predicates.orient2d(a[i], b[i], c[i]).value)
                    for i in range(n)])
    assert np.array_equal(ours, ref)
    assert (ref == 0).sum() > 0 and (ref != 0).sum() > 0


def test_tri_tri_matches_igl_on_random_and_touching_pairs():
    rng = np.random.default_rng(3)
    for trial in range(3000):
        T = rng.integers(-3, 4, size=(6, 3)).astype(float) * 0.5
        if trial % 3 == 0:  # coplanar pairs
            T[:, 2] = 0.0
        elif trial % 3 == 1:  # a vertex of one on the other
            T[3] = (T[0] + T[1] + T[2]) / 3.0 if trial % 2 else \
                0.5 * (T[0] + T[1])
        ref, _ = igl.predicates.triangle_triangle_intersect(*T)
        ours = _k.tri_tri_intersect(*map(tuple, T))
        assert ours == ref, T


# --------------------------------------------------------------------------
# Global check
# --------------------------------------------------------------------------


def _mesh_cases():
    cases = []
    V, F = icosphere(3)
    for frac, seed in [(0.05, 0), (0.5, 1), (0.7, 2), (1.0, 3)]:
        cases.append((f"ico3-jitter{frac}", jitter(V, F, frac, seed), F))
    V, F = icosphere(4)
    cases.append(("ico4-jitter0.5", jitter(V, F, 0.5, 4), F))
    cases.append(("ico4-pushed", push_through(V), F))
    cases.append(("ico4-pushed-jitter", jitter(push_through(V), F, 0.2, 5),
                  F))
    cases.append(("ico4-dent", dent_fold(V, V[7], 0.5, 0.3, 2.0), F))
    Vb, Fb = cube_mesh(20)
    cases.append(("box-jitter0.7", jitter(Vb, Fb, 0.7, 6), Fb))
    cases.append(("box-jitter0.05", jitter(Vb, Fb, 0.05, 7), Fb))
    cases.append(("box-pushed", push_through(Vb, depth=1.9, cap=0.5), Fb))
    cases.append(("box-pushed-far", push_through(Vb, depth=2.0, cap=0.95),
                  Fb))  # a flat side moved exactly onto the opposite one
    Vs, Fs = cube_mesh(24, sphere=True)
    cases.append(("cubesphere-offset",
                  jitter(Vs, Fs, 0.5, 8) * 10.0 + 1000.0, Fs))
    return cases


MESH_CASES = _mesh_cases()


@pytest.mark.parametrize("parallel", [False, True], ids=["serial", "threads"])
@pytest.mark.parametrize("name,V,F", MESH_CASES,
                         ids=[c[0] for c in MESH_CASES])
def test_global_matches_igl(name, V, F, parallel):
    ref = igl_pairs(V, F)
    ours = itg.find_crossings(V, F, parallel=parallel)
    assert_same(ours, ref)
    if name not in ("ico3-jitter0.05", "box-jitter0.05"):
        assert len(ref) > 0, "case meant to cross"


def test_global_many_seeds():
    V, F = icosphere(2)
    for seed in range(40):
        Vj = jitter(V, F, 0.15 + 0.02 * seed, 100 + seed)
        assert_same(itg.find_crossings(Vj, F), igl_pairs(Vj, F))


@pytest.mark.parametrize("mesh", ["ico", "box", "cubesphere"])
def test_clean_meshes_have_no_crossings(mesh):
    V, F = {"ico": lambda: icosphere(4), "box": lambda: cube_mesh(16),
            "cubesphere": lambda: cube_mesh(16, sphere=True)}[mesh]()
    tm = trimesh.Trimesh(V, F, process=False)
    assert tm.is_watertight and tm.is_winding_consistent and tm.volume > 0
    assert len(igl_pairs(V, F)) == 0
    assert itg.find_crossings(V, F).shape == (0, 2)
    q = patch_faces(V, F, 0, 200)
    assert itg.find_crossings(V, F, query=q).shape == (0, 2)


# --------------------------------------------------------------------------
# Local check
# --------------------------------------------------------------------------


LOCAL_CASES = [c for c in MESH_CASES
               if c[0] in ("ico3-jitter0.7", "ico4-pushed", "ico4-dent",
                           "box-jitter0.7", "box-pushed", "cubesphere-offset")]


@pytest.mark.parametrize("name,V,F", LOCAL_CASES,
                         ids=[c[0] for c in LOCAL_CASES])
def test_local_matches_igl_subset(name, V, F):
    ref = igl_pairs(V, F)
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    hit_nonempty = False
    for trial in range(6):
        count = int(rng.integers(1, 400))
        q = patch_faces(V, F, int(rng.integers(len(V))), count)
        want = involving(ref, q)
        hit_nonempty |= len(want) > 0
        assert_same(itg.find_crossings(V, F, query=q), want)
        # with a candidate set: faces whose boxes meet the query's box
        lo = V[F[q]].min(axis=(0, 1))
        hi = V[F[q]].max(axis=(0, 1))
        flo, fhi = V[F].min(axis=1), V[F].max(axis=1)
        cand = np.nonzero(np.all((flo <= hi) & (fhi >= lo), axis=1))[0]
        assert_same(itg.find_crossings(V, F, query=q, candidates=cand), want)
        assert_same(itg.find_crossings(V, F, query=q, parallel=True), want)
    assert hit_nonempty


@pytest.mark.parametrize("name,V,F", LOCAL_CASES[:3], ids=[c[0] for c in LOCAL_CASES[:3]])
def test_a_check_in_paused_steps_finds_the_same_pairs(name, V, F, monkeypatch):
    """find_crossings(pause=...), the live check's way: the query in parts, the stream in blocks."""
    monkeypatch.setattr(itg, "CROSSING_STEP_QUERY", 37)      # many parts, pairs across parts
    monkeypatch.setattr(itg, "CROSSING_STEP_FACES", 101)
    ref = igl_pairs(V, F)
    pauses = []
    for q in (np.arange(len(F)), patch_faces(V, F, 11, 300)):
        pauses.clear()
        assert_same(itg.find_crossings(V, F, query=q, pause=lambda: pauses.append(1)), involving(ref, q))
        assert len(pauses) >= 3 * -(-len(q) // 37)       # each part: its set-up, its grid, its blocks
    lo, hi = V[F[q]].min(axis=(0, 1)), V[F[q]].max(axis=(0, 1))
    cand = np.nonzero(np.all((V[F].min(axis=1) <= hi) & (V[F].max(axis=1) >= lo), axis=1))[0]
    assert_same(itg.find_crossings(V, F, query=q, candidates=cand, pause=lambda: None), involving(ref, q))
    assert len(ref) > 0


def test_local_query_as_list_with_repeats_and_all_faces():
    V, F = MESH_CASES[2][1], MESH_CASES[2][2]
    ref = igl_pairs(V, F)
    q = [5, 5, 17, 3, 17]
    assert_same(itg.find_crossings(V, F, query=q), involving(ref, np.array(q)))
    assert_same(itg.find_crossings(V, F, query=np.arange(len(F))), ref)
    assert itg.find_crossings(V, F, query=[]).shape == (0, 2)


# --------------------------------------------------------------------------
# Edge cases (small meshes): agreement with igl and the expected answer
# --------------------------------------------------------------------------


EDGE_CASES = {
    # shared edge 0-1, consistent orientation
    "shared-edge-flat": ([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]],
                         [[0, 1, 2], [1, 3, 2]], False),
    "shared-edge-folded-flat": (
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.3, 0.4, 0]],
        [[0, 1, 2], [1, 0, 3]], True),
    "shared-edge-almost-folded-1e-9": (
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.3, 0.4, 1e-9]],
        [[0, 1, 2], [1, 0, 3]], True),  # within libigl's 1e-8 rad
    "shared-edge-almost-folded-1e-7": (
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.3, 0.4, 1e-7]],
        [[0, 1, 2], [1, 0, 3]], False),
    "shared-edge-sharp-fold": (
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.3, 0.4, 0.01]],
        [[0, 1, 2], [1, 0, 3]], False),
    # libigl compares normals only: inconsistent orientation flips the answer
    "shared-edge-flat-inconsistent": (
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]],
        [[0, 1, 2], [1, 2, 3]], True),
    "shared-edge-folded-inconsistent": (
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.3, 0.4, 0]],
        [[0, 1, 2], [0, 1, 3]], False),
    "duplicate-face-reversed": ([[0, 0, 0], [1, 0, 0], [0, 1, 0]],
                                [[0, 1, 2], [0, 2, 1]], True),
    "duplicate-face": ([[0, 0, 0], [1, 0, 0], [0, 1, 0]],
                       [[0, 1, 2], [0, 1, 2]], False),
    # one shared vertex (0)
    "shared-vertex-crossing": (
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.5, 0.5, -1], [0.5, 0.5, 1]],
        [[0, 1, 2], [0, 3, 4]], True),
    "shared-vertex-apart": (
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [-0.2, -0.2, -1], [-0.2, -0.3, 1]],
        [[0, 1, 2], [0, 3, 4]], False),
    "shared-vertex-touch-only-there": (
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 1], [0, -1, 1]],
        [[0, 1, 2], [0, 3, 4]], False),
    "shared-vertex-vertex-on-opposite-edge": (
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.5, 0.5, 0], [0.6, 0.6, 1]],
        [[0, 1, 2], [0, 3, 4]], True),
    "shared-vertex-coplanar-overlap": (
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 0.5, 0], [0.5, 1, 0]],
        [[0, 1, 2], [0, 3, 4]], True),
    "shared-vertex-coplanar-inside": (
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.1, 0.1, 0], [0.2, 0.1, 0]],
        [[0, 1, 2], [0, 3, 4]], True),
    "shared-vertex-coplanar-apart": (
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0.5, 0], [-0.5, -1, 0]],
        [[0, 1, 2], [0, 3, 4]], False),
    # no shared vertex id: closed triangles, exact
    "disjoint-crossing": (
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.2, 0.2, -1], [0.3, 0.2, 1],
         [0.2, 0.3, 1]], [[0, 1, 2], [3, 4, 5]], True),
    "disjoint-apart": (
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.2, 0.2, 0.1], [0.3, 0.2, 1],
         [0.2, 0.3, 1]], [[0, 1, 2], [3, 4, 5]], False),
    "touch-vertex-in-face": (
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.2, 0.2, 0], [0.3, 0.2, 1],
         [0.2, 0.3, 1]], [[0, 1, 2], [3, 4, 5]], True),
    "touch-edge-on-edge": (
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.5, -1, 0], [0.5, 0, 0],
         [0.5, -1, 1]], [[0, 1, 2], [3, 4, 5]], True),
    "near-touch-1ulp-above": (
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.2, 0.2, 1e-17],
         [0.3, 0.2, 1], [0.2, 0.3, 1]], [[0, 1, 2], [3, 4, 5]], False),
    "coplanar-overlap": (
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.1, 0.1, 0], [1.1, 0.1, 0],
         [0.1, 1.1, 0]], [[0, 1, 2], [3, 4, 5]], True),
    "coplanar-touch-vertex-on-edge": (
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.5, 0.5, 0], [1.5, 0.5, 0],
         [0.5, 1.5, 0]], [[0, 1, 2], [3, 4, 5]], True),
    "coplanar-apart": (
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.6, 0.6, 0], [1.5, 0.6, 0],
         [0.6, 1.5, 0]], [[0, 1, 2], [3, 4, 5]], False),
    "coincident-vertex-distinct-ids": (
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 0], [-1, 0, 0],
         [0, -1, 0]], [[0, 1, 2], [3, 4, 5]], True),
}


@pytest.mark.parametrize("name", sorted(EDGE_CASES))
def test_edge_cases(name):
    V, F, expected = EDGE_CASES[name]
    V = np.array(V, dtype=np.float64)
    F = np.array(F, dtype=np.int64)
    ref = igl_pairs(V, F)
    assert (len(ref) == 1) == expected, "igl changed its mind"
    ours = itg.find_crossings(V, F)
    assert_same(ours, ref)
    assert_same(itg.find_crossings(V, F, query=[1]), ref)
    # and rotated / translated copies (other projection axes, other rounding)
    rng = np.random.default_rng(len(name))
    for perm in ([1, 2, 0], [2, 0, 1]):
        Vp = V[:, perm] + rng.integers(-4, 4, 3)
        assert_same(itg.find_crossings(Vp, F), igl_pairs(Vp, F))


def test_folded_flat_pair_inside_a_mesh():
    """Move a vertex so that two neighbours fold exactly flat onto each
    other."""
    V, F = icosphere(3)
    V = V.copy()
    f0 = 0
    # the face across edge (F[f0,0], F[f0,1])
    a, b, c = F[f0]
    g = [i for i in range(len(F)) if i != f0 and a in F[i] and b in F[i]][0]
    d = [x for x in F[g] if x not in (a, b)][0]
    V[d] = V[a] + 0.25 * (V[b] - V[a]) + 0.25 * (V[c] - V[a])
    ref = igl_pairs(V, F)
    assert (min(f0, g), max(f0, g)) in set(map(tuple, ref.tolist()))
    assert_same(itg.find_crossings(V, F), ref)
    assert_same(itg.find_crossings(V, F, query=[g]), involving(ref, [g]))


# --------------------------------------------------------------------------
# Issue 22: one crossing count (find_crossings and libigl, pair for pair)
# --------------------------------------------------------------------------


def _fold_onto(a, b, c, angle, s=0.3, r=0.7):
    """A corner ``d`` for the face (b, a, d) across edge a-b of (a, b, c), folded back over (a, b, c)
    to ``angle`` rad off flat (0: flat onto it), at ``s`` along the edge and ``r`` of c's height."""
    e = (b - a) / np.linalg.norm(b - a)
    u = (c - a) - np.dot(c - a, e) * e
    height = np.linalg.norm(u)
    u /= height
    w = np.cross(e, u)
    return a + s * (b - a) + r * height * (np.cos(angle) * u + np.sin(angle) * w)


@pytest.mark.parametrize("scale", [1e-3, 1e-2, 1.0, 1e2, 1e3])
@pytest.mark.parametrize("angle", [0.0, 1e-10, 1e-6, 1e-3, 1.0, 2.0])
def test_edge_sharing_folded_pair_counts_as_libigl(scale, angle):
    """Regression (issue 22): on a saved mesh find_crossings found 4 pairs where libigl found 2, the
    extra two faces on one edge, [8504, 8506, 2133] and [8506, 8504, 2132], folded onto each other.

    The shared-edge test scaled the edge's unit vector by the square of its largest coordinate
    (o / r * w for Eigen's stableNormalized o / (r * w)), and with it the sine of the fold angle: on
    edges shorter than 1, pairs folded far past libigl's 1e-8 rad counted as crossing (every pair
    folded past 90 degrees at edges of 1e-4), on longer ones pairs folded flat were missed.  A pair
    crosses when folded to within 1e-8 rad of flat, at every scale."""
    rng = np.random.default_rng(int(1e3 * angle) + int(np.log10(scale)) + 7)
    rot, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    a, b, c = np.array([[0.0, 0.0, 0.0], [1.0, 0.1, 0.0], [0.2, 0.9, 0.0]]) @ rot.T
    V = np.array([a, b, c, _fold_onto(a, b, c, angle)]) * scale + 3.0 * scale
    F = np.array([[0, 1, 2], [1, 0, 3]], dtype=np.int64)        # one edge, opposite directions, as reported
    ref = igl_pairs(V, F)
    assert (len(ref) == 1) == (angle < 1e-8), "libigl changed its mind"
    assert_same(itg.find_crossings(V, F), ref)
    assert_same(itg.find_crossings(V, F, query=[1], pause=lambda: None), ref)


def test_edge_sharing_folds_inside_a_mesh_of_short_edges_count_as_libigl():
    """The reported case inside a closed mesh of short edges (about 0.01): one neighbour folded flat
    onto its face (crossing), another folded 1e-6 rad off flat (libigl: not crossing; it used to
    count), and the pairs sharing a vertex around them; the global check, a local one, in paused
    steps and on threads."""
    V, F = icosphere(3)
    V = V * 0.05
    folded = []
    for f0, angle in ((0, 0.0), (200, 1e-6)):
        a, b, c = F[f0]
        g = [i for i in range(len(F)) if i != f0 and a in F[i] and b in F[i]][0]
        d = [x for x in F[g] if x not in (a, b)][0]
        V[d] = _fold_onto(V[a], V[b], V[c], angle, s=0.4, r=0.5)
        folded.append((min(f0, g), max(f0, g)))
    ref = igl_pairs(V, F)
    pairs = set(map(tuple, ref.tolist()))
    assert folded[0] in pairs and folded[1] not in pairs
    assert_same(itg.find_crossings(V, F), ref)
    assert_same(itg.find_crossings(V, F, parallel=True), ref)
    assert_same(itg.find_crossings(V, F, pause=lambda: None), ref)
    q = np.array(sorted(set(folded[0]) | set(folded[1])))
    assert_same(itg.find_crossings(V, F, query=q), involving(ref, q))
    assert_same(itg.find_crossings(V, F, query=q, pause=lambda: None), involving(ref, q))


def _random_mesh(rng, mode):
    """A small closed mesh made to cross itself, at a random scale and offset."""
    V, F = icosphere(1) if rng.random() < 0.6 else cube_mesh(2)
    V = V.copy()
    e = mean_edge(V, F)
    if mode == "noise":
        V += rng.normal(size=V.shape) * e * rng.uniform(0.2, 1.5)
    elif mode == "crumple":
        V *= 1 + 0.5 * np.sin(rng.uniform(2, 9) * V[:, [1]]) * np.cos(rng.uniform(2, 9) * V[:, [2]])
        V += rng.normal(size=V.shape) * e * 0.3
    elif mode == "drag":                               # vertices dragged through the far side
        for v in rng.integers(len(V), size=int(rng.integers(1, 4))):
            V[v] *= 1.0 - rng.uniform(0.5, 2.5)
    elif mode == "fold":                               # neighbours folded back onto faces, flat to 1e-6 rad
        for f0 in rng.integers(len(F), size=int(rng.integers(1, 5))):
            a, b, c = F[f0]
            g = [i for i in np.flatnonzero((F == a).any(1) & (F == b).any(1)) if i != f0][0]
            d = [x for x in F[g] if x not in (a, b)][0]
            V[d] = _fold_onto(V[a], V[b], V[c], rng.choice([0.0, 1e-10, 1e-7, 1e-6, 1e-3]) * rng.choice([-1, 1]),
                              s=rng.uniform(0.1, 0.9), r=rng.uniform(0.2, 1.5))
    elif mode == "lattice":                            # exact coplanar and collinear corners
        V = np.round((V + rng.normal(size=V.shape) * e * 0.7) * 8.0) / 8.0
    elif mode == "flattened":                          # a cap pressed flat onto z = 0, spread in the plane
        sel = V[:, 2] > rng.uniform(-0.5, 0.5)
        V[sel, 2] = 0.0
        V[sel, :2] += rng.normal(size=(int(sel.sum()), 2)) * e * rng.uniform(0.0, 1.5)
    scale = 10.0 ** rng.integers(-4, 4)
    return np.ascontiguousarray(V * scale + rng.choice([0.0, 10.0]) * scale), F


def test_random_crossing_meshes_agree_with_libigl_pair_for_pair():
    """Small closed meshes crumpled, dragged through themselves, folded onto their neighbours,
    snapped to a lattice or pressed flat, at scales 1e-4 to 1e3: find_crossings reports libigl's
    pairs, globally and (every fourth mesh) for a random query, with candidates, in paused steps
    and on threads.  (Before issue 22's fix 51 of these 240 meshes disagreed, all on
    pairs sharing an edge.)"""
    modes = ["noise", "crumple", "drag", "fold", "lattice", "flattened"]
    kinds = np.zeros(3, dtype=np.int64)                # crossing pairs sharing 0, 1, 2 vertices
    for seed in range(240):
        rng = np.random.default_rng(seed)
        V, F = _random_mesh(rng, modes[seed % len(modes)])
        ref = igl_pairs(V, F)
        assert_same(itg.find_crossings(V, F, parallel=False), ref)
        for i, j in ref:
            kinds[min(2, len(set(F[i]) & set(F[j])))] += 1
        if seed % 4 == 0:
            q = np.unique(rng.integers(len(F), size=int(rng.integers(1, len(F)))))
            want = involving(ref, q)
            lo, hi = V[F[q]].min(axis=(0, 1)), V[F[q]].max(axis=(0, 1))
            cand = np.flatnonzero(np.all((V[F].min(axis=1) <= hi) & (V[F].max(axis=1) >= lo), axis=1))
            assert_same(itg.find_crossings(V, F, query=q), want)
            assert_same(itg.find_crossings(V, F, query=q, candidates=cand, pause=lambda: None), want)
            assert_same(itg.find_crossings(V, F, query=q, parallel=True), want)
            assert_same(itg.find_crossings(V, F, pause=lambda: None), ref)
    assert kinds.min() > 20, kinds                     # all three tests were exercised, crossing


# --------------------------------------------------------------------------
# Input checks
# --------------------------------------------------------------------------


def test_input_errors_quote_what_was_received():
    V, F = icosphere(1)
    with pytest.raises(ValueError, match=r"shape \(42, 2\)"):
        itg.find_crossings(V[:, :2], F)
    with pytest.raises(ValueError, match="dtype float64"):
        itg.find_crossings(V, F.astype(float))
    with pytest.raises(ValueError, match=r"ids in \[0, 42\]"):
        F2 = F.copy()
        F2[0, 0] = 42
        itg.find_crossings(V, F2)
    with pytest.raises(ValueError, match="1 vertices with NaN"):
        V2 = V.copy()
        V2[3, 1] = np.nan
        itg.find_crossings(V2, F)
    with pytest.raises(ValueError,
                       match=r"query must hold face ids in \[0, 80\)"):
        itg.find_crossings(V, F, query=[0, 80])
    with pytest.raises(ValueError,
                       match=r"query must be a 1-D.*shape \(1, 2\)"):
        itg.find_crossings(V, F, query=[[0, 1]])
    with pytest.raises(ValueError, match="candidates"):
        itg.find_crossings(V, F, query=[0], candidates=[-1])


def test_empty_mesh():
    assert itg.find_crossings(np.zeros((0, 3)), np.zeros((0, 3), int)).shape \
        == (0, 2)


def test_a_face_covering_more_cells_than_the_query_has_faces_is_tested_directly():
    """A coarse face beside a refined band spans many of the grid's cells; past the
    query's face count it is tested against the query faces directly (bounded cost),
    with the same answer."""
    V1, F1 = icosphere(5)
    V1 = V1 * 1e-2                                   # 20,480 faces with edges of about 4e-4
    big = trimesh.creation.box(extents=(10.0, 10.0, 10.0))
    V2 = np.array(big.vertices) + (5.0, 0.0, 0.0)   # one face plane (x = 0) cuts the sphere
    V = np.concatenate([V1, V2])
    F = np.concatenate([F1, np.array(big.faces) + len(V1)])
    x = V1[F1].mean(axis=1)[:, 0]
    query = np.flatnonzero((np.abs(x) < 4e-4) | (x > 9.5e-3))      # two far-apart strips: a wide, fine region
    got = itg.find_crossings(V, F, query)
    ref = _reference(V, F)
    np.testing.assert_array_equal(got, ref[np.isin(ref, query).any(axis=1)])
    assert np.isin(got, len(F1) + np.arange(len(big.faces))).any()   # the box's faces were found


def test_unique_pair_rows_is_numpys_unique_rows():
    rng = np.random.default_rng(5)
    m = 1_000
    pairs = np.sort(rng.integers(0, m, (5_000, 2)), axis=1).astype(np.int64)
    pairs = np.concatenate([pairs, pairs[rng.integers(0, len(pairs), 2_000)], [[m - 1, m - 1], [0, 0]]])
    assert np.array_equal(_k._unique_pair_rows(pairs, m), np.unique(pairs, axis=0))


def test_a_check_deduping_millions_of_pairs_on_a_thread_lets_the_window_give_up_meanwhile():
    """Soak seed 11: a stroke-end check of a pleated region ends in ``np.unique(pairs, axis=0)`` over
    millions of pairs, which sorts them as structured values holding the GIL: the thread the window's
    give-up runs on waited for it (a backstop given up after 234 s instead of 60, gdb: the main thread in
    ``take_gil``, the check in numpy's ``VOID_compare``).  The check's dedupe now runs in a kernel without
    the GIL: a thread doing it leaves the caller's loop running."""
    rng = np.random.default_rng(0)
    m = 2_000_000
    pairs = np.sort(rng.integers(0, m, (3_000_000, 2)), axis=1).astype(np.int64)
    _k._unique_pair_rows(pairs[:4], m)               # compiled before the thread starts
    done, box = threading.Event(), {}

    def dedupe():
        box["rows"] = _k._unique_pair_rows(pairs, m)
        done.set()

    worker = threading.Thread(target=dedupe)
    gaps, last = [], time.perf_counter()
    worker.start()
    while not done.is_set():
        time.sleep(0.001)
        now = time.perf_counter()
        gaps.append(now - last)
        last = now
    worker.join()
    assert len(box["rows"]) == len(np.unique(pairs[:, 0] * m + pairs[:, 1]))
    assert max(gaps) < 0.5      # numpy's sort of rows: 9.3 s without a break at 5M pairs, the kernel 5 ms


@pytest.mark.parametrize("steps", [False, True])
def test_max_pairs_raises_past_the_bound_and_changes_nothing_within_it(steps):
    a = trimesh.creation.icosphere(subdivisions=3)
    b = trimesh.creation.icosphere(subdivisions=3)
    V = np.vstack([a.vertices, b.vertices + (0.9, 0.2, 0.1)])
    F = np.vstack([a.faces, b.faces + len(a.vertices)]).astype(np.int64)
    pause = (lambda: None) if steps else None
    pairs = itg.find_crossings(V, F, pause=pause)
    assert len(pairs) > 20
    assert np.array_equal(itg.find_crossings(V, F, pause=pause, max_pairs=len(pairs)), pairs)
    with pytest.raises(itg.TooManyCrossings) as raised:
        itg.find_crossings(V, F, pause=pause, max_pairs=len(pairs) // 4)
    assert len(pairs) // 4 < raised.value.at_least <= len(pairs)
    with pytest.raises(ValueError, match="max_pairs"):
        itg.find_crossings(V, F, max_pairs=-1)
