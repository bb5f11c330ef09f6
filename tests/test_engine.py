"""The sculpt session: reversal, prints, penetration, volume, bad input."""
import numpy as np
import pytest

from curlsculpt.core.flow.motion import Pose, rotation_matrix
from curlsculpt.core.geometry.mesh import closed_manifold_problems, min_angles_deg, signed_volume, unique_edges
from curlsculpt.core.geometry.shapes import earth_slab
from curlsculpt.core.scenes import highest_under, press_stroke, run_press, run_stroke, surface_height
from curlsculpt.core.sculpt.session import SculptSession, ToolInsideTargetError
from curlsculpt.core.tool.sdf import SphereSDF
from curlsculpt.core.tool.spec import ToolSpec

R = 0.1


@pytest.fixture(scope="module")
def slab():
    return earth_slab(40, size=1.6, thickness=0.4)


def sphere_tool():
    return ToolSpec("sphere", SphereSDF(0.3), -0.3)


def test_reversal_returns_every_vertex(slab):
    """Press in while turning, then go back along the same path, engaged both ways."""
    v, f = slab
    tool = sphere_tool()
    poses = [Pose([0.0, 0.0, 0.3 + 1.05 * R - 0.0 * k], rotation_matrix([0, 0, 1], 0.0)) for k in range(1)]
    for k in range(1, 21):
        poses.append(Pose([0.004 * k, 0.0, 0.3 + 1.05 * R - 0.01 * k],
                          rotation_matrix([0.3, 1.0, 0.2], 0.02 * k)))
    s = SculptSession(v, f, tool.sdf, poses[0], R=R, substep_fraction=0.05)
    for p in poses[1:]:
        s.step(p)
    assert np.abs(s.vertices - v).max() > 0.05  # it did deform
    for p in poses[-2::-1]:
        s.step(p)
    assert np.abs(s.vertices - v).max() < 1e-6


def test_press_then_lift_leaves_print_and_nothing_inside_tool():
    r = run_press(tool=sphere_tool(), frames=60, remesh=False)
    s = r["session"]
    assert r["print_depth"] >= 0.9 * r["press_depth"]
    # deepest pose of the stroke: lowest point at -depth
    centre = np.array([0.0, 0.0, -r["press_depth"] + 0.3])
    d = np.linalg.norm(s.vertices - centre, axis=1) - 0.3
    assert d.min() > -1e-4 * R


def test_replay_of_rest_positions_reproduces_current_positions(slab):
    v, f = slab
    tool = sphere_tool()
    stroke = press_stroke(tool, R, 0.12, 30)
    s = SculptSession(v, f, tool.sdf, stroke[0][0], R=R)
    run_stroke(s, stroke)
    np.testing.assert_allclose(s.replay(s.rest), s.vertices, rtol=0, atol=1e-12)


def test_step_counts_the_integration_of_advection_and_replay(slab):
    """Each frame reports the point-substeps its advection and its replay
    integrated: every culled vertex for every substep, and what the
    remesher's replays added to the session's running count."""
    from curlsculpt.core.sculpt.remesher import Remesher
    from curlsculpt.core.sculpt.stats import replay_per_advect
    v, f = slab
    tool = sphere_tool()
    stroke = press_stroke(tool, R, 0.12, 30)
    s = SculptSession(v, f, tool.sdf, stroke[0][0], R=R, remesher=Remesher(tool.sdf.spacing))
    stats = run_stroke(s, stroke)
    for st in stats:
        assert st.advect_substeps == st.vertices_advected * st.substeps
    assert sum(st.replay_substeps for st in stats) == s.replay_work > 0
    assert all(st.replay_substeps == 0 for st in stats if st.splits == 0 and st.collapses == 0)
    ratio = replay_per_advect(stats)
    assert ratio == s.replay_work / sum(st.advect_substeps for st in stats) > 0


