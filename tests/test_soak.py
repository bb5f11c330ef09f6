"""curlsculpt.app.studies.soak: random strokes through the controller, headless."""
import pytest

from curlsculpt.app.studies.soak import soak


def test_a_short_soak_runs_every_kind_of_stroke_without_an_exception(monkeypatch):
    # R from the upper half of the slider and strokes at most 0.3 of the tool's height deep: the stroke
    # kinds are what this test is for, not the pleats of a deep drag at a small R, whose backstop takes
    # minutes in the worker (docs/benchmarks.md, "Soak"); `bench --soak` draws from the whole range.
    # Seed 1 draws a drag, a press, a drag, a reset and an effect: four of the six kinds in five strokes.
    import curlsculpt.app.studies.soak as soak_module
    monkeypatch.setattr(soak_module, "SLOW_TICK_MS", 0.0)        # every tick is logged with its stages
    result = soak(strokes=5, seed=1, tools=["sphere"], warm=False, r_range=(0.1, 0.2), depth_range=(0.05, 0.3))
    rows = result["rows"]
    assert result["exceptions"] == 0, result["exception_samples"]
    assert len(rows) == 5 and {r["kind"] for r in rows} >= {"press", "drag", "reset", "effect"}
    assert result["not_closed"] == 0 and all(r["closed"] for r in rows)
    assert result["stopped"] == sum(r["stopped"] is not None for r in rows)
    assert result["most_triangles"] == max([16654] + [r["tris"] for r in rows])   # the default slab, then each stroke
    assert result["worst_stroke_drift_pct"] == max(abs(r["stroke_drift_pct"]) for r in rows
                                                   if r["kind"] in ("press", "drag", "effect"))
    assert 0 <= result["crossed"] <= sum(1 for r in rows if r["crossings"])
    assert result["slowest_tick_ms"] == max(r["slowest_tick_ms"] for r in rows if "slowest_tick_ms" in r)
    # the slowest tick's engine parts (its frame's StepStats.ms) are within the tick's own time
    stroked = [r for r in rows if r["kind"] in ("press", "drag")]
    assert all(r["slowest_tick_parts"] for r in stroked)
    assert all(sum(r["slowest_tick_parts"].values()) <= r["slowest_tick_ms"] + 0.5 for r in rows
               if "slowest_tick_parts" in r)
    # each tick logged: the slowest among them, and the remesher's own stages and the collector within each
    for r in stroked:
        assert max(t["ms"] for t in r["slow_ticks"]) == pytest.approx(r["slowest_tick_ms"], abs=0.05)
        assert all(set(t["remesher_ms"]) == {"split", "collapse", "flip", "coarsen"} for t in r["slow_ticks"])
        assert all(sum(t["remesher_ms"].values()) <= t["ms"] + 0.1 and 0 <= t["gc_ms"] <= t["ms"] + 0.1
                   for t in r["slow_ticks"])
        assert any(t["remesher_ms"]["split"] > 0 for t in r["slow_ticks"])
        # the ticking thread's CPU time is part of the process's (the two clocks are read a moment
        # apart, and the process's sums its threads less finely: a millisecond's slack)
        assert all(0 <= t["thread_cpu_ms"] <= t["process_cpu_ms"] + 1.0 and t["steal_ms"] >= 0
                   for t in r["slow_ticks"])


@pytest.mark.parametrize("kwargs, match", [
    (dict(r_range=(0.5, 0.1)), "r_range"),
    (dict(depth_range=(0.0, 0.5)), "depth_range"),
    (dict(depth_range=(0.2, 1.5)), "depth_range"),
    (dict(strokes=0), "strokes"),
])
def test_bad_soak_settings_raise_value_error_saying_what_it_got(kwargs, match):
    with pytest.raises(ValueError, match=match):
        soak(warm=False, **kwargs)


