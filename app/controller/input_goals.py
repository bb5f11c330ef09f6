"""Where the tool is going: the goal pose that keys, drags and clicks set, and the bounded step toward it.

Motion is rate limited: the tool moves toward a *goal* pose by at most
:attr:`InputGoals.speed` scene units (and :attr:`InputGoals.max_turn` radians) per tick,
so a big jump of the goal (a held key) becomes several engine frames, each of a size the
integrator handles with few substeps.  A pointer's goal (a drag) is followed at once.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np

from curlsculpt.core.flow.motion import Pose, rotation_matrix, turn_toward

from .limits import DIRECTIONS, KEY_MAX_DT, KEY_SPEED, KEY_TURN_RATE
from .stage import Stage

if TYPE_CHECKING:
    from .effect_keys import EffectKeys
    from .loaded_target import LoadedTarget
    from .playback import Playback
    from .surface_brush import SurfaceBrush


class GoalsHost(Stage, Protocol):
    """What :class:`InputGoals` needs of the controller."""

    R: float
    target: LoadedTarget
    playback: Playback
    brush: SurfaceBrush
    effects: EffectKeys

    def clock(self) -> float: ...


#: What one held direction adds: (offset in camera axes: right, forward, up), (turn, tilt, roll).
_DIRECTION_STEPS = {
    "left": ((-1, 0, 0), (0, 0, 0)), "right": ((1, 0, 0), (0, 0, 0)),
    "forward": ((0, 1, 0), (0, 0, 0)), "back": ((0, -1, 0), (0, 0, 0)),
    "up": ((0, 0, 1), (0, 0, 0)), "down": ((0, 0, -1), (0, 0, 0)),
    "turn_left": ((0, 0, 0), (1, 0, 0)), "turn_right": ((0, 0, 0), (-1, 0, 0)),
    "tilt_forward": ((0, 0, 0), (0, 1, 0)), "tilt_back": ((0, 0, 0), (0, -1, 0)),
    "roll_left": ((0, 0, 0), (0, 0, -1)), "roll_right": ((0, 0, 0), (0, 0, 1)),
}
assert set(_DIRECTION_STEPS) == set(DIRECTIONS)


class InputGoals:
    """The goal's inputs: held keys (scripted or timed), the pointer, and the view axes keys move in."""

    def __init__(self, host: GoalsHost, speed: float, max_turn: float):
        self._c = host
        #: Largest tool translation (scene units) and rotation (radians) per tick toward a key's goal.
        self.speed = float(speed)
        self.max_turn = float(max_turn)
        #: Timed keys (``key_down(..., timed=True)``, the window's keyboard): units and radians per second.
        self.key_speed = KEY_SPEED
        self.key_turn_rate = KEY_TURN_RATE
        self.fine = False                      # slow motion (Shift held)
        self.held: set[str] = set()
        self.timed: set[str] = set()           # the held keys that move by the time held
        self._key_time = 0.0                   # the clock when their motion was last counted
        self.pointer_goal = False              # the goal came from a mouse drag (followed at once)
        #: The clock at the last tick of a press's travel (``set_goal_position(..., press=True)``), else None.
        self.catch_up: float | None = None
        self.view_forward = np.array([0.0, 1.0, 0.0])   # set by the viewport's camera
        self.view_right = np.array([1.0, 0.0, 0.0])

    def release_keys(self) -> None:
        """Forget the held keys (motion only)."""
        self.held.clear()
        self.timed.clear()

    def key_down(self, direction: str, timed: bool = False) -> None:
        """Start moving the tool while the key is held (until :meth:`key_up`).

        ``timed`` (the window's keyboard): the tool moves :attr:`key_speed` scene units (and
        turns :attr:`key_turn_rate` radians) per second held, on the controller's clock, whatever
        the frame rate: from the press to the release, counted at each tick and at the release
        (at most ``KEY_MAX_DT`` seconds a tick).  Otherwise (scripts, the soak, tests) the press
        moves the goal one step at once and each tick one more (``speed``, ``max_turn``: what
        ``KEY_TICK_S`` of holding moves), so a headless run is the same on any machine.
        """
        if direction not in DIRECTIONS:
            raise ValueError(f"unknown direction {direction!r}")
        if timed:
            if not self.timed:
                self._key_time = self._c.clock()
            self.timed.add(direction)
            self.held.add(direction)
            return
        self.held.add(direction)
        self.nudge_goal({direction})

    def key_up(self, direction: str) -> None:
        if direction in self.timed:
            self.timed_motion()                  # the time from the last tick to the release counts too
            self.timed.discard(direction)
        self.held.discard(direction)

    def release_all(self) -> None:
        """Forget every held key (motion and effect; an effect let go so gets its backstop, ``EffectKeys.finish``)."""
        self.release_keys()
        self._c.effects.finish()

    def timed_motion(self) -> None:
        """Move the goal by what the timed keys held since their motion was last counted."""
        c = self._c
        now = c.clock()
        dt = min(max(now - self._key_time, 0.0), KEY_MAX_DT)
        self._key_time = now
        if self.timed and not c.playback.playing and not c.brush.brushing:
            fine = 0.25 if self.fine else 1.0
            self.nudge_goal(self.held, step=self.key_speed * fine * dt, angle=self.key_turn_rate * fine * dt)

    def set_view_axes(self, forward, right) -> None:
        """Horizontal unit vectors of the camera, for camera-relative arrow keys."""
        self.view_forward = np.asarray(forward, dtype=np.float64)
        self.view_right = np.asarray(right, dtype=np.float64)

    def set_goal_position(self, position, press: bool = False) -> None:
        """Move the goal (mouse drags): the tool is there at the next tick, however far.

        A long move in one frame costs the engine more substeps
        (:func:`curlsculpt.core.flow.motion.plan_frame` bounds each by a
        fraction of R), not a lag behind the pointer: the pointer-to-tool
        lag is one tick at any frame rate.

        ``press``: the goal of a mouse press (a click).  Engaged, and more
        than R from the tool, the tool *travels* there, engaged, at the
        brush's ``max_speed`` per second of the clock (the moves of the
        drag after it go on updating the goal), and follows at once again
        once it has caught up: a click far away never drags the target 1.4
        units in one tick.
        """
        c = self._c
        p = np.asarray(position, dtype=np.float64)
        if p.shape != (3,) or not np.isfinite(p).all():
            return
        c.goal = Pose(c.target.clamp(p, c.goal.rotation), c.goal.rotation)
        self.pointer_goal = True
        if press and c.engaged and float(np.linalg.norm(c.goal.position - c.pose.position)) > c.R:
            self.catch_up = c.clock()

    def set_goal_rotation(self, rotation) -> None:
        """Turn the goal to ``rotation`` (3, 3), a right-drag trackball on the tool: reached at the next tick."""
        q = np.asarray(rotation, dtype=np.float64)
        if q.shape != (3, 3) or not np.isfinite(q).all():
            return
        u, _, vt = np.linalg.svd(q)                    # exactly orthonormal
        self._c.goal = Pose(self._c.goal.position, u @ vt)
        self.pointer_goal = True

    def set_goal_xy(self, x: float, y: float) -> None:
        """Move the goal in its horizontal plane (a drag of the tool)."""
        self.set_goal_position([x, y, self._c.goal.position[2]])

    def set_goal_z(self, z: float) -> None:
        """Move the goal to height ``z`` (a drag of the tool in depth)."""
        g = self._c.goal.position
        self.set_goal_position([g[0], g[1], z])

    def nudge_goal(self, directions, step: float | None = None, angle: float | None = None) -> None:
        """Move the goal from the pose by ``step`` (and turn it by ``angle``) in the held ``directions``.

        None: one tick's bounded step (``speed``, ``max_turn``, a quarter with Shift), which the
        tool then approaches at that speed; a given step (timed keys) is reached at the next tick.
        """
        c = self._c
        timed = step is not None
        if step is None:
            step = self.speed * (0.25 if self.fine else 1.0)
        offset = np.zeros(3)
        turn = tilt = roll = 0.0
        for d in directions:
            (right, forward, up), (dturn, dtilt, droll) = _DIRECTION_STEPS[d]
            if right:
                offset += right * self.view_right
            if forward:
                offset += forward * self.view_forward
            if up:
                offset[2] += up
            turn, tilt, roll = turn + dturn, tilt + dtilt, roll + droll
        n = np.linalg.norm(offset)
        # Keys move the goal relative to where the tool is now, so releasing
        # a key stops the tool at once.
        position = c.pose.position + (offset / n * step if n > 0 else 0.0)
        rotation = c.pose.rotation
        if angle is None:
            angle = self.max_turn * (0.25 if self.fine else 1.0)
        # Turn about the vertical, tilt about the camera's horizontal right
        # axis (the far side goes down), roll about its forward axis: all
        # about the tool's pivot, in world axes, so a key does the same
        # whatever the tool's orientation.
        for amount, axis in ((turn, (0.0, 0.0, 1.0)), (tilt, -self.view_right), (roll, self.view_forward)):
            if amount:
                rotation = rotation_matrix(axis, np.sign(amount) * angle) @ rotation
        c.goal = Pose(c.target.clamp(position, rotation), rotation)
        self.pointer_goal = timed

    def approach(self, current: Pose, goal: Pose) -> Pose:
        """``current`` one bounded step toward ``goal`` (a key's goal), or ``goal`` itself (a pointer's)."""
        c = self._c
        stroke = c.playback.playing
        step = self.speed * (0.25 if self.fine else 1.0) if not stroke else self.speed
        if self.pointer_goal and not stroke:
            step = np.inf                      # follow the pointer at once (see set_goal_position)
            if self.catch_up is not None:      # ... but after a press far away, travel there
                now = c.clock()
                step = c.brush.settings.max_speed * min(max(now - self.catch_up, 0.0), KEY_MAX_DT)
                self.catch_up = now
                if step >= float(np.linalg.norm(goal.position - current.position)) or not c.engaged:
                    self.catch_up = None
                    step = np.inf
        d = goal.position - current.position
        n = float(np.linalg.norm(d))
        position = goal.position if n <= step else current.position + d * (step / n)
        rotation = goal.rotation if step == np.inf else turn_toward(current.rotation, goal.rotation, self.max_turn)
        return Pose(position, rotation)
