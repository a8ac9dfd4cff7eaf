"""The heading-agnostic coordinate frame (HACF): IMU data rotated into a gravity-aligned world.

Training and inference both compute their network inputs here, so there is one implementation.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from ronin_cli.choices import FRAMES, Frame  # noqa: F401 - re-exported

CHANNELS = ("gyro_x", "gyro_y", "gyro_z", "acc_x", "acc_y", "acc_z")  # the model contract's order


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


# --- The device-heading frame -------------------------------------------------------------------
# The HACF's yaw is arbitrary, so a network in it must find the walking direction from the motion
# alone (12-24 deg RMS error on OxIOD). Rotating each window about z so that x points along the
# device's own mean heading leaves the network to learn only the offset between where the phone
# points and where the person walks: zero in the hand, a habit of the placement in a pocket or bag.


def yaw_phasor(quat_wxyz: np.ndarray) -> np.ndarray:
    """(N,) complex: ``(w + i z)^2`` of each device->world quaternion.

    Its argument is the yaw of the pure rotation about z nearest (Frobenius) to the device's
    rotation R: ``atan2(R10 - R01, R00 + R11)``, and the phasor itself equals
    ``(R00 + R11 + i (R10 - R01)) / 2``, so summing phasors over frames gives the yaw nearest to
    all of them together. The sum is defined for every tilt; a frame whose nearest yaw is
    ill-defined (screen straight down: w = z = 0) contributes almost nothing. The sign of the
    quaternion does not matter.
    """
    q = np.asarray(quat_wxyz, dtype=np.float64)
    return (q[:, 0] + 1j * q[:, 3]) ** 2


HEADING_FRAMES = (Frame.DEVICE_HEADING, Frame.DEVICE_HEADING_FLIP)
# device_heading_flip takes the flipped heading where a span's mean x^2 + y^2 (sin^2 of half the
# tilt) is over this: tilt over 120 deg. Not 0.5 (90 deg): phones held upright sit at 90-100 deg,
# and where they are also rolled the two headings differ, so their windows would jump between
# them. OxIOD's training windows never exceed 0.73.
FACE_DOWN_ABOVE = 0.75


def heading_terms(quat_wxyz: np.ndarray) -> np.ndarray:
    """(N, 3) complex per frame: ``(w + i z)^2`` (the device's nearest-yaw phasor), ``(x + i y)^2``
    (the same phasor of the device turned half a turn about its own x axis: q (0, 1, 0, 0) =
    (-x, w, z, -y)) and ``x^2 + y^2`` (real: sin^2 of half the tilt, over 0.5 when the screen faces
    down). ``(w + i z)^2`` vanishes for a phone lying face down, where its yaw is noise; the flipped
    phasor is largest exactly there."""
    q = np.asarray(quat_wxyz, dtype=np.float64)
    return np.stack([(q[:, 0] + 1j * q[:, 3]) ** 2, (q[:, 1] + 1j * q[:, 2]) ** 2,
                     (q[:, 1] ** 2 + q[:, 2] ** 2).astype(np.complex128)], axis=1)


def phasor_cumsum(quat_wxyz: np.ndarray) -> np.ndarray:
    """(N + 1, 3) complex running sums of :func:`heading_terms`, zeros first: any span's heading
    by difference (``window_yaw_rad`` / ``span_yaw_rad``)."""
    return np.concatenate([np.zeros((1, 3), dtype=np.complex128), np.cumsum(heading_terms(quat_wxyz), axis=0)])


def span_yaw_rad(cumsum: np.ndarray, lo: np.ndarray, hi: np.ndarray, frame: str = Frame.DEVICE_HEADING) -> np.ndarray:
    """(K,) device heading of the frame spans ``[lo, hi)`` from :func:`phasor_cumsum` sums.

    ``device_heading``: the argument of the span's summed ``(w + i z)^2``. ``device_heading_flip``:
    the same unless the phone faces down over the span (mean ``x^2 + y^2`` over
    ``FACE_DOWN_ABOVE``, a tilt over 120 deg), there the argument of the summed flipped phasor.
    """
    return yaw_of_sums(cumsum[hi] - cumsum[lo], np.asarray(hi) - np.asarray(lo), frame)


def yaw_of_sums(sums: np.ndarray, count: np.ndarray | int, frame: str = Frame.DEVICE_HEADING) -> np.ndarray:
    """(K,) heading of (K, 3) summed :func:`heading_terms` over spans of (K,) frames each (or one count for all)."""
    if frame == Frame.DEVICE_HEADING_FLIP:
        down = sums[:, 2].real > FACE_DOWN_ABOVE * np.asarray(count)
        if down.any():
            return np.where(down, np.angle(sums[:, 1]), np.angle(sums[:, 0]))
    return np.angle(sums[:, 0])


def window_yaw_rad(cumsum: np.ndarray, starts: np.ndarray, window: int,
                   frame: str = Frame.DEVICE_HEADING) -> np.ndarray:
    """(K,) the device heading of each window ``[s, s + window)`` (``span_yaw_rad``)."""
    starts = np.asarray(starts)
    return span_yaw_rad(cumsum, starts, starts + window, frame)


def model_windows(features: np.ndarray, starts: np.ndarray, window: int, frame: str,
                  quat_wxyz: np.ndarray | None = None) -> np.ndarray:
    """(K, 6, window) float32: the windows of (N, 6) ``features`` at (K,) ``starts`` as a model in
    ``frame`` is fed them (a device-heading frame's turned by minus each window's heading, from
    the (N, 4) ``quat_wxyz`` the features were rotated with). ``inference.runner.run_windows``
    does the same batch by batch."""
    starts = np.asarray(starts, dtype=np.int64)
    windows = np.ascontiguousarray(np.lib.stride_tricks.sliding_window_view(features, window, axis=0)[starts],
                                   dtype=np.float32)
    if frame in HEADING_FRAMES:
        if quat_wxyz is None:
            raise ValueError(f"frame {frame!r} needs the device orientation")
        windows = rotate_windows_about_z(windows, -window_yaw_rad(phasor_cumsum(quat_wxyz), starts, window, frame))
    return windows


def rotate_windows_about_z(windows: np.ndarray, angle_rad: np.ndarray) -> np.ndarray:
    """(B, 6, W) windows of gyro + acceleration rotated about z by (B,) angles (counter-clockwise);
    returns a new float32 array."""
    return turn_windows_about_z(windows, np.cos(angle_rad).astype(np.float32), np.sin(angle_rad).astype(np.float32))


def turn_windows_about_z(windows: np.ndarray, cos: np.ndarray, sin: np.ndarray) -> np.ndarray:
    """``rotate_windows_about_z`` by the angles of (B,) float32 cosines and sines."""
    c, s = cos[:, None, None], sin[:, None, None]
    x, y = windows[:, 0::3], windows[:, 1::3]     # (B, 2, W): the x and y rows of gyro and acc
    out = np.empty(windows.shape, dtype=np.float32)
    out[:, 0::3] = c * x - s * y
    out[:, 1::3] = s * x + c * y
    out[:, 2::3] = windows[:, 2::3]
    return out
