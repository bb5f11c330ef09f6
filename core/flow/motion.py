"""Tool poses, the motion inside one frame, and the recorded path.

A pose is a position ``c`` (3,) and a rotation ``Q`` (3, 3): a tool point
``p`` in its own frame sits at ``Q p + c`` in the world.  Time is measured in
frames: a frame moves the tool from pose k (t = 0) to pose k+1 (t = 1) with
``c(t)`` linear and ``Q(t)`` a slerp, so the linear velocity ``v`` (scene
units per frame) and angular velocity ``omega`` (radians per frame, world
axis) are constant inside a frame.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from curlsculpt.core import constants
from curlsculpt.core.flow.field_arrays import FrameArrays


def rotation_matrix(axis, angle: float) -> np.ndarray:
    """(3, 3) rotation by ``angle`` radians about ``axis`` (right-hand rule)."""
    axis = np.asarray(axis, dtype=np.float64).reshape(3)
    n = np.linalg.norm(axis)
    if n == 0 or not np.isfinite(n) or not np.isfinite(angle):
        raise ValueError(f"rotation needs a finite non-zero axis and a finite angle, got {axis}, {angle!r}")
    return _rodrigues(axis / n * angle)


def _rodrigues(rotvec: np.ndarray) -> np.ndarray:
    theta = float(np.linalg.norm(rotvec))
    if theta < 1e-300:
        return np.eye(3)
    k = rotvec / theta
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(theta) * K + (1.0 - np.cos(theta)) * (K @ K)


def _rodrigues_many(rotvecs: np.ndarray) -> np.ndarray:
    """(k, 3, 3) rotation matrices of (k, 3) rotation vectors."""
    theta = np.linalg.norm(rotvecs, axis=1)
    k = rotvecs / np.where(theta > 1e-300, theta, 1.0)[:, None]
    K = np.zeros((len(rotvecs), 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -k[:, 2], k[:, 1], -k[:, 0]
    K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = k[:, 2], -k[:, 1], k[:, 0]
    s, c = np.sin(theta)[:, None, None], (1.0 - np.cos(theta))[:, None, None]
    return np.eye(3)[None] + s * K + c * (K @ K)


def _log_rotation(R: np.ndarray) -> np.ndarray:
    """Rotation vector (3,) of a rotation matrix (angle in [0, pi])."""
    cos = np.clip(0.5 * (np.trace(R) - 1.0), -1.0, 1.0)
    axis2s = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])  # 2 sin(t) axis
    if cos > 0.99:  # small angles: the antisymmetric part is accurate
        s = 0.5 * np.linalg.norm(axis2s)
        theta = np.arcsin(min(s, 1.0))
        return axis2s * (0.5 * theta / s) if s > 1e-300 else np.zeros(3)
    from scipy.spatial.transform import Rotation
    return Rotation.from_matrix(R).as_rotvec()


def without_twist(start: np.ndarray, end: np.ndarray, axis) -> np.ndarray:
    """The end rotation (3, 3) of the turn ``start`` -> ``end`` (both (3, 3)) less its twist about ``axis``.

    ``axis`` (3,) is a unit vector of the tool's own frame.  The relative turn
    ``Q = end start^T`` splits into a swing and a twist about the axis as it
    lies at the start, ``a = start axis``: ``Q = S T`` with ``T`` a rotation
    about ``a`` (the swing-twist split, by quaternions).  Returns ``S start``,
    which carries ``axis`` where ``end`` does and differs from ``end`` by a
    turn about ``axis`` in the tool frame only: ``(S start)^T end = start^T T
    start``.  A tool that is a solid of revolution about ``axis`` has the same
    shape at both.  A half turn about a line across the axis has no twist
    part (``end`` itself).
    """
    rel = end @ start.T
    rv = _log_rotation(rel)
    theta = float(np.linalg.norm(rv))
    if theta == 0.0:
        return end.copy()
    w, v = math.cos(0.5 * theta), math.sin(0.5 * theta) * (rv / theta)
    a = start @ np.asarray(axis, dtype=np.float64)
    p = float(v @ a) * a
    norm = math.sqrt(w * w + float(p @ p))
    if norm < 1e-12:
        return end.copy()
    tw, tv = w / norm, p / norm
    s0 = w * tw + float(v @ tv)                       # the swing: q times the twist's conjugate
    sv = tw * v - w * tv - np.cross(v, tv)
    K = np.array([[0.0, -sv[2], sv[1]], [sv[2], 0.0, -sv[0]], [-sv[1], sv[0], 0.0]])
    swing = np.eye(3) + 2.0 * s0 * K + 2.0 * (K @ K)
    return swing @ start


def slerp(r0: np.ndarray, r1: np.ndarray, t: float) -> np.ndarray:
    """(3, 3) rotation a fraction ``t`` of the way from ``r0`` to ``r1`` (both (3, 3)) along the geodesic.

    ``r0`` itself (a copy) at ``t = 0`` or when the two are equal; ``t = 1`` gives ``r1`` up to
    rounding.  Scene files' key interpolation (``scene_file.tool_frames``) and the window's turn
    toward a goal (:func:`turn_toward`) turn along the same geodesic.  The relative rotation's vector is scipy's; a
    frame's angular velocity (:func:`plan_frame`) is :func:`_log_rotation`'s, exact near 0 and pi.
    """
    if np.array_equal(r0, r1):
        return r0.copy()
    rel = r1 @ r0.T
    angle = math.acos(max(-1.0, min(1.0, 0.5 * (np.trace(rel) - 1.0))))
    if angle < 1e-15:
        return r0.copy()
    from scipy.spatial.transform import Rotation
    rotvec = Rotation.from_matrix(rel).as_rotvec()
    return rotation_matrix(rotvec, t * float(np.linalg.norm(rotvec))) @ r0


def turn_toward(current: np.ndarray, goal: np.ndarray, max_turn: float) -> np.ndarray:
    """(3, 3) ``current`` turned toward ``goal`` (both (3, 3) rotations) by at most ``max_turn`` radians.

    Along the geodesic (as :func:`slerp`: ``max_turn`` about the axis of ``goal current^T``), made
    exactly orthonormal again; ``goal`` itself when it is within ``max_turn``.
    """
    from scipy.spatial.transform import Rotation
    rotvec = Rotation.from_matrix(goal @ current.T).as_rotvec()
    if float(np.linalg.norm(rotvec)) <= max_turn:
        return goal
    u, _, vt = np.linalg.svd(rotation_matrix(rotvec, max_turn) @ current)   # keep it exactly orthonormal
    return u @ vt


@dataclass(frozen=True)
class Pose:
    """Position (3,) and rotation (3, 3) of the tool; checked on creation."""

    position: np.ndarray
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))

    def __post_init__(self):
        pos = np.asarray(self.position, dtype=np.float64)
        rot = np.asarray(self.rotation, dtype=np.float64)
        if pos.shape != (3,):
            raise ValueError(f"pose position must have shape (3,), got {pos.shape}")
        if rot.shape != (3, 3):
            raise ValueError(f"pose rotation must have shape (3, 3), got {rot.shape}")
        if not (np.isfinite(pos).all() and np.isfinite(rot).all()):
            raise ValueError(f"pose must be finite, got position {pos.tolist()} and rotation {rot.tolist()}")
        if np.abs(rot.T @ rot - np.eye(3)).max() > 1e-6 or np.linalg.det(rot) < 0:
            raise ValueError("pose rotation must be a proper rotation matrix (orthonormal, det +1)")
        object.__setattr__(self, "position", pos.copy())
        object.__setattr__(self, "rotation", rot.copy())

    def moved(self, offset=(0.0, 0.0, 0.0), rotation=None) -> "Pose":
        """A new pose translated by ``offset`` and (pre-)rotated in world axes."""
        rot = self.rotation if rotation is None else np.asarray(rotation) @ self.rotation
        return Pose(self.position + np.asarray(offset, dtype=np.float64), rot)


@dataclass
class FramePlan:
    """Everything the kernels need to integrate one frame.

    Attributes
    ----------
    centres : (2 n + 1, 3) float64
        Tool position at t = 0, 1/(2n), ..., 1 (substep starts, middles, ends).
    rotations : (2 n + 1, 3, 3) float64
    velocity : (3,) float64, scene units per frame
    omega : (3,) float64, radians per frame
    substeps : int
        n, the number of RK4 substeps.
    bound : (4,) float64
        Centre and radius of a sphere holding the whole swept band: a point
        outside it at the start of the frame does not move during the frame.
    """

    centres: np.ndarray
    rotations: np.ndarray
    velocity: np.ndarray
    omega: np.ndarray
    substeps: int
    bound: np.ndarray


def substep_count(velocity, omega, bounding_radius: float, R: float,
                  fraction: float = constants.SUBSTEP_FRACTION) -> int:
    """Substeps so no tool surface point sweeps more than ``fraction * R`` in one."""
    sweep = float(np.linalg.norm(velocity)) + float(np.linalg.norm(omega)) * bounding_radius
    return max(1, int(np.ceil(sweep / (fraction * R) - 1e-12)))


def plan_frame(start: Pose, end: Pose, bounding_radius: float, R: float,
               fraction: float = constants.SUBSTEP_FRACTION, reach: float | None = None) -> FramePlan:
    """Lerp/slerp motion from ``start`` to ``end`` split into RK4 substeps.

    ``R`` (the band's thinnest) sets the substeps; ``reach`` (the widest,
    default R: a lever band's ``band_max``) the bounding sphere.

    A frame without rotation (the two rotations are equal, the common case
    of a press or a drag) skips the slerp: ω is exactly zero and every
    substep pose keeps the start rotation.
    """
    v = end.position - start.position
    speed = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if np.array_equal(end.rotation, start.rotation):
        omega = np.zeros(3)
        n = max(1, int(math.ceil(speed / (fraction * R) - 1e-12)))
        ts = np.linspace(0.0, 1.0, 2 * n + 1)
        rotations = np.empty((2 * n + 1, 3, 3))
        rotations[:] = start.rotation
    else:
        omega = _log_rotation(end.rotation @ start.rotation.T)
        n = substep_count(v, omega, bounding_radius, R, fraction)
        ts = np.linspace(0.0, 1.0, 2 * n + 1)
        rotations = _rodrigues_many(ts[:, None] * omega[None, :]) @ start.rotation
    centres = start.position[None, :] + ts[:, None] * v[None, :]
    mid = 0.5 * (start.position + end.position)
    band = R if reach is None else max(float(reach), R)
    bound = np.array([mid[0], mid[1], mid[2], 0.5 * speed + bounding_radius + band])
    return FramePlan(centres, rotations, v, omega, n, bound)

def motion_parts(start: Pose, end: Pose, bounding_radius: float, R: float, most_substeps: int,
                 fraction: float = constants.SUBSTEP_FRACTION) -> list[Pose]:
    """The end poses of the fewest equal parts of the motion ``start`` -> ``end`` that need at most
    ``most_substeps`` substeps each (:func:`substep_count`).

    The parts follow :func:`plan_frame`'s own path (positions in a straight
    line, the rotation turning at a constant rate about one axis), so
    playing them one after the other moves the tool as the whole frame
    would; the last pose is ``end`` itself.

    Parameters
    ----------
    start, end : Pose
    bounding_radius : float, the tool's (scene units)
    R : float, the band's thinnest (scene units)
    most_substeps : int, >= 1
    fraction : float, a substep's sweep in R (``constants.SUBSTEP_FRACTION``)

    Returns
    -------
    list of Pose, ``k >= 1`` of them
    """
    if isinstance(most_substeps, bool) or not isinstance(most_substeps, (int, np.integer)) or most_substeps < 1:
        raise ValueError(f"most_substeps must be an integer >= 1, got {most_substeps!r}")
    v = end.position - start.position
    turned = not np.array_equal(end.rotation, start.rotation)
    omega = _log_rotation(end.rotation @ start.rotation.T) if turned else np.zeros(3)
    n = substep_count(v, omega, bounding_radius, R, fraction)
    k = -(-n // int(most_substeps))
    if k <= 1:
        return [end]
    parts = []
    for j in range(1, k):
        t = j / k
        rotation = _rodrigues(t * omega) @ start.rotation if turned else start.rotation
        parts.append(Pose(start.position + t * v, rotation))
    return parts + [end]


class Recording:
    """The engaged frames of a session, packed for the replay kernel.

    Arrays grow by doubling, so appending a frame is amortised O(1).

    Attributes (views of the filled part)
    ----------
    pose_offset : (F,) int64, index of each frame's first pose
    substeps : (F,) int64
    velocity, omega : (F, 3) float64
    bound : (F, 4) float64
    centres : (P, 3) float64
    rotations : (P, 9) float64, row-major
    """

    def __init__(self):
        self.n_frames = 0
        self.n_poses = 0
        self._off = np.zeros(64, np.int64)
        self._sub = np.zeros(64, np.int64)
        self._v = np.zeros((64, 3))
        self._w = np.zeros((64, 3))
        self._b = np.zeros((64, 4))
        self._c = np.zeros((192, 3))
        self._r = np.zeros((192, 9))

    @staticmethod
    def _grow(arr, need):
        if need <= len(arr):
            return arr
        new = np.zeros((max(need, 2 * len(arr)),) + arr.shape[1:], arr.dtype)
        new[:len(arr)] = arr
        return new

    def append(self, plan: FramePlan) -> int:
        """Store a frame; returns its index."""
        f, p, k = self.n_frames, self.n_poses, len(plan.centres)
        self._off, self._sub = self._grow(self._off, f + 1), self._grow(self._sub, f + 1)
        self._v, self._w, self._b = (self._grow(a, f + 1) for a in (self._v, self._w, self._b))
        self._c, self._r = self._grow(self._c, p + k), self._grow(self._r, p + k)
        self._off[f], self._sub[f] = p, plan.substeps
        self._v[f], self._w[f], self._b[f] = plan.velocity, plan.omega, plan.bound
        self._c[p:p + k] = plan.centres
        self._r[p:p + k] = plan.rotations.reshape(k, 9)
        self.n_frames, self.n_poses = f + 1, p + k
        return f

    def truncate(self, n_frames: int) -> None:
        """Forget every frame from ``n_frames`` on (used by undo)."""
        if n_frames < self.n_frames:
            # Frames are stored back to back: frame n_frames starts where
            # the kept ones end.
            self.n_poses = int(self._off[max(n_frames, 0)])
            self.n_frames = max(n_frames, 0)

    def arrays(self) -> FrameArrays:
        """The packed arrays (views), as the kernels take them."""
        f, p = self.n_frames, self.n_poses
        return FrameArrays(self._off[:f], self._sub[:f], self._v[:f], self._w[:f], self._b[:f],
                           self._c[:p], self._r[:p])

    def plan(self, k: int) -> FramePlan:
        """Frame ``k`` as a :class:`FramePlan`."""
        off, n = int(self._off[k]), int(self._sub[k])
        sl = slice(off, off + 2 * n + 1)
        return FramePlan(self._c[sl].copy(), self._r[sl].reshape(-1, 3, 3).copy(),
                         self._v[k].copy(), self._w[k].copy(), n, self._b[k].copy())