def test_disengaged_steps_move_nothing(slab):
    v, f = slab
    s = SculptSession(v, f, SphereSDF(0.3), Pose([0, 0, 0.35]), R=R)
    st = s.step(Pose([0, 0, 0.2]), engaged=False)
    assert st.vertices_moved == 0 and np.array_equal(s.vertices, v)
    assert s.recording.n_frames == 0


def test_press_volume_drift_without_remeshing_is_bounded():
    """Fixed connectivity: the polyhedron's error is the only source of drift."""
    r = run_press(tool=sphere_tool(), frames=60, remesh=False)
    assert abs(r["drift_pct"]) < 0.25


def test_press_drift_shrinks_with_resolution():
    coarse = run_press(tool=sphere_tool(), frames=40, remesh=False, slab_n=40)
    fine = run_press(tool=sphere_tool(), frames=40, remesh=False, slab_n=80)
    assert abs(fine["drift_pct"]) < 0.5 * abs(coarse["drift_pct"])


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_pose_is_refused(bad):
    with pytest.raises(ValueError, match="finite"):
        Pose([0.0, bad, 0.0])


def test_non_finite_vertices_are_refused(slab):
    v, f = slab
    v = v.copy()
    v[3, 1] = np.nan
    with pytest.raises(ValueError, match="NaN or infinite"):
        SculptSession(v, f, SphereSDF(0.3), Pose([0, 0, 1]), R=R)


@pytest.mark.parametrize("radius", [0.0, -0.1, np.nan])
def test_bad_field_radius_is_refused(slab, radius):
    v, f = slab
    with pytest.raises(ValueError, match="field radius R"):
        SculptSession(v, f, SphereSDF(0.3), Pose([0, 0, 1]), R=radius)


def test_open_target_is_refused(slab):
    v, f = slab
    with pytest.raises(ValueError, match="holes"):
        SculptSession(v, f[:-3], SphereSDF(0.3), Pose([0, 0, 1]), R=R)


def test_non_manifold_target_is_refused(slab):
    v, f = slab
    # a second copy of one face makes three of its edges shared by 3+ faces
    with pytest.raises(ValueError, match="non-manifold"):
        SculptSession(v, np.concatenate([f, f[:1]]), SphereSDF(0.3), Pose([0, 0, 1]), R=R)


def test_inverted_target_is_refused(slab):
    v, f = slab
    with pytest.raises(ValueError, match="inside out"):
        SculptSession(v, f[:, ::-1], SphereSDF(0.3), Pose([0, 0, 1]), R=R)


def test_field_radius_beyond_grid_is_refused(slab, ico_grid):
    v, f = slab
    with pytest.raises(ValueError, match="max_band"):
        SculptSession(v, f, ico_grid, Pose([0, 0, 1]), R=1.0)


def test_wrong_shapes_are_refused(slab):
    v, f = slab
    with pytest.raises(ValueError, match=r"shape \(n, 3\)"):
        SculptSession(v[:, :2], f, SphereSDF(0.3), Pose([0, 0, 1]), R=R)
    with pytest.raises(ValueError, match="shape"):
        Pose([0.0, 0.0])


def test_vertices_inside_tool_are_those_a_plain_distance_test_finds(slab):
    v, f = slab
    tool = sphere_tool()
    pose = Pose([0.1, -0.05, 0.3 - 0.08])          # sphere sunk 0.08 into the slab's top
    s = SculptSession(v, f, tool.sdf, pose, R=R)
    d = np.linalg.norm(v - pose.position, axis=1) - 0.3
    for depth in (0.0, 0.001, 0.03):
        np.testing.assert_array_equal(s.vertices_inside_tool(depth=depth), np.nonzero(d < -depth)[0])
    assert len(s.vertices_inside_tool(depth=0.03)) > 0
    assert len(s.vertices_inside_tool(Pose([0.0, 0.0, 0.3 + 1.05 * R]))) == 0


