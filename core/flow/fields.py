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
band").  With the paper's falloff the lever band writes ``B`` in the
sole gauge, ``B + grad phi`` (:func:`sole_gauge`): the turn about the
tool's up then slides over the floor under its sole instead of carrying
it round.  ``curl(w grad phi) = grad w x grad phi`` is tangential on the
tool, so neither property changes.

With a :class:`CarveWindow` (carve mode) the potential is windowed to the
tool's leading side and written in a gauge that sends the window's return
flow into the tool from above (docs/method.md, "Carve mode"):

    V(x) = curl(chi w B_g) = chi (w u + grad w x B_g) + w grad chi x B_g,

``chi = S(1 + (r . v_hat) / L)`` (S the C2 quintic step), ``B_g`` the rigid potential in a gauge
(:func:`carve_potential`) with ``curl B_g = u``.  Still a curl, so ``div V = 0``; where ``chi = 1`` (ahead of the plane through
the pivot across the motion) ``V . n = u . n`` on the tool; behind the ramp ``V = 0``.

These are the plain numpy references; :mod:`curlsculpt.core.flow._field_kernels` holds the fused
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
    ring : float, the sole gauge's ring ``c`` over the tool's bounding radius (>= 0; :func:`sole_gauge`)
    """

    band_max: float
    slope: float = constants.LEVER_SLOPE
    ring: float = constants.SOLE_RING

    def __post_init__(self):
        for name in ("slope", "band_max"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float, np.integer, np.floating)) and np.isfinite(value) and value > 0):
                raise ValueError(f"lever band {name} must be a positive finite number, got {value!r}")
        ring = self.ring
        if not (isinstance(ring, (int, float, np.integer, np.floating)) and np.isfinite(ring) and ring >= 0):
            raise ValueError(f"lever band ring must be a finite number >= 0, got {ring!r}")

    def ring2(self, bounding_radius: float) -> float:
        """``c^2`` of the sole gauge (:func:`sole_gauge`) for a tool of ``bounding_radius``: ``(ring rho)^2``."""
        return (float(self.ring) * float(bounding_radius)) ** 2

    def reach(self, R: float) -> float:
        """The widest band this lever band gives with R: ``max(R, R_max)``."""
        return max(float(R), float(self.band_max))

    def kernel_args(self, R: float) -> tuple[float, float]:
        """``(k^2, D)`` as the kernels take them; ``(0, 0)`` (the constant band R) when R_max <= R."""
        delta2 = float(self.band_max) ** 2 - float(R) ** 2
        if delta2 <= 0.0:
            return 0.0, 0.0
        return float(self.slope) ** 2, delta2


@dataclass(frozen=True)
class CarveWindow:
    """Carve mode: the field pushes on the tool's leading side and leaves the trailing side where it is.

    The tool's potential is multiplied by a window ``chi(x)``: 1 ahead of the
    plane through the pivot across the motion (``r . v_hat >= 0``), 0 from
    ``ramp`` behind it, the C2 quintic ``6 t^5 - 15 t^4 + 10 t^3`` between.
    The potential is taken in the gauge (:func:`carve_potential`)

        B_g = B_f + grad(lam phi) - 1/2 |r|^2 omega,   B_f = v x M_side r,
        B_e = B_f + grad phi = v x M_0 (r + drop p_hat),
        M_s = 1/2 (I - v_hat v_hat^T) + (1/2 - s) (p p^T - q q^T),
        p = e - (e . v_hat) v_hat,   q = v_hat x p,

    (``curl B_g = u``: ``tr M_s = 1``, ``M_s v = 0``, and ``B_e - B_f`` is a gradient), with ``e`` the
    tool's own up (the third column of its rotation) and ``lam`` a C2 step from 0 at ``blend`` ahead
    of the pivot's plane to 1 on it.  Ahead of the tool (``side = 1/2``) it is the paper's potential:
    the slip carries the material round the tool as in the paper's field.  At the window's edge it is
    ``B_e``, about the line ``drop`` from the pivot across the motion, towards the tool's underside:
    the window's return flow ``w grad chi x B_g`` converges on that line, so it leaves the tool's
    underside, where it touches the material, and enters the tool from above, where a carving tool
    has air (docs/method.md, "Carve mode").  A turn in place (``v = 0``) has no leading side: it is
    the paper's field.  A press is too: the window is ``a + (1 - a) chi``, ``a`` = :func:`press_share` of
    the motion about the tool's up (0 for a drag, 1 from 60 degrees below the tool's horizontal on), since
    there the edge gauge's line has faded into the line of motion and the window's edge would draw the
    rim that a press raises up the tool's sides into the tool (docs/method.md, "A press is the paper's
    field").

    With ``floor > 0`` the return flow converges on a curved floor instead of the drop's flat one:
    ``B_e - |v| S m g(eta) q_hat`` (``m`` in :func:`carve_floor`), ``eta = r . q_hat`` the offset across the
    motion, ``g(eta) = floor eta^2 / (width^2 + eta^2)`` (0 under the tool, ``floor`` beside it), ``S`` the
    drop's tilt fade; its curl is the same (``q_hat x q_hat = 0``) and it differs from ``B_e`` by the
    gradient of ``-|v| S m G(eta)``, ``G = floor (eta - width atan(eta / width))``.  The surface beside the groove,
    ``floor`` above the tool's lowest point, is then left where it is instead of pulled down to it
    (docs/method.md, "The floor of the return flow").

    Parameters
    ----------
    ramp : float, L (scene units, > 0): how far behind the pivot's plane the window falls to 0
    side : float, in [0, 1]: ahead of the tool, 1/2 the paper's potential; 1 about the plane through
        the motion and the up (the slip goes sideways), 0 about the plane across the up (up and down)
    drop : float, h (scene units, >= 0): how far from the pivot (towards the tool's underside) the
        edge gauge's line lies: the tool's reach down (:func:`carve_drop`)
    blend : float, optional (scene units, > 0; default ``ramp``): the length over which the gauge
        goes from ``B_f`` to ``B_e``
    floor : float, optional (scene units, >= 0; default 0, the flat floor): how far above the drop line
        the return flow's floor lies beside the tool
    width : float, optional (scene units, > 0): the floor's bottom, where it rises from the drop line
        (half its height at ``eta = width``)
    """

    ramp: float
    side: float = constants.CARVE_SIDE_SHARE
    drop: float = 0.0
    blend: float | None = None
    floor: float = 0.0
    width: float = 1.0

    def __post_init__(self):
        def real(value):
            return isinstance(value, (int, float, np.integer, np.floating)) and np.isfinite(value)
        if not (real(self.ramp) and self.ramp > 0):
            raise ValueError(f"carve ramp must be a positive finite length, got {self.ramp!r}")
        if not (real(self.side) and 0.0 <= self.side <= 1.0):
            raise ValueError(f"carve side share must be in [0, 1], got {self.side!r}")
        if not (real(self.drop) and self.drop >= 0):
            raise ValueError(f"carve drop must be a finite length >= 0, got {self.drop!r}")
        if self.blend is None:
            object.__setattr__(self, "blend", float(self.ramp))
        if not (real(self.blend) and self.blend > 0):
            raise ValueError(f"carve blend must be a positive finite length, got {self.blend!r}")
        if not (real(self.floor) and self.floor >= 0):
            raise ValueError(f"carve floor must be a finite length >= 0, got {self.floor!r}")
        if not (real(self.width) and self.width > 0):
            raise ValueError(f"carve floor width must be a positive finite length, got {self.width!r}")

    def kernel_args(self) -> np.ndarray:
        """``[ramp, side, drop, blend, floor, width]`` (6,) float64, as the kernels take it."""
        return np.array([float(self.ramp), float(self.side), float(self.drop), float(self.blend),
                         float(self.floor), float(self.width)])


def carve_drop(sdf) -> float:
    """How far a tool reaches below its pivot along its own -z (scene units, >= 0): carve mode's ``drop``.

    The sphere's radius; for a distance grid, the lowest grid node inside the tool (to a cell).
    """
    if hasattr(sdf, "radius"):
        return float(sdf.radius)
    if not hasattr(sdf, "reach_down"):
        raise TypeError(f"carve_drop needs a SphereSDF or SignedDistanceGrid, got {type(sdf).__name__}")
    return sdf.reach_down()


#: What the kernels take for "no carve window" (the paper's and the lever band's field).
NO_CARVE = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.0])


def carve_kernel_args(carve: CarveWindow | None) -> np.ndarray:
    """The window's kernel arguments (6,); :data:`NO_CARVE` (ramp 0) for None."""
    if carve is None:
        return NO_CARVE
    if not isinstance(carve, CarveWindow):
        raise TypeError(f"carve must be a CarveWindow or None, got {type(carve).__name__}")
    return carve.kernel_args()


def press_share(velocity, up) -> float:
    """How much of a press the motion is, ``a`` in [0, 1]: the C2 quintic step of ``-v_hat . e`` (the sine
    of the motion's angle below the plane across the tool's unit up ``e``) from ``CARVE_PRESS_FROM`` (0:
    carve's window) to ``CARVE_PRESS_FULL`` (1: the paper's field); 0 when the pivot does not move."""
    velocity = np.asarray(velocity, dtype=np.float64)
    speed = float(np.linalg.norm(velocity))
    if speed == 0.0:
        return 0.0
    t = (-float(velocity @ np.asarray(up, dtype=np.float64)) / speed - constants.CARVE_PRESS_FROM) / (
        constants.CARVE_PRESS_FULL - constants.CARVE_PRESS_FROM)
    t = min(max(t, 0.0), 1.0)
    return t * t * t * (10.0 + t * (-15.0 + 6.0 * t))


def carve_window(r, velocity, ramp: float, up=None):
    """The window ``chi`` (n,) and its gradient (n, 3) at offsets ``r`` (n, 3) from the pivot.

    1 where ``r . v_hat >= 0``, 0 where ``r . v_hat <= -ramp``; 1 everywhere (gradient 0)
    when the pivot does not move.  With the tool's unit up ``up`` (3,), a press is the paper's field:
    the window is ``a + (1 - a) chi`` with ``a`` = :func:`press_share` (a constant through a frame, so the
    field stays the curl of a windowed potential, divergence-free); without it, ``a = 0``.
    """
    r = np.asarray(r, dtype=np.float64)
    velocity = np.asarray(velocity, dtype=np.float64)
    speed = float(np.linalg.norm(velocity))
    if speed == 0.0:
        return np.ones(len(r)), np.zeros_like(r)
    a = 0.0 if up is None else press_share(velocity, up)
    vh = velocity / speed
    t = np.clip((r @ vh + ramp) / ramp, 0.0, 1.0)
    chi = t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
    dchi = 30.0 * t * t * (1.0 - t) * (1.0 - t) / ramp
    return a + (1.0 - a) * chi, ((1.0 - a) * dchi)[:, None] * vh


def _carve_matrix(vh, up, side: float) -> np.ndarray:
    """``M = 1/2 (I - v_hat v_hat^T) + (1/2 - side) (p p^T - q q^T)`` (3, 3), ``p = e - (e . v_hat) v_hat``,
    ``q = v_hat x p``: ``tr M = 1`` and ``M v_hat = 0``, so ``curl (v x M r) = v``.  ``side = 1``: about the
    plane through the motion and the up (``v x M r`` pushes sideways); ``side = 0``: about the plane through
    the motion across the up (it pushes up and down); 1/2: about the line of motion."""
    p = up - (up @ vh) * vh
    q = np.cross(vh, p)
    return 0.5 * (np.eye(3) - np.outer(vh, vh)) + (0.5 - side) * (np.outer(p, p) - np.outer(q, q))


def _cross_matrix(v) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _tilt_fade(vh, up) -> tuple[float, np.ndarray]:
    """``(S(|p| / CARVE_TILT), p)`` with ``p = e - (e . v_hat) v_hat`` (3,): the fade of the edge gauge's
    drop and floor where the motion nears the up (a press: the line of motion itself)."""
    p = up - (up @ vh) * vh
    t = min(float(np.linalg.norm(p)) / constants.CARVE_TILT, 1.0)
    return t * t * t * (10.0 + t * (-15.0 + 6.0 * t)), p


def _drop_direction(vh, up) -> np.ndarray:
    """Where the edge gauge's line lies from the pivot, per unit of ``drop`` (3,): ``-p_hat`` towards the tool's
    underside across the motion, ``p = e - (e . v_hat) v_hat``, faded by ``S(|p| / CARVE_TILT)`` where the
    motion nears the up (a press: the line of motion itself).  Returned as ``+p_hat`` times that fade: the
    potential takes ``r + drop * this``."""
    fade, p = _tilt_fade(vh, up)
    n = float(np.linalg.norm(p))
    if n == 0.0:
        return np.zeros(3)
    return (fade / n) * p


def carve_floor(r, velocity, up, floor: float, width: float) -> tuple[np.ndarray, np.ndarray]:
    """The curved floor's terms of the edge gauge at offsets ``r`` (n, 3): ``(-|v| S m g(eta) q_hat`` (n, 3),
    ``-|v| S m G(eta)`` (n,))``, the first the gradient of the second (:class:`CarveWindow`, ``floor``).

    ``m = max(0, (3 |p|^2 - 1) / 2)``, 1 for a motion across the up.  A tilted motion's ``M_0`` also
    draws the return flow across it, ``-|v| (1 - |p|^2) / 2 eta q_hat``; ``M_0``'s share along ``p_hat``
    is ``a = (1 + |p|^2) / 2``, and the flow stops at ``m / a`` of the floor.  Under a sphere of radius
    ``rho`` with ``width^2 = 2 rho floor``, that floor lies below the tool's bottom by at least what
    the sideways draw takes, ``(1 - |p|^2) / (1 + |p|^2) eta^2 / rho``, so nothing is pushed into the
    tool where it touches the surface at any tilt (``tests/test_carve.py``)."""
    r = np.asarray(r, dtype=np.float64)
    velocity = np.asarray(velocity, dtype=np.float64)
    speed = float(np.linalg.norm(velocity))
    if speed == 0.0 or floor == 0.0:
        return np.zeros_like(r), np.zeros(len(r))
    vh = velocity / speed
    fade, p = _tilt_fade(vh, np.asarray(up, dtype=np.float64))
    n = float(np.linalg.norm(p))
    if n == 0.0:
        return np.zeros_like(r), np.zeros(len(r))
    qh = np.cross(vh, p) / n
    eta = r @ qh
    g = floor * eta * eta / (width * width + eta * eta)
    G = floor * (eta - width * np.arctan(eta / width))
    m = speed * fade * max(0.0, 0.5 * (3.0 * n * n - 1.0))
    return (-m * g)[:, None] * qh, -m * G


def carve_potential(r, velocity, omega, up, blend: float, side: float, drop: float, floor: float = 0.0,
                    width: float = 1.0) -> np.ndarray:
    """The carve gauge of the rigid potential, ``B_g`` (n, 3) (:class:`CarveWindow`); ``curl B_g = u``.

    ``B_g = B_f + grad(lam phi) - 1/2 |r|^2 omega``: ``B_f = v x M_side r`` ahead of the pivot's plane
    (``lam = 0`` from ``r . v_hat >= blend``), ``B_e = B_f + grad phi = v x M_0 (r + drop p_hat)`` behind it
    (``lam = 1`` for ``r . v_hat <= 0``), with the curved floor's term (:func:`carve_floor`) when
    ``floor > 0``; ``lam`` the C2 quintic step between.  ``up`` (3,) is the tool's unit up (world frame);
    with ``velocity = 0`` this is ``potential_B``.
    """
    r = np.asarray(r, dtype=np.float64)
    velocity, omega, up = (np.asarray(a, dtype=np.float64) for a in (velocity, omega, up))
    speed = float(np.linalg.norm(velocity))
    if speed == 0.0:
        return potential_B(r, velocity, omega)
    vh = velocity / speed
    mf, me = _carve_matrix(vh, up, side), _carve_matrix(vh, up, 0.0)
    vx = _cross_matrix(velocity)
    bf = r @ (vx @ mf).T
    c = vx @ me @ (drop * _drop_direction(vh, up))
    bg, G = carve_floor(r, velocity, up, floor, width)
    be = r @ (vx @ me).T + c + bg
    k = vx @ (me - mf)                                # symmetric: v x N r is a gradient
    phi = 0.5 * np.einsum("ij,ij->i", r @ k.T, r) + r @ c + G
    t = np.clip(1.0 - (r @ vh) / blend, 0.0, 1.0)
    lam = t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
    dlam = -30.0 * t * t * (1.0 - t) * (1.0 - t) / blend
    B = bf + lam[:, None] * (be - bf) + (phi * dlam)[:, None] * vh
    return B - 0.5 * np.einsum("ij,ij->i", r, r)[:, None] * omega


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


def sole_gauge(r, up, omega, Rx, grad_Rx, c2: float = 0.0) -> np.ndarray:
    """``grad phi`` (n, 3) of the sole gauge, added to the lever band's ``B``:

        phi = (omega . e) (c^2 (r . e) / 2 - R(x) |r_perp|^2 / 4),   r_perp = r - (r . e) e.

    On the tool's surface the paper's falloff (``w'(0) = -2``) gives the
    field ``u + (2 / R(x)) (B x n)``.  For a turn about the tool's up
    ``e`` the paper's ``B = -|r|^2 omega / 2`` is parallel to ``e``, so on
    a face looking down (``n = -e``, a foot's sole) the field is the
    turn's own velocity: the sole carries the floor under it round, the
    floor just below lags it, and a foot turned in place shears that
    layer into pleats (docs/remeshing.md, "Fold stop").  With ``grad phi``
    added, ``(2 / R(x)) (grad phi x n) = -(omega . e) e x r`` there: the
    turn's velocity cancels on such a face, and the sole slides over the
    floor.  A gradient, so the curl of ``w (B + grad phi)`` keeps
    ``div V = 0``, and ``grad w`` is normal to the tool on its surface, so
    ``V . n = u . n`` is kept too.  Elsewhere on the tool the slip it adds
    is at most the turn's speed ``|omega . e| |r_perp|`` (on side walls,
    along ``e``), not the lever over R.  The ring term ``c^2 (omega . e) e / 2``
    (a constant, the gradient of the first term) does nothing on such a
    face; across the side walls it makes the turn's slip ``(|r|^2 - c^2)
    (omega . e) / R(x)`` instead of ``|r|^2 (omega . e) / R(x)``: zero on the
    ring ``|r| = c`` instead of at the pivot.

    Parameters
    ----------
    r : (n, 3) float64, offsets from the pivot (world frame)
    up : (3,) float64, the tool's unit up ``e`` (its rotation's third column)
    omega : (3,) float64, the turn (radians per frame)
    Rx : (n,) float64, the band's thickness R(x) there (:func:`band_radius`)
    grad_Rx : (n, 3) float64, its gradient
    c2 : float, the ring's ``c^2`` (:meth:`LeverBand.ring2`; scene units squared)
    """
    r = np.asarray(r, dtype=np.float64)
    e = np.asarray(up, dtype=np.float64)
    perp = r - (r @ e)[:, None] * e
    p2 = np.einsum("ij,ij->i", perp, perp)
    turn = float(np.asarray(omega, dtype=np.float64) @ e)
    return turn * (0.5 * float(c2) * e - 0.25 * (2.0 * np.asarray(Rx)[:, None] * perp + p2[:, None] * np.asarray(grad_Rx)))


def _lever_gauge(r, rotation, velocity, omega, sdf, falloff: str, lever: LeverBand, carve, Rx, grad_Rx):
    """The lever band's :func:`sole_gauge` (n, 3) where it applies, else 0: the paper's falloff, and no carve
    window or a pivot that does not move (then carve's window is 1 and its gauge the paper's ``B``)."""
    if falloff != "paper" or (carve_kernel_args(carve)[0] > 0.0 and np.any(velocity)):
        return 0.0
    return sole_gauge(r, np.asarray(rotation)[:, 2], omega, Rx, grad_Rx, lever.ring2(sdf.bounding_radius))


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
               falloff: str = constants.DEFAULT_FALLOFF, lever: LeverBand | None = None,
               carve: CarveWindow | None = None) -> np.ndarray:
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
    carve : CarveWindow, optional: carve mode, the potential windowed to the leading side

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
    chi, gchi, Bg = np.ones(len(r)), np.zeros_like(r), B
    if carve_kernel_args(carve)[0] > 0.0:
        chi, gchi = carve_window(r, velocity, carve.ramp, np.asarray(rotation)[:, 2])
        Bg = carve_potential(r, velocity, omega, np.asarray(rotation)[:, 2], carve.blend, carve.side, carve.drop,
                             carve.floor, carve.width)
    finite = np.isfinite(d)
    d = np.where(finite, d, np.inf)
    if lever_kernel_args(lever, R)[0] == 0.0:
        w, dw = falloff_weight(d, R, falloff)
        V = chi[:, None] * (w[:, None] * u + dw[:, None] * np.cross(grad, Bg)) + w[:, None] * np.cross(gchi, Bg)
    else:
        # w(s), s = d / R(x): falloff_weight at unit band gives w(s) and dw/ds.
        Rx, gR = band_radius(r, velocity, omega, sdf.bounding_radius, R, lever)
        Bg = Bg + _lever_gauge(r, rotation, velocity, omega, sdf, falloff, lever, carve, Rx, gR)
        s = d / Rx
        w, dws = falloff_weight(s, 1.0, falloff)
        grad_s = (grad - np.where(np.isfinite(s), s, 0.0)[:, None] * gR) / Rx[:, None]
        V = chi[:, None] * (w[:, None] * u + dws[:, None] * np.cross(grad_s, Bg)) + w[:, None] * np.cross(gchi, Bg)
    V[~finite] = 0.0
    return V


