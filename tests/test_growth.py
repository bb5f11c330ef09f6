"""Bounded growth (issue 14): the remesher coarsens the tool's trail, strokes have budgets,
effects refine only what they stretch."""
import numpy as np
import pytest

from curlsculpt.core.studies.bench import repeated_drags
from curlsculpt.core.flow.effects import effect_for
from curlsculpt.core.geometry.crossings import find_crossings
from curlsculpt.core.geometry.mesh import closed_manifold_problems, median_edge_length, signed_volume
from curlsculpt.core.geometry.shapes import earth_slab
from curlsculpt.core.scenes import drag_stroke, make_target, run_stroke
from curlsculpt.core.sculpt.effect_stroke import EffectStroke
from curlsculpt.core.sculpt.remesher import Remesher
from curlsculpt.core.sculpt.session import SculptSession
from curlsculpt.core.tool.sdf import SphereSDF
from curlsculpt.core.tool.spec import ToolSpec

R = 0.1
TOOL = ToolSpec("sphere", SphereSDF(0.3), -0.3)


def _drag(**remesher_kw):
    """A shallow sphere drag (0.05 deep, 0.6 long) across a small slab; returns (session, remesher)."""
    v, f = earth_slab(40, size=1.6, thickness=0.4)
    remesher = Remesher(TOOL.sdf.spacing, **remesher_kw)
    stroke = [(p.moved((-0.3, 0.0, 0.0)), e) for p, e in drag_stroke(TOOL, R, 0.05, 0.6, 60, lift_frames=8)]
    s = SculptSession(v, f, TOOL.sdf, stroke[0][0], R=R, remesher=remesher)
    run_stroke(s, stroke)
    return s, remesher


@pytest.fixture(scope="module")
def drags():
    return _drag(coarsen_ratio=None), _drag()


def test_coarsening_the_trail_saves_triangles_and_keeps_the_surface_sound(drags):
    (plain, _), (coarse, remesher) = drags
    assert remesher.coarsened > 0
    assert len(coarse.faces) < len(plain.faces)
    assert closed_manifold_problems(coarse.vertices, coarse.faces) == []
    assert len(find_crossings(coarse.vertices, coarse.faces)) == 0
    # The books kept in place agree with the mesh, and the volume is kept as well as without coarsening.
    assert coarse.volume == pytest.approx(signed_volume(coarse.vertices, coarse.faces), rel=1e-12)
    assert abs(coarse.drift_pct) < 0.01


def test_merged_vertices_lie_on_the_exact_surface(drags):
    _, (coarse, remesher) = drags
    # Every vertex off the exact surface is one the remesher kept at a midpoint or pushed out of the tool;
    # coarsening adds only the merged vertices whose exact position would make triangles cross.
    assert len(coarse.off_surface()) <= remesher.fallbacks + remesher.pushed_out + remesher.coarsen_kept


def test_coarsening_keeps_the_shape():
    import igl
    (plain, _), (coarse, _) = _drag(coarsen_ratio=None), _drag()
    base = median_edge_length(*earth_slab(40, size=1.6, thickness=0.4))
    d2, _, _ = igl.point_mesh_squared_distance(coarse.vertices, plain.vertices, plain.faces)
    # Chords over the coarser edges leave the exact surface by a small fraction of an edge.
    assert np.sqrt(d2.max()) < 0.25 * base
    assert coarse.vertices[:, 2].max() == pytest.approx(plain.vertices[:, 2].max(), abs=0.02 * base)


def test_the_trail_lists_only_what_the_sculpting_moved_behind_the_tool(drags):
    _, (s, remesher) = drags
    heading = np.array([1.0, 0.0, 0.0])                  # the way the drag went
    trail = remesher.trail(s, heading)
    assert len(trail) and np.all(np.any(s.vertices[trail] != s.rest[trail], axis=1))
    centre = s.pose.position
    reach = s.tool.bounding_radius + s.R
    assert np.all(np.linalg.norm(s.vertices[trail] - centre, axis=1) >= reach + remesher.trail_margin
                  * remesher.split_length())
    assert np.all((s.vertices[trail] - centre) @ heading <= 0)
    assert len(remesher.trail(s, np.zeros(3))) == 0     # turning in place: nothing is behind


