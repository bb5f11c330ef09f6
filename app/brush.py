"""The surface brush's geometry: where the tool goes for a point of the surface, and a stroke along it.

No Qt: :mod:`curlsculpt.app.input` turns the pointer into rays, the controller
(:mod:`curlsculpt.app.controller`) steps a :class:`BrushStroke` once a tick and moves the
tool to the pose it returns.

Conventions
-----------
* A surface point ``p`` with its unit outward normal ``n`` (``curlsculpt.core.geometry.raycast``).
* The *push direction* ``u`` is ``n`` (``along_normal``) or straight up, ``(0, 0, 1)`` (upright).
* The tool's *contact point* is its lowest point along ``u``: with the tool's vertices ``v``
  (its own frame) turned by the pose's rotation ``Q``, the pivot plus ``u`` times
  ``min_v (Q v) . u`` (:func:`lowest_along`; the sphere: minus its radius, whatever ``u``).
* *Offset* ``s``: how far the contact point lies below ``p`` along ``-u``, scene units
  (positive: into the target; negative: clear above it).  The depth of the brush is the offset
  a stroke presses in to and keeps.
* A stroke keeps its depth below the surface **as it was when the stroke began**: every ray of
  the stroke is cast onto a copy of the mesh taken at the press, never onto the groove it makes
  (which would drill deeper tick after tick).
* Speeds are in scene units per second of the controller's clock; lengths in scene units.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from curlsculpt.core.flow.motion import Pose
from curlsculpt.core.geometry.raycast import RayHit, first_hit

UP = np.array([0.0, 0.0, 1.0])

#: A step of the brush point longer than this fraction of its normal-smoothing length is put back on
#: the surface by a ray from the eye (a chord across a curved surface would cut under it).
REPROJECT_FRACTION = 0.25
#: The brush point is at the pointer's target when the gap left (less the lazy radius) is shorter
#: than this fraction of its normal-smoothing length.  Without it the point crept there over a
#: tick or two by rounding-sized steps (the surface's re-cast landing 1e-17 off the target), each
#: of which moved the tool and ran a frame of the engine after the hand had stopped.
REST_FRACTION = 1e-9


@dataclass(frozen=True)
class BrushSettings:
    """How the surface brush places and moves the tool (lengths in scene units, speeds per second).

    Attributes
    ----------
    depth : float
        ``>= 0``: how far the tool's contact point is pressed below the surface.
    along_normal : bool
        Push along the surface normal (True) or straight down, the tool upright (False).
    lazy_radius : float
        ``>= 0``: lazy mouse (Blender's "stabilize stroke", SculptGL's "lazy radius"): the
        brush point moves only when the pointer is farther than this, and then trails it by this
        much.  It smooths the stroke and spaces it: a hand's jitter smaller than the radius moves
        nothing.  0: the brush point is the pointer's.
    max_speed : float
        ``> 0``: the fastest the brush point travels along the surface.  A pointer that jumps
        (a flick, the cursor off the mesh and back) is followed at this speed, never in one tick.
    press_speed : float
        ``> 0``: how fast the tool goes in to the depth after a press.
    normal_length : float
        ``> 0``: the push direction follows the surface normal averaged over this much brush
        travel (an exponential over the path, frame-rate independent): the facets of a mesh
        do not shake the tool.
    """

    depth: float = 0.05
    along_normal: bool = True
    lazy_radius: float = 0.0
    max_speed: float = 2.0
    press_speed: float = 0.6
    normal_length: float = 0.1

    def __post_init__(self):
        for name in ("depth", "lazy_radius", "max_speed", "press_speed", "normal_length"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
                raise TypeError(f"BrushSettings.{name} must be a real number, got {value!r}")
            if not np.isfinite(value):
                raise ValueError(f"BrushSettings.{name} must be finite, got {value!r}")
        if self.depth < 0 or self.lazy_radius < 0:
            raise ValueError(f"BrushSettings depth and lazy_radius must be >= 0, got {self.depth!r}, "
                             f"{self.lazy_radius!r}")
        if not (self.max_speed > 0 and self.press_speed > 0 and self.normal_length > 0):
            raise ValueError(f"BrushSettings max_speed, press_speed and normal_length must be > 0, got "
                             f"{self.max_speed!r}, {self.press_speed!r}, {self.normal_length!r}")
        if not isinstance(self.along_normal, (bool, np.bool_)):
            raise TypeError(f"BrushSettings.along_normal must be a bool, got {self.along_normal!r}")

    def scaled(self, ratio: float) -> "BrushSettings":
        """The same brush in a scene ``ratio`` times as large (every length and speed times ``ratio``)."""
        return BrushSettings(self.depth * ratio, self.along_normal, self.lazy_radius * ratio,
                             self.max_speed * ratio, self.press_speed * ratio, self.normal_length * ratio)


def _unit(v, name: str) -> np.ndarray:
    a = np.asarray(v, dtype=np.float64)
    n = float(np.linalg.norm(a)) if a.shape == (3,) else 0.0
    if a.shape != (3,) or not np.isfinite(a).all() or not n > 0:
        raise ValueError(f"{name} must be a finite nonzero 3-vector, got {v!r}")
    return a / n


def push_direction(normal, along_normal: bool) -> np.ndarray:
    """(3,) unit: the surface's ``normal`` made unit, or straight up when not ``along_normal``."""
    return _unit(normal, "normal") if along_normal else UP.copy()


