"""The heading-agnostic coordinate frame (HACF): IMU data rotated into a gravity-aligned world.

Training and inference both compute their network inputs here, so there is one implementation.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

CHANNELS = ("gyro_x", "gyro_y", "gyro_z", "acc_x", "acc_y", "acc_z")


def to_world(vectors_device: np.ndarray, quat_wxyz: np.ndarray) -> np.ndarray:
    """Rotate (N, 3) device-frame vectors into the world frame by (N, 4) device->world quats."""
    return Rotation.from_quat(quat_wxyz, scalar_first=True).apply(vectors_device)


def world_frame_features(gyro_rad_s: np.ndarray, acc_m_s2: np.ndarray,
                         quat_wxyz: np.ndarray) -> np.ndarray:
    """Network input features, (N, 6) float32: world-frame gyro (rad/s) then acceleration (m/s^2).

    The world frame is the orientation's own: z up (gravity-aligned), yaw whatever the device's
    orientation source chose. Acceleration keeps gravity (+9.8 on z at rest), as the paper does.
    """
    rot = Rotation.from_quat(quat_wxyz, scalar_first=True)
    return np.concatenate([rot.apply(gyro_rad_s), rot.apply(acc_m_s2)], axis=1).astype(np.float32)


def rotate_about_z(xy_or_xyz: np.ndarray, angle_rad: float | np.ndarray) -> np.ndarray:
    """Rotate (N, 2) or (N, 3) vectors about the vertical axis (counter-clockwise, radians)."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    out = np.array(xy_or_xyz, dtype=np.float64, copy=True)
    x, y = xy_or_xyz[..., 0], xy_or_xyz[..., 1]
    out[..., 0] = c * x - s * y
    out[..., 1] = s * x + c * y
    return out


def device_heading_rad(quat_wxyz: np.ndarray) -> np.ndarray:
    """(N,) yaw of the device's pointing direction in the world frame.

    The pointing direction is the phone's top edge (+y) when it lies flat and its back (-z) when
    it stands upright in front of the user; summing the horizontal parts of both is continuous
    across every tilt in between.
    """
    rot = Rotation.from_quat(quat_wxyz, scalar_first=True)
    forward = rot.apply(np.array([0.0, 1.0, 0.0])) + rot.apply(np.array([0.0, 0.0, -1.0]))
    return np.arctan2(forward[:, 1], forward[:, 0])
