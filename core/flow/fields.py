"""The curl vector field around a moving rigid tool (Zeng et al. 2012, eqs. 3-5).

With ``r = x - c``, rigid velocity ``u = v + omega x r`` and potential
``B = 1/2 v x r - 1/2 |r|^2 omega`` (``curl B = u``), the field is

    V(x) = curl(w(d) B) = w(d) u + w'(d) grad d x B

where ``d`` is the tool's signed distance (positive outside) and ``w`` a
falloff on the band ``d < R`` (how it goes on inside the tool: see
:func:`falloff_weight`).  ``div V = 0`` wherever ``d`` is C2,
``V . grad d = u . grad d`` on the surface ``d = 0`` and ``V = 0`` for ``d >= R``.

With a :class:`LeverBand` the band's thickness is a smooth function
``R(x)`` of the distance from the pivot instead of the constant R, and the
falloff is ``w(s)`` with ``s = d / R(x)``:

    V(x) = curl(w(s) B) = w(s) u + w'(s) grad s x B,
    grad s = (grad d - s grad R(x)) / R(x).

It is still a curl, so ``div V = 0``; on the tool's surface ``s = 0``,
``w = 1`` and ``grad s = n / R(x)``, so ``V . n = u . n`` still holds
exactly, and ``V = 0`` where ``d >= R(x)`` (docs/method.md, "The lever
band").

These are the plain numpy references; :mod:`curlsculpt.core.flow._kernels` holds the fused
numba versions that the engine runs and the tests compare against these.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from curlsculpt.core import constants


@dataclass(frozen=True)
class LeverBand:
    """A band that widens with the lever of the motion: thin where the tool pushes straight on.

    All the material a tool displaces must pass through its band, and the
    paper's slip along the tool, ``w'(0) n x B / R``, grows with ``|B|``,
    the lever of the motion about the point: for a translation ``|B| =
    |v| r_perp / 2`` (``r_perp`` the distance from the line of motion
    through the pivot), for a turn ``|B| = |omega| |r|^2 / 2``.  This band
    is as thick as that lever asks:

        R(x)^2 = R^2 + D sig(k^2 l(x)^2 / D),   l(x) = 2 |B(x)| / U,   sig(t) = t / sqrt(1 + t^2),
        D = R_max^2 - R^2,   U = |v| + |omega| rho

    (``rho`` the tool's bounding radius, so ``l`` is a length: ``r_perp``
    for a translation, ``|r|^2 / rho`` for a turn, the same at any speed).
    Straight ahead of a press or a drag ``l = 0`` and the band is R thick,
    so the surface ahead meets the tool as in the paper's field; at the
    tool's sides it is about ``k r_perp``, never more than ``R_max`` (it
    stays local and inside the tool's distance grid), and the slip there
    stays about ``2 / k`` times the tool's speed instead of growing with
    ``r_perp / R``.  ``R`` is the session's own R.

    Parameters
    ----------
    band_max : float, R_max (scene units, > 0): the widest the band gets
    slope : float, k (> 0): band thickness per unit of lever
    """

    band_max: float
    slope: float = constants.LEVER_SLOPE

    def __post_init__(self):
        for name in ("slope", "band_max"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float, np.integer, np.floating)) and np.isfinite(value) and value > 0):
                raise ValueError(f"lever band {name} must be a positive finite number, got {value!r}")

    def reach(self, R: float) -> float:
        """The widest band this lever band gives with R: ``max(R, R_max)``."""
        return max(float(R), float(self.band_max))

    def kernel_args(self, R: float) -> tuple[float, float]:
        """``(k^2, D)`` as the kernels take them; ``(0, 0)`` (the constant band R) when R_max <= R."""
        delta2 = float(self.band_max) ** 2 - float(R) ** 2
        if delta2 <= 0.0:
            return 0.0, 0.0
        return float(self.slope) ** 2, delta2


def lever_kernel_args(lever: LeverBand | None, R: float) -> tuple[float, float]:
    """``(k^2, D)`` of ``lever`` for the kernels; ``(0, 0)`` (the paper's constant band) for None."""
    if lever is None:
        return 0.0, 0.0
    if not isinstance(lever, LeverBand):
        raise TypeError(f"lever must be a LeverBand or None, got {type(lever).__name__}")
    return lever.kernel_args(R)


def potential_B(r, velocity, omega) -> np.ndarray:
    """The paper's potential ``B = 1/2 v x r - 1/2 |r|^2 omega`` (n, 3), whose curl is the rigid velocity."""
    r = np.asarray(r, dtype=np.float64)
    return 0.5 * np.cross(velocity, r) - 0.5 * np.einsum("ij,ij->i", r, r)[:, None] * np.asarray(omega)


def band_radius(r, velocity, omega, bounding_radius: float, R: float, lever: LeverBand | None = None):
    """The band's thickness ``R(x)`` at offsets ``r = x - c`` from the pivot, and its gradient.

    Parameters
    ----------
    r : (n, 3) float64, offsets from the pivot (world frame)
    velocity, omega : (3,) float64, the tool's motion (per frame; only their ratio matters)
    bounding_radius : float, the tool's (``rho`` in :class:`LeverBand`)
    R : float, the band where the lever is zero
    lever : LeverBand or None (the paper's constant R)

    Returns
    -------
    Rx : (n,) float64, scene units
    grad : (n, 3) float64, ``grad R(x)``
    """
    r = np.asarray(r, dtype=np.float64)
    velocity, omega = np.asarray(velocity, np.float64), np.asarray(omega, np.float64)
    kappa2, delta2 = lever_kernel_args(lever, R)
    speed = float(np.linalg.norm(velocity)) + float(np.linalg.norm(omega)) * float(bounding_radius)
    if kappa2 == 0.0 or speed == 0.0:
        return np.full(len(r), float(R)), np.zeros_like(r)
    c = 4.0 * kappa2 / speed ** 2
    B = potential_B(r, velocity, omega)
    t = c * np.einsum("ij,ij->i", B, B) / delta2
    inv = 1.0 / np.sqrt(1.0 + t * t)
    Rx = np.sqrt(R * R + delta2 * t * inv)           # sig(t) = t / sqrt(1 + t^2), sig'(t) = inv^3
    grad_b2 = np.cross(B, velocity) - 2.0 * (B @ omega)[:, None] * r
    return Rx, (0.5 * c * inv ** 3 / Rx)[:, None] * grad_b2


def falloff_code(falloff: str) -> int:
    """Integer code of a falloff name; raises ValueError for unknown names."""
    try:
        return constants.FALLOFFS[falloff]
    except KeyError:
        raise ValueError(f"falloff must be one of {sorted(constants.FALLOFFS)}, got {falloff!r}") from None


def falloff_weight(d: np.ndarray, R: float, falloff: str = constants.DEFAULT_FALLOFF):
    """Falloff ``w(d)`` and its derivative ``dw/dd``.

    Outside the tool (``0 <= d < R``) the falloff is ``w = (1 - d/R)^2``
    (``"paper"``) or ``w = (1 - s)^3 (1 + 3 s)`` with ``s = d/R``
    (``"smooth"``), and zero from ``d = R`` on.  Inside the tool (``d < 0``)
    the paper falloff goes on as the same polynomial in ``d``; the smooth
    one is mirrored (``s = |d|/R``, zero again from ``d = -R``).  Either
    way ``w`` is C1 across the tool's surface: the target never lies inside
    the tool, but RK4's intermediate evaluations of points near the surface
    do, and the paper falloff mirrored in ``|d|`` would make ``w'`` jump
    there (from ``-2/R`` to ``2/R``) and with it the tangential field.

    Parameters
    ----------
    d : (n,) float64, signed distance
    R : float, band radius (> 0)
    falloff : ``"paper"`` or ``"smooth"``

    Returns
    -------
    w, dw : (n,) float64, both zero where ``d >= R`` (and, smooth, ``d <= -R``)
    """
    code = falloff_code(falloff)
    d = np.asarray(d, dtype=np.float64)
    a = d if code == 0 else np.abs(d)
    inside = (a < R) & (d < R)
    sgn = np.ones_like(d) if code == 0 else np.sign(d)
    inv_r = 1.0 / R                      # as the kernels: products with 1/R, not quotients
    s = np.where(inside, a * inv_r, 1.0)
    q = 1.0 - s
    if code == 0:
        w = q * q
        dw = -2.0 * q * sgn * inv_r
    else:
        w = q * q * q * (1.0 + 3.0 * s)
        dw = -12.0 * s * q * q * sgn * inv_r
    return np.where(inside, w, 0.0), np.where(inside, dw, 0.0)


def tool_field(points, centre, rotation, velocity, omega, sdf, R: float,
               falloff: str = constants.DEFAULT_FALLOFF, lever: LeverBand | None = None) -> np.ndarray:
    """Velocity of the curl field at world points for one tool pose.

    Parameters
    ----------
    points : (n, 3) float64, world coordinates
    centre : (3,) float64, tool pivot position
    rotation : (3, 3) float64, tool frame to world
    velocity : (3,) float64, linear velocity of the pivot (units per frame)
    omega : (3,) float64, angular velocity (radians per frame)
    sdf : SphereSDF or SignedDistanceGrid, in the tool frame
    R : float, band radius (with ``lever``: at the pivot)
    lever : LeverBand, optional: the band widens with the lever (module docstring)

    Returns
    -------
    V : (n, 3) float64, units per frame
    """
    points = np.asarray(points, dtype=np.float64)
    r = points - centre
    d, g_local = sdf.evaluate(r @ rotation)  # rows: Q^T r
    grad = g_local @ rotation.T
    u = velocity + np.cross(omega, r)
    B = 0.5 * np.cross(velocity, r) - 0.5 * np.einsum("ij,ij->i", r, r)[:, None] * omega
    finite = np.isfinite(d)
    d = np.where(finite, d, np.inf)
    if lever_kernel_args(lever, R)[0] == 0.0:
        w, dw = falloff_weight(d, R, falloff)
        V = w[:, None] * u + dw[:, None] * np.cross(grad, B)
    else:
        # w(s), s = d / R(x): falloff_weight at unit band gives w(s) and dw/ds.
        Rx, gR = band_radius(r, velocity, omega, sdf.bounding_radius, R, lever)
        s = d / Rx
        w, dws = falloff_weight(s, 1.0, falloff)
        grad_s = (grad - np.where(np.isfinite(s), s, 0.0)[:, None] * gR) / Rx[:, None]
        V = w[:, None] * u + dws[:, None] * np.cross(grad_s, B)
    V[~finite] = 0.0
    return V


def potential(points, centre, rotation, velocity, omega, sdf, R: float,
              falloff: str = constants.DEFAULT_FALLOFF, lever: LeverBand | None = None) -> np.ndarray:
    """The windowed vector potential ``w(d) B`` (``w(d / R(x)) B`` with ``lever``) whose curl is :func:`tool_field`.

    Returns
    -------
    A : (n, 3) float64
    """
    points = np.asarray(points, dtype=np.float64)
    r = points - centre
    d, _ = sdf.evaluate(r @ rotation)
    B = 0.5 * np.cross(velocity, r) - 0.5 * np.einsum("ij,ij->i", r, r)[:, None] * omega
    d = np.where(np.isfinite(d), d, np.inf)
    if lever_kernel_args(lever, R)[0] == 0.0:
        w, _ = falloff_weight(d, R, falloff)
    else:
        w, _ = falloff_weight(d / band_radius(r, velocity, omega, sdf.bounding_radius, R, lever)[0], 1.0, falloff)
    return w[:, None] * B


def summed_field(points, motions, R: float, falloff: str = constants.DEFAULT_FALLOFF,
                 lever: LeverBand | None = None) -> np.ndarray:
    """The field of several tools at once: the sum of their :func:`tool_field`.

    Each term is the curl of its windowed potential, so the sum is the curl
    of the summed potential and is divergence-free too.  On a tool's surface
    ``V . n = u . n`` still holds wherever no other tool's band reaches
    (there the other terms are zero); inside another band it does not.

    Parameters
    ----------
    points : (n, 3) float64, world coordinates
    motions : sequence of (centre, rotation, velocity, omega, sdf), one per tool,
        as :func:`tool_field` takes them
    R : float, the band radius shared by the tools

    Returns
    -------
    V : (n, 3) float64, units per frame
    """
    points = np.asarray(points, dtype=np.float64)
    V = np.zeros_like(points)
    for centre, rotation, velocity, omega, sdf in motions:
        V += tool_field(points, centre, rotation, velocity, omega, sdf, R, falloff, lever)
    return V
