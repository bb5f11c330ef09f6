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
in closed form, exactly, so an effect stroke
(:class:`curlsculpt.core.sculpt.effect_stroke.EffectStroke`) needs no
integrator and a new vertex's exact position is the flow of its rest
position.

Units: ``rate`` k is in radians per unit time for ``rotate``, per unit
time and scene unit for ``twist`` and per unit time and squared scene unit
for ``bend``; positive turns counter-clockwise seen from the tip of ``a``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from curlsculpt.core.flow import effect_flow_kernels
from curlsculpt.core.flow.field_arrays import EffectParams
from curlsculpt.core.geometry.mesh import as_vertices

EFFECTS = ("twist", "bend", "rotate")
_KIND_CODES = {"rotate": effect_flow_kernels.ROTATE, "twist": effect_flow_kernels.TWIST,
               "bend": effect_flow_kernels.BEND}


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

    def kernel_args(self, t: float) -> EffectParams:
        """The effect as :mod:`curlsculpt.core.flow.effect_flow_kernels` takes it, over time ``t``."""
        return EffectParams(*self.axis, *self.pivot, _KIND_CODES[self.kind], float(self.lo), float(self.hi),
                            float(self.ramp), float(t) * float(self.rate))

    def flow(self, points, t: float) -> np.ndarray:
        """Where the field carries ``points`` (k, 3) in time ``t``: exact, in closed form.

        Each point turns about the axis by ``w(x) t`` (Rodrigues' formula);
        a point the field does not turn (``w t = 0``) is returned unchanged,
        bit for bit.
        """
        x = as_vertices(points, "points")
        if not np.isfinite(t):
            raise ValueError(f"t must be a finite time, got {t!r}")
        return effect_flow_kernels.flow_points(np.ascontiguousarray(x), self.kernel_args(t))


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
