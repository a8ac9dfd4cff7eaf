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


def valid_velocity_mask(v_xy_m_s: np.ndarray, rate_hz: float, max_speed_m_s: float = 4.0,
                        margin_s: float = 0.5) -> np.ndarray:
    """(N,) False around ground-truth jumps (Tango relocalisation shows as 100+ m/s spikes)."""
    bad = np.linalg.norm(v_xy_m_s, axis=1) > max_speed_m_s
    if not bad.any():
        return np.ones(bad.shape[0], dtype=bool)
    width = int(2 * margin_s * rate_hz) + 1
    spread = np.convolve(bad.astype(float), np.ones(width), mode="same") > 0
    return ~spread


def yaw_correction_from_acceleration(acc_world_xy_m_s2: np.ndarray, v_xy_m_s: np.ndarray,
                                     valid: np.ndarray, rate_hz: float, window_s: float = 1.0,
                                     smooth_s: float = 0.2) -> tuple[float, float]:
    """(phi_rad, coherence): the constant yaw that best turns ground-truth velocity changes into
    the velocity changes the accelerometer measured, over windows of ``window_s``.

    The hand-eye fit cannot see a rotation about an axis the phone never turns about (a phone
    held flat, or on a trolley, turns about the vertical only), which leaves the targets rotated
    by a constant; the accelerometer pins it down. Coherence (0..1) says how well the rotated
    increments agree; low values mean the labels cannot be trusted.
    """
    k = max(1, int(smooth_s * rate_hz))
    kernel = np.ones(k) / k
    a = np.convolve(acc_world_xy_m_s2[:, 0] + 1j * acc_world_xy_m_s2[:, 1], kernel, mode="same")
    v = np.convolve(v_xy_m_s[:, 0] + 1j * v_xy_m_s[:, 1], kernel, mode="same")
    w = max(2, int(window_s * rate_hz))
    integral = np.concatenate([[0.0], np.cumsum(a)]) / rate_hz
    invalid = np.concatenate([[0], np.cumsum(~valid)])
    starts = np.arange(0, v.shape[0] - w, max(1, w // 2))
    starts = starts[(invalid[starts + w] - invalid[starts]) == 0]
    if starts.shape[0] < 10:
        return 0.0, 0.0
    dv_imu = integral[starts + w] - integral[starts]
    dv_gt = v[starts + w] - v[starts]
    cross = np.sum(dv_imu * np.conj(dv_gt))
    coherence = float(abs(cross) / np.sqrt(np.sum(abs(dv_imu) ** 2) * np.sum(abs(dv_gt) ** 2)))
    return float(np.angle(cross)), coherence


def shift_frames(values: np.ndarray, lag: int) -> np.ndarray:
    """Row i takes row i + lag (edge rows held): undoes a delay of ``lag`` frames."""
    index = np.clip(np.arange(values.shape[0]) + lag, 0, values.shape[0] - 1)
    return values[index]


def refine_lag_by_acceleration(acc_world_xy_m_s2: np.ndarray, v_xy_m_s: np.ndarray, valid: np.ndarray,
                               rate_hz: float, max_lag_s: float = 1.0) -> tuple[int, float, float]:
    """(lag in frames, coherence at that lag, coherence at lag 0): the delay of the ground-truth
    velocity against the accelerometer that makes their 1 s velocity changes agree best.

    The velocity is what the network learns, so its own timing is checked against the
    accelerometer (rotation-invariant coherence, see ``yaw_correction_from_acceleration``); the
    yaw-rate correlation of ``ronin_cli.core.sync`` finds the coarse lag first.
    """
    best_lag, best = 0, -1.0
    at_zero = yaw_correction_from_acceleration(acc_world_xy_m_s2, v_xy_m_s, valid, rate_hz)[1]
    step = max(1, int(round(0.01 * rate_hz)))
    limit = int(max_lag_s * rate_hz)
    for lag in range(-limit, limit + 1, step):
        coherence = yaw_correction_from_acceleration(acc_world_xy_m_s2, shift_frames(v_xy_m_s, lag),
                                                     shift_frames(valid, lag), rate_hz)[1]
        if coherence > best:
            best_lag, best = lag, coherence
    return best_lag, best, at_zero