def lowest_along(tool, rotation, direction) -> float:
    """``min_v (Q v) . u`` over the tool's vertices ``v``: the contact point's offset from the pivot along ``u``.

    Parameters
    ----------
    tool : ToolSpec
        With ``vertices`` (its own frame), or the analytic sphere (``vertices`` None: ``tool.lowest``,
        minus its radius, in every direction).
    rotation : (3, 3) float64
        The pose's rotation ``Q``.
    direction : (3,) float64
        ``u``, made unit.

    Returns
    -------
    float
        Negative for a pivot inside the tool (scene units).
    """
    u = _unit(direction, "direction")
    if tool.vertices is None:
        return float(tool.lowest)
    q = np.asarray(rotation, dtype=np.float64)
    return float(np.min(tool.vertices @ (q.T @ u)))


def tool_pose(point, normal, offset: float, tool, rotation, along_normal: bool = True) -> Pose:
    """The pose whose contact point lies ``offset`` below ``point`` along the push direction.

    Parameters
    ----------
    point : (3,) float64
        A point of the surface.
    normal : (3,) float64
        The surface's outward normal there (any length but 0).
    offset : float
        Scene units along ``-u``: positive presses into the target, negative hovers clear of it.
    tool : ToolSpec
    rotation : (3, 3) float64
        The tool keeps this rotation (the brush never turns the tool).
    along_normal : bool
        ``u`` is the normal (True) or straight up (False).

    Returns
    -------
    Pose
        ``pivot = point - (offset + lowest_along(tool, rotation, u)) u``.
    """
    p = np.asarray(point, dtype=np.float64)
    if p.shape != (3,) or not np.isfinite(p).all():
        raise ValueError(f"point must be 3 finite numbers, got {point!r}")
    if not np.isfinite(offset):
        raise ValueError(f"offset must be finite, got {offset!r}")
    u = push_direction(normal, along_normal)
    return Pose(p - (float(offset) + lowest_along(tool, rotation, u)) * u, rotation)


def contact_offset(pose: Pose, tool, point, normal, along_normal: bool = True) -> float:
    """The inverse of :func:`tool_pose`: how far ``pose``'s contact point lies below ``point`` along ``-u``."""
    u = push_direction(normal, along_normal)
    contact = pose.position + lowest_along(tool, pose.rotation, u) * u
    return float((np.asarray(point, dtype=np.float64) - contact) @ u)


