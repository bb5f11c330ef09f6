"""Tools ready for sessions: library meshes become signed-distance grids."""
import numpy as np
import pytest

from curlsculpt.core.tool.spec import make_tool


def test_open_hand_implicit_sdf_agrees_with_grid_of_shipped_mesh():
    from curlsculpt.core.tool.library import load_tool
    spec = make_tool("hand", max_band=0.1)
    implicit = load_tool("hand").implicit
    grid = spec.sdf
    rng = np.random.default_rng(30)
    lo, hi = spec.vertices.min(axis=0) - 0.08, spec.vertices.max(axis=0) + 0.08
    p = rng.uniform(lo, hi, size=(20000, 3))
    d_grid, _ = grid.evaluate(p)
    d_exact = implicit(p)
    # Outside the hand the implicit function is the distance (up to the blends' rounding).
    band = (d_exact > 0) & (d_exact < 0.08)
    assert band.sum() > 2000
    assert np.abs(d_grid[band] - d_exact[band]).max() <= grid.spacing
    # Inside, where the pieces overlap, it is a lower bound on the depth: never deeper than the mesh's.
    inside = d_exact <= 0
    assert inside.sum() > 500
    assert np.all(d_grid[inside] <= d_exact[inside] + grid.spacing)


def test_foot_alias_and_tool_geometry():
    spec = make_tool("foot")
    assert spec.name == "foot_left"
    assert spec.lowest == pytest.approx(spec.vertices[:, 2].min())
    d, _ = spec.sdf.evaluate(spec.vertices)
    assert np.abs(d).max() < 0.5 * spec.sdf.spacing  # zero set within half a cell of every vertex


def test_sphere_tool_is_analytic():
    spec = make_tool("sphere", size=0.25)
    assert spec.sdf.radius == 0.25 and spec.lowest == -0.25 and spec.vertices is None


def test_unknown_tool_lists_known_ones():
    with pytest.raises(ValueError, match="bunny"):
        make_tool("teapot")
