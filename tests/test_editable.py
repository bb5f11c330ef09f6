"""curlsculpt.core.sculpt.editable: in-place splits, collapses and flips on the mesh's buffers."""
import numba
import numpy as np
import pytest

from curlsculpt.core.flow.motion import Pose
from curlsculpt.core.geometry._crossing_kernels import _face_points, pair_crosses
from curlsculpt.core.geometry.mesh import closed_manifold_problems, min_angles_deg, signed_volume, unique_edges
from curlsculpt.core.geometry.shapes import earth_slab
from curlsculpt.core.sculpt._flip_kernels import _pair_apart
from curlsculpt.core.sculpt.session import SculptSession
from curlsculpt.core.tool.sdf import SphereSDF


def _deformed_session(cur, faces, rest):
    """A session whose target is ``cur`` with rest positions ``rest``."""
    s = SculptSession(rest, faces, SphereSDF(0.3), Pose([0.0, 0.0, 5.0]), R=0.1)
    s.replace_mesh(cur, faces, rest)
    return s


def _tables_match_rebuild(s):
    """The session's corner lists and face volumes equal a rebuild from its faces."""
    from curlsculpt.core.geometry.kernel_primitives import face_volumes
    from curlsculpt.core.sculpt import _corner_kernels
    n, m = len(s.vertices), len(s.faces)
    head = np.empty(n, np.int64)
    nxt = np.empty(3 * m, np.int64)
    prv = np.empty(3 * m, np.int64)
    _corner_kernels.build_corner_lists(s.faces, n, head, nxt, prv)

    def corners(h, x):
        out = []
        for v in range(n):
            c, cs = h[v], []
            while c >= 0:
                cs.append(int(c))
                c = x[c]
            out.append(sorted(cs))
        return out
    fvol = face_volumes(s.vertices, s.faces, s.mesh.origin)
    return (corners(s.mesh._head, s.mesh._next) == corners(head, nxt)
            and np.allclose(s.mesh._fvol[:m], fvol, rtol=0, atol=1e-15)
            and abs(s.volume - fvol.sum()) <= 1e-12 * abs(fvol.sum()))


def _stretched_slab(n=30, size=2.0):
    from scipy.special import erf
    rest, faces = earth_slab(n, size=size, thickness=0.5)
    cur = rest.copy()
    cur[:, 0] = rest[:, 0] + 1.5 * 0.4 * np.sqrt(np.pi) / 2 * erf(rest[:, 0] / 0.4)   # up to 2.5x along x
    return cur, faces, rest, size / n


def test_split_around_bisects_every_long_edge_and_keeps_the_polyhedron():
    cur, faces, rest, h = _stretched_slab()
    s = _deformed_session(cur, faces, rest)
    v0 = s.volume
    new, any_long, shortest, stopped = s.split_around(np.arange(len(cur)), 1.2 * h, 1.2 * h, 10 ** 6)
    assert any_long and not stopped and len(new) > 100
    assert closed_manifold_problems(s.vertices, s.faces) == []
    edges, _ = unique_edges(s.faces)
    assert np.linalg.norm(s.vertices[edges[:, 0]] - s.vertices[edges[:, 1]], axis=1).max() <= 1.2 * h
    # Midpoint splits cut triangles in their planes: the polyhedron is unchanged.
    assert abs(signed_volume(s.vertices, s.faces) - v0) <= 1e-12 * v0
    assert abs(s.volume - v0) <= 1e-12 * v0
    assert _tables_match_rebuild(s)
    # Old vertices keep their indices and positions.
    np.testing.assert_array_equal(s.vertices[:len(cur)], cur)
    assert min_angles_deg(s.vertices, s.faces).min() > 10.0
    assert shortest == pytest.approx(np.linalg.norm(cur[faces[:, [0, 1, 2]]] - cur[faces[:, [1, 2, 0]]],
                                                    axis=2).min())


