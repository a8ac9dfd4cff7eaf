"""Walking direction as the device's heading plus the network's offset from it, low-passed.

A device-heading network estimates, per window, the offset between where the phone points and
where the person walks. While the phone stays in one grip that offset is near constant, and the
network's estimate of it is noisy (12-24 deg RMS in the hand on OxIOD). ``fuse_direction`` keeps
the network's speed and takes the direction from the device heading (turns at the gyro's rate)
plus the network's offset averaged over ``span_s`` seconds, each frame weighted by the network's
speed: a complementary filter, the gyro for fast changes of direction, the network for slow ones.
Measurements and the choice of the default span: ``models/notes/direction_fusion.md``.
"""

from __future__ import annotations

import numpy as np

from ronin_cli.core.frame import Frame, phasor_cumsum, span_yaw_rad


def centred_device_heading_rad(quat_wxyz: np.ndarray, window: int, frame: str = Frame.DEVICE_HEADING) -> np.ndarray:
    """(N,) device heading (rad, world frame) of the ``window``-frame span centred on each frame
    (shortened at the ends), by the same phasor mean the device-heading frame turns windows by."""
    n = quat_wxyz.shape[0]
    centre = np.arange(n)
    lo = np.clip(centre - window // 2, 0, n)
    hi = np.clip(lo + window, 1, n)
    lo = np.minimum(lo, hi - 1)
    return span_yaw_rad(phasor_cumsum(quat_wxyz), lo, hi, frame)


def box_mean(values: np.ndarray, frames: int) -> np.ndarray:
    """(N, ...) centred running mean over ``frames`` frames (fewer at the ends) of (N, ...) values."""
    n = values.shape[0]
    if frames <= 1 or n == 0:
        return values
    sums = np.concatenate([np.zeros((1,) + values.shape[1:], dtype=values.dtype), np.cumsum(values, axis=0)])
    centre = np.arange(n)
    lo = np.clip(centre - frames // 2, 0, n)
    hi = np.clip(centre + (frames - frames // 2), 0, n)
    count = (hi - lo).reshape((n,) + (1,) * (values.ndim - 1))
    return (sums[hi] - sums[lo]) / count


def fuse_direction(velocity_m_s: np.ndarray, quat_wxyz: np.ndarray, rate_hz: float, span_s: float,
                   window: int, frame: str = Frame.DEVICE_HEADING) -> np.ndarray:
    """(N, 2) world-frame velocity (m/s): the (N, 2) network velocity's speed, walking along the
    device heading (``centred_device_heading_rad`` over ``window`` frames of the (N, 4)
    device->world ``quat_wxyz``) plus the network's offset from it averaged over ``span_s``
    seconds. Where the averaged offset has no direction (standing still throughout the span) the
    network's own direction is kept. ``span_s`` <= 0 returns the velocity unchanged."""
    velocity_m_s = np.asarray(velocity_m_s, dtype=np.float64)
    if span_s <= 0 or velocity_m_s.shape[0] == 0:
        return velocity_m_s
    v = velocity_m_s[:, 0] + 1j * velocity_m_s[:, 1]
    heading = np.exp(1j * centred_device_heading_rad(quat_wxyz, window, frame))
    offset = box_mean(v * np.conj(heading), max(1, int(round(span_s * rate_hz))))
    magnitude = np.abs(offset)
    direction = np.where(magnitude > 1e-6, heading * offset / np.maximum(magnitude, 1e-12),
                         v / np.maximum(np.abs(v), 1e-12))
    fused = np.abs(v) * direction
    return np.stack([fused.real, fused.imag], axis=1)
