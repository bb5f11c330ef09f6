"""Global effects (twist, bend...; ``curlsculpt.core.flow.effects``) applied while an effect key is held."""
from __future__ import annotations

import time
from typing import TYPE_CHECKING, Protocol

import numpy as np

from curlsculpt.core.flow.effects import EFFECT_AXES, EFFECT_REGIONS, EFFECTS, Effect, effect_for
from curlsculpt.core.sculpt.effect_stroke import EffectStroke
from curlsculpt.core.sculpt.session import StepStats

from .limits import EFFECT_AXIS_HALF_LENGTH, EFFECT_TURN_PER_TICK
from .stage import Stage
from .tick_result import TickResult

if TYPE_CHECKING:
    from .history import Snapshot, UndoHistory
    from .input_goals import InputGoals
    from .stroke_backstop import StrokeBackstop


class EffectsHost(Stage, Protocol):
    """What :class:`EffectKeys` needs of the controller."""

    goals: InputGoals
    history: UndoHistory
    backstop: StrokeBackstop

    def refuse_while_resolving(self) -> bool: ...


class EffectKeys:
    """The effect T applies (:attr:`kind`, :attr:`axis`, :attr:`region`) and the one being applied."""

    def __init__(self, host: EffectsHost):
        self._c = host
        self.kind = "twist"
        self.axis = "auto"
        self.region = "whole"
        #: The effect stroke being applied (None when no effect key is held), and its direction (+1, -1; 0: none).
        self.stroke: EffectStroke | None = None
        self.direction = 0
        self._snapshot: Snapshot | None = None

    def set(self, kind: str | None = None, axis: str | None = None, region: str | None = None) -> None:
        """Choose what :meth:`key` applies (``curlsculpt.core.flow.effects``): kind, axis, region."""
        if kind is not None and kind not in EFFECTS:
            raise ValueError(f"effect must be one of {EFFECTS}, got {kind!r}")
        if axis is not None and axis not in EFFECT_AXES:
            raise ValueError(f"effect axis must be one of {EFFECT_AXES}, got {axis!r}")
        if region is not None and region not in EFFECT_REGIONS:
            raise ValueError(f"effect region must be one of {EFFECT_REGIONS}, got {region!r}")
        self.release()
        self.kind = kind or self.kind
        self.axis = axis or self.axis
        self.region = region or self.region

    def make(self, vertices=None) -> Effect:
        """The chosen effect sized to ``vertices`` (the current target by default).

        Its rate turns the target's fastest point by ``EFFECT_TURN_PER_TICK``
        per tick (time is counted in ticks); see ``curlsculpt.core.flow.effects.effect_for``.
        """
        v = self._c.session.vertices if vertices is None else vertices
        return effect_for(v, self.kind, self.axis, self.region, EFFECT_TURN_PER_TICK)

    def key(self, direction: int) -> None:
        """Start applying the chosen effect (``direction`` +1 or -1) until :meth:`release`.

        Each press is one undoable stroke.  The tool is lifted first; the
        stroke continues from a fresh session on the current shape, since
        the tool's recorded motion does not describe the effect.
        """
        if direction not in (1, -1):
            raise ValueError(f"direction must be +1 or -1, got {direction!r}")
        if self.direction:
            self.direction = direction
            return
        c = self._c
        if c.refuse_while_resolving():               # the notice says why; nothing starts
            return
        s = c.session
        effect = self.make(s.vertices)              # raises (changing nothing) if it cannot act
        c.stop_stroke()
        c.goals.held.clear()
        self._snapshot = c.history.snapshot()        # pushed at the first tick: a tap changes nothing
        remesher = s.remesher
        split = remesher.split_length() if remesher is not None and remesher.base_length else None
        c.session = c.new_session(s.vertices, s.faces, c.pose)
        self.stroke = EffectStroke(s.vertices, s.faces, effect, split_length=split,
                                   max_triangles=remesher.max_triangles if remesher is not None else 2_000_000)
        self.direction = direction

    def finish(self) -> None:
        """The effect key let go: stop applying the effect, and hand the shape's crossings to the backstop.

        An effect's flow is exact, but its linear triangles can cross where
        it folds the surface tight (a bend of a pressed slab left 15 to 80
        pairs).  The backstop finds them over the whole mesh and resolves
        them in the worker, as it does at a tool stroke's end
        (``SculptSession.note_edit``); the status bar says so meanwhile.
        """
        advanced = self.stroke is not None and self.stroke.t != 0.0
        self.release()
        if advanced:
            self._c.session.note_edit()
            self._c.backstop.start()

    def release(self) -> None:
        """Stop applying the effect (the shape stays)."""
        self.direction = 0
        self.stroke = None
        self._snapshot = None

    @property
    def applying(self) -> bool:
        return self.direction != 0

    @property
    def current(self) -> Effect | None:
        """The effect being applied (None when no effect key is held)."""
        return self.stroke.effect if self.stroke is not None else None

    @property
    def axis_name(self) -> str | None:
        """``x``, ``y`` or ``z``: the axis of the effect being applied (None when none is)."""
        effect = self.current
        return None if effect is None else "xyz"[int(np.argmax(np.abs(effect.axis)))]

    def axis_line(self) -> tuple[np.ndarray, np.ndarray, float] | None:
        """(pivot, unit axis, half length) of the axis to draw for the effect being
        applied (``EFFECT_AXIS_HALF_LENGTH`` box diagonals), or None."""
        effect = self.current
        if effect is None:
            return None
        v = self._c.session.vertices
        diagonal = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))
        return effect.pivot, effect.axis, EFFECT_AXIS_HALF_LENGTH * diagonal

    def tick(self) -> TickResult:
        """The effect one tick on (the first tick of a press makes it an undo step)."""
        c = self._c
        t0 = time.perf_counter()
        if self._snapshot is not None:
            c.history.push(self._snapshot)
            self._snapshot = None
        st = self.stroke
        splits = st.advance(float(self.direction))
        s = c.session
        s.replace_mesh(st.vertices, st.faces, st.vertices)
        ms = 1e3 * (time.perf_counter() - t0)
        c.last_stats = StepStats(frame=s.frame, engaged=False, volume=s.volume, drift_pct=s.drift_pct,
                                 vertices_advected=len(st.vertices), vertices_moved=len(st.vertices),
                                 substeps=0, tris=len(st.faces), splits=splits, ms={"effect": ms})
        return TickResult(c.last_stats, False, True, False)