def test_engaging_with_the_tool_inside_the_target_is_refused_and_changes_nothing(slab):
    v, f = slab
    tool = sphere_tool()
    s = SculptSession(v, f, tool.sdf, Pose([0.0, 0.0, 0.3 + 1.05 * R]), R=R)
    s.step(Pose([0.0, 0.0, 0.3 - 0.05]), engaged=False)      # lowered into the target lifted
    volume = s.volume
    with pytest.raises(ToolInsideTargetError, match="inside the target"):
        s.step(Pose([0.0, 0.0, 0.3 - 0.06]))
    assert s.recording.n_frames == 0 and s.volume == volume
    np.testing.assert_array_equal(s.vertices, v)
    s.step(Pose([0.0, 0.0, 0.3 + 1.05 * R]), engaged=False)  # raised clear: engaging works
    s.step(Pose([0.0, 0.0, 0.3 + 1.0 * R]))
    assert s.recording.n_frames == 1


def test_second_press_at_the_same_spot_does_not_run_away():
    """Regression: a second footprint pressed into the first began with the print's
    rim inside the foot, and splits fed on themselves to the 2M-triangle cap."""
    from curlsculpt.core.sculpt.remesher import Remesher
    from curlsculpt.core.tool.spec import make_tool
    v, f = earth_slab(70, size=2.0, thickness=0.5)
    spec = make_tool("bunny", max_band=0.2)
    s = None
    tris = []
    for press in range(2):
        top = 0.0 if s is None else surface_height(s.vertices, s.faces, 0.0, 0.0)
        rim = 0.0 if s is None else highest_under(s.vertices, 0.0, 0.0, spec.sdf.bounding_radius) - top
        stroke = [(p.moved((0, 0, top)), e) for p, e in press_stroke(spec, R, 0.1, 30, rim=max(rim, 0.0))]
        if s is None:
            s = SculptSession(v, f, spec.sdf, stroke[0][0], R=R, remesher=Remesher(spec.sdf.spacing))
        else:
            s.step(stroke[0][0], engaged=False)
        assert len(s.vertices_inside_tool()) == 0
        run_stroke(s, stroke)
        tris.append(len(s.faces))
    assert rim > 0.05                          # the first print did raise a rim
    assert tris[1] < 2 * tris[0]               # it ran to 3.3x, then 100x, before
    assert not closed_manifold_problems(s.vertices, s.faces)
    assert abs(s.drift_pct) < 0.05


def test_highest_under_and_press_stroke_start_clear_of_the_rim():
    v = np.array([[0.0, 0.0, 0.1], [0.3, 0.0, 0.5], [2.0, 0.0, 9.0]])
    assert highest_under(v, 0.0, 0.0, 0.5) == 0.5
    assert highest_under(v, 0.0, 0.0, 0.2) == 0.1
    assert highest_under(v, 5.0, 5.0, 0.1) == -np.inf
    tool = sphere_tool()
    stroke = press_stroke(tool, R, 0.1, 10, rim=0.25)
    assert stroke[0][0].position[2] - 0.3 == pytest.approx(0.25 + 1.05 * R)
    assert min(p.position[2] for p, _ in stroke) - 0.3 == pytest.approx(-0.1)
    with pytest.raises(ValueError, match="rim"):
        press_stroke(tool, R, 0.1, 10, rim=-1.0)
    with pytest.raises(ValueError, match="radius"):
        highest_under(v, 0.0, 0.0, float("nan"))


def test_surface_height_of_flat_slab(slab):
    v, f = slab
    assert surface_height(v, f, 0.1, -0.2) == pytest.approx(0.0, abs=1e-15)


