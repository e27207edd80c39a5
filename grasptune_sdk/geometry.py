"""The only home of SE(3) math and of GraspTune's frame conventions.

Canonical TCP frame (used everywhere after a proposal adapter):

* ``+z`` is the approach direction, from the gripper toward the object.
* ``+y`` is the finger closing axis, pointing from the **left** finger to the **right** finger.
* ``+x`` completes a right-handed frame (``x = y cross z``).
* The origin is the midpoint between the two finger-pad centres.

Poses are 4x4 float64 homogeneous transforms ``T_base_tcp`` (TCP expressed in the robot base /
world frame), in metres and radians. A residual ``(dx, dy, dz, dyaw)`` is always expressed in the
local TCP frame of the fixed proposal: ``T = T_proposal @ trans(dx, dy, dz) @ rot_z(dyaw)``.

Tactile maps (simulated and real) share one convention, see :mod:`grasptune_sdk.types`.
"""

from __future__ import annotations

import numpy as np

ORTHONORMAL_TOL = 1e-6


def rot_x(angle_rad: float) -> np.ndarray:
    """3x3 rotation about x by ``angle_rad``."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(angle_rad: float) -> np.ndarray:
    """3x3 rotation about y by ``angle_rad``."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(angle_rad: float) -> np.ndarray:
    """3x3 rotation about z by ``angle_rad``."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def make_pose(rotation: np.ndarray, translation_m: np.ndarray) -> np.ndarray:
    """4x4 pose from a 3x3 rotation and a translation in metres."""
    T = np.eye(4)
    T[:3, :3] = np.asarray(rotation, dtype=np.float64)
    T[:3, 3] = np.asarray(translation_m, dtype=np.float64)
    return T


def translation(dx_m: float, dy_m: float, dz_m: float) -> np.ndarray:
    """4x4 pure translation."""
    T = np.eye(4)
    T[:3, 3] = (dx_m, dy_m, dz_m)
    return T


def invert(T: np.ndarray) -> np.ndarray:
    """Inverse of a rigid 4x4 transform."""
    R, t = T[:3, :3], T[:3, 3]
    out = np.eye(4)
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ t
    return out


_EYE3 = np.eye(3)


def rotation_error(R: np.ndarray) -> tuple[float, float]:
    """(max |R^T R - I|, det R): how far ``R`` is from a proper rotation."""
    R = np.asarray(R, dtype=np.float64)
    err = float(np.abs(R.T @ R - _EYE3).max())
    # the 3x3 determinant by cofactors in plain floats: every servo command is checked, and np.linalg.det
    # costs ~10 us of call overhead on a 3x3
    (a, b, c), (d, e, f), (g, h, i) = R.tolist()
    return err, a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)


def is_rotation(R: np.ndarray, tol: float = ORTHONORMAL_TOL) -> bool:
    """True when ``R`` is orthonormal within ``tol`` and has determinant +1."""
    err, det = rotation_error(R)
    return err <= tol and abs(det - 1.0) <= tol * 3


def apply_residual(T_proposal: np.ndarray, residual: np.ndarray) -> np.ndarray:
    """Pose of the TCP after a residual ``(x_m, y_m, z_m, yaw_rad)`` in the proposal's TCP frame."""
    x, y, z, yaw = (float(v) for v in residual)
    return T_proposal @ translation(x, y, z) @ make_pose(rot_z(yaw), (0.0, 0.0, 0.0))


def residual_of(T_proposal: np.ndarray, T_tcp: np.ndarray) -> np.ndarray:
    """Inverse of :func:`apply_residual`: ``(x_m, y_m, z_m, yaw_rad)`` of ``T_tcp`` in the proposal frame.

    Only the yaw about the proposal's z is kept; tilt (which residuals never command) is dropped.
    """
    rel = invert(T_proposal) @ T_tcp
    yaw = float(np.arctan2(rel[1, 0], rel[0, 0]))
    return np.array([rel[0, 3], rel[1, 3], rel[2, 3], yaw])


def pose_from_axes(approach: np.ndarray, closing: np.ndarray, centre_m: np.ndarray) -> np.ndarray:
    """Canonical TCP pose from an approach direction, a closing axis and the pad midpoint.

    ``closing`` is orthogonalised against ``approach``; both need not be unit length.
    """
    z = np.asarray(approach, dtype=np.float64)
    z = z / np.linalg.norm(z)
    y = np.asarray(closing, dtype=np.float64)
    y = y - z * (y @ z)
    y = y / np.linalg.norm(y)
    x = np.cross(y, z)
    return make_pose(np.column_stack([x, y, z]), centre_m)


def rotvec_from_matrix(R: np.ndarray) -> np.ndarray:
    """Axis-angle vector (radians), as used by UR controllers, from a 3x3 rotation."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(R).as_rotvec()


def matrix_from_rotvec(rotvec: np.ndarray) -> np.ndarray:
    """3x3 rotation from an axis-angle vector (radians)."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_rotvec(np.asarray(rotvec, dtype=np.float64)).as_matrix()


def pose_to_ur(T: np.ndarray) -> list[float]:
    """4x4 pose to UR's ``[x, y, z, rx, ry, rz]`` (metres, axis-angle radians)."""
    return [*map(float, T[:3, 3]), *map(float, rotvec_from_matrix(T[:3, :3]))]


def pose_from_ur(p: list[float] | np.ndarray) -> np.ndarray:
    """UR's ``[x, y, z, rx, ry, rz]`` to a 4x4 pose."""
    p = np.asarray(p, dtype=np.float64)
    return make_pose(matrix_from_rotvec(p[3:]), p[:3])


def native_to_tcp(T_native: np.ndarray, C: np.ndarray, advance_m: float) -> np.ndarray:
    """Convert a generator's native grasp pose to the canonical TCP frame.

    ``T_tcp = T_native @ [C, 0] @ trans(0, 0, advance_m)``: ``C`` re-labels the native axes so that
    ``R[:, 2]`` is the approach and ``R[:, 1]`` the closing axis; ``advance_m`` moves the origin along
    the approach onto the executing gripper's pad centres (see ``shared/specs`` section 5).
    """
    return T_native @ make_pose(C, (0.0, 0.0, 0.0)) @ translation(0.0, 0.0, advance_m)


def tcp_to_native(T_tcp: np.ndarray, C: np.ndarray, advance_m: float) -> np.ndarray:
    """Inverse of :func:`native_to_tcp`."""
    return T_tcp @ translation(0.0, 0.0, -advance_m) @ make_pose(C.T, (0.0, 0.0, 0.0))


def yaw_about_axis(T: np.ndarray) -> float:
    """Heading of the TCP x axis in the base x-y plane (radians), for logging."""
    return float(np.arctan2(T[1, 0], T[0, 0]))


def wrap_angle(angle_rad: float) -> float:
    """Wrap to (-pi, pi]."""
    return float((angle_rad + np.pi) % (2 * np.pi) - np.pi)