def potential(points, centre, rotation, velocity, omega, sdf, R: float,
              falloff: str = constants.DEFAULT_FALLOFF, lever: LeverBand | None = None,
              carve: CarveWindow | None = None) -> np.ndarray:
    """The windowed vector potential ``w(d) B`` (``w(d / R(x)) B`` with ``lever``; ``chi w B_g`` with
    ``carve``) whose curl is :func:`tool_field`.

    Returns
    -------
    A : (n, 3) float64
    """
    points = np.asarray(points, dtype=np.float64)
    r = points - centre
    d, _ = sdf.evaluate(r @ rotation)
    B = 0.5 * np.cross(velocity, r) - 0.5 * np.einsum("ij,ij->i", r, r)[:, None] * omega
    d = np.where(np.isfinite(d), d, np.inf)
    gauge = 0.0
    if lever_kernel_args(lever, R)[0] == 0.0:
        w, _ = falloff_weight(d, R, falloff)
    else:
        Rx, gR = band_radius(r, velocity, omega, sdf.bounding_radius, R, lever)
        w, _ = falloff_weight(d / Rx, 1.0, falloff)
        gauge = _lever_gauge(r, rotation, velocity, omega, sdf, falloff, lever, carve, Rx, gR)
    if carve_kernel_args(carve)[0] > 0.0:
        chi, _ = carve_window(r, velocity, carve.ramp, np.asarray(rotation)[:, 2])
        B = chi[:, None] * carve_potential(r, velocity, omega, np.asarray(rotation)[:, 2], carve.blend, carve.side,
                                           carve.drop, carve.floor, carve.width)
    return w[:, None] * (B + gauge)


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
