"""Rotations of the simulator, on scipy's ``Rotation``; quaternions are (w, x, y, z) arrays.

The simulator composes many per-sample rotations; these helpers keep its code to one line per
physical step and pin the sign convention of the quaternions it writes (the game rotation vector
is stored as a quaternion, and its sign must not change with the library's internals).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def about(axis: int, angle_rad) -> Rotation:
    """Rotation(s) by ``angle_rad`` (scalar or (N,)) about the world axis 0, 1 or 2."""
    angle = np.asarray(angle_rad, dtype=np.float64)
    unit = np.zeros(3)
    unit[axis] = 1.0
    return Rotation.from_rotvec(angle[..., None] * unit)


def from_columns(matrix: np.ndarray) -> Rotation:
    """The rotation whose matrix has the rotated axes as its columns, its quaternion signed so that
    its largest component is positive (w on ties)."""
    q = Rotation.from_matrix(matrix).as_quat(scalar_first=True)
    k = int(np.argmax(np.round(np.abs(q), 12)))
    return Rotation.from_quat(q if q[k] > 0 else -q, scalar_first=True)


def wxyz(rotation: Rotation) -> np.ndarray:
    """(N, 4) or (4,) quaternions (w, x, y, z) of ``rotation`` (the composition's own sign)."""
    return rotation.as_quat(scalar_first=True)


def rotation(quat_wxyz: np.ndarray) -> Rotation:
    return Rotation.from_quat(quat_wxyz, scalar_first=True)


def nlerp(a_wxyz: np.ndarray, b_wxyz: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """Normalised linear blend of (N, 4) quaternion tracks, ``weight`` (N,) in [0, 1] (the placement
    change: smooth, cheap, exact at 0 and 1).

    ``b`` is moved to ``a``'s hemisphere by one sign for the whole track, the one that holds where
    the blend is half done: choosing it per sample would flip ``b`` wherever the two tracks pass
    90 degrees apart in quaternion space, and a flip in mid-blend is a jump of the orientation (a
    spike of ~100 rad/s in the angular rate).
    """
    middle = int(np.argmin(np.abs(np.asarray(weight) - 0.5)))
    sign = -1.0 if float(np.sum(a_wxyz[middle] * b_wxyz[middle])) < 0 else 1.0
    q = (1 - weight)[..., None] * a_wxyz + weight[..., None] * (sign * b_wxyz)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def body_angular_rate(time_s: np.ndarray, quat_wxyz: np.ndarray) -> np.ndarray:
    """(N, 3) body-frame angular rate of a smooth (N, 4) quaternion track: 2 vec(q* dq/dt)."""
    q = quat_wxyz.copy()
    flip = np.concatenate([[False], np.sum(q[1:] * q[:-1], axis=1) < 0])
    q[np.cumsum(flip) % 2 == 1] *= -1  # keep the track continuous (q and -q are one rotation)
    q_dot = np.gradient(q, time_s, axis=0)
    w, v = q[:, 0:1], -q[:, 1:]          # q* = (w, -v)
    dw, dv = q_dot[:, 0:1], q_dot[:, 1:]
    return 2.0 * (w * dv + dw * v + np.cross(v, dv))
