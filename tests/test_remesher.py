"""Adaptive remeshing inside sculpt sessions (issue 3's must-shows) and the remesher's split."""
import igl.predicates
import numpy as np
import pytest
import trimesh

from curlsculpt.core import constants
from curlsculpt.core.geometry import kernel_primitives
from curlsculpt.core.geometry.mesh import closed_manifold_problems, min_angles_deg, signed_volume, unique_edges
from curlsculpt.core.geometry.shapes import earth_slab
from curlsculpt.core.scenes import drag_stroke, run_footprint, run_stroke
from curlsculpt.core.sculpt.remesher import Remesher, split_longer_than
from curlsculpt.core.sculpt.session import SculptSession
from curlsculpt.core.tool.sdf import SphereSDF
from curlsculpt.core.tool.spec import ToolSpec


R = 0.1


#: Smallest triangle angle allowed anywhere during the long stroke (degrees).
#: Advection shears triangles (no remesher can prevent that between two
#: frames); remeshing must keep them from collapsing to slivers.
MIN_ANGLE_BOUND_DEG = 1.0


#: Replayed vertices sit on the exact surface, off their edge's chord, so an
#: edge may end a frame slightly above the split length.
SPLIT_TOLERANCE = 1.10


def incidence_problems(s):
    """How the session's in-place tables differ from ones rebuilt from scratch."""
    n, m = len(s.vertices), len(s.faces)
    problems = []
    walked = [[] for _ in range(n)]
    for v in range(n):
        c, prev = s.mesh._head[v], -(v + 1)
        while c >= 0:
            if s.mesh._prev[c] != prev or s.faces[c // 3, c % 3] != v:
                problems.append(f"corner {c} misfiled at vertex {v}")
                break
            walked[v].append(c)
            prev, c = c, s.mesh._next[c]
    if sorted(c for cs in walked for c in cs) != list(range(3 * m)):
        problems.append("corners lost or duplicated")
    fvol = kernel_primitives.face_volumes(s.vertices, s.faces, s.mesh.origin)
    if not np.allclose(s.mesh._fvol[:m], fvol, rtol=0, atol=1e-15):
        problems.append("face volumes out of date")
    if abs(s.volume - fvol.sum()) > 1e-12 * abs(fvol.sum()):
        problems.append(f"volume {s.volume!r} against {fvol.sum()!r}")
    return problems


@pytest.fixture(scope="module")
def long_stroke_session():
    """Sphere pressed 0.08 into a slab and dragged 0.5 across it, checked after every frame."""
    v, f = earth_slab(40, size=1.6, thickness=0.4)
    tool = ToolSpec("sphere", SphereSDF(0.3), -0.3)
    remesher = Remesher(tool.sdf.spacing)
    s = SculptSession(v, f, tool.sdf, drag_stroke(tool, R, 0.08, 0.5, 60)[0][0], R=R, remesher=remesher)
    records = []
    for pose, engaged in drag_stroke(tool, R, 0.08, 0.5, 60)[1:]:
        st = s.step(pose, engaged)
        edges, counts = unique_edges(s.faces)
        length = np.linalg.norm(s.vertices[edges[:, 0]] - s.vertices[edges[:, 1]], axis=1)
        d, _ = tool.sdf.evaluate((s.vertices - s.pose.position) @ s.pose.rotation)
        in_band = (np.abs(d[edges[:, 0]]) < R) | (np.abs(d[edges[:, 1]]) < R)
        records.append({
            "problems": closed_manifold_problems(s.vertices, s.faces),
            "edge_counts": set(np.unique(counts).tolist()),
            "watertight": trimesh.Trimesh(s.vertices, s.faces, process=False).is_watertight,
            "min_angle": float(min_angles_deg(s.vertices, s.faces).min()),
            "max_band_edge": float(length[in_band].max() / remesher.split_length()),
            "splits": st.splits,
            "collapses": st.collapses,
            "tables": incidence_problems(s),
            "remesh_ms": st.ms.get("remesh", 0.0),
            "stage_ms": dict(remesher.stage_ms),
        })
    return s, remesher, records


def test_every_frame_stays_closed_manifold_oriented(long_stroke_session):
    _, _, records = long_stroke_session
    assert sum(r["splits"] for r in records) > 100  # the remesher did work
    for k, r in enumerate(records):
        assert r["problems"] == [], f"frame {k}: {r['problems']}"
        assert r["edge_counts"] == {2}, f"frame {k}"
        assert r["watertight"], f"frame {k}"


def test_in_place_remeshing_keeps_incidence_and_volumes_exact(long_stroke_session):
    """After every frame the corner lists, face volumes and volume equal a rebuild."""
    _, _, records = long_stroke_session
    assert sum(r["collapses"] for r in records) > 0   # both edits were exercised
    for k, r in enumerate(records):
        assert r["tables"] == [], f"frame {k}: {r['tables']}"


def test_the_remeshers_own_stages_add_up_within_its_frames_remesh_time(long_stroke_session):
    """``Remesher.stage_ms`` (the soak logs a slow tick's stages by its difference) counts each frame's
    split, collapse, flip and coarsening, all inside the frame's ``StepStats.ms["remesh"]``."""
    _, remesher, records = long_stroke_session
    before = {k: 0.0 for k in remesher.stage_ms}
    for r in records:
        spent = {k: r["stage_ms"][k] - before[k] for k in before}
        assert all(ms >= 0.0 for ms in spent.values())
        assert sum(spent.values()) <= r["remesh_ms"] + 1e-6
        if r["splits"]:
            assert spent["split"] > 0.0
        before = r["stage_ms"]
    assert set(before) == {"split", "collapse", "flip", "coarsen"} and before["flip"] > 0.0


def test_every_frame_has_no_sliver_triangles(long_stroke_session):
    _, _, records = long_stroke_session
    assert min(r["min_angle"] for r in records) > MIN_ANGLE_BOUND_DEG


def test_every_edge_is_at_most_the_split_length(long_stroke_session):
    """Edges with an end in the tool's band |d| < R, after each frame."""
    s, remesher, records = long_stroke_session
    assert max(r["max_band_edge"] for r in records) <= SPLIT_TOLERANCE


def test_remeshed_drag_keeps_volume(long_stroke_session):
    s, _, _ = long_stroke_session
    assert abs(s.drift_pct) < 0.05


def _shallow_drag():
    """(rest vertices, session, remesher) after a sphere dragged 0.08 deep, no collapses."""
    v, f = earth_slab(40, size=1.6, thickness=0.4)
    tool = ToolSpec("sphere", SphereSDF(0.3), -0.3)
    remesher = Remesher(tool.sdf.spacing, collapse_ratio=None)
    stroke = drag_stroke(tool, R, 0.08, 0.3, 30)
    s = SculptSession(v, f, tool.sdf, stroke[0][0], R=R, remesher=remesher)
    run_stroke(s, stroke)
    return v, s, remesher


def test_replay_reproduces_original_and_new_vertices():
    v, s, remesher = _shallow_drag()
    assert len(s.vertices) > len(v)
    replayed = s.replay(s.rest)
    np.testing.assert_allclose(replayed[:len(v)], s.vertices[:len(v)], rtol=0, atol=1e-6)
    exact = np.all(replayed == s.vertices, axis=1)
    # every new vertex is exact except the few kept at a midpoint against folds
    assert (~exact[len(v):]).sum() <= remesher.fallbacks


def test_off_surface_lists_exactly_the_vertices_replay_does_not_reproduce():
    from curlsculpt.core.constants import OFF_SURFACE_TOLERANCE
    _, s, remesher = _shallow_drag()
    off = s.off_surface()
    replayed = s.replay(s.rest)
    tolerance = OFF_SURFACE_TOLERANCE * np.ptp(s.vertices, axis=0).max()
    far = np.flatnonzero(np.linalg.norm(replayed - s.vertices, axis=1) > tolerance)
    np.testing.assert_array_equal(off, far)
    assert len(off) <= remesher.fallbacks + remesher.pushed_out
    moved = int(np.argmax(np.linalg.norm(s.vertices - s.rest, axis=1)))
    s.vertices[moved] += 1e-6                       # a vertex nudged off the exact surface is listed
    assert moved in s.off_surface() and moved not in off


def test_midpoint_splits_never_change_the_polyhedron_volume():
    v, f = earth_slab(40, size=1.6, thickness=0.4)
    tool = ToolSpec("sphere", SphereSDF(0.3), -0.3)
    inner = Remesher(tool.sdf.spacing, collapse_ratio=None, placement="midpoint", flips=False)
    changes = []

    def watched(session, moved):
        before = session.volume
        out = inner(session, moved)
        if out[0]:
            changes.append(abs(session.volume - before) / before)
        return out

    stroke = drag_stroke(tool, R, 0.08, 0.3, 30)
    s = SculptSession(v, f, tool.sdf, stroke[0][0], R=R, remesher=watched)
    run_stroke(s, stroke)
    assert len(changes) > 5
    assert max(changes) < 1e-12


@pytest.fixture(scope="module")
def footprint():
    return run_footprint()


def test_footprint_has_no_self_intersections(footprint):
    s = footprint["session"]
    found, pairs, _ = igl.predicates.find_self_intersections(s.vertices, s.faces)
    assert not found and len(pairs) == 0


def test_footprint_keeps_volume_and_prints(footprint):
    assert footprint["tris_before"] <= 20_000
    assert abs(footprint["drift_pct"]) <= 0.05
    assert footprint["print_depth"] >= 0.8 * footprint["press_depth"]
    assert closed_manifold_problems(footprint["session"].vertices, footprint["session"].faces) == []


def test_handprint_keeps_volume_prints_and_does_not_cross_itself():
    from curlsculpt.core.geometry.mesh import self_intersections
    from curlsculpt.core.scenes import run_print
    r = run_print("handprint")
    s = r["session"]
    assert r["scene"] == "handprint" and r["tool"] == "hand" and r["tris_before"] <= 20_000
    assert abs(r["drift_pct"]) <= 0.05
    assert r["print_depth"] >= 0.8 * r["press_depth"]
    assert closed_manifold_problems(s.vertices, s.faces) == []
    assert len(self_intersections(s.vertices, s.faces)) == 0


def test_bad_remesher_settings_are_refused():
    with pytest.raises(ValueError, match="stretch_ratio"):
        Remesher(0.01, stretch_ratio=1.0)
    with pytest.raises(ValueError, match="placement"):
        Remesher(0.01, placement="nearest")
    with pytest.raises(ValueError, match="feature_size"):
        Remesher(-1.0)


def test_split_does_not_report_false_holes_on_a_deep_sphere_press():
    """Regression: the fast split's first look took only the triangles around
    the active vertices; a longest-edge path leaving through a region vertex's
    other triangles was reported as a hole (frame 50 of this press)."""
    from curlsculpt.core.flow.motion import Pose
    from curlsculpt.core.scenes import make_target
    v, f, top = make_target("slab")
    tool = ToolSpec("sphere", SphereSDF(0.3), -0.3)
    start = top + 1.05 * R + 0.3
    s = SculptSession(v, f, tool.sdf, Pose([0, 0, start]), R=R, remesher=Remesher(tool.sdf.spacing))
    for k in range(1, 61):
        s.step(Pose([0.0, 0.0, start - 0.01 * k]))
    assert closed_manifold_problems(s.vertices, s.faces) == []
    assert abs(s.drift_pct) < 0.05


def test_band_detail_refines_under_the_tool_down_to_its_feature_size():
    """Every edge whose midpoint is in the band ends the frame at most the fine length."""
    from curlsculpt.core.flow.motion import Pose
    v, f = earth_slab(30, size=1.2, thickness=0.3)
    tool = ToolSpec("sphere", SphereSDF(0.2), -0.2)
    fine = 0.02
    remesher = Remesher(fine, band_detail=True)
    s = SculptSession(v, f, tool.sdf, Pose([0, 0, 0.2 + 1.05 * R]), R=R, remesher=remesher)
    for k in range(1, 16):
        s.step(Pose([0.0, 0.0, 0.2 + 1.05 * R - 0.01 * k]))
        edges, _ = unique_edges(s.faces)
        mid = 0.5 * (s.vertices[edges[:, 0]] + s.vertices[edges[:, 1]])
        d, _ = tool.sdf.evaluate(mid - s.pose.position)
        length = np.linalg.norm(s.vertices[edges[:, 0]] - s.vertices[edges[:, 1]], axis=1)
        assert length[np.abs(d) < R].max() <= SPLIT_TOLERANCE * fine, f"frame {k}"
    assert fine < remesher.split_length() / 2             # the band really is finer
    assert closed_manifold_problems(s.vertices, s.faces) == []
    assert abs(s.drift_pct) < 0.05
    found, pairs, _ = igl.predicates.find_self_intersections(s.vertices, s.faces)
    assert len(pairs) == 0


def test_deep_drag_leaves_no_vertex_inside_the_tool_and_stays_bounded():
    """Regression: a sphere pressed as deep as its radius and dragged left vertices
    at chord midpoints inside the tool; they never left it, dragged the surface
    through the tool and the slab grew without bound (194k triangles by frame 120,
    50 s for that frame)."""
    v, f = earth_slab(40, size=1.6, thickness=0.5)
    tool = ToolSpec("sphere", SphereSDF(0.3), -0.3)
    remesher = Remesher(tool.sdf.spacing)
    stroke = drag_stroke(tool, R, 0.3, 0.4, 100)
    s = SculptSession(v, f, tool.sdf, stroke[0][0], R=R, remesher=remesher, field="paper")   # the paper's band folds
    inside = []
    for pose, engaged in stroke[1:]:
        s.step(pose, engaged)
        d, _ = tool.sdf.evaluate(s.vertices - s.pose.position)
        inside.append(int((d < 0).sum()))
    assert remesher.pushed_out > 0           # the case arose and was handled
    assert max(inside) == 0
    assert len(s.faces) < 3 * len(f)
    assert closed_manifold_problems(s.vertices, s.faces) == []
    assert incidence_problems(s) == []


def test_flips_raise_the_smallest_angle_of_a_sheared_flat_top():
    """On a flat top, flips only re-triangulate: volume and surface unchanged."""
    from curlsculpt.core.flow.motion import Pose
    v, f = earth_slab(12, size=1.0, thickness=0.3)
    top = np.flatnonzero(v[:, 2] > -1e-12)
    inner = top[np.all(np.abs(v[top, :2]) < 0.5 - 1e-9, axis=1)]    # off the rim
    v = v.copy()
    v[top, 0] += 2.5 * v[top, 1]               # shear: long, thin triangles
    s = SculptSession(v, f, SphereSDF(0.1), Pose([0, 0, 5.0]), R=R)
    before = float(min_angles_deg(s.vertices, s.faces[np.all(np.isin(s.faces, top), axis=1)]).min())
    volume = s.volume
    flips = s.mesh.flip_edges(inner)
    after_faces = s.faces[np.all(np.isin(s.faces, top), axis=1)]
    assert flips > 10
    assert float(min_angles_deg(s.vertices, after_faces).min()) > before + 5.0
    assert abs(s.volume - volume) < 1e-12 * volume
    assert closed_manifold_problems(s.vertices, s.faces) == []
    assert incidence_problems(s) == []
    assert s.mesh.flip_edges(inner) == 0            # nothing left to improve


def test_triangle_cap_stops_splitting():
    v, f = earth_slab(20, size=1.0, thickness=0.3)
    tool = ToolSpec("sphere", SphereSDF(0.2), -0.2)
    stroke = drag_stroke(tool, R, 0.1, 0.3, 30)
    free = SculptSession(v, f, tool.sdf, stroke[0][0], R=R, remesher=Remesher(tool.sdf.spacing))
    growth = [len(free.faces)] + [st.tris for st in run_stroke(free, stroke)]
    cap = len(f) + (growth[-1] - len(f)) // 4
    remesher = Remesher(tool.sdf.spacing, max_triangles=cap)
    s = SculptSession(v, f, tool.sdf, stroke[0][0], R=R, remesher=remesher)
    run_stroke(s, stroke)
    assert remesher.capped and not free.remesher.capped
    assert len(s.faces) <= cap + max(np.diff(growth))   # only the frame that crossed the cap
    assert closed_manifold_problems(s.vertices, s.faces) == []
    with pytest.raises(ValueError, match="max_triangles"):
        Remesher(0.01, max_triangles=0)


def test_bunny_drag_stops_the_stroke_when_the_surface_folds_instead_of_running_away():
    """Regression: a bunny dragged 0.1 deep with band detail went from 96k to
    700k triangles in four frames (12 s a frame), nearly every replayed
    vertex folding a triangle.  The stroke now stops there (the tool goes on
    lifted, nothing deforms) and remeshing stays on for the next stroke."""
    from curlsculpt.core.scenes import make_target
    from curlsculpt.core.tool.spec import make_tool
    v, f, top = make_target("slab")
    spec = make_tool("bunny", max_band=constants.TOOL_GRID_BAND)   # the scenes' band: one grid a run
    stroke = [(p.moved((0, 0, top)), e) for p, e in drag_stroke(spec, R, 0.1, 0.4, 60)][:26]
    remesher = Remesher(spec.sdf.spacing, band_detail=True)
    s = SculptSession(v, f, spec.sdf, stroke[0][0], R=R, remesher=remesher, field="paper")
    # The crossing backstop the stopped stroke's end runs took 79 of this test's 83 s; it is tested on
    # a stopped stroke in test_backstop.py (test_a_stroke_that_ends_engaged_still_gets_the_backstop_at_end_stroke).
    s.backstop = False
    stats = run_stroke(s, stroke)
    assert s.stroke_stopped is not None and "folds" in s.stroke_stopped
    stopped_at = next(i for i, st in enumerate(stats) if not st.engaged)
    assert all(not st.engaged for st in stats[stopped_at:])        # the rest of the stroke is lifted
    assert max(st.tris for st in stats) < 150_000
    assert closed_manifold_problems(s.vertices, s.faces) == []
    s.step(s.pose.moved((0, 0, 0.5)), engaged=False)                # lifting ends the stopped stroke
    assert s.stroke_stopped is None
    s.step(s.pose, engaged=True)                                   # a new stroke remeshes again
    assert remesher.stop_reason is None


# --------------------------------------------------------------------------
# split_longer_than: the remesher's split on plain arrays (the paper's Table 1 refinement)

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


def _budget_drag(budget, splits=None, key="replay_substeps"):
    """(session, remesher, per-frame ``key``) of the sphere dragged 0.15 deep with a replay ``budget`` and
    a split budget ``splits``."""
    v, f = earth_slab(40, size=1.6, thickness=0.4)
    tool = ToolSpec("sphere", SphereSDF(0.3), -0.3)
    remesher = Remesher(tool.sdf.spacing, replay_budget=budget, split_budget=splits)
    stroke = drag_stroke(tool, R, 0.15, 0.3, 20)
    s = SculptSession(v, f, tool.sdf, stroke[0][0], R=R, remesher=remesher)
    # the remesher's budgets apply in the frames of a step with a work budget (one that never binds here)
    work = [getattr(s.step(pose, engaged, work_budget=10**12), key) for pose, engaged in stroke[1:]]
    return s, remesher, work


def test_a_replay_budget_no_frame_reaches_changes_nothing():
    s0, r0, work = _budget_drag(None)
    s1, r1, _ = _budget_drag(max(work) + 1)
    assert r1.deferred == 0
    np.testing.assert_array_equal(s1.faces, s0.faces)
    np.testing.assert_array_equal(s1.vertices, s0.vertices)


def test_a_replay_budget_bounds_each_frames_replay_and_leaves_the_rest_at_their_midpoints():
    _, _, work = _budget_drag(None)
    budget = max(work) // 4
    s, remesher, capped = _budget_drag(budget)
    assert remesher.deferred > 0
    # the last chunk may overrun what was left: by the work of the points the budget paid for
    assert max(capped) < 2 * budget and max(capped) < max(work)
    assert closed_manifold_problems(s.vertices, s.faces) == []
    assert incidence_problems(s) == []
    assert abs(s.drift_pct) < 0.05
    # a vertex left at its midpoint is off the exact surface, as a replay fallback is
    assert len(s.off_surface()) <= remesher.fallbacks + remesher.deferred + remesher.pushed_out


def test_a_split_budget_no_frame_reaches_changes_nothing():
    s0, _, splits = _budget_drag(None, key="splits")
    s1, r1, _ = _budget_drag(None, max(splits) + 1)
    assert r1.split_deferred == 0
    np.testing.assert_array_equal(s1.faces, s0.faces)
    np.testing.assert_array_equal(s1.vertices, s0.vertices)


def test_a_split_budget_bounds_each_frames_splits_and_the_stroke_goes_on():
    _, _, splits = _budget_drag(None, key="splits")
    cap = max(splits) // 3
    s, remesher, capped = _budget_drag(None, cap, key="splits")
    assert remesher.split_deferred > 0 and remesher.stop_reason is None and s.stroke_stopped is None
    assert max(capped) <= cap
    assert sum(capped) > 0.8 * sum(splits)          # the later frames split what the earlier left
    assert closed_manifold_problems(s.vertices, s.faces) == []
    assert incidence_problems(s) == []
    assert abs(s.drift_pct) < 0.05


def test_the_remeshers_budgets_apply_only_to_a_step_with_a_work_budget():
    """A scene file or a demo played in the window (steps without a work budget) remeshes as headless."""
    v, f = earth_slab(40, size=1.6, thickness=0.4)
    tool = ToolSpec("sphere", SphereSDF(0.3), -0.3)
    stroke = drag_stroke(tool, R, 0.15, 0.3, 20)
    meshes = []
    for budget in (None, 1):
        s = SculptSession(v, f, tool.sdf, stroke[0][0], R=R, remesher=Remesher(tool.sdf.spacing, replay_budget=budget,
                                                                               split_budget=budget))
        run_stroke(s, stroke)
        assert s.remesher.deferred == 0 and s.remesher.split_deferred == 0
        meshes.append((s.vertices, s.faces))
    np.testing.assert_array_equal(meshes[0][0], meshes[1][0])
    np.testing.assert_array_equal(meshes[0][1], meshes[1][1])


@pytest.mark.parametrize("budget", [0, -5, 2.5, "many"])
def test_a_bad_replay_or_split_budget_is_refused(budget):
    with pytest.raises(ValueError, match="replay_budget"):
        Remesher(0.01, replay_budget=budget)
    with pytest.raises(ValueError, match="split_budget"):
        Remesher(0.01, split_budget=budget)


def test_a_collapse_that_renumbers_the_mesh_sends_no_flip_far_from_the_tool():
    """Soak seed 11, stroke 83: a collapse fills the rows it frees with the mesh's last rows, and the flips
    then took their seeds by the indices chosen before it.  After a stroke-end backstop the last rows are
    the vertices it made, wherever its region was: the flips re-triangulated faces 1.48 from the fist and
    made 4 crossing pairs there, outside every region the checks look at.  Here the last rows are
    sliver-prone vertices far from the tool, and the frames collapse much more than they split (a base
    length four times the tessellation's): nothing beyond the tool's reach may change."""
    n = 40
    v, f = earth_slab(n, size=1.6, thickness=0.4)
    h = 1.6 / n
    top = (v[:, 2] > -1e-12) & np.all(np.abs(v[:, :2]) < 0.8 - 1e-9, axis=1)
    far = np.flatnonzero(top & (v[:, 0] > 0.55))
    v = v.copy()
    v[far, :2] += np.random.default_rng(0).uniform(-0.3 * h, 0.3 * h, (len(far), 2))    # triangles flips would fix
    order = np.concatenate([np.setdiff1d(np.arange(len(v)), far), far])                  # ... in the last rows
    inverse = np.empty_like(order)
    inverse[order] = np.arange(len(order))
    v, f = v[order], inverse[f]
    tool = ToolSpec("sphere", SphereSDF(0.3), -0.3)
    remesher = Remesher(tool.sdf.spacing, base_length=4 * h)
    stroke = [(p.moved((-0.55, 0.0, 0.0)), e) for p, e in drag_stroke(tool, R, 0.08, 0.2, 20)]
    s = SculptSession(v, f, tool.sdf, stroke[0][0], R=R, remesher=remesher)
    reach = max(p.position[0] for p, _ in stroke) + tool.sdf.bounding_radius + s.band_max + remesher.split_length()
    assert reach < 0.55

    def far_faces():
        corners = s.vertices[s.faces]
        return {tuple(sorted(map(tuple, c))) for c in corners[corners[:, :, 0].min(axis=1) > reach]}

    before = far_faces()
    collapses = splits = 0
    for pose, engaged in stroke[1:]:
        st = s.step(pose, engaged)
        collapses, splits = collapses + st.collapses, splits + st.splits
    assert collapses > 2 * splits + 100                  # the frames renumber: more rows freed than made
    assert far_faces() == before
    assert closed_manifold_problems(s.vertices, s.faces) == []
    assert incidence_problems(s) == []
