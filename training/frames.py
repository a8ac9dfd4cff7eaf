"""Putting network inputs and velocity targets into one frame (numpy only).

The phone's orientation and the ground truth live in different world frames (and for OxIOD
the ground-truth quaternion is a marker body, not the phone). With a constant marker-to-phone
rotation X, ``R_gt(t) = Rz(theta(t)) R_phone(t) X``, where theta drifts slowly with the phone's
yaw drift. X comes from a hand-eye calibration on relative rotations; theta(t) then rotates the
ground-truth velocities into the phone's own world frame, the frame the features are in at test
time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation


@dataclass(frozen=True)
class FrameFit:
    yaw_offset_rad: np.ndarray   # (N,) theta(t), smoothed, phone world -> ground-truth world
    tilt_residual_deg: float     # median tilt left in Rz(theta): large means the model fails
    marker_to_phone: Rotation    # X


def hand_eye_rotation(gt_rot: Rotation, phone_rot: Rotation, lag: int) -> Rotation:
    """X with ``R_gt^-1(i) R_gt(j) = X^-1 R_phone^-1(i) R_phone(j) X`` (rotation axes, Kabsch)."""
    a = (gt_rot[:-lag].inv() * gt_rot[lag:]).as_rotvec()
    b = (phone_rot[:-lag].inv() * phone_rot[lag:]).as_rotvec()
    turning = (np.linalg.norm(a, axis=1) > 0.2) & (np.linalg.norm(b, axis=1) > 0.2)
    if turning.sum() < 10:
        turning = np.ones(a.shape[0], dtype=bool)
    x_inv, _ = Rotation.align_vectors(a[turning], b[turning])
    return x_inv.inv()


def _moving_average(values: np.ndarray, width: int) -> np.ndarray:
    if width <= 1:
        return values
    kernel = np.ones(width) / width
    padded = np.pad(values, (width // 2, width - 1 - width // 2), mode="edge")
    return np.convolve(padded, kernel, mode="valid")


def fit_yaw_offset(gt_quat_wxyz: np.ndarray, phone_quat_wxyz: np.ndarray, rate_hz: float,
                   smooth_s: float = 2.0) -> FrameFit:
    """theta(t) between the phone's world and the ground-truth world, via hand-eye calibration."""
    gt_rot = Rotation.from_quat(gt_quat_wxyz, scalar_first=True)
    phone_rot = Rotation.from_quat(phone_quat_wxyz, scalar_first=True)
    x = hand_eye_rotation(gt_rot, phone_rot, lag=max(1, int(0.5 * rate_hz)))
    offset = gt_rot * x.inv() * phone_rot.inv()
    up = offset.apply(np.array([0.0, 0.0, 1.0]))
    tilt = np.degrees(np.arccos(np.clip(up[:, 2], -1.0, 1.0)))
    east = offset.apply(np.array([1.0, 0.0, 0.0]))
    theta = np.unwrap(np.arctan2(east[:, 1], east[:, 0]))
    theta = _moving_average(theta, int(smooth_s * rate_hz))
    return FrameFit(yaw_offset_rad=theta, tilt_residual_deg=float(np.median(tilt)), marker_to_phone=x)