def test_indexed_cull_finds_the_same_vertices_as_the_plain_pass():
    from curlsculpt.core.sculpt import _culling_kernels
    rng = np.random.default_rng(40)
    ref = rng.uniform(-2, 2, (50_000, 3))
    cur = ref.copy()
    moved = rng.choice(len(ref), 5000, replace=False)
    cur[moved] += rng.normal(scale=0.05, size=(5000, 3))
    slack = _culling_kernels.max_distance(cur, ref, moved)
    index = _culling_kernels.CellIndex(*_culling_kernels.build_cell_index(ref, 0.2))
    for c in rng.uniform(-2.5, 2.5, (20, 3)):
        plain = _culling_kernels.points_in_ball(cur, c[0], c[1], c[2], 0.45)
        fast = np.sort(_culling_kernels.points_in_ball_indexed(cur, index, 0.2, slack, c[0], c[1], c[2], 0.45))
        np.testing.assert_array_equal(fast, plain)


def test_session_with_cull_index_deforms_exactly_like_plain_cull(monkeypatch, slab):
    from curlsculpt.core import constants
    v, f = slab
    tool = sphere_tool()
    stroke = press_stroke(tool, R, 0.1, 30)
    plain = SculptSession(v, f, tool.sdf, stroke[0][0], R=R)
    run_stroke(plain, stroke)
    monkeypatch.setattr(constants, "CULL_INDEX_MIN_VERTICES", 0)
    indexed = SculptSession(v, f, tool.sdf, stroke[0][0], R=R)
    run_stroke(indexed, stroke)
    assert indexed.culler.indexed
    np.testing.assert_array_equal(indexed.vertices, plain.vertices)
    assert indexed.volume == plain.volume


# --------------------------------------------------------------------------
# In-place splits and collapses on the session's buffers (the remesher's kernels)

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


@pytest.mark.parametrize("tool", ["sphere", "foot"])
def test_per_frame_crossing_check_sees_what_the_exact_check_finds_after_the_stroke(tool):
    """With check_crossings, a frame that leaves crossing faces reports them; a clean stroke reports none."""
    from curlsculpt.core.geometry.mesh import self_intersections
    from curlsculpt.core.scenes import make_target, press_stroke
    from curlsculpt.core.sculpt.remesher import Remesher
    from curlsculpt.core.tool.spec import make_tool
    spec = make_tool(tool, max_band=0.2)
    v, f, top = make_target("slab")
    stroke = [(p.moved((0, 0, top)), e) for p, e in press_stroke(spec, 0.1, min(spec.height / 3, 0.15), 60)]
    s = SculptSession(v, f, spec.sdf, stroke[0][0], R=0.1, remesher=Remesher(spec.sdf.spacing),
                      check_crossings=True)
    stats = [s.step(p, e) for p, e in stroke[1:]]
    final = len(self_intersections(s.vertices, s.faces))
    assert (final > 0) == any(st.crossings for st in stats)
    engaged = [st for st in stats if st.engaged and st.vertices_moved]
    assert all("check" in st.ms for st in engaged)


def test_vertices_in_band_are_exactly_those_closer_than_R():
    from curlsculpt.core.flow.motion import Pose
    from curlsculpt.core.geometry.shapes import earth_slab
    from curlsculpt.core.sculpt.session import SculptSession
    from curlsculpt.core.tool.sdf import SphereSDF
    v, f = earth_slab(30, size=1.6, thickness=0.4)
    top = v[:, 2].max()
    R = 0.1
    s = SculptSession(v, f, SphereSDF(0.3), Pose([0.1, 0.0, top + 0.3 + 0.4 * R]), R=R)
    inside = s.vertices_in_band()
    d = np.linalg.norm(v - s.pose.position, axis=1) - 0.3
    np.testing.assert_array_equal(np.sort(inside), np.flatnonzero(d < R))
    assert len(inside) > 0
    assert len(s.vertices_in_band(Pose([0.1, 0.0, top + 0.3 + 1.5 * R]))) == 0


