"""Rotation helpers in the reference's Euler convention: R = Rx(roll) @ Ry(pitch) @ Rz(yaw), angles (yaw, pitch, roll).

Hand-written numpy (a few microseconds) because they run every env step.
"""

from __future__ import annotations

import math

import numpy as np


def ypr_to_matrix(ypr: np.ndarray) -> np.ndarray:
    """(yaw, pitch, roll) [rad] -> 3x3 rotation matrix Rx(roll) Ry(pitch) Rz(yaw)."""
    y, p, r = (float(v) for v in ypr)
    cy, sy, cp, sp, cr, sr = math.cos(y), math.sin(y), math.cos(p), math.sin(p), math.cos(r), math.sin(r)
    return np.array([
        [cp * cy, -cp * sy, sp],
        [cr * sy + sr * sp * cy, cr * cy - sr * sp * sy, -sr * cp],
        [sr * sy - cr * sp * cy, sr * cy + cr * sp * sy, cr * cp],
    ])


def matrix_to_ypr(R: np.ndarray) -> np.ndarray:
    """Inverse of ``ypr_to_matrix`` (pitch in [-pi/2, pi/2])."""
    pitch = math.asin(min(1.0, max(-1.0, float(R[0, 2]))))
    yaw = math.atan2(-float(R[0, 1]), float(R[0, 0]))
    roll = math.atan2(-float(R[1, 2]), float(R[2, 2]))
    return np.array([yaw, pitch, roll])


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) -> rotation matrix."""
    w, x, y, z = np.asarray(q, dtype=np.float64) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """Rotation matrix -> unit quaternion (w, x, y, z) with w >= 0."""
    import mujoco

    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=np.float64).ravel())
    return q if q[0] >= 0 else -q


def yaw_matrix(yaw: float) -> np.ndarray:
    """Rotation about world z."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def matrix_to_rot6d(R: np.ndarray) -> np.ndarray:
    """Rotation matrix -> its 6-D form (first column, then second column): continuous over all rotations
    (Zhou et al. 2019), unlike Euler angles, which jump by 2 pi."""
    return np.concatenate([R[:, 0], R[:, 1]])


def matrix_to_rotvec(R: np.ndarray) -> np.ndarray:
    """Rotation matrix -> rotation vector (axis * angle, angle in [0, pi]); exact to first order near identity,
    where the IK target's small offsets live."""
    skew = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    cos = min(1.0, max(-1.0, 0.5 * (float(R[0, 0] + R[1, 1] + R[2, 2]) - 1.0)))
    sin = float(np.linalg.norm(skew))
    angle = math.atan2(sin, cos)
    if sin < 1e-9:
        if cos > 0:  # identity (or within rounding of it)
            return skew
        # a half turn: the axis is the dominant column of R + I
        M = R + np.eye(3)
        axis = M[:, int(np.argmax(np.linalg.norm(M, axis=0)))]
        return math.pi * axis / np.linalg.norm(axis)
    return skew * (angle / sin)
