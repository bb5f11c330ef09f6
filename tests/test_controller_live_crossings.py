"""The controller's live crossings figure (app/controller/live_crossings.py) against the exact check."""
import numpy as np

from curlsculpt.app.controller import FieldSettings, SculptController
from curlsculpt.core.scenes import press_stroke
from curlsculpt.core.tool.spec import make_tool


def test_stroke_crossings_come_from_the_live_check_and_clear_on_undo():
    """The default foot press folds the slab (the live check, on its thread, sees it
    while the stroke goes on); the sphere press does not; undo clears the figure.  The
    paper's field: the lever band's foot press leaves no crossing to see."""
    for name, crosses in (("sphere", False), ("foot", True)):
        tool = make_tool(name)
        c = SculptController(tool, settings=FieldSettings(field="paper", R=0.1))   # the foot press, R 0.1
        seen = 0
        c.play_stroke([(p.moved((0, 0, c.session.vertices[:, 2].max())), e)
                       for p, e in press_stroke(tool, c.R, min(tool.height / 3, 0.15), 60)])
        for _ in range(4000):
            if not c.playing:
                break
            c.tick()
            seen = max(seen, c.stroke_crossings)
        seen = max(seen, c.finish_live_check())      # the live check covers every frame, a few frames behind
        assert (seen > 0) == crosses
        assert c.undo() and c.stroke_crossings == 0


def test_live_check_counts_what_the_exact_check_of_the_region_finds():
    """The live check's count over the swept region equals find_crossings over the same faces."""
    from curlsculpt.app.live_check import LiveCrossingCheck, crossings_in_region
    from curlsculpt.core.geometry.crossings import find_crossings
    tool = make_tool("foot")
    c = SculptController(tool, settings=FieldSettings(field="paper", R=0.1))   # the paper's field at R 0.1: it crosses
    c.session.backstop = False                       # left as it crossed, for the checks to count
    c.play_stroke([(p.moved((0, 0, c.session.vertices[:, 2].max())), e)
                   for p, e in press_stroke(tool, c.R, min(tool.height / 3, 0.15), 60)])
    while c.playing:
        c.tick()
    s = c.session
    everything = np.array([0.0, 0.0, 0.0, 1e3])
    assert crossings_in_region(s.vertices, s.faces, everything) == len(find_crossings(s.vertices, s.faces)) > 0
    check = LiveCrossingCheck()
    assert check.submit("g", s.vertices, s.faces, everything) and not check.submit("h", s.vertices, s.faces,
                                                                                     everything)
    check.wait()
    assert check.poll() == ("g", len(find_crossings(s.vertices, s.faces))) and check.poll() is None
    far = np.array([50.0, 50.0, 50.0, 0.1])
    assert crossings_in_region(s.vertices, s.faces, far) == 0