def test_split_around_refines_only_around_the_seeds_where_every_edge_is_too_long():
    """Regression: on a target refined unevenly, the split length fell below
    every coarse edge and one frame split its way over the whole slab."""
    v, f = earth_slab(30, size=2.0, thickness=0.5)
    h = 2.0 / 30
    s = _deformed_session(v, f, v)
    seed = int(np.argmin(np.linalg.norm(v - [0.0, 0.0, 0.0], axis=1)))
    new, any_long, _, stopped = s.split_around(np.array([seed]), 0.3 * h, 0.3 * h, 10 ** 6)
    assert any_long and not stopped
    edges, _ = unique_edges(s.faces)
    at_seed = (edges == seed).any(axis=1)
    lengths = np.linalg.norm(s.vertices[edges[:, 0]] - s.vertices[edges[:, 1]], axis=1)
    assert lengths[at_seed].max() <= 0.3 * h            # the seed's edges are refined...
    reach = np.linalg.norm(s.vertices[new] - v[seed], axis=1).max()
    assert reach < 4 * h                                 # ...and nothing far away is touched
    assert len(new) < 500                                # (the whole slab would need ~40,000)
    assert closed_manifold_problems(s.vertices, s.faces) == []
    assert _tables_match_rebuild(s)
    assert not s.mesh._vmark.any()                            # the scratch flags are cleared


def test_split_around_in_small_buffers_refines_like_one_call(monkeypatch):
    """When a buffer fills, the session goes on from the seeds and the new
    vertices still flagged near them; a restart from every new vertex used to
    bring back the cascade (17,142 splits against 5,532)."""
    from curlsculpt.core.sculpt import _remesh_kernels
    v, f = earth_slab(30, size=2.0, thickness=0.5)
    h = 2.0 / 30
    top = np.nonzero(np.abs(v[:, 2]) < 1e-12)[0]
    seeds = np.sort(np.random.default_rng(0).choice(top, 40, replace=False))
    results = []
    for reserve in (False, True):
        s = _deformed_session(v, f, v)
        if reserve:
            s.mesh.reserve(10 ** 5, 2 * 10 ** 5)
        calls = []
        real = _remesh_kernels.split_around
        monkeypatch.setattr(_remesh_kernels, "split_around", lambda *a: calls.append(1) or real(*a))
        new, _, _, stopped = s.split_around(seeds, 0.3 * h, 0.3 * h, 10 ** 6)
        monkeypatch.setattr(_remesh_kernels, "split_around", real)
        reach = np.linalg.norm(s.vertices[new][:, None, :] - v[seeds][None], axis=2).min(axis=1).max()
        results.append((len(calls), len(new), reach))
        assert not stopped and not s.mesh._vmark.any()
        assert closed_manifold_problems(s.vertices, s.faces) == [] and _tables_match_rebuild(s)
    (calls_small, splits_small, reach_small), (calls_big, splits_big, reach_big) = results
    assert calls_small > 1 and calls_big == 1
    assert abs(splits_small - splits_big) <= 0.05 * splits_big      # work order differs a little
    assert reach_small <= 1.05 * reach_big


def test_split_around_stops_at_max_splits():
    cur, faces, rest, h = _stretched_slab()
    s = _deformed_session(cur, faces, rest)
    new, any_long, _, stopped = s.split_around(np.arange(len(cur)), 1.2 * h, 1.2 * h, 7)
    assert any_long and stopped and len(new) == 7
    assert closed_manifold_problems(s.vertices, s.faces) == [] and _tables_match_rebuild(s)


def _squeezed_slab(height=0.1, n=30, size=2.0):
    rest, faces = earth_slab(n, size=size, thickness=0.5)
    top = np.abs(rest[:, 2]) < 1e-12
    g = np.exp(-(rest[:, 0] ** 2 + rest[:, 1] ** 2) / (2 * 0.15 ** 2)) * top
    cur = rest.copy()
    cur[:, :2] *= (1 - 0.6 * g)[:, None]
    cur[:, 2] += height * g
    return cur, faces, rest, size / n, top


def test_collapse_around_keeps_closed_manifold_normals_and_tables():
    cur, faces, rest, h, top = _squeezed_slab()
    s = _deformed_session(cur, faces, rest)
    merged, count = s.collapse_around(np.arange(len(cur)), 0.8 * h, np.inf, np.inf)
    assert count >= 10
    assert len(s.vertices) == len(cur) - count and len(s.faces) == len(faces) - 2 * count
    assert closed_manifold_problems(s.vertices, s.faces) == []
    assert min_angles_deg(s.vertices, s.faces).min() > 1.0
    assert _tables_match_rebuild(s)
    # The deformed top stays a height field: no triangle turned over.
    up = (np.abs(s.rest[:, 2]) < 1e-12)[s.faces].all(axis=1)
    p = s.vertices[s.faces[up]]
    assert (np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])[:, 2] > 0).all()
    # Merged vertices sit at midpoints: their rest positions are on the rest top.
    assert len(merged) and (np.abs(s.rest[merged, 2]) < 1e-12).all()


