"""Global effects: twist and bend (paper section 3.3, eqs. 6-8; docs/method.md).

An effect is a divergence-free field about an axis ``a`` (unit) through a
pivot ``o``.  With ``r = x - o``, ``s = r . a`` (the axial coordinate) and
``r_perp = r - s a``:

=========  ==========================  ============================
effect     velocity u                   vector potential A (u = curl A)
=========  ==========================  ============================
rotate     k a x r                      -k |r|^2 a / 2
twist      k s a x r                    -k s |r_perp|^2 a / 2
bend       k |r|^2 a x r                -k |r|^4 a / 4   (the Tai Chi swirl)
=========  ==========================  ============================

An effect is confined to a region of the axis by a smooth window
``chi(s)`` on the *potential*: ``V = curl(chi A) = chi u + grad chi x A``.
Here ``grad chi`` is parallel to ``a`` and so is ``A``, so the second term
vanishes and ``V = chi(s) u``, which stays divergence-free because u is
perpendicular to ``a`` (``div V = chi' a . u = 0``).

Every such ``V`` turns a point about the axis at the angular speed
``w(x) = k chi(s) m(x)`` with ``m = 1, s, |r|^2``, and ``s``, ``|r_perp|`` and
``|r|`` stay constant along the path: the flow over a time ``t`` is the
rotation of each point by ``w(x) t`` about the axis.  :func:`flow` applies it
in closed form, exactly, so an effect stroke needs no integrator and a new
vertex's exact position is the flow of its rest position.

Units: ``rate`` k is in radians per unit time for ``rotate``, per unit
time and scene unit for ``twist`` and per unit time and squared scene unit
for ``bend``; positive turns counter-clockwise seen from the tip of ``a``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from curlsculpt.core.geometry.mesh import as_faces, as_vertices, require_closed_manifold
from curlsculpt.core.geometry.remesh import collapse_short_edges, split_long_edges

EFFECTS = ("twist", "bend", "rotate")


def _smoothstep(t: np.ndarray) -> np.ndarray:
    """C2 ramp from 0 (t <= 0) to 1 (t >= 1): 6t^5 - 15t^4 + 10t^3."""
    t = np.clip(t, 0.0, 1.0)
    return t * t * t * (t * (6.0 * t - 15.0) + 10.0)


@dataclass(frozen=True)
class Effect:
    """A twist, bend or rotation about an axis, confined to ``lo <= s <= hi``.

    Parameters
    ----------
    kind : ``"twist"``, ``"bend"`` or ``"rotate"``
    axis : (3,) float, any non-zero length (normalised here)
    pivot : (3,) float, a point of the axis (scene units)
    rate : float, k (see the module docstring for its units)
    lo, hi : float, the axial range of full strength, ``s = (x - pivot) . axis``
        (``-inf`` / ``inf`` for no limit)
    ramp : float, the window falls from 1 to 0 over this distance beyond
        ``lo`` and ``hi`` (a C2 quintic ramp); must be positive where a
        limit is finite
    """

    kind: str
    axis: tuple
    pivot: tuple
    rate: float
    lo: float = -np.inf
    hi: float = np.inf
    ramp: float = 0.0

    def __post_init__(self):
        if self.kind not in EFFECTS:
            raise ValueError(f"kind must be one of {EFFECTS}, got {self.kind!r}")
        axis = np.asarray(self.axis, dtype=np.float64).reshape(-1)
        pivot = np.asarray(self.pivot, dtype=np.float64).reshape(-1)
        if axis.shape != (3,) or not np.isfinite(axis).all() or np.linalg.norm(axis) == 0.0:
            raise ValueError(f"axis must be a finite non-zero 3-vector, got {self.axis!r}")
        if pivot.shape != (3,) or not np.isfinite(pivot).all():
            raise ValueError(f"pivot must be a finite 3-vector, got {self.pivot!r}")
        if not np.isfinite(self.rate):
            raise ValueError(f"rate must be a finite number, got {self.rate!r}")
        if np.isnan(self.lo) or np.isnan(self.hi) or not self.lo < self.hi:
            raise ValueError(f"the window needs lo < hi, got lo={self.lo!r}, hi={self.hi!r}")
        limited = np.isfinite(self.lo) or np.isfinite(self.hi)
        if not np.isfinite(self.ramp) or self.ramp < 0 or (limited and self.ramp == 0):
            raise ValueError(f"ramp must be a positive length when the window is limited, got {self.ramp!r}")
        object.__setattr__(self, "axis", tuple(axis / np.linalg.norm(axis)))
        object.__setattr__(self, "pivot", tuple(pivot))

    # ------------------------------------------------------------------
    def _parts(self, x: np.ndarray):
        a = np.asarray(self.axis)
        r = x - np.asarray(self.pivot)
        s = r @ a
        return a, r, s

    def window(self, s: np.ndarray) -> np.ndarray:
        """chi(s) (k,) in [0, 1]."""
        chi = np.ones_like(s)
        if np.isfinite(self.lo):
            chi = chi * _smoothstep((s - (self.lo - self.ramp)) / self.ramp)
        if np.isfinite(self.hi):
            chi = chi * _smoothstep(((self.hi + self.ramp) - s) / self.ramp)
        return chi

    def _magnitude(self, r: np.ndarray, s: np.ndarray) -> np.ndarray:
        if self.kind == "rotate":
            return np.ones_like(s)
        if self.kind == "twist":
            return s
        return (r * r).sum(axis=1)

    def angular_speed(self, points) -> np.ndarray:
        """w (k,) radians per unit time about the axis at ``points`` (k, 3)."""
        x = as_vertices(points, "points")
        _, r, s = self._parts(x)
        return self.rate * self.window(s) * self._magnitude(r, s)

    def velocity(self, points) -> np.ndarray:
        """V = chi u (k, 3) at ``points`` (k, 3)."""
        x = as_vertices(points, "points")
        a, r, s = self._parts(x)
        w = self.rate * self.window(s) * self._magnitude(r, s)
        return w[:, None] * np.cross(a, r)

    def potential(self, points) -> np.ndarray:
        """chi A (k, 3) at ``points``, whose curl is :meth:`velocity`."""
        x = as_vertices(points, "points")
        a, r, s = self._parts(x)
        perp2 = (r * r).sum(axis=1) - s * s
        if self.kind == "rotate":
            f = -0.5 * (r * r).sum(axis=1)
        elif self.kind == "twist":
            f = -0.5 * s * perp2
        else:
            f = -0.25 * (r * r).sum(axis=1) ** 2
        return (self.rate * self.window(s) * f)[:, None] * a

    def flow(self, points, t: float) -> np.ndarray:
        """Where the field carries ``points`` (k, 3) in time ``t``: exact, in closed form."""
        x = as_vertices(points, "points")
        if not np.isfinite(t):
            raise ValueError(f"t must be a finite time, got {t!r}")
        a, r, s = self._parts(x)
        theta = float(t) * self.rate * self.window(s) * self._magnitude(r, s)
        c = np.cos(theta)[:, None]
        sn = np.sin(theta)[:, None]
        along = s[:, None] * a
        perp = r - along
        # Rodrigues: rotate perp about a (a x perp is perpendicular to both).
        turned = c * perp + sn * np.cross(a, perp)
        return np.asarray(self.pivot) + along + turned


#: Axis choices of :func:`effect_for`: ``auto`` is the longest side of the
#: bounding box; the axis passes through the box's centre.
EFFECT_AXES = ("auto", "x", "y", "z")
#: ``whole``: the whole target; ``upper half``: the half beyond the centre
#: along the axis, fading out over a tenth of the target's extent below it
#: (twist the upper body of a statue).
EFFECT_REGIONS = ("whole", "upper half")


def effect_for(vertices, kind: str, axis: str = "auto", region: str = "whole", fastest_turn: float = 1.0) -> Effect:
    """An effect about an axis of ``vertices``' (n, 3) bounding box, sized to them.

    The rate turns the fastest of ``vertices`` by ``fastest_turn`` radians
    per unit time.
    """
    v = as_vertices(vertices)
    if axis not in EFFECT_AXES:
        raise ValueError(f"effect axis must be one of {EFFECT_AXES}, got {axis!r}")
    if region not in EFFECT_REGIONS:
        raise ValueError(f"effect region must be one of {EFFECT_REGIONS}, got {region!r}")
    if not (np.isfinite(fastest_turn) and fastest_turn != 0):
        raise ValueError(f"fastest_turn must be a finite non-zero angle, got {fastest_turn!r}")
    lo, hi = v.min(axis=0), v.max(axis=0)
    centre = 0.5 * (lo + hi)
    k = int(np.argmax(hi - lo)) if axis == "auto" else "xyz".index(axis)
    window = {}
    if region == "upper half":
        window = dict(lo=0.0, hi=np.inf, ramp=0.1 * float(hi[k] - lo[k]))
    direction = np.eye(3)[k]
    fastest = float(np.abs(Effect(kind, direction, centre, 1.0, **window).angular_speed(v)).max())
    if fastest == 0.0:
        raise ValueError(f"a {kind} about {'xyz'[k]} does not move this mesh")
    return Effect(kind, direction, centre, float(fastest_turn) / fastest, **window)


class EffectStroke:
    """An effect applied over time to a closed mesh, refined where edges stretch.

    The shape at time ``t`` is the exact flow of the stroke's rest shape
    (the mesh when the stroke began): every vertex, old or new, sits at
    ``effect.flow(rest, t)``.  A vertex made by splitting an edge gets the
    midpoint of its edge's rest positions and that point's flow, so it lies
    on the exact deformed surface, like a replayed vertex of a tool stroke.

    Parameters
    ----------
    vertices : (n, 3) float64, faces : (m, 3) int64
        Closed, manifold, outward-oriented target.
    effect : Effect
    split_length : float or None
        Edges longer than this (scene units) are split after every step;
        None: never split.
    max_triangles : int
        The stroke's triangle budget: no splits beyond this many triangles
        (``capped`` says when it bit).
    stretch_ratio : float or None
        Split only edges the effect stretched: longer than ``split_length``
        *and* than this many times their own rest length (default 1.02:
        lengthened at all, beyond a margin).  A statue's
        own long edges, which a bend carries along unstretched, stay whole
        (a bend of the 75k-triangle bunny split every edge over the limit:
        250k triangles).  Splitting still stops, since a half edge halves
        both lengths while the split length stays.  None: every edge over
        ``split_length``.
    coarsen_ratio : float or None
        After each step's splits, collapse the edges between vertices this
        stroke made that are shorter than this fraction of
        ``split_length`` (where the effect compresses what it refined),
        when no triangle turns more than ``coarsen_turn_deg`` and no new
        edge reaches ``0.8 x split_length``; merged vertices go to the
        exact flow of their rest positions.  None: no coarsening.
    coarsen_turn_deg : float
    """

    def __init__(self, vertices, faces, effect: Effect, split_length: float | None = None,
                 max_triangles: int = 2_000_000, stretch_ratio: float | None = 1.02,
                 coarsen_ratio: float | None = 0.45, coarsen_turn_deg: float = 5.0):
        if not isinstance(effect, Effect):
            raise TypeError(f"effect must be a curlsculpt.core.flow.effects.Effect, got {type(effect).__name__}")
        if split_length is not None and not (np.isfinite(split_length) and split_length > 0):
            raise ValueError(f"split_length must be a positive length or None, got {split_length!r}")
        self.rest = as_vertices(vertices).copy()
        self.faces = as_faces(faces, len(self.rest)).copy()
        require_closed_manifold(self.rest, self.faces, "target")
        self.effect = effect
        self.split_length = split_length
        if int(max_triangles) != max_triangles or max_triangles < 1:
            raise ValueError(f"max_triangles must be a positive integer, got {max_triangles!r}")
        self.max_triangles = int(max_triangles)
        if stretch_ratio is not None and not (np.isfinite(stretch_ratio) and stretch_ratio >= 1):
            raise ValueError(f"stretch_ratio must be a number >= 1 or None, got {stretch_ratio!r}")
        if coarsen_ratio is not None and not (np.isfinite(coarsen_ratio) and 0 < coarsen_ratio < 0.8):
            raise ValueError(f"coarsen_ratio must be in (0, 0.8) or None, got {coarsen_ratio!r}")
        if not (np.isfinite(coarsen_turn_deg) and 0 < coarsen_turn_deg < 90):
            raise ValueError(f"coarsen_turn_deg must be an angle in (0, 90) degrees, got {coarsen_turn_deg!r}")
        self.stretch_ratio = stretch_ratio
        self.coarsen_ratio = coarsen_ratio
        self.coarsen_turn_deg = float(coarsen_turn_deg)
        #: Collapses made by coarsening.
        self.collapses = 0
        self._made = np.zeros(len(self.rest), dtype=bool)   # vertices this stroke's splits made
        self.t = 0.0
        self.vertices = self.rest.copy()
        self.splits = 0
        #: True once ``max_triangles`` stopped the splitting (checked before
        #: each step's splits, so one step may go past it).
        self.capped = False

    def advance(self, dt: float) -> int:
        """Move on by ``dt`` (either sign); returns the number of edges split."""
        if not np.isfinite(dt):
            raise ValueError(f"dt must be a finite time, got {dt!r}")
        self.t += float(dt)
        before = self.vertices
        self.vertices = self.effect.flow(self.rest, self.t)
        if self.split_length is None:
            return 0
        if len(self.faces) >= self.max_triangles:
            self.capped = True
            return 0
        moved = np.any(self.vertices != before, axis=1)
        if not moved.any():
            return 0
        result = split_long_edges(self.vertices, self.faces, self.rest, self._edge_limit(), active=moved)
        new = result.new_vertices
        if len(new) == 0:
            return 0
        self.rest = result.rest
        self.faces = result.faces
        vertices = result.vertices
        vertices[new] = self.effect.flow(self.rest[new], self.t)
        self.vertices = vertices
        self.splits += len(new)
        self._made = np.concatenate([self._made, np.ones(len(new), dtype=bool)])
        self._coarsen()
        return int(len(new))

    def _edge_limit(self):
        """The split test: ``split_length``, or with ``stretch_ratio`` also the edge's stretch."""
        split = float(self.split_length)
        if self.stretch_ratio is None:
            return split
        ratio = float(self.stretch_ratio)
        return lambda p0, p1, r0, r1: np.maximum(split, ratio * np.linalg.norm(r1 - r0, axis=1))

    def _coarsen(self) -> None:
        """Collapse the short edges between vertices this stroke made (``coarsen_ratio``)."""
        if self.coarsen_ratio is None or self._made.sum() < 2:
            return
        split = float(self.split_length)
        result = collapse_short_edges(self.vertices, self.faces, self.rest, self.coarsen_ratio * split,
                                      active=self._made, max_new_length=0.8 * split,
                                      max_normal_turn_deg=self.coarsen_turn_deg)
        if result.n_collapses == 0:
            return
        keep = result.old_to_new >= 0
        made = np.zeros(len(result.vertices), dtype=bool)
        made[result.old_to_new[keep]] = self._made[keep]
        self._made = made
        self.rest, self.faces, vertices = result.rest, result.faces, result.vertices
        merged = result.merged_vertices
        vertices[merged] = self.effect.flow(self.rest[merged], self.t)
        self.vertices = vertices
        self.collapses += result.n_collapses
