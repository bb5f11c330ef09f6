"""The field every new session gets (R, falloff, field, mode, remeshing), and the sessions it makes.

:class:`FieldSettings` is what a controller starts with; :class:`FieldChoice` holds the
settings in force, changes them (each change continues from the current shape in a fresh
session: a recording is only valid for the field it was recorded with) and builds the
sessions every other part of the controller starts.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

from curlsculpt.core import constants
from curlsculpt.core.flow.motion import Pose
from curlsculpt.core.sculpt.remesher import Remesher
from curlsculpt.core.sculpt.session import SculptSession
from curlsculpt.core.tool.spec import ToolSpec

from .limits import FALLOFF_NAMES, FIELD_NAMES, R_EDGE_FRACTION, R_MAX, R_MIN, R_STEP
from .stage import Stage

if TYPE_CHECKING:
    from .mirror import Mirror
    from .history import UndoHistory
    from .playback import Playback


@dataclass(frozen=True)
class FieldSettings:
    """The field and remeshing a controller's sessions start with (``SculptController(settings=...)``).

    Parameters
    ----------
    R : float, field band radius (scene units)
    falloff : ``"paper"`` or ``"smooth"``
    field : ``"lever"`` (the band widens where the motion's lever is long) or ``"paper"``
    mode : ``"carve"`` (the field pushes, never pulls: a drag leaves a groove) or ``"paper"``
        (the paper's field, which flows round the tool and fills the trail back in)
    remesh : bool, adaptive remeshing after each engaged frame
    band_detail : bool, refine under the tool down to its SDF spacing (with remesh)
    """

    R: float = 0.15
    falloff: str = "paper"
    field: str = constants.DEFAULT_FIELD
    mode: str = constants.DEFAULT_MODE
    remesh: bool = True
    band_detail: bool = False

    def __post_init__(self):
        if self.field not in constants.FIELDS:
            raise ValueError(f"field must be one of {FIELD_NAMES}, got {self.field!r}")
        if self.mode not in constants.MODES:
            raise ValueError(f"mode must be one of {list(constants.MODES)}, got {self.mode!r}")


class RefusalScene(Protocol):
    """What :func:`R_refusal` reads of a controller."""

    tool: ToolSpec
    base_length: float | None


def R_refusal(c: RefusalScene, R: float) -> str | None:  # noqa: N802 - R is the paper's name
    """Why the field radius ``R`` cannot work in the scene of controller ``c``, or None if it can.

    Two choices cannot work, whatever the units: a band thinner than one
    cell of the tool's distance grid (the distance, hence the field, is
    not resolved inside it), and a band much thinner than the target's
    edges (under ``R_EDGE_FRACTION`` of their median length: the field
    would pull single vertices out of their triangles).
    """
    spacing = float(c.tool.sdf.spacing)
    if R < spacing:
        return (f"R = {R:.3g} is below the tool's distance grid spacing ({spacing:.3g} scene units): the band "
                f"would be thinner than one cell of the grid, which cannot resolve the field in it. Use R of at "
                f"least {spacing:.3g}, or a tool with a finer grid.")
    edge = c.base_length
    if edge and R < R_EDGE_FRACTION * edge:
        return (f"R = {R:.3g} is under a quarter of the target's edge length ({edge:.3g} scene units): the band "
                f"would hold single vertices, which the field would pull out of their triangles. Use R of at "
                f"least {R_EDGE_FRACTION * edge:.3g}, or a finer target.")
    return None


class FieldHost(Stage, Protocol):
    """What :class:`FieldChoice` needs of the controller."""

    unit: float
    base_length: float | None
    reflection: Mirror
    history: UndoHistory
    playback: Playback


class FieldChoice:
    """The field settings in force, and the sessions they make (see the module's docstring)."""

    def __init__(self, host: FieldHost, settings: FieldSettings):
        self._c = host
        self.R = float(settings.R)
        self.falloff = settings.falloff
        self.field = settings.field
        self.mode = settings.mode
        self.remesh = bool(settings.remesh)
        self.band_detail = bool(settings.band_detail)

    def new_session(self, vertices, faces, pose: Pose, R=None, falloff=None, tool=None, field=None,
                    new_target: bool = False, mode=None) -> SculptSession:
        """A session on ``vertices, faces``; its remesher splits at the loaded
        target's length, or, for a ``new_target``, at one taken from this mesh."""
        c = self._c
        tool = c.tool if tool is None else tool
        session = SculptSession(vertices, faces, tool.sdf, pose,
                                R=self.R if R is None else R,
                                falloff=self.falloff if falloff is None else falloff,
                                remesher=self.remesher(tool, None if new_target else c.base_length),
                                check_crossings=False,      # checked live, off the frame's path
                                field=self.field if field is None else field,
                                mode=self.mode if mode is None else mode)
        session.defer_backstop = True       # run in the worker process (see SculptController.session)
        if c.reflection.on:
            session.add_tool(c.reflection.tool(tool).sdf, c.reflection.pose(pose))
        return session

    def remesher(self, tool: ToolSpec, base_length: float | None) -> Remesher | None:
        """None with remeshing off; ``base_length`` None: taken from the session's mesh.

        The window's remesher has a frame budget (``constants.WINDOW_REPLAY_BUDGET``,
        ``WINDOW_SPLIT_BUDGET``): a frame where the surface folds faster than splitting resolves it
        splits thousands of edges, and their exact replay alone took 150-300 ms of a tick; past the
        budgets new vertices stay at their edges' midpoints and long edges wait for the next frame
        (docs/remeshing.md, "The window's frame budget").  One stroke may add at most
        ``constants.WINDOW_STROKE_TRIANGLES``: past it the stroke ends, saying so."""
        if not self.remesh:
            return None
        return Remesher(tool.sdf.spacing, band_detail=self.band_detail, base_length=base_length,
                        replay_budget=constants.WINDOW_REPLAY_BUDGET, split_budget=constants.WINDOW_SPLIT_BUDGET,
                        stroke_triangles=constants.WINDOW_STROKE_TRIANGLES)

    @property
    def R_range(self) -> tuple[float, float, float]:  # noqa: N802 - R is the paper's name
        """(smallest, largest, step) of R in this scene's units (``R_MIN``, ``R_MAX``, ``R_STEP`` times the unit)."""
        unit = self._c.unit
        return R_MIN * unit, R_MAX * unit, R_STEP * unit

    def restart(self, **kw) -> None:
        """Continue from the current shape with new field settings (a fresh session).

        The recorded motion is only valid for the R and falloff it was
        recorded with, so changing either starts a new session whose rest
        shape is the current one.  Undo snapshots of earlier sessions stay
        valid.  ``kw``: :meth:`new_session`'s ``R``, ``falloff``, ``field``, ``mode``.
        """
        c = self._c
        c.playback.end_scene()                # a several-tool scene plays in its own session only
        s = c.session
        session = self.new_session(s.vertices, s.faces, c.pose, **kw)
        self.R = session.R
        self.falloff = session.falloff
        self.field = session.field
        self.mode = session.mode
        c.session = session
        c.history.snapshot_pending = c.engaged
        c.last_stats = None

    def set_R(self, R: float) -> None:  # noqa: N802 - R is the paper's name
        self.set_field(R, self.falloff)

    def set_falloff(self, falloff: str) -> None:
        self.set_field(self.R, falloff)

    def set_mode(self, mode: str) -> None:
        """The session's mode: ``"carve"`` or ``"paper"`` (a fresh session from the current shape); the brush
        and every stroke from now on use it."""
        self.set_field(self.R, self.falloff, mode=mode)

    def set_field_kind(self, field: str) -> None:
        """The session's field: ``"lever"`` or ``"paper"`` (a fresh session from the current shape)."""
        if field not in constants.FIELDS:
            raise ValueError(f"field must be one of {FIELD_NAMES}, got {field!r}")
        if field != self.field:
            self.restart(field=field)

    def set_field(self, R: float, falloff: str, check: bool = True, mode: str | None = None) -> None:
        """Set R and the falloff together, and the mode if given (one restart at most).

        Raises ValueError with the reason for an R that cannot work in this
        scene (:func:`R_refusal`), and changes nothing.  ``check=False`` is
        for the demos: their R is the scene's own, and putting back the R
        the user had before a demo needs no second judgement.
        """
        if falloff not in FALLOFF_NAMES:
            raise ValueError(f"falloff must be one of {FALLOFF_NAMES}, got {falloff!r}")
        R = float(R)
        if R != self.R and check:
            why = R_refusal(self._c, R)
            if why is not None:
                raise ValueError(why)
        mode = self.mode if mode is None else mode
        if mode not in constants.MODES:
            raise ValueError(f"mode must be one of {list(constants.MODES)}, got {mode!r}")
        if R != self.R or falloff != self.falloff or mode != self.mode:
            self.restart(R=R, falloff=falloff, mode=mode)

    def _set_remesher(self) -> None:
        c = self._c
        remesher = self.remesher(c.tool, c.base_length)
        if remesher is not None:
            remesher.attach(c.session)
        c.session.remesher = remesher

    def set_remesh(self, on: bool) -> None:
        self.remesh = bool(on)
        self._set_remesher()

    def set_band_detail(self, on: bool) -> None:
        """Refine under the tool down to its SDF spacing (fine prints, more triangles)."""
        self.band_detail = bool(on)
        self._set_remesher()
