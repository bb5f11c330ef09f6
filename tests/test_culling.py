"""curlsculpt.core.sculpt.culling: the band cull, plain and through the cell index, and the trail ring."""
import numpy as np

from curlsculpt.core.scenes import press_stroke, run_stroke
from curlsculpt.core.sculpt.session import SculptSession


R = 0.1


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


def test_session_with_cull_index_deforms_exactly_like_plain_cull(monkeypatch, slab40, sphere_tool):
    from curlsculpt.core import constants
    v, f = slab40
    tool = sphere_tool
    stroke = press_stroke(tool, R, 0.1, 30)
    plain = SculptSession(v, f, tool.sdf, stroke[0][0], R=R)
    run_stroke(plain, stroke)
    monkeypatch.setattr(constants, "CULL_INDEX_MIN_VERTICES", 0)
    indexed = SculptSession(v, f, tool.sdf, stroke[0][0], R=R)
    run_stroke(indexed, stroke)
    assert indexed.culler.indexed
    np.testing.assert_array_equal(indexed.vertices, plain.vertices)
    assert indexed.volume == plain.volume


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
