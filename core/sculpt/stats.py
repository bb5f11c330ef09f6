"""What the frames of a sculpt session did: per-frame figures and their sums."""
from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class StepStats:
    """What one frame did.

    ``ms`` maps a stage name (``plan``, ``cull``, ``advect``, ``remesh``,
    ``replay``, ``volume``, ``check``, ``backstop``) to milliseconds; ``engine_ms`` is their sum
    without ``check``.
    ``advect_substeps`` and ``replay_substeps`` count the point-substeps
    of RK4 integrated by the frame's advection and by the replay of its
    new (and merged) vertices: the replay integrates each new vertex
    through every recorded frame whose band it reached.
    """

    frame: int
    engaged: bool
    volume: float
    drift_pct: float
    vertices_advected: int
    vertices_moved: int
    substeps: int
    tris: int
    splits: int = 0
    collapses: int = 0
    ms: dict = field(default_factory=dict)
    advect_substeps: int = 0
    replay_substeps: int = 0
    #: Crossing triangle pairs found around the frame's band (0 unless the
    #: session checks every frame: ``SculptSession(check_crossings=True)``).
    crossings: int = 0
    #: Crossing triangle pairs the backstop resolved in this frame
    #: (``SculptSession.backstop``): those the frame's check found, and in
    #: the frame that ends a stroke those its region held
    #: (``ms["backstop"]`` times it).
    crossings_resolved: int = 0
    #: False when the frame stopped part way to its pose, its work budget spent
    #: (``SculptSession.step(..., work_budget=...)``): the tool is where the session's
    #: ``pose`` says, and the rest of the motion is the caller's to step next.
    reached: bool = True

    @property
    def engine_ms(self) -> float:
        """Milliseconds of the frame's stages, the optional crossing check (``ms["check"]``) excluded."""
        return float(sum(v for k, v in self.ms.items() if k != "check"))


def remesh_share_pct(stats) -> float:
    """Remeshing plus replay milliseconds over the engine milliseconds of ``stats``, percent."""
    return float(100.0 * sum(s.ms.get("remesh", 0.0) + s.ms.get("replay", 0.0) for s in stats)
                 / max(sum(s.engine_ms for s in stats), 1e-12))


def replay_per_advect(stats) -> float:
    """Point-substeps integrated by the replay over those of the advection, summed over ``stats``.

    Exact replay integrates every new vertex through each recorded frame
    it reached, which costs as much per point-substep as advecting: at a
    ratio q, the replay's integration alone is q / (1 + q) of all the
    integration the frames did (0 when nothing was advected).
    """
    advected = sum(s.advect_substeps for s in stats)
    return float(sum(s.replay_substeps for s in stats) / advected) if advected else 0.0