def test_collapse_around_in_a_plane_keeps_the_volume_and_only_touches_seeds():
    cur, faces, rest, h, top = _squeezed_slab(height=0.0)
    s = _deformed_session(cur, faces, rest)
    v0 = s.volume
    seeds = np.flatnonzero(np.linalg.norm(rest[:, :2], axis=1) < 0.25)
    outside = np.setdiff1d(np.arange(len(cur)), seeds)
    merged, count = s.collapse_around(seeds, 0.6 * h, np.inf, np.inf)
    assert count > 0
    assert abs(signed_volume(s.vertices, s.faces) - v0) <= 1e-12 * v0
    assert abs(s.volume - v0) <= 1e-12 * v0 and _tables_match_rebuild(s)
    # Vertices outside the seeds survive unmoved (compaction may renumber them).
    kept = {tuple(p) for p in s.vertices}
    assert all(tuple(p) in kept for p in cur[outside])


def test_collapse_around_never_makes_an_edge_too_long_to_keep():
    cur, faces, rest, h, top = _squeezed_slab()
    s = _deformed_session(cur, faces, rest)
    cap = 1.1 * h
    merged, count = s.collapse_around(np.arange(len(cur)), 0.6 * h, cap, cap)
    assert count > 0
    edges, _ = unique_edges(s.faces)
    at_merged = np.isin(edges, merged).any(axis=1)
    lengths = np.linalg.norm(s.vertices[edges[:, 0]] - s.vertices[edges[:, 1]], axis=1)
    assert (lengths[at_merged] <= cap).all()


@pytest.mark.parametrize("jitter", [0.0, 1e-3])
def test_collapse_after_split_collapses_like_collapse_around_of_the_seeds_and_new_vertices(jitter):
    """The split's pass notes the seeds' short edges; the collapse after it walks only the new vertices.

    The symmetric slab has equally short edges (their order is the walk's:
    every seed is walked); jittered, none (only the new vertices are).
    """
    cur, faces, rest, h, top = _squeezed_slab(height=0.3)
    cur = cur + jitter * h * np.random.default_rng(1).standard_normal(cur.shape) * top[:, None]
    seeds = np.flatnonzero(np.linalg.norm(rest[:, :2], axis=1) < 0.5)
    results = []
    for after in (False, True):
        s = _deformed_session(cur, faces, rest)
        new, _, _, _ = s.mesh.split_around(seeds, s.tool_at_pose(), s.R, 1.5 * h, 1.5 * h, 10 ** 6,
                                           short=0.6 * h if after else 0.0)
        if after:
            assert s.mesh._after_split[1] is not None        # the split noted its short edges
            merged, count = s.mesh.collapse_after_split(0.6 * h, s.tool_at_pose(), s.R, 1.5 * h, 1.5 * h)
        else:
            merged, count = s.collapse_around(np.concatenate([seeds, new]), 0.6 * h, 1.5 * h, 1.5 * h)
        assert _tables_match_rebuild(s) and not s.mesh._vmark.any()
        results.append((len(new), count, merged, s.vertices.copy(), s.faces.copy()))
    (n0, c0, m0, v0, f0), (n1, c1, m1, v1, f1) = results
    assert n0 > 0 and c0 > 0
    assert (n0, c0) == (n1, c1) and np.array_equal(m0, m1)
    assert np.array_equal(v0, v1) and np.array_equal(f0, f1)
    with pytest.raises(ValueError, match="split_around"):
        s.mesh.collapse_after_split(0.6 * h, s.tool_at_pose(), s.R, 1.5 * h, 1.5 * h)


def test_collapse_after_split_walks_every_seed_after_a_flip():
    """A flip between them changes edges the split noted: the collapse walks every seed, as collapse_around."""
    cur, faces, rest, h, top = _squeezed_slab(height=0.3)
    cur = cur + 1e-3 * h * np.random.default_rng(1).standard_normal(cur.shape) * top[:, None]
    seeds = np.flatnonzero(np.linalg.norm(rest[:, :2], axis=1) < 0.5)
    results = []
    for after in (False, True):
        s = _deformed_session(cur, faces, rest)
        new, _, _, _ = s.mesh.split_around(seeds, s.tool_at_pose(), s.R, 1.5 * h, 1.5 * h, 10 ** 6, short=0.6 * h)
        flips = s.mesh.flip_edges(np.concatenate([seeds, new]))
        if after:
            assert s.mesh._after_split[1] is None                  # the notes are gone, the seeds kept
            merged, count = s.mesh.collapse_after_split(0.6 * h, s.tool_at_pose(), s.R, 1.5 * h, 1.5 * h)
        else:
            merged, count = s.collapse_around(np.concatenate([seeds, new]), 0.6 * h, 1.5 * h, 1.5 * h)
        results.append((flips, count, s.vertices.copy(), s.faces.copy()))
    (k0, c0, v0, f0), (k1, c1, v1, f1) = results
    assert k0 > 0 and c0 > 0 and (k0, c0) == (k1, c1)
    assert np.array_equal(v0, v1) and np.array_equal(f0, f1)