def test_a_stroke_that_crossed_is_saved_for_a_look_after_the_run(tmp_path, monkeypatch):
    """Soak seed 11, stroke 127 crossed, and a second run parted before it (the give-up is on the wall
    clock): with ``save_crossed`` such a stroke is written, its mesh before and after and its poses."""
    import numpy as np

    import curlsculpt.app.studies.soak as soak_module
    real = soak_module.find_crossings
    fake = np.array([[0, 1]], np.int64)
    monkeypatch.setattr(soak_module, "find_crossings", lambda v, f: fake)    # every stroke "crosses"
    result = soak(strokes=2, seed=1, tools=["sphere"], warm=False, r_range=(0.1, 0.2), depth_range=(0.05, 0.3),
                  save_crossed=tmp_path)
    rows = result["rows"]
    assert rows[0]["kind"] == "drag" and result["crossed"] == 1               # the next began crossed
    assert [p.name for p in tmp_path.iterdir()] == ["stroke0.npz"]
    saved = np.load(tmp_path / "stroke0.npz")
    assert len(saved["before_faces"]) == 16654 and len(saved["after_faces"]) == rows[0]["tris"]
    assert np.array_equal(saved["pairs"], fake)
    k = len(saved["positions"])
    assert saved["rotations"].shape == (k, 3, 3) and saved["engaged"].shape == (k,) and saved["engaged"].any()
    assert float(saved["R"]) == rows[0]["R"] and str(saved["tool"]) == "sphere" and str(saved["kind"]) == "drag"
    assert len(real(saved["after_vertices"], saved["after_faces"])) == 0        # the real check: it did not cross


def test_soak_strokes_go_no_deeper_than_the_windows_floor_lets_a_user():
    """Soak seed 11's worst stroke in three runs (0.055-0.059 %, a fold stop headless) was the sphere
    dragged 1.74 at 0.46 deep in the 0.5-thick slab, its lowest point 0.04 above the slab's bottom.
    Keys and the pointer stop an engaged tool R above that bottom (``LoadedTarget.floor``); the
    soak plays what a user can do, so its drawn depths stop there too, and shallower ones are kept."""
    import numpy as np

    from curlsculpt.app.brush import lowest_along
    from curlsculpt.app.controller import TOOL_BAND, SculptController
    from curlsculpt.app.studies.soak import _stroke
    from curlsculpt.core.tool.spec import make_tool
    c = SculptController()
    spec = make_tool("sphere", max_band=TOOL_BAND)
    up = np.array([0.0, 0.0, 1.0])
    floor = float(c.session.vertices[:, 2].min()) + 0.1
    for depth_range, floored in (((1.0, 1.0), True), ((0.2, 0.2), False)):
        stroke, params = _stroke(c, spec, np.random.default_rng(0), "drag", (0.1, 0.1), depth_range)
        lowest = min(p.position[2] + lowest_along(spec, p.rotation, up) for p, engaged in stroke if engaged)
        assert params["floored"] is floored and c.target.floor == pytest.approx(floor, abs=1e-12)
        if floored:                                 # a tool height deep is through the 0.5-thick slab
            assert lowest == pytest.approx(floor, abs=1e-9) and params["depth"] < spec.height
        else:
            assert lowest > floor and params["depth"] == pytest.approx(0.2 * spec.height)
    c.target.bottom = 0.0                          # the top (z = 0) now lies R under the floor, as in a dug pit
    stroke, params = _stroke(c, spec, np.random.default_rng(0), "press", (0.1, 0.1), (0.2, 0.2))
    lowest = min(p.position[2] + lowest_along(spec, p.rotation, up) for p, engaged in stroke if engaged)
    assert params["floored"] and lowest == pytest.approx(c.target.floor, abs=1e-9)    # held at the floor


