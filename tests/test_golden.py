"""Golden figures of the engine, pinned so that a refactor that claims to
change no behaviour shows it: the same triangle counts, splits, collapses
and drift to the last digits, from the same commands a user runs.

These are regression pins, not physics: a change that is meant to alter
the remeshing updates them in its own commit and says why.
"""
import pytest

from curlsculpt.core.studies.bench import drag_table
from curlsculpt.core.scenes import run_footprint

#: ``curlsculpt bench --drag-table``: (depth, triangles after, crossing pairs).
#: The remesher coarsens the drag's trail (Remesher.coarsen_ratio, issue 14):
#: before it, (0.1, 22812, 0), (0.12, 23762, 0), (0.15, 38026, 17494), (0.3, 33874, 7867).
pytestmark = pytest.mark.golden

#: The flips take their seeds only where a collapse left the vertex chosen in its row
#: (``remesher.flip_seeds_after_renumbering``, soak seed 11's stroke 83): before it, (0.1, 20552, 0),
#: (0.12, 21236, 0), (0.15, 35268, 17492), (0.3, 32486, 7587).
DRAG_GOLDEN = [(0.1, 20564, 0), (0.12, 21240, 0), (0.15, 35268, 17472), (0.3, 32458, 7571)]


def test_drag_table_triangle_counts_and_crossings_are_unchanged():
    rows = drag_table()
    got = [(r["depth"], r["tris_after"], r["self_intersections"]) for r in rows]
    assert got == DRAG_GOLDEN
    assert all(r["closed_manifold"] and r["vertices_inside_tool"] == 0 for r in rows)


#: ``curlsculpt run footprint --field paper``.  The feet are Loop-subdivided twice on loading (issue 13: the
#: files' heel facets printed a sawtooth); with the files' feet: 61946, 22832, 186, 0.0007019748556880144.
#: The feet's distance grids are built for the band 0.3 (``constants.TOOL_GRID_BAND``, the lever
#: band's widest; 0.2 before): their cells lie elsewhere, and the paper's field prints with
#: 61332, 22465, 126 on grids built for 0.2.  The flips' seeds after a collapse (above): before it,
#: 61320, 22458, 125 and drift 0.0006894719903893786 (the print depth the same, 0.0711).
FOOTPRINT_GOLDEN = (16654, 61330, 22461, 123)


def test_footprint_figures_are_unchanged():
    r = run_footprint(field="paper")
    assert (r["tris_before"], r["tris_after"], r["splits"], r["collapses"]) == FOOTPRINT_GOLDEN
    assert r["drift_pct"] == pytest.approx(0.000684442854947953, rel=1e-6)


#: ``curlsculpt run footprint``: the product's field, the lever band (issue 22).
LEVER_FOOTPRINT_GOLDEN = (16654, 50672, 17018, 9)


def test_lever_band_footprint_figures_are_unchanged():
    r = run_footprint()
    assert r["field"] == "lever"
    assert (r["tris_before"], r["tris_after"], r["splits"], r["collapses"]) == LEVER_FOOTPRINT_GOLDEN
    assert r["drift_pct"] == pytest.approx(0.0011594397924419295, rel=1e-6)
    assert r["crossings_resolved"] == 0