def test_split_kernel_by_faces_reads_the_seeds_like_the_walk():
    """The pass over the face rows (many seeds) finds the walk's work list, shortest and short pairs."""
    from curlsculpt.core.sculpt import _remesh_kernels
    cur, faces, rest, h = _stretched_slab()
    seeds = np.flatnonzero(np.random.default_rng(2).random(len(cur)) < 0.4)
    out = []
    for by_faces in (False, True):
        s = _deformed_session(cur, faces, rest)
        s.mesh.reserve(10 ** 4, 2 * 10 ** 4)
        band = _remesh_kernels.SplitBand(s.R, (1.2 * h) * (1.2 * h), (1.2 * h) * (1.2 * h))
        got = _remesh_kernels.split_around(s.mesh._buffers(), len(s.vertices), len(s.faces), seeds,
                                           s.tool_at_pose(), band, 10 ** 6, 1.1 * h, by_faces,
                                           _remesh_kernels.NO_STRETCH)
        assert not s.mesh._vmark.any()
        nv, nf = got[0], got[1]
        out.append((got, s.mesh._V[:nv].copy(), s.mesh._F[:nf].copy()))
    (a, va, fa), (b, vb, fb) = out
    assert a[2] > 0 and len(a[7]) > 0                      # splits made, short pairs noted
    assert a[:7] == b[:7]                                   # counts, flags, shortest, volume change
    assert sorted(map(tuple, a[7])) == sorted(map(tuple, b[7]))     # the same pairs (in face order)
    assert np.array_equal(va, vb) and np.array_equal(fa, fb)


def _ridge_quad(with_piercing_face: bool):
    """A flip candidate: the thin pair (u, v, c), (v, u, d) with its ridge u-v 0.05 above the
    diagonal c-d, fans that give u and v four faces, and, optionally, a face at c whose edge
    a-b runs inside the tetrahedron (u, v, c, d): it misses the ridge pair but would cross
    the flipped pair (c, u, d), (d, v, c)."""
    V = np.array([[-1.0, 0, 0.05], [1.0, 0, 0.05], [0, -0.3, 0], [0, 0.3, 0],
                  [-1.5, -0.3, 0], [-1.5, 0.3, 0], [1.5, -0.3, 0], [1.5, 0.3, 0],
                  [-0.5, 0, 0.01], [0.5, 0, 0.01]])
    u, v, c, d, p1, p2, q1, q2, a, b = range(10)
    F = [(u, v, c), (v, u, d), (u, c, p1), (u, p1, p2), (u, p2, d), (v, q1, c), (v, q2, q1), (v, d, q2)]
    if with_piercing_face:
        F.append((c, a, b))
    return V, np.array(F, dtype=np.int64)


@pytest.mark.parametrize("with_piercing_face", [False, True])
def test_a_flip_that_would_make_a_crossing_is_rejected(with_piercing_face):
    from curlsculpt.core import constants as c
    from curlsculpt.core.geometry.crossings import find_crossings
    from curlsculpt.core.sculpt import _corner_kernels, _flip_kernels
    V, F = _ridge_quad(with_piercing_face)
    assert len(find_crossings(V, F)) == 0
    head = np.empty(len(V), np.int64)
    nxt, prv = np.empty(3 * len(F), np.int64), np.empty(3 * len(F), np.int64)
    _corner_kernels.build_corner_lists(F, len(V), head, nxt, prv)
    rule = _flip_kernels.FlipRule(float(np.cos(np.radians(c.FLIP_TRIGGER_DEG))),
                                  float(np.cos(np.radians(c.FLIP_PLANAR_DEG))), c.FLIP_GAIN_COS, 10)
    flips, _ = _flip_kernels.flip_edges(V, F, head, nxt, prv, np.zeros(len(F)), np.zeros(3), np.array([0, 1]),
                                        np.zeros(len(F), np.uint8), rule)
    if with_piercing_face:
        assert flips == 0 and {tuple(F[0]), tuple(F[1])} == {(0, 1, 2), (1, 0, 3)}
    else:
        assert flips == 1 and {tuple(F[0]), tuple(F[1])} == {(2, 0, 3), (3, 1, 2)}
    assert len(find_crossings(V, F)) == 0


