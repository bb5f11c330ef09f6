"""The curl vector field around a moving rigid tool (Zeng et al. 2012, eqs. 3-5).

With ``r = x - c``, rigid velocity ``u = v + omega x r`` and potential
``B = 1/2 v x r - 1/2 |r|^2 omega`` (``curl B = u``), the field is

    V(x) = curl(w(d) B) = w(d) u + w'(d) grad d x B

where ``d`` is the tool's signed distance (positive outside) and ``w`` a
falloff on the band ``d < R`` (how it goes on inside the tool: see
:func:`falloff_weight`).  ``div V = 0`` wherever ``d`` is C2,
``V . grad d = u . grad d`` on the surface ``d = 0`` and ``V = 0`` for ``d >= R``.

These are the plain numpy references; :mod:`curlsculpt.core.flow._kernels` holds the fused
numba versions that the engine runs and the tests compare against these.
"""
from __future__ import annotations

import numpy as np

from curlsculpt.core import constants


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
               falloff: str = constants.DEFAULT_FALLOFF) -> np.ndarray:
    """Velocity of the curl field at world points for one tool pose.

    Parameters
    ----------
    points : (n, 3) float64, world coordinates
    centre : (3,) float64, tool pivot position
    rotation : (3, 3) float64, tool frame to world
    velocity : (3,) float64, linear velocity of the pivot (units per frame)
    omega : (3,) float64, angular velocity (radians per frame)
    sdf : SphereSDF or SignedDistanceGrid, in the tool frame
    R : float, band radius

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
    w, dw = falloff_weight(np.where(finite, d, np.inf), R, falloff)
    V = w[:, None] * u + dw[:, None] * np.cross(grad, B)
    V[~finite] = 0.0
    return V


def potential(points, centre, rotation, velocity, omega, sdf, R: float,
              falloff: str = constants.DEFAULT_FALLOFF) -> np.ndarray:
    """The windowed vector potential ``w(d) B`` whose curl is :func:`tool_field`.

    Returns
    -------
    A : (n, 3) float64
    """
    points = np.asarray(points, dtype=np.float64)
    r = points - centre
    d, _ = sdf.evaluate(r @ rotation)
    B = 0.5 * np.cross(velocity, r) - 0.5 * np.einsum("ij,ij->i", r, r)[:, None] * omega
    w, _ = falloff_weight(np.where(np.isfinite(d), d, np.inf), R, falloff)
    return w[:, None] * B


def summed_field(points, motions, R: float, falloff: str = constants.DEFAULT_FALLOFF) -> np.ndarray:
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
        V += tool_field(points, centre, rotation, velocity, omega, sdf, R, falloff)
    return V
