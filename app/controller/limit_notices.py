"""Messages for the limits reached: an effect's triangle cap, a stroke the engine stopped, drift."""
from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

from .limits import DRIFT_WARNING_PCT
from .stage import Stage

if TYPE_CHECKING:
    from .effect_keys import EffectKeys
    from .field_choice import FieldChoice


class NoticesHost(Stage, Protocol):
    """What :class:`LimitNotices` needs of the controller."""

    drift_pct: float
    effects: EffectKeys
    field_choice: FieldChoice


class LimitNotices:
    """Says each limit once: the effect's cap, the engine's :attr:`stop_notice`, drift past ``DRIFT_WARNING_PCT``."""

    def __init__(self, host: NoticesHost):
        self._c = host
        #: A stroke stop to report (the engine's reason), set by the ticks.
        self.stop_notice: str | None = None
        self._cap_reported = None              # the effect stroke whose triangle cap was last reported
        self._drift_reported = False

    def take(self) -> list[str]:
        """Messages for the limits reached since the last call: a triangle cap of the
        effect, a stroke the engine stopped (the remesher's triangle cap, or
        folding faster than refinement), drift with remeshing off (each once)."""
        c = self._c
        notices = []
        effect = c.effects.stroke
        if effect is not None and effect.capped and effect is not self._cap_reported:
            self._cap_reported = effect
            notices.append(f"{effect.max_triangles:,} triangles reached: the effect no longer splits edges")
        if self.stop_notice:
            reason, self.stop_notice = self.stop_notice, None
            notices.append(reason[0].upper() + reason[1:])
        drifting = not c.field_choice.remesh and abs(c.drift_pct) > DRIFT_WARNING_PCT
        if drifting and not self._drift_reported:
            notices.append(f"Volume drift {c.drift_pct:+.2f} % with remeshing off: stretched triangles no "
                           "longer follow the volume-preserving flow; turn Adaptive remeshing on, or Undo")
        self._drift_reported = drifting
        return notices