def test_the_stroke_budget_ends_the_stroke_and_the_next_stroke_goes_on():
    s, remesher = _drag(stroke_triangles=300)
    assert s.stroke_stopped is None                     # the lift ended the stopped stroke
    assert remesher.stop_reason is not None and "one stroke may add" in remesher.stop_reason
    v, f = earth_slab(40, size=1.6, thickness=0.4)
    assert len(s.faces) - len(f) <= 300
    grown = len(s.faces)
    stroke = [(p.moved((0.3, 0.3, 0.0)), e) for p, e in drag_stroke(TOOL, R, 0.05, 0.3, 30)]
    s.step(stroke[0][0], False)
    run_stroke(s, stroke)
    assert len(s.faces) > grown                         # a new stroke, a new budget


def test_repeated_strokes_stay_bounded_with_coarsening():
    before = repeated_drags(Remesher(TOOL.sdf.spacing, coarsen_ratio=None), strokes=4, n=40, frames=50)
    after = repeated_drags(Remesher(TOOL.sdf.spacing), strokes=4, n=40, frames=50)
    assert after[1][-1] < before[1][-1]
    assert len(find_crossings(after[0].vertices, after[0].faces)) == 0


@pytest.mark.parametrize("kw, name", [(dict(coarsen_ratio=1.0), "coarsen_ratio"),
                                      (dict(coarsen_turn_deg=0), "coarsen_turn_deg"),
                                      (dict(coarsen_flat_deg=95), "coarsen_flat_deg"),
                                      (dict(coarsen_new_edge=1.5), "coarsen_new_edge"),
                                      (dict(coarsen_min_angle_deg=70), "coarsen_min_angle_deg"),
                                      (dict(stroke_triangles=0), "stroke_triangles"),
                                      (dict(stroke_triangles=2.5), "stroke_triangles")])
def test_bad_budgets_and_coarsening_settings_are_refused_by_name(kw, name):
    with pytest.raises(ValueError, match=name):
        Remesher(0.01, **kw)


@pytest.fixture(scope="module")
def bends():
    v, f, _ = make_target("pawn")
    split = 1.5 * median_edge_length(v, f)
    out = {}
    for label, kw in (("length", dict(stretch_ratio=None, coarsen_ratio=None)), ("stretch", dict(coarsen_ratio=None)),
                      ("default", {})):
        stroke = EffectStroke(v, f, effect_for(v, "bend", fastest_turn=np.radians(3.0)), split_length=split, **kw)
        for _ in range(60):
            stroke.advance(1.0)
        out[label] = stroke
    return v, f, out


def test_an_effect_splits_only_what_it_stretches_and_coarsens_what_it_made(bends):
    v, f, out = bends
    assert len(out["default"].faces) < len(out["stretch"].faces) < len(out["length"].faces)
    assert out["default"].collapses > 0
    for stroke in out.values():
        V, F = stroke.vertices, stroke.faces
        np.testing.assert_allclose(V, stroke.effect.flow(stroke.rest, stroke.t), atol=0)   # all on the exact flow
        assert closed_manifold_problems(V, F) == []
        assert len(find_crossings(V, F)) == 0
        assert abs(signed_volume(V, F) / signed_volume(v, f) - 1) < 1e-3


def test_an_unstretched_edge_is_not_split_however_long():
    v, f, _ = make_target("pawn")
    # A rotation moves every vertex rigidly: with the stretch test nothing splits, without it the long edges do.
    rotate = effect_for(v, "rotate", fastest_turn=0.1)
    short = 0.5 * median_edge_length(v, f)
    kept = EffectStroke(v, f, rotate, split_length=short)
    split = EffectStroke(v, f, rotate, split_length=short, stretch_ratio=None)
    kept.advance(1.0)
    split.advance(1.0)
    assert kept.splits == 0 and split.splits > 0


def test_the_effect_budget_is_refused_when_bad():
    v, f, _ = make_target("pawn")
    e = effect_for(v, "bend")
    for kw, name in ((dict(max_triangles=0), "max_triangles"), (dict(stretch_ratio=0.5), "stretch_ratio"),
                     (dict(coarsen_ratio=0.9), "coarsen_ratio")):
        with pytest.raises(ValueError, match=name):
            EffectStroke(v, f, e, split_length=0.01, **kw)