class BrushStroke:
    """One stroke of the surface brush, from a press to its release, on the surface as it was at the press.

    Parameters
    ----------
    vertices : (n, 3) float64
    faces : (m, 3) int64
        The target at the press; copied (the stroke's rays are cast onto this copy).
    hit : RayHit
        Where the press met that surface.
    eye : (3,) float64
        Where the pointer's rays start (the camera): a step that cuts across the surface and
        cannot be put back on it along the normal is put back along a ray from here.
    settings : BrushSettings
    tool : ToolSpec
    rotation : (3, 3) float64
        The tool's rotation (kept).
    start_offset : float
        The offset the tool starts at (negative: the hover clearance above the surface); it goes
        to ``settings.depth`` at ``settings.press_speed``.

    Attributes
    ----------
    point, normal : (3,) float64
        The brush point on the stroke's surface and the smoothed normal there.
    offset : float
        The contact point's offset below ``point`` now.
    target : RayHit
        The pointer's last hit on the stroke's surface (the brush point goes there).
    travelled : float
        The brush point's path length so far.
    """

    def __init__(self, vertices, faces, hit: RayHit, eye, settings: BrushSettings, tool, rotation,
                 start_offset: float = 0.0):
        if not isinstance(hit, RayHit):
            raise TypeError(f"hit must be a RayHit, got {hit!r}")
        if not isinstance(settings, BrushSettings):
            raise TypeError(f"settings must be BrushSettings, got {settings!r}")
        self.vertices = np.array(vertices, dtype=np.float64)          # a copy: the surface at the press
        self.faces = np.array(faces, dtype=np.int64)
        self.settings = settings
        self.tool = tool
        self.rotation = np.asarray(rotation, dtype=np.float64).copy()
        self.eye = np.asarray(eye, dtype=np.float64).copy()
        self.point = np.asarray(hit.point, dtype=np.float64).copy()
        self.normal = _unit(hit.normal, "hit normal")
        self.target = hit
        self.offset = float(start_offset)
        self.travelled = 0.0

    # ------------------------------------------------------------------ input
    def cast(self, origin, direction) -> RayHit | None:
        """The first hit of a ray on the stroke's surface (the target as it was at the press)."""
        return first_hit(self.vertices, self.faces, origin, direction)

    def aim(self, origin, direction) -> RayHit | None:
        """Aim the brush along a pointer ray: the point it meets on the stroke's surface becomes the target.

        A ray that misses (the pointer off the target) leaves the target where it was; returns the hit or None.
        """
        hit = self.cast(origin, direction)
        if hit is not None:
            self.target = hit
            self.eye = np.asarray(origin, dtype=np.float64).copy()
        return hit

    def set_settings(self, settings: BrushSettings) -> None:
        """New settings mid-stroke: a new depth is gone to at the press speed, not in one tick."""
        if not isinstance(settings, BrushSettings):
            raise TypeError(f"settings must be BrushSettings, got {settings!r}")
        self.settings = settings

    # ------------------------------------------------------------------ motion
    @property
    def settled(self) -> bool:
        """Whether the tool has gone in to the depth (the press is over; the offset is the depth now)."""
        return self.offset == self.settings.depth

    def advance(self, dt: float) -> Pose:
        """Move the brush ``dt`` seconds on and return the tool's pose.

        The offset goes toward the depth at ``press_speed``; the brush point goes toward the
        pointer's target, less the lazy radius, at ``max_speed`` at most.  A step longer than
        ``REPROJECT_FRACTION`` of ``normal_length`` (or one the speed cut short) is put back on
        the surface (:meth:`_onto_surface`), no farther than the speed allows; the push
        direction follows the normal averaged over ``normal_length`` of travel.
        """
        if not (np.isfinite(dt) and dt >= 0):
            raise ValueError(f"dt must be a finite number of seconds >= 0, got {dt!r}")
        s = self.settings
        change = s.depth - self.offset
        press = s.press_speed * dt
        self.offset = s.depth if abs(change) <= press else self.offset + float(np.sign(change)) * press
        d = np.asarray(self.target.point, dtype=np.float64) - self.point
        gap = float(np.linalg.norm(d))
        want = gap - s.lazy_radius
        if want > REST_FRACTION * s.normal_length:
            step = min(want, s.max_speed * dt)
            new, normal = self.point + d * (step / gap), np.asarray(self.target.normal, dtype=np.float64)
            if step < want or step > REPROJECT_FRACTION * s.normal_length:
                # Along the surface: the step in the tangent plane, then back onto the surface.
                tangent = d - (d @ self.normal) * self.normal
                if np.linalg.norm(tangent) > 1e-9 * gap:
                    new = self.point + tangent * (step / np.linalg.norm(tangent))
                new, normal = self._onto_surface(new, normal, step)
                far = float(np.linalg.norm(new - self.point))
                if far > step:                           # the speed bound holds whatever the surface does
                    new = self.point + (new - self.point) * (step / far)
            moved = float(np.linalg.norm(new - self.point))
            blend = 1.0 - np.exp(-moved / s.normal_length)
            mixed = self.normal + blend * (_unit(normal, "normal") - self.normal)
            if np.linalg.norm(mixed) > 1e-12:
                self.normal = mixed / np.linalg.norm(mixed)
            self.point = np.asarray(new, dtype=np.float64)
            self.travelled += moved
        return self.pose()

    def _onto_surface(self, point, normal, step: float):
        """``point`` (a step ``step`` long in the tangent plane) put back on the stroke's surface, with its normal.

        Cast along minus the brush point's normal from ``step`` above (more than the sag of a
        tangent step on a surface curved no tighter than ``step / 2``); failing that, along the
        ray from the eye; failing both, ``point`` as it is, with ``normal``.
        """
        hit = self.cast(point + step * self.normal, -self.normal)
        if hit is None and np.linalg.norm(point - self.eye) > 0:
            hit = self.cast(self.eye, point - self.eye)
        return (hit.point, hit.normal) if hit is not None else (point, normal)

    def pose(self) -> Pose:
        """The tool's pose now: its contact point ``offset`` below the brush point."""
        return tool_pose(self.point, self.normal, self.offset, self.tool, self.rotation, self.settings.along_normal)

    @property
    def push(self) -> np.ndarray:
        """(3,) the push direction now (the smoothed normal, or straight up)."""
        return push_direction(self.normal, self.settings.along_normal)


__all__ = ["BrushSettings", "BrushStroke", "REPROJECT_FRACTION", "UP", "contact_offset", "lowest_along",
           "push_direction", "tool_pose"]
