"""Helpers of the controller's tests (tests/test_controller*.py): tick a SculptController to the end
of what it plays, and a clock the test moves by hand.  Not a test module (no ``test_`` prefix)."""


def tick_until_done(c, limit=2000):
    """Tick ``c`` until the stroke playing ends; fail after ``limit`` ticks."""
    for _ in range(limit):
        if not c.playing:
            return
        c.tick()
    raise AssertionError("the stroke did not finish")


def play_to_end(c, stroke, limit=2000):
    """Play ``stroke`` ([(Pose, engaged), ...]) on ``c`` to its end."""
    c.play_stroke(stroke)
    tick_until_done(c, limit)


class FakeClock:
    """A clock the test moves by hand (seconds)."""

    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def brush_controller():
    """(controller on a hand-moved clock, the clock, ``down(x, y)``: the ray hit straight down on its target)."""
    from curlsculpt.app.controller import SculptController
    from curlsculpt.core.geometry.raycast import first_hit
    clock = FakeClock()
    c = SculptController(clock=clock)
    return c, clock, lambda x, y: first_hit(c.session.vertices, c.session.faces, [x, y, 3.0], [0.0, 0.0, -1.0])