@numba.njit
def _prefilter_tally(V, pairs, sin2, orders):
    """(cleared, crossing, cleared and crossing) over face pairs ``pairs`` (k, 6): the flip's crossing
    prefilter (``_pair_apart``) against the exact pair test, in the order (first, second) and, with
    ``orders`` 2, also (second, first).  One kernel for both prefilter tests (one compile, not two)."""
    out = np.zeros(3, np.int64)
    for k in range(pairs.shape[0]):
        a = (pairs[k, 0], pairs[k, 1], pairs[k, 2])
        b = (pairs[k, 3], pairs[k, 4], pairs[k, 5])
        for o in range(orders):
            fi, fj = (a, b) if o == 0 else (b, a)
            P, Q = _face_points(V, fi), _face_points(V, fj)
            apart, cross = _pair_apart(fi, fj, P, Q, sin2), pair_crosses(fi, fj, P, Q)
            out[0] += apart
            out[1] += cross
            out[2] += apart and cross
    return out


def test_the_flip_crossing_prefilter_clears_only_pairs_that_do_not_cross():
    """_pair_apart (a cheap sufficient test) never clears a pair that the pair test finds crossing.

    Random pairs sharing a vertex (fans, nearly flat to folded), sharing
    none (near and far), sharing an edge (some folded flat onto each
    other), many of them crossing; the prefilter must clear
    most of the pairs that do not cross too, or it saves nothing.
    """
    from curlsculpt.core import constants as c

    rng = np.random.default_rng(5)
    n = 20000
    base = 6 * np.arange(n)[:, None]
    for shift, corners in ((0.0, [0, 1, 2, 0, 3, 4]), (0.7, [0, 1, 2, 3, 4, 5]), (0.0, [0, 1, 2, 1, 0, 3])):
        V = rng.standard_normal((n, 6, 3))
        V[:, 0] = 0.0                                          # the shared vertex (if any)
        V[:, :, 2] *= rng.choice([1e-4, 1e-2, 0.3, 3.0], (n, 1))       # flat to folded
        V[:, 3:] += shift * rng.standard_normal((n, 1, 3))
        if corners[3] == 1:                                    # sharing edge 0-1: a tenth folded onto P
            folded = rng.random(n) < 0.1
            V[folded, 3] = V[folded, 2]
        cleared, crossing, wrong = _prefilter_tally(V.reshape(-1, 3), base + np.array(corners), c.FLIP_APART_SIN ** 2, 1)
        assert crossing > 1000 and wrong == 0
        assert cleared > 0.4 * (n - crossing)


def test_the_flip_crossing_prefilter_does_not_clear_pairs_with_a_face_flat_to_rounding():
    """Regression: _pair_apart read the plane of a face flat to rounding (its normal is noise) or with a
    corner next to the shared vertex, and cleared pairs the pair test finds crossing (libigl's
    tolerances act there): a face whose edge opposite the shared vertex passes through it, one with
    a corner within 1e-12 of it, and a pair sharing an edge whose other face is collinear."""
    from curlsculpt.core import constants as c

    rng = np.random.default_rng(11)
    n = 10000
    base = 6 * np.arange(n)[:, None]
    noise = 10.0 ** rng.uniform(-18, -12, (n, 1))
    for case in ("through the shared vertex", "next to the shared vertex", "collinear across an edge"):
        V = rng.standard_normal((n, 6, 3))
        corners = [0, 1, 2, 0, 3, 4]
        V[:, 0] = 0.0                                            # the shared vertex
        if case == "through the shared vertex":                  # P = (s, p1, p2): s on the edge p1 p2
            V[:, 2] = -V[:, 1] * rng.uniform(0.1, 2.0, (n, 1)) + noise * rng.standard_normal((n, 3))
        elif case == "next to the shared vertex":
            V[:, 2] = noise * 1e4 * rng.standard_normal((n, 3))
        else:                                                    # P = (v0, v1, v2) on a line, Q across v0 v1
            corners = [0, 1, 2, 1, 0, 3]
            V[:, 0] = rng.standard_normal((n, 3))
            V[:, 2] = V[:, 0] + rng.uniform(-1.0, 2.0, (n, 1)) * (V[:, 1] - V[:, 0]) + noise * rng.standard_normal((n, 3))
        _, crossing, cleared = _prefilter_tally(V.reshape(-1, 3), base + np.array(corners), c.FLIP_APART_SIN ** 2, 2)
        assert crossing > 50, case
        assert cleared == 0, case