def test_enclosing_sphere_holds_both_and_is_the_smallest():
    from curlsculpt.core.sculpt.session import enclosing_sphere
    rng = np.random.default_rng(5)
    for _ in range(200):
        a = np.concatenate([rng.normal(size=3), [rng.uniform(0.01, 1.0)]])
        b = np.concatenate([rng.normal(size=3), [rng.uniform(0.01, 1.0)]])
        e = enclosing_sphere(a, b)
        for s in (a, b):                                   # each sphere lies inside
            assert np.linalg.norm(s[:3] - e[:3]) + s[3] <= e[3] * (1 + 1e-12) + 1e-12
        d = np.linalg.norm(a[:3] - b[:3])
        assert e[3] == pytest.approx(max(a[3], b[3], 0.5 * (d + a[3] + b[3])), rel=1e-12)
    inner, outer = np.array([0.1, 0, 0, 0.2]), np.array([0.0, 0, 0, 1.0])
    np.testing.assert_array_equal(enclosing_sphere(inner, outer), outer)
    np.testing.assert_array_equal(enclosing_sphere(outer, inner), outer)


def test_vertices_in_band_of_a_turned_grid_tool_match_the_numpy_spline():
    """The contact tint's kernel (regression: it ran the numpy spline, 130 ms a frame at the footprint's peak)."""
    from curlsculpt.core.flow.motion import Pose
    from curlsculpt.core.geometry.shapes import earth_slab
    from curlsculpt.core.sculpt.session import SculptSession
    from curlsculpt.core.tool.spec import make_tool
    tool = make_tool("foot")
    v, f = earth_slab(40)
    R = 0.1
    c, s_ = np.cos(0.4), np.sin(0.4)
    rot = np.array([[c, 0.0, s_], [0.0, 1.0, 0.0], [-s_, 0.0, c]])
    pose = Pose([0.05, -0.1, v[:, 2].max() - tool.lowest + 0.03], rot)
    s = SculptSession(v, f, tool.sdf, pose, R=R)
    d, _ = tool.sdf.evaluate((v - pose.position) @ pose.rotation)
    expected = np.flatnonzero(d < R)
    assert len(expected) > 100
    np.testing.assert_array_equal(np.sort(s.vertices_in_band()), expected)


def test_trail_ring_kernel_equals_the_plain_selection():
    """The one-pass trail ring: the shell, the back half-space and the moved points, as numpy selects them."""
    from curlsculpt.core.sculpt import _culling_kernels
    rng = np.random.default_rng(3)
    rest = rng.uniform(-1.0, 1.0, (5000, 3))
    points = rest.copy()
    moved = rng.random(5000) < 0.7
    points[moved] += 0.01 * rng.standard_normal((moved.sum(), 3))
    c, h, inner, outer = np.array([0.1, -0.2, 0.05]), np.array([0.3, 0.0, -1.0]), 0.4, 0.8
    d = points - c
    d2 = np.einsum("ij,ij->i", d, d)
    want = np.flatnonzero((d2 >= inner ** 2) & (d2 < outer ** 2) & (d @ h <= 0.0) & np.any(points != rest, axis=1))
    got = _culling_kernels.trail_ring(points, rest, *c, inner, outer, *h)
    assert len(want) > 100 and np.array_equal(got, want)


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
                                           s.tool_at_pose(), band, 10 ** 6, 1.1 * h, by_faces)
        assert not s.mesh._vmark.any()
        nv, nf = got[0], got[1]
        out.append((got, s.mesh._V[:nv].copy(), s.mesh._F[:nf].copy()))
    (a, va, fa), (b, vb, fb) = out
    assert a[2] > 0 and len(a[7]) > 0                      # splits made, short pairs noted
    assert a[:7] == b[:7]                                   # counts, flags, shortest, volume change
    assert sorted(map(tuple, a[7])) == sorted(map(tuple, b[7]))     # the same pairs (in face order)
    assert np.array_equal(va, vb) and np.array_equal(fa, fb)