def test_a_tick_over_the_slow_tick_bound_is_logged_with_the_kernels_it_compiled(monkeypatch):
    """Soak seed 11's one tick over 250 ms (617 ms, stroke 80) did not come back when the stroke was
    replayed from a capture, whose kernels numba had cached by then: a tick that compiles a kernel for
    a new argument type now says so (``compiled``), beside the remesher's stages and the collector."""
    import sys
    import types

    import numba
    import numpy as np

    import curlsculpt.app.studies.soak as soak_module

    module = types.ModuleType("curlsculpt._soak_test_kernels")

    @numba.njit
    def twice(x):
        return 2 * x

    module.twice = twice
    monkeypatch.setitem(sys.modules, module.__name__, module)
    monkeypatch.setattr(soak_module, "SLOW_TICK_MS", 0.0)        # every tick is logged

    class Session:
        remesher = None
        faces = np.zeros((4, 3), np.int64)

    class LiveCheck:
        held = False

        def hold(self):
            self.held = True

        def release(self):
            self.held = False

    class Controller:
        session_now = Session()     # what a tick reads, without waiting for a backstop (as the soak's ticks)
        argument = 1.5
        live_check = LiveCheck()
        held_in_tick = []

        @property
        def session(self):          # waits for a stroke-end check: the first version's log blocked each tick so
            raise AssertionError("SlowestTick.tick waited for the session")

        def tick(self):
            self.held_in_tick.append(self.live_check.held)
            twice(self.argument)

    c, slowest = Controller(), soak_module.SlowestTick()
    name = f"{twice.py_func.__module__}.twice"
    slowest.tick(c)                 # compiles twice(float64)
    slowest.tick(c)                 # the same type: nothing new
    c.argument = 3                  # int64: a new signature
    slowest.tick(c)
    assert [t["compiled"] for t in slowest.slow] == [[name], [], [name]]
    assert all(t["tris"] == 4 and t["remesher_ms"] == {} and t["parts"] == {} for t in slowest.slow)
    assert slowest.ms == pytest.approx(max(t["ms"] for t in slowest.slow), abs=0.05)


def test_the_soak_holds_the_live_check_through_each_tick_as_the_window_does():
    """Soak seed 11, stroke 80: a tick whose own thread computed 107 ms took 640 ms (replay 569 ms), the
    process's other threads busy meanwhile.  The window holds the live crossing check from the start
    of a tick to its draw (``MainWindow.tick``); the soak did not, so the check of the stroke's region
    ran on the second core beside the engine's two threads.  The soak's ticks hold it now."""
    import numpy as np

    from curlsculpt.app.controller import SculptController
    from curlsculpt.app.studies.soak import SlowestTick
    c = SculptController()
    gate = c.live_check.gate
    held = []
    real_tick = c._tick

    def tick():
        held.append(not gate.is_set())
        return real_tick()

    c._tick = tick
    slowest = SlowestTick()
    for _ in range(3):
        slowest.tick(c)
    assert held == [True, True, True] and gate.is_set()
    assert np.isfinite(slowest.ms)


def test_a_stroke_the_engine_stopped_is_reported_in_its_row(monkeypatch):
    """The rows read the session's ``stroke_stopped`` after each tick, but the controller's tick lifts a
    stopped stroke's tool and that clears it: no row said ``stopped``, though the fold stop had ended
    seed 1's stroke 150.  A fold stop made to fire at the first split must be reported."""
    import curlsculpt.core.sculpt.remesher as remesher_module
    monkeypatch.setattr(remesher_module, "FOLD_STOP_MIN", 1)
    monkeypatch.setattr(remesher_module, "FOLD_STOP_FRACTION", -1.0)     # any frame that splits stops
    result = soak(strokes=1, seed=1, tools=["sphere"], warm=False, r_range=(0.1, 0.2), depth_range=(0.2, 0.3))
    row = result["rows"][0]
    assert row["kind"] == "drag"
    assert row["stopped"].startswith("stroke stopped: the surface folds around the tool")
    assert result["stopped"] == 1


def test_a_reset_is_not_counted_as_a_strokes_drift():
    """Soak seed 1, stroke 146: a reset, which puts back the target as loaded, showed the cumulative drift it
    took away (-0.039 %) as its own and was the run's worst stroke drift.  Seed 1's fourth stroke is a reset
    after three that drift; the worst stroke drift is that of the strokes."""
    result = soak(strokes=4, seed=1, tools=["sphere"], warm=False, r_range=(0.1, 0.2), depth_range=(0.05, 0.3))
    rows = result["rows"]
    assert [r["kind"] for r in rows] == ["drag", "press", "drag", "reset"]
    assert rows[3]["stroke_drift_pct"] == pytest.approx(-100.0 * (1.0 - 1.0 / (1.0 + rows[2]["cumulative_drift_pct"] / 100.0)))
    assert abs(rows[3]["stroke_drift_pct"]) > 0.0
    assert result["worst_stroke_drift_pct"] == max(abs(r["stroke_drift_pct"]) for r in rows[:3])
    assert rows[3]["cumulative_drift_pct"] == 0.0
