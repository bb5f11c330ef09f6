"""curlsculpt.core.sculpt.effect_stroke: an effect applied over time, refined where it stretches."""
import numpy as np
import pytest

from curlsculpt.core.flow.effects import Effect, effect_for
from curlsculpt.core.geometry.crossings import find_crossings
from curlsculpt.core.geometry.mesh import (
    closed_manifold_problems,
    median_edge_length,
    self_intersections,
    signed_volume,
)
from curlsculpt.core.scenes import make_target
from curlsculpt.core.sculpt.effect_stroke import EffectStroke
from curlsculpt.core.tool.library import load_target


def _edges(faces):
    e = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    return np.unique(e, axis=0)


def test_twisting_a_rod_turns_its_ends_by_the_angle_and_keeps_it_closed():
    v, f = load_target("rod")                          # along x, from -1 to 1
    e = Effect("twist", (1, 0, 0), (0, 0, 0), rate=np.pi)   # half a turn per unit of x and time
    # Every moved edge over the length splits (stretch_ratio=None): the twist stretches the rod's
    # edges by only about 5 %, under the default stretch test; tests/test_growth.py tests that one.
    stroke = EffectStroke(v, f, e, split_length=1.5 * median_edge_length(v, f), stretch_ratio=None)
    for _ in range(50):
        stroke.advance(0.01)                           # t = 0.5: the ends turn by +-pi/2
    V, F = stroke.vertices, stroke.faces
    end = np.flatnonzero(np.isclose(stroke.rest[:, 0], 1.0)
                         & (np.linalg.norm(stroke.rest[:, 1:], axis=1) > 1e-9))   # off the axis
    a0 = np.arctan2(stroke.rest[end, 2], stroke.rest[end, 1])
    a1 = np.arctan2(V[end, 2], V[end, 1])
    np.testing.assert_allclose(np.angle(np.exp(1j * (a1 - a0))), np.pi / 2, atol=1e-9)
    np.testing.assert_allclose(V, e.flow(stroke.rest, stroke.t), atol=0)   # every vertex on the exact flow
    assert stroke.splits > 0 and len(F) > len(f)
    assert closed_manifold_problems(V, F) == []
    assert len(self_intersections(V, F)) == 0
    assert abs(signed_volume(V, F) / signed_volume(v, f) - 1) < 5e-4
    for _ in range(50):
        stroke.advance(-0.01)                          # and back: the refined rod is straight again
    np.testing.assert_allclose(stroke.vertices, stroke.rest, atol=1e-12)


@pytest.mark.parametrize("stretch_ratio", [1.02, None])
def test_no_edge_the_effect_moves_is_left_too_long(stretch_ratio):
    v, f, _ = make_target("pawn")
    split = 1.2 * median_edge_length(v, f)
    effect = effect_for(v, "bend", fastest_turn=np.radians(4.0))
    stroke = EffectStroke(v, f, effect, split_length=split, stretch_ratio=stretch_ratio)
    for _ in range(12):
        stroke.advance(1.0)
        V, R, F = stroke.vertices, stroke.rest, stroke.faces
        e = _edges(F)
        moving = (effect.angular_speed(R) != 0)[e].any(axis=1)
        length = np.linalg.norm(V[e[:, 0]] - V[e[:, 1]], axis=1)
        limit = np.full(len(e), split)
        if stretch_ratio is not None:
            limit = np.maximum(limit, stretch_ratio * np.linalg.norm(R[e[:, 0]] - R[e[:, 1]], axis=1))
        assert not np.any(moving & (length > limit))
    np.testing.assert_allclose(V, effect.flow(R, stroke.t), atol=0)
    assert stroke.splits > 0 and closed_manifold_problems(V, F) == []
    assert len(find_crossings(V, F)) == 0


def test_coarsening_every_step_or_every_fourth_gives_sound_meshes_of_like_size():
    v, f, _ = make_target("pawn")
    split = 1.5 * median_edge_length(v, f)
    out = {}
    for every in (1, 4):
        stroke = EffectStroke(v, f, effect_for(v, "bend", fastest_turn=np.radians(3.0)), split_length=split,
                              coarsen_every=every)
        for _ in range(40):
            stroke.advance(1.0)
        assert stroke.collapses > 0
        assert closed_manifold_problems(stroke.vertices, stroke.faces) == []
        assert len(find_crossings(stroke.vertices, stroke.faces)) == 0
        out[every] = len(stroke.faces)
    assert abs(out[4] - out[1]) < 0.05 * out[1]


def test_a_stroke_that_reaches_its_budget_stops_splitting():
    v, f, _ = make_target("pawn")
    stroke = EffectStroke(v, f, effect_for(v, "bend", fastest_turn=np.radians(6.0)),
                          split_length=0.8 * median_edge_length(v, f), max_triangles=len(f) + 500)
    for _ in range(20):
        stroke.advance(1.0)
    assert stroke.capped
    grown = len(stroke.faces)
    stroke.advance(1.0)
    assert len(stroke.faces) == grown and closed_manifold_problems(stroke.vertices, stroke.faces) == []


def test_one_step_does_not_split_past_max_triangles():
    """Regression: the budget was checked only before a step's splits, so one step went past it
    (the pawn's bend below: 10,250 allowed, 12,544 after its first step)."""
    v, f, _ = make_target("pawn")
    effect = effect_for(v, "bend", fastest_turn=np.radians(6.0))
    for budget in (len(f) + 1, len(f) + 10, len(f) + 501):
        stroke = EffectStroke(v, f, effect, split_length=0.8 * median_edge_length(v, f), max_triangles=budget)
        for _ in range(3):
            stroke.advance(1.0)
            assert len(stroke.faces) <= budget
        assert stroke.capped and len(stroke.faces) >= budget - 1
        assert closed_manifold_problems(stroke.vertices, stroke.faces) == []
        np.testing.assert_array_equal(stroke.vertices, effect.flow(stroke.rest, stroke.t))


def test_bad_strokes_are_refused():
    v, f = load_target("rod")
    twist = Effect("twist", (1, 0, 0), (0, 0, 0), 1.0)
    with pytest.raises(ValueError, match="target"):
        EffectStroke(v, f[:-1], twist)
    with pytest.raises(TypeError, match="Effect"):
        EffectStroke(v, f, "twist")
    with pytest.raises(ValueError, match="finite"):
        EffectStroke(v, f, twist).advance(np.inf)
    with pytest.raises(ValueError, match="coarsen_every"):
        EffectStroke(v, f, twist, coarsen_every=0)
